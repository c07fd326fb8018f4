"""The ILC per period on a 1-DOF wiping contact: the force error over 50 periods.

Run: ``python bench/periodic_learning.py``. Not part of the tests
(``tests/controllers/test_periodic.py::test_the_ilc_per_period_learns_the_force_error_down_and_
does_not_drift`` runs the noisy Q-filtered case and checks its bounds).

The scenario of that test: a ``PeriodicDMP`` (30 kernels) learned from one period of a 0.5 Hz
rhythm about 1.0 m (1 cm fundamental, 5 mm second harmonic), run at 200 Hz (dt = 5 ms) against a
surface at 1.005 m of 1000 N/m (free above; the tool leaves it in part of the cycle) with
F_d = 5 N. ``C = c e + F_c(phi)`` at the velocity level, c = 0.02 m/N (``check_periodic_gains``
accepts it), ``F_c`` a ``PeriodicILCMemory`` updated at the end of every period; seeded white
noise on the measured force. Printed per setting: the RMS force error (N) of periods 1, 2, 5, 10,
20 and 50, period 10 over period 1, and the mean of the last ten periods over the mean of the
best ten.
"""

from __future__ import annotations

import math

import numpy as np

from coupled_dmp.controllers.coupling import virtual_environment_force
from coupled_dmp.controllers.periodic import PeriodicDMP
from coupled_dmp.controllers.periodic_ilc import PeriodicILCMemory

FREQUENCY_HZ, DT = 0.5, 0.005


def rhythm() -> PeriodicDMP:
    t = np.arange(0.0, 1 / FREQUENCY_HZ + 1e-9, DT)
    w = 2 * math.pi * FREQUENCY_HZ
    y = 1.0 + 0.01 * np.sin(w * t) + 0.005 * np.sin(2 * w * t + 0.4)
    return PeriodicDMP(1, n_kernels=30).fit(t, y, frequency_hz=FREQUENCY_HZ)


def run(memory: PeriodicILCMemory, periods: int, noise: float, seed: int = 0) -> np.ndarray:
    """RMS force error (N) of each period."""
    dmp = rhythm()
    rng = np.random.default_rng(seed)
    rms, errors = [], []
    while dmp.periods < periods:
        force = virtual_environment_force(dmp.y[0], 1.005, 1000.0)
        measured = force + noise * rng.standard_normal() - 5.0
        memory.record(dmp.phase, measured, dmp.t)
        before = dmp.periods
        dmp.step(DT, memory.coupling(measured, dmp.phase))
        errors.append(force - 5.0)
        if dmp.periods > before:
            memory.update()
            rms.append(math.sqrt(np.mean(np.square(errors))))
            errors = []
    return np.array(rms)


def main() -> int:
    print("ILC per period, 1-DOF wiping contact (0.5 Hz, 1000 N/m, F_d = 5 N, c = 0.02 m/N, "
          "dt = 5 ms); RMS force error (N) of periods 1, 2, 5, 10, 20, 50")
    settings = [("Q = 0.99, no Q filter", dict(q=0.99)),
                ("Q = 1, Q filter 2 Hz", dict(q=1.0, q_filter_hz=2.0))]
    for label, options in settings:
        for noise in (0.0, 0.5):
            rms = run(PeriodicILCMemory(1, n_kernels=30, c=0.02, **options), 50, noise)
            shown = " ".join(f"{rms[i - 1]:.3f}" for i in (1, 2, 5, 10, 20, 50))
            best = np.mean(np.sort(rms)[:10])
            print(f"  {label:22s} noise {noise:.1f} N: {shown}; period 10 / 1 = "
                  f"{rms[9] / rms[0]:.3f}; last ten / best ten = {np.mean(rms[-10:]) / best:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
