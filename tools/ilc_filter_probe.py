"""Try a phase lead on the ILC's update, over many epochs of one scenario.

Run: ``python tools/ilc_filter_probe.py [--scenario contact-short] [--epochs 30] [--lead 1]
[--scenario-text YAML] [--out DIR]`` (after ``pip install -e .``). The package's own settings (``q``, ``l``,
``n_kernels``, the Q filter ``q_filter_hz``) are tried through ``--scenario-text``, e.g.
``"task: {arms: {left: {ilc: {q: 1.0, q_filter_hz: 2.0}}}}"``.

``--lead N`` replaces, in this process only, the one-sample-ahead error of ``ILCMemory.update``
(``update="error"``) by the error ``N`` samples ahead, ``F_c,i(k) = Q (F_c,i-1(k) + L c
e_i-1(k + N))`` (Bristow et al.'s time-shift learning: the coupling held at sample ``k`` shows in
the force only after the command path's delay); the Q filter and the kernel fit are the
package's. ``--lead 1`` is the package's own update. Runs the scenario with its experiment's
analysis into a temporary folder and prints the figure its target is judged on for every epoch
(``coupled_dmp.experiments.targets.long_learning_figure``), the best of the first ten and the
worst after it (the criterion of ``bench/long_learning.py``).
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Callable

import numpy as np

from coupled_dmp.controllers import ilc
from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.experiments.targets import long_learning_figure, stays_learned
from coupled_dmp.station.results import read_summary
from coupled_dmp.station.scenario import load_scenario


def with_lead(update: Callable, lead: int) -> Callable:
    """``update`` (``ILCMemory.update``) fed the error ``lead`` samples ahead instead of one:
    the errors are shifted by ``lead - 1`` samples (the last one repeated) before ``update``
    shifts them by one more."""

    def shifted(self, x_samples=None, error_samples=None, times=None):
        errors = np.asarray(error_samples, dtype=float).reshape(-1, self.n_dofs)
        extra = lead - 1
        if extra > 0:
            errors = np.vstack([errors[extra:], np.repeat(errors[-1:], extra, axis=0)])
        return update(self, x_samples, errors, times)

    return shifted


def main() -> None:
    """Runs the epochs and prints the figures and the criterion."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="contact-short")
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--lead", type=int, default=1)
    parser.add_argument("--scenario-text", default=None)
    parser.add_argument("--out", default=None,
                        help="keep the run's folder here (default: a temporary one)")
    arguments = parser.parse_args()
    if arguments.lead < 1:
        parser.error(f"--lead must be >= 1, got {arguments.lead}")
    if arguments.epochs < 11:
        parser.error(f"--epochs must be at least 11, got {arguments.epochs}")
    scenario = load_scenario(arguments.scenario, overrides_text=arguments.scenario_text)
    ilc.ILCMemory.update = with_lead(ilc.ILCMemory.update, arguments.lead)
    with tempfile.TemporaryDirectory() as scratch:
        out = arguments.out or scratch
        run_experiment(scenario, arguments.epochs, out, quiet=True,
                       scenario_name=arguments.scenario, replays="none")
        summary = read_summary(out)
    values = [long_learning_figure(summary, record, arguments.scenario)
              for record in summary["epochs"]]
    verdict = stays_learned(values)
    print("figure per epoch:", " ".join(f"{value:.4g}" for value in values))
    print(f"lead {arguments.lead}: best of epochs 1-10 {verdict['best']:.4g} (epoch "
          f"{verdict['best_epoch']}), worst after it {verdict['worst_after']:.4g} (epoch "
          f"{verdict['worst_epoch']}), ratio {verdict['ratio']:.3f}")


if __name__ == "__main__":
    main()
