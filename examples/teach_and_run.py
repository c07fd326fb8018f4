"""Teach the station a motion from a recorded demonstration file, run it, and read it back.

Run it with::

    python examples/teach_and_run.py results/taught                      # the packaged stroke
    python examples/teach_and_run.py results/taught --demonstration my_teach_in.csv \
        --duration 8 --goal-offset 0.0 0.05 0.0 --plot results/taught.png

The demonstration is a CSV (header ``t,x,y,z`` and optionally ``qw,qx,qy,qz``; times in s,
positions in m) or NPZ file, e.g. one written by ``coupled-dmp record``; the default is the
recorded handwriting stroke the package ships (``station/scenario/demonstrations/``: a 12 cm
"C" from the LASA handwriting dataset). The script gives it to a scenario's arm as
``motion.demonstration`` (relative to its first sample, so it starts at the arm's tool), with an
optional new duration and a goal moved by ``--goal-offset`` (the stroke is turned and scaled to
reach it), and runs the scenario's epochs through the harness. It then reads the result folder
back and prints, per epoch, how far the tool's measured path stayed from the demonstration (as
moved onto the task), and the fit's figures from ``summary.json``. Headless; a few seconds of
wall time per epoch of ``free-air``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from coupled_dmp.controllers.demonstration import load_demonstration
from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.runs.results import read_results
from coupled_dmp.station.scenario import SCENARIOS_FILE, load_scenario

#: The handwriting stroke shipped with the package.
PACKAGED_STROKE = SCENARIOS_FILE.parent / "demonstrations" / "lasa_cshape_1.csv"


def taught_overrides(arm: str, demonstration: Path, duration_s: float | None,
                     goal_offset_m: list[float] | None, n_kernels: int) -> str:
    """The YAML overrides that teach ``arm`` the motion of ``demonstration``: its path from
    the arm's start, in ``duration_s`` (None: the recording's own), to its own goal moved by
    ``goal_offset_m`` (m, world), on ``n_kernels`` kernels; uncoupled unless the scenario
    couples it."""
    motion = {"demonstration": {"file": str(demonstration.resolve())}, "n_kernels": n_kernels,
              "duration_s": duration_s, "goal_m": None, "displacement_m": None,
              "via_m": None}
    if goal_offset_m is not None:
        recorded = load_demonstration(demonstration)
        motion["displacement_m"] = (recorded.position[-1] - recorded.position[0]
                                    + np.asarray(goal_offset_m)).tolist()
    return json.dumps({"task": {"arms": {arm: {"motion": motion}}}})


def main(argv: list[str] | None = None) -> int:
    """Teach, run, read back; print the per-epoch path errors (``--json``: one document)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", type=Path, help="result folder (created; must be new)")
    parser.add_argument("--demonstration", type=Path, default=PACKAGED_STROKE,
                        help="CSV or NPZ file of the tool pose (default: the packaged stroke)")
    parser.add_argument("--scenario", default="free-air",
                        help="the scenario whose arm is taught (default free-air)")
    parser.add_argument("--arm", default="left", help="the arm to teach (default left)")
    parser.add_argument("--epochs", type=int, default=1, help="number of epochs (default 1)")
    parser.add_argument("--duration", type=float, default=None,
                        help="the motion's duration (s; default: the recording's)")
    parser.add_argument("--goal-offset", type=float, nargs=3, default=None, metavar="M",
                        help="move the goal by dx dy dz (m, world)")
    parser.add_argument("--kernels", type=int, default=60, help="DMP kernels (default 60)")
    parser.add_argument("--plot", type=Path, default=None, help="write the paths to this PNG")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args(argv)

    # Every file and key is checked here, before anything runs: a bad file raises an error
    # that names it and the problem.
    scenario = load_scenario(args.scenario, overrides_text=taught_overrides(
        args.arm, args.demonstration, args.duration, args.goal_offset, args.kernels))
    plan = plan_task(scenario, args.scenario)[args.arm]
    taught = plan.taught
    run_experiment(scenario, args.epochs, args.out_dir, quiet=True, scenario_name=args.scenario)

    summary, epochs = read_results(args.out_dir)
    fit = summary["task"][args.arm]["demonstration"]
    rows = []
    for record, arrays in zip(summary["epochs"], epochs, strict=True):
        times = arrays["time_s"]
        during = times <= taught.mean.t[-1]
        demonstrated = np.stack([np.interp(times, taught.mean.t, taught.mean.position[:, axis])
                                 for axis in range(3)], axis=1)
        measured = arrays[f"{args.arm}.measured_position_m"]
        error = np.linalg.norm(measured - demonstrated, axis=1)[during]
        rows.append({"epoch": record["epoch"], "path_rms_m": float(np.sqrt(np.mean(error**2))),
                     "path_max_m": float(error.max()),
                     "final_position_m": measured[-1].tolist()})
    if args.plot is not None:
        _plot(args.plot, taught.mean.position, epochs, args.arm)
    if args.json:
        print(json.dumps({"demonstration": fit, "goal_m": plan.goal_m.tolist(),
                          "start_m": plan.start_m.tolist(), "epochs": rows}))
        return 0
    print(f"taught {args.arm} arm of {args.scenario!r} by {', '.join(fit['files'])}: "
          f"{fit['duration_s']:.2f} s, scale {fit['scale']:.3f}, fit {1e3 * fit['fit_rms_m']:.2f} "
          f"mm RMS from rest")
    for row in rows:
        print(f"epoch {row['epoch']}: measured path {1e3 * row['path_rms_m']:.2f} mm RMS, "
              f"{1e3 * row['path_max_m']:.2f} mm at most from the demonstration")
    print(f"saved in {args.out_dir}")
    return 0


def _plot(path: Path, demonstrated: np.ndarray, epochs: list[dict], arm: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(5, 5))
    axes.plot(demonstrated[:, 0], demonstrated[:, 1], "k--", label="demonstration (moved)")
    for index, arrays in enumerate(epochs, start=1):
        measured = arrays[f"{arm}.measured_position_m"]
        axes.plot(measured[:, 0], measured[:, 1], label=f"epoch {index}")
    axes.set_xlabel("x (m, world)")
    axes.set_ylabel("y (m, world)")
    axes.set_aspect("equal")
    axes.legend()
    figure.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(figure)


if __name__ == "__main__":
    sys.exit(main())
