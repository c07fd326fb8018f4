"""Does learning stay learned? Every named task scenario run for 30 epochs.

Run: ``python bench/long_learning.py [--epochs 30] [--out results/long] [--only NAME ...]
[--scenario-text YAML] [--resume]`` (after ``pip install -e .``); about 35 min on one core of the
2-core machine.

Each scenario runs with its own analysis into ``OUT/<name>``. The figure judged per epoch is the
one its target is judged on: the true peak contact force (F_d = 0) or the contact phase's true RMS
force error (a desired force) for the contact scenarios, the larger final hand difference for the
lift, the true peak bar force for the carries, the largest distance error of the spring for the
virtual-spring scenarios, the true peak force for a scenario without an analysis
(``contact-short``). The criterion (issue: "learning that stays learned"): no epoch after
the best of the first ten is more than 25 % above that best. Prints one Markdown row per
scenario and writes the rows to ``OUT/long_learning.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.experiments.targets import STAY_FIRST, long_learning_figure, stays_learned
from coupled_dmp.station.runs.results import read_summary
from coupled_dmp.station.scenario import load_scenario, scenario_names


def task_scenarios() -> list[str]:
    """The named scenarios that have a task."""
    return [name for name in scenario_names() if load_scenario(name).task.arms]


def main(argv: list[str] | None = None) -> int:
    """Runs the scenarios, prints the table; 0 when every one is met."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--out", default="results/long")
    parser.add_argument("--only", nargs="*", default=None)
    parser.add_argument("--scenario-text", default=None,
                        help="YAML overrides applied to every scenario run (e.g. an ILC's q)")
    parser.add_argument("--resume", action="store_true")
    arguments = parser.parse_args(argv)
    if arguments.epochs < STAY_FIRST + 1:
        parser.error(f"--epochs must be at least {STAY_FIRST + 1}, got {arguments.epochs}")
    names = task_scenarios()
    if arguments.only:
        unknown = sorted(set(arguments.only) - set(names))
        if unknown:
            parser.error(f"--only: not a named task scenario: {unknown}")
        names = [name for name in names if name in arguments.only]
    out = Path(arguments.out)
    rows = []
    print("| scenario | figure | best of epochs 1-10 | worst after it | ratio (<= 1.25) | wall |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name in names:
        folder = out / name
        start = time.perf_counter()
        scenario = load_scenario(name, overrides_text=arguments.scenario_text)
        run_experiment(scenario, arguments.epochs, folder, quiet=True,
                       scenario_name=name, replays="none",
                       resume=arguments.resume and folder.exists())
        wall = time.perf_counter() - start
        summary = read_summary(folder)
        values = [long_learning_figure(summary, record, name) for record in summary["epochs"]]
        verdict = stays_learned(values)
        rows.append({"scenario": name, "values": values, "wall_s": wall, **verdict})
        print(f"| `{name}` | {', '.join(f'{v:.4g}' for v in values)} | {verdict['best']:.4g} "
              f"(epoch {verdict['best_epoch']}) | {verdict['worst_after']:.4g} (epoch "
              f"{verdict['worst_epoch']}) | {verdict['ratio']:.3f} "
              f"{'met' if verdict['met'] else '**not met**'} | {wall / 60:.1f} min |",
              flush=True)
    (out / "long_learning.json").write_text(json.dumps(rows, indent=1))
    return 0 if all(row["met"] for row in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
