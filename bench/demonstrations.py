"""How well recorded demonstrations are fitted and moved: the figures of docs/results.md,
"Demonstrations from files".

Run: ``python bench/demonstrations.py [--duration 6] [--kernels 60] [--json]`` from the
repository root. Not part of the tests; numpy only (no simulation), a few seconds.

For every LASA stroke of ``tests/data/lasa`` (human handwriting, 12 cm; tests/data/README.md),
its times scaled to ``--duration`` s, resampled every 5 ms (200 Hz) and smoothed over 0.1 s:

- the fit: the RMS and largest distance between the DMP run from the recording's first position
  and velocity and the recording, as a percentage of the stroke's extent (target 1 %);
- the DMP run from rest (as on the station), its RMS distance from the recording;
- the run-on after the motion's end: the largest distance from the goal over one more duration,
  without and with the fitted rest (``controllers.demonstration.REST_FRACTION``);
- the stroke moved to a goal 10 cm away in its plane: the RMS distance between the DMP run,
  mapped back by the inverse of the similarity map, and the recording (target 2 mm);

and for the three ``Sshape`` strokes fitted together: their spread (RMS and largest distance
from their mean) and the fit's RMS distance from that mean (target: within the spread).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from coupled_dmp.controllers.demonstration import (
    REST_FRACTION,
    checked_demonstration,
    fit_demonstrations,
    load_demonstration,
    moved_demonstration,
    position_spread,
    prepare_demonstration,
    similarity_map,
)

LASA = Path(__file__).resolve().parents[1] / "tests" / "data" / "lasa"
PERIOD_S = 0.005
SMOOTHING_S = 0.1
START = np.array([0.6, 0.4, 1.0])


def _prepared(path: Path, duration_s: float):
    recorded = load_demonstration(path)
    scaled = checked_demonstration(recorded.t * duration_s / recorded.duration_s,
                                   recorded.position, None, recorded.source)
    return prepare_demonstration(scaled, PERIOD_S, SMOOTHING_S)


def _moved(prepared, goal=None):
    goal = START + prepared.goal - prepared.start if goal is None else goal
    mapping = similarity_map(prepared.start, prepared.goal, START, goal, 0.01)
    return moved_demonstration(prepared, mapping, prepared.duration_s), mapping


def _run(dmp, target, from_rest: bool, extra_s: float = 0.0) -> np.ndarray:
    """The DMP's positions at ``target``'s samples (and ``extra_s`` after), from rest or from
    the recording's first velocity."""
    dmp.reset(target.position[0], None if from_rest else target.velocity[0])
    dt = float(target.t[1] - target.t[0])
    steps = len(target.t) - 1 + int(round(extra_s / dt))
    positions = [dmp.y.copy()]
    for _ in range(steps):
        positions.append(dmp.step(dt)[0].copy())
    return np.array(positions)


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def stroke_row(path: Path, duration_s: float, kernels: int) -> dict[str, float | str]:
    """The figures of one stroke (module docstring); lengths in mm."""
    prepared = _prepared(path, duration_s)
    moved, _ = _moved(prepared)
    n = len(moved.t)
    dmp = fit_demonstrations([moved], kernels)
    plain = fit_demonstrations([moved], kernels, rest_fraction=0.0)
    fit_error = np.linalg.norm(_run(dmp, moved, False) - moved.position, axis=1)
    rest_error = np.linalg.norm(_run(dmp, moved, True) - moved.position, axis=1)
    run_on = np.linalg.norm(_run(dmp, moved, False, duration_s)[n:] - moved.goal, axis=1)
    plain_run_on = np.linalg.norm(_run(plain, moved, False, duration_s)[n:] - moved.goal, axis=1)
    vector = prepared.goal - prepared.start
    side = np.cross([0.0, 0.0, 1.0], vector / np.linalg.norm(vector))
    far, mapping = _moved(prepared, START + vector + 0.10 * side)
    far_run = _run(fit_demonstrations([far], kernels), far, False)
    back = (far_run - START) @ mapping.rotation / mapping.scale + prepared.start
    extent = moved.extent_m
    speed = np.linalg.norm(moved.velocity, axis=1)
    return {"file": path.name, "extent_mm": 1e3 * extent,
            "start_speed_pct": 100.0 * speed[0] / speed.max(),
            "end_speed_pct": 100.0 * speed[-1] / speed.max(),
            "fit_rms_pct": 100.0 * _rms(fit_error) / extent,
            "fit_max_mm": 1e3 * float(fit_error.max()),
            "from_rest_rms_mm": 1e3 * _rms(rest_error),
            "run_on_mm": 1e3 * float(run_on.max()),
            "run_on_without_rest_mm": 1e3 * float(plain_run_on.max()),
            "goal_10cm_shape_rms_mm": 1e3 * _rms(np.linalg.norm(back - prepared.position,
                                                                axis=1)),
            "goal_10cm_scale": mapping.scale}


def several_row(duration_s: float, kernels: int) -> dict[str, float]:
    """The three Sshape strokes fitted together; lengths in mm."""
    moved = [_moved(_prepared(LASA / f"lasa_sshape_{index}.csv", duration_s))[0]
             for index in range(3)]
    spread_rms, spread_worst = position_spread(moved)
    mean = np.mean([demonstration.position for demonstration in moved], axis=0)
    dmp = fit_demonstrations(moved, kernels)
    dmp.reset(mean[0], np.mean([d.velocity[0] for d in moved], axis=0))
    dt = float(moved[0].t[1] - moved[0].t[0])
    run = np.array([dmp.y.copy()] + [dmp.step(dt)[0].copy() for _ in range(len(mean) - 1)])
    return {"spread_rms_mm": 1e3 * spread_rms, "spread_worst_mm": 1e3 * spread_worst,
            "fit_to_mean_rms_mm": 1e3 * _rms(np.linalg.norm(run - mean, axis=1))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=6.0, help="motion duration (s)")
    parser.add_argument("--kernels", type=int, default=60, help="DMP kernels")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    options = parser.parse_args(argv)
    rows = [stroke_row(path, options.duration, options.kernels)
            for path in sorted(LASA.glob("*.csv"))]
    several = several_row(options.duration, options.kernels)
    if options.json:
        print(json.dumps({"strokes": rows, "several": several, "rest_fraction": REST_FRACTION}))
        return 0
    print(f"{options.duration:g} s, {options.kernels} kernels, 200 Hz, smoothing {SMOOTHING_S} s")
    header = ("file", "start %", "end %", "fit RMS %", "fit max mm", "from rest mm",
              "run-on mm", "no rest mm", "10 cm shape mm")
    print(" | ".join(header))
    for row in rows:
        print(f"{row['file']} | {row['start_speed_pct']:.0f} | {row['end_speed_pct']:.0f} | "
              f"{row['fit_rms_pct']:.2f} | {row['fit_max_mm']:.2f} | "
              f"{row['from_rest_rms_mm']:.2f} | {row['run_on_mm']:.2f} | "
              f"{row['run_on_without_rest_mm']:.2f} | {row['goal_10cm_shape_rms_mm']:.3f}")
    print(f"Sshape 0-2 together: spread {several['spread_rms_mm']:.2f} mm RMS "
          f"({several['spread_worst_mm']:.2f} mm at most), fit {several['fit_to_mean_rms_mm']:.2f}"
          " mm RMS from their mean")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
