"""Try a Q filter and a phase lead on the ILC's update, over many epochs of one scenario.

Run: ``python tools/ilc_filter_probe.py [--scenario contact-short] [--epochs 30]
[--cutoff-hz 0] [--lead 1] [--scenario-text YAML]`` (after ``pip install -e .``).

Replaces, in this process only, ``ILCMemory.update`` (``update="error"``) by Bristow's form with a
zero-phase filter: ``F_c,i = Q filt(F_c,i-1 + L c e_i-1(k + lead))``, ``filt`` a second-order
Butterworth low-pass at ``--cutoff-hz`` run forwards and backwards over the epoch's samples (none
at 0), then the same kernel fit. ``--cutoff-hz 0 --lead 1`` is the package's own update. Prints
the true peak force of every epoch, the best of the first ten and the worst after it (the
long-learning criterion of ``bench/long_learning.py``).
"""

from __future__ import annotations

import argparse
import tempfile

import numpy as np
from scipy.signal import butter, filtfilt

from coupled_dmp.controllers import ilc
from coupled_dmp.experiments.targets import stays_learned
from coupled_dmp.station.harness import run_epochs
from coupled_dmp.station.scenario import load_scenario


def filtered_update(cutoff_hz: float, lead: int, rate_hz: float):
    """An ``ILCMemory.update`` for ``update="error"`` with the filter and lead above."""

    def update(self, x_samples=None, error_samples=None, times=None):
        x = np.asarray(x_samples, dtype=float)
        errors = np.asarray(error_samples, dtype=float).reshape(-1, self.n_dofs)
        innovation = np.vstack([errors[lead:], np.repeat(errors[-1:], lead, axis=0)])
        targets = self.basis.evaluate(self.weights_, x) + self.l * self.c * innovation
        if cutoff_hz > 0.0:
            b, a = butter(2, cutoff_hz / (rate_hz / 2.0))
            targets = filtfilt(b, a, targets, axis=0)
        self.weights_ = self.basis.fit(x, self.q * targets, ridge=self.ridge)
        self.history_.append(self.weights_.copy())
        self.start_epoch()
        return self.weights_.copy()

    return update


def main() -> None:
    """Runs the epochs and prints the peaks and the criterion."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="contact-short")
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--cutoff-hz", type=float, default=0.0)
    parser.add_argument("--lead", type=int, default=1)
    parser.add_argument("--scenario-text", default=None)
    arguments = parser.parse_args()
    if arguments.lead < 1:
        parser.error(f"--lead must be >= 1, got {arguments.lead}")
    scenario = load_scenario(arguments.scenario, overrides_text=arguments.scenario_text)
    ilc.ILCMemory.update = filtered_update(arguments.cutoff_hz, arguments.lead,
                                           float(scenario.controller_rate_hz))
    with tempfile.TemporaryDirectory() as out:
        records = run_epochs(scenario, arguments.epochs, out, quiet=True,
                             scenario_name=arguments.scenario, replays="none")
    peaks = [record["true_peak_force_N"] for record in records]
    verdict = stays_learned(peaks)
    print("true peak force per epoch (N):", " ".join(f"{value:.2f}" for value in peaks))
    print(f"cutoff {arguments.cutoff_hz:g} Hz, lead {arguments.lead}: best of epochs 1-10 "
          f"{verdict['best']:.2f} N (epoch {verdict['best_epoch']}), worst after it "
          f"{verdict['worst_after']:.2f} N, ratio {verdict['ratio']:.2f}")


if __name__ == "__main__":
    main()
