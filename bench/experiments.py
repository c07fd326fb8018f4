"""The paper's five experiments (and those beyond it) on the simulated iiwa pair, with their
epoch counts and targets.

Run: ``python bench/experiments.py [--out results/experiments] [--only NAME ...] [--resume]``
(after ``pip install -e .``). Not part of the tests: the full runs take minutes each.

For every scenario it runs ``coupled_dmp.experiments.registry.run_experiment`` with the paper's
number of epochs (``coupled_dmp.experiments.targets``) into ``OUT/<scenario>``, draws the
figures, and prints per scenario the target, the figure reached, whether the target is met, and
the wall time per epoch against the simulated time of an epoch (the real-time rate of the whole
closed loop).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from coupled_dmp.experiments import registry
from coupled_dmp.experiments.registry import analysis_for, draw_figures
from coupled_dmp.experiments.targets import EPOCHS as EXPERIMENTS
from coupled_dmp.station.runs.results import SUMMARY_FILE
from coupled_dmp.station.scenario import load_scenario


def run_experiment(name: str, epochs: int, out_dir: Path, resume: bool) -> list[str]:
    """Run one experiment and return its report lines."""
    scenario = load_scenario(name)
    module = analysis_for(scenario)
    started = time.perf_counter()
    records = registry.run_experiment(scenario, epochs, out_dir, resume=resume, quiet=False,
                                      scenario_name=name)
    wall = time.perf_counter() - started
    draw_figures(out_dir)
    summary = json.loads((out_dir / SUMMARY_FILE).read_text())
    lines = []
    for label, (reached, description, met) in module.evaluate(summary).items():
        target = module.TARGETS.get(label, "")
        verdict = "met" if met else "NOT MET"
        shown = f"{reached:.4g}" if isinstance(reached, float) else str(reached)
        lines.append(f"  {label}: {description} = {shown}; target: {target} -> {verdict}")
    sim = sum(record["sim_time_s"] for record in records)
    epoch_wall = sum(record["wall_time_s"] for record in records)
    if records:
        lines.append(f"  {len(records)} epochs of {records[-1]['sim_time_s']:.1f} s simulated: "
                     f"{epoch_wall / len(records):.1f} s wall per epoch "
                     f"({sim / max(epoch_wall, 1e-9):.2f}x real time; whole run {wall:.0f} s "
                     "with build and figures)")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/experiments", help="folder of the results")
    parser.add_argument("--only", nargs="*", default=None, choices=sorted(EXPERIMENTS),
                        help="run only these scenarios")
    parser.add_argument("--resume", action="store_true",
                        help="continue runs already saved in --out")
    arguments = parser.parse_args(argv)
    names = arguments.only or list(EXPERIMENTS)
    report = []
    for name in names:
        print(f"== {name} ({EXPERIMENTS[name]} epochs)", flush=True)
        lines = run_experiment(name, EXPERIMENTS[name], Path(arguments.out) / name,
                               arguments.resume)
        report.append((name, lines))
        print("\n".join(lines), flush=True)
    print("\nsummary")
    for name, lines in report:
        print(name)
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
