"""Where learning holds: each paper experiment with one condition changed at a time.

Run: ``python bench/robustness.py [--out results/robustness] [--workers 2] [--only NAME ...]
[--resume]`` (after ``pip install -e .``); about half an hour with 2 workers on a 2-core machine.

Every experiment of ``coupled_dmp.experiments.targets`` runs its paper epoch count with one
change from the named scenario per point: the environment's stiffness (the box's hydroelastic
modulus x0.5, x2, x4, and for the contact tasks the stiffness the coupling states, which the
gain checks use; the held bar is rigid), the controller rate (30 and 1000 Hz against 200 Hz),
the wrist sensor's force noise (0.5 and 1.0 N std, noise seed 0; for the contact experiments
over ten seeds with ``bench/noise_seeds.py`` instead), the box's friction (0.5, 0.7 against 0.9),
the object's mass (0.5 and 2 kg against 1 kg) and the obstacles' positions (+-3 cm). All points
run in one process pool (``coupled_dmp.experiments.sweep.run_points``), each into
``OUT/<scenario>/<condition>``; the script prints one Markdown table (condition, target figure,
met or not) and writes it with the rows to ``OUT/robustness.json``. A resumed run skips the
points whose folders are complete.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from coupled_dmp.experiments import sweep
from coupled_dmp.experiments.targets import EPOCHS

#: The box of the contact experiments (Pa) and of the lift.
CONTACT_MODULUS_PA = 2.27e4
LIFT_MODULUS_PA = 1.0e6


def _stiffness(modulus_pa: float, stated_n_per_m: float | None = None) -> list[tuple[str, dict]]:
    """The box's modulus x0.5, x2, x4; for a contact task also the coupling's stated stiffness,
    which is the box's own (the gain check with the arm in the loop uses it)."""
    points = []
    for factor in (0.5, 2.0, 4.0):
        overrides = {"boxes.box.hydroelastic_modulus_pa": f"{factor * modulus_pa:g}"}
        if stated_n_per_m is not None:
            overrides["task.arms.left.coupling.stiffness_n_per_m"] = f"{factor * stated_n_per_m:g}"
        points.append((f"stiffness x{factor:g}", overrides))
    return points


def _one(label: str, key: str, value: str) -> tuple[str, dict]:
    return label, {key: value}


RATE = [_one("rate 30 Hz", "controller_rate_hz", "30"),
        _one("rate 1000 Hz", "controller_rate_hz", "1000")]
#: contact-force's lead is in seconds (``ilc.lead_s``), so only the rate changes; its 15 Hz Q
#: filter, at the 15 Hz Nyquist frequency of a 30 Hz controller, goes to 10 Hz there.
FORCE_RATE = [
    ("rate 30 Hz", {"controller_rate_hz": "30", "task.arms.left.ilc.q_filter_hz": "10"}),
    ("rate 1000 Hz", {"controller_rate_hz": "1000"}),
]
NOISE = [_one(f"noise {sigma} N", "sensor.force_noise_std_n", sigma) for sigma in ("0.5", "1.0")]
FRICTION = [_one(f"friction {mu}", "boxes.box.friction", mu) for mu in ("0.5", "0.7")]
BOX_MASS = [_one(f"mass {mass} kg", "boxes.box.mass_kg", mass) for mass in ("0.5", "2.0")]
BAR_MASS = [_one(f"mass {mass} kg", "bars.bar.mass_kg", mass) for mass in ("0.5", "2.0")]
BALL = [_one("ball y -3 cm", "obstacles.ball.position_m", "[0.7, 0.42, 1.0]"),
        _one("ball y +3 cm", "obstacles.ball.position_m", "[0.7, 0.48, 1.0]")]
FOAM = [_one("foam x -3 cm", "obstacles.foam.position_m", "[0.72, -0.4, 0.9]"),
        _one("foam x +3 cm", "obstacles.foam.position_m", "[0.78, -0.4, 0.9]")]
#: The soft box's stiffness under the pad (N/m), as the contact scenarios state it.
CONTACT_STIFFNESS_N_PER_M = 1000.0

#: Scenario -> its conditions: (label, {dotted key: YAML value}).
#: The contact experiments' noise rows are measured over ten noise seeds instead, with their
#: median and worst (``bench/noise_seeds.py``): one seed's figure says little there.
GRID: dict[str, list[tuple[str, dict]]] = {
    "contact-box": _stiffness(CONTACT_MODULUS_PA, CONTACT_STIFFNESS_N_PER_M) + RATE,
    "contact-force": _stiffness(CONTACT_MODULUS_PA, CONTACT_STIFFNESS_N_PER_M) + FORCE_RATE,
    "bimanual-lift": _stiffness(LIFT_MODULUS_PA) + RATE + NOISE + FRICTION + BOX_MASS,
    "bimanual-carry": RATE + NOISE + BAR_MASS + BALL,
    "bimanual-carry-two-obstacles": RATE + NOISE + BAR_MASS + BALL + FOAM,
}


def _folder_name(label: str) -> str:
    return "".join(character if character.isalnum() or character in ".-" else "_"
                   for character in label)


def _describe(row: dict) -> str:
    if row["status"] != "complete":
        return f"{row['status']}: {(row['error'] or '').splitlines()[0][:160]}"
    value = row["target_value"]
    shown = "-" if value is None else f"{value:.4g}"
    return f"{shown} ({'met' if row['target_met'] else 'NOT met'})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/robustness", help="folder of the results")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    parser.add_argument("--only", nargs="*", default=None, choices=sorted(GRID),
                        help="only these experiments")
    parser.add_argument("--resume", action="store_true", help="keep complete points")
    arguments = parser.parse_args(argv)
    out = Path(arguments.out)
    if out.exists() and not arguments.resume and any(out.iterdir()):
        parser.error(f"--out {out} is not empty: pass --resume or choose another folder")
    tasks, labels = [], {}
    for scenario_name in arguments.only or list(GRID):
        for label, overrides in GRID[scenario_name]:
            index = len(tasks) + 1
            folder = out / scenario_name / _folder_name(label)
            tasks.append(sweep.PointTask(index, scenario_name, None, None, dict(overrides),
                                         EPOCHS[scenario_name], str(folder)))
            labels[index] = (scenario_name, label)
    for task in tasks:  # every point's scenario, checked before anything runs
        sweep.load_point_scenario(task)
    started = time.perf_counter()
    rows = {}
    for row in sweep.run_points(tasks, arguments.workers, None):
        rows[row["point"]] = row
        scenario_name, label = labels[row["point"]]
        print(f"{scenario_name:30s} {label:16s} {_describe(row)}  "
              f"[{row['wall_time_s']:.0f} s]", flush=True)
    elapsed = time.perf_counter() - started
    lines = ["| experiment | condition | target figure (met?) | epoch 1 -> last |",
             "| --- | --- | --- | --- |"]
    for task in tasks:
        row = rows[task.index]
        scenario_name, label = labels[task.index]
        figures = "; ".join(
            f"{key} {row['first'][key]:.3g} -> {row['last'][key]:.3g}"
            for key in row["first"] if isinstance(row["first"][key], float))
        lines.append(f"| {scenario_name} | {label} | {_describe(row)} | {figures} |")
    table = "\n".join(lines)
    print(f"\n{table}\n\n{len(tasks)} points in {elapsed / 60:.1f} min wall")
    out.mkdir(parents=True, exist_ok=True)
    (out / "robustness.json").write_text(json.dumps(
        {"rows": [rows[task.index] | {"scenario": labels[task.index][0],
                                      "condition": labels[task.index][1]} for task in tasks],
         "table": table, "wall_time_s": elapsed}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
