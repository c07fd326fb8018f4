"""Accuracy of ``frequency.estimate_frequency`` on seeded synthetic demonstrations.

Run: ``python bench/periodic_frequency.py [--cases 400] [--seed 26]``. Not part of the tests
(``tests/controllers/test_periodic.py`` checks a few of these cases against the 1 % target).

Each case: 2 to 5 periods of a fundamental of 0.2-3 Hz; 1-3 DOFs, each a sum of 1-4 harmonics
of random amplitudes and phases (in one case of four the first DOF's second harmonic is 2-3x its
fundamental); a linear drift of up to 20 % of the signal's RMS over the recording; white noise
of ``--noise`` (default 5 %) of the signal's RMS; 100-400 samples per period on average, each
sample time jittered uniformly by up to 40 % of the mean sample period (uneven sampling).
Printed: the median, 95th percentile and worst relative error (%), and the share within 1 %.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from coupled_dmp.controllers.frequency import estimate_frequency


def case(rng: np.random.Generator, noise: float) -> tuple[np.ndarray, np.ndarray, float]:
    """One synthetic demonstration: ``(t, y, frequency_hz)``."""
    frequency = rng.uniform(0.2, 3.0)
    periods = rng.uniform(2.0, 5.0)
    per_period = rng.integers(100, 401)
    n = int(periods * per_period)
    duration = periods / frequency
    step = duration / (n - 1)
    t = np.arange(n) * step + rng.uniform(-0.4, 0.4, n) * step
    t[0], t[-1] = 0.0, duration
    t = np.sort(t)
    n_dofs = int(rng.integers(1, 4))
    columns = []
    for dof in range(n_dofs):
        count = int(rng.integers(1, 5))
        amplitudes = rng.uniform(0.1, 1.0, count) / np.arange(1, count + 1)
        amplitudes[0] = 1.0
        if dof == 0 and count >= 2 and rng.uniform() < 0.25:
            amplitudes[1] = rng.uniform(2.0, 3.0)
        phases = rng.uniform(0.0, 2 * np.pi, count)
        signal = sum(a * np.sin(2 * np.pi * (k + 1) * frequency * t + p)
                     for k, (a, p) in enumerate(zip(amplitudes, phases)))
        rms = np.sqrt(np.mean(signal**2))
        signal = signal + rng.uniform(-0.2, 0.2) * rms * t / duration
        columns.append(rng.uniform(-1, 1) + signal + rng.normal(0.0, noise * rms, n))
    return t, np.column_stack(columns), frequency


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=400)
    parser.add_argument("--seed", type=int, default=26)
    parser.add_argument("--noise", type=float, default=0.05, help="noise std / signal RMS")
    arguments = parser.parse_args(argv)
    rng = np.random.default_rng(arguments.seed)
    errors = []
    start = time.perf_counter()
    for _ in range(arguments.cases):
        t, y, frequency = case(rng, arguments.noise)
        errors.append(abs(estimate_frequency(t, y) - frequency) / frequency)
    elapsed = time.perf_counter() - start
    errors = 100.0 * np.array(errors)
    print(f"estimate_frequency on {arguments.cases} cases (seed {arguments.seed}, noise "
          f"{100 * arguments.noise:g} % of RMS, 2-5 periods, uneven sampling): relative error "
          f"median {np.median(errors):.4f} %, 95th percentile {np.percentile(errors, 95):.4f} %, "
          f"worst {errors.max():.4f} %; within 1 %: {np.mean(errors < 1.0) * 100:.1f} % of "
          f"cases; {1e3 * elapsed / arguments.cases:.1f} ms per estimate")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
