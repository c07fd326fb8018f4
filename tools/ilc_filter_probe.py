"""Try other ILC settings on one scenario over many epochs, against the long-learning criterion.

Run: ``python tools/ilc_filter_probe.py [--scenario contact-short] [--epochs 30]
[--scenario-text YAML] [--out DIR]`` (after ``pip install -e .``). The settings are the package's
own (``q``, ``l``, ``n_kernels``, the Q filter ``q_filter_hz``, the lead ``lead_s`` in s,
``compensate_tool_inertia``), tried through ``--scenario-text``, e.g.
``"task: {arms: {left: {ilc: {q: 1.0, q_filter_hz: 2.0, lead_s: 0.03}}}}"``. Runs the scenario
with its experiment's analysis into ``--out`` (default: a temporary folder) and prints the figure
its target is judged on for every epoch (``coupled_dmp.experiments.targets.long_learning_figure``),
the best of the first ten and the worst after it (the criterion of ``bench/long_learning.py``).
"""

from __future__ import annotations

import argparse
import tempfile

from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.experiments.targets import long_learning_figure, stays_learned
from coupled_dmp.station.runs.results import read_summary
from coupled_dmp.station.scenario import load_scenario


def main() -> None:
    """Runs the epochs and prints the figures and the criterion."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="contact-short")
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--scenario-text", default=None)
    parser.add_argument("--out", default=None,
                        help="keep the run's folder here (default: a temporary one)")
    arguments = parser.parse_args()
    if arguments.epochs < 11:
        parser.error(f"--epochs must be at least 11, got {arguments.epochs}")
    scenario = load_scenario(arguments.scenario, overrides_text=arguments.scenario_text)
    with tempfile.TemporaryDirectory() as scratch:
        out = arguments.out or scratch
        run_experiment(scenario, arguments.epochs, out, quiet=True,
                       scenario_name=arguments.scenario, replays="none")
        summary = read_summary(out)
    values = [long_learning_figure(summary, record, arguments.scenario)
              for record in summary["epochs"]]
    verdict = stays_learned(values)
    print("figure per epoch:", " ".join(f"{value:.4g}" for value in values))
    print(f"best of epochs 1-10 {verdict['best']:.4g} (epoch {verdict['best_epoch']}), worst "
          f"after it {verdict['worst_after']:.4g} (epoch {verdict['worst_epoch']}), ratio "
          f"{verdict['ratio']:.3f}")


if __name__ == "__main__":
    main()
