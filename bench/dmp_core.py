"""Cost of the DMP core against movement_primitives and a plain numpy Euler loop.

Run: ``python bench/dmp_core.py [--repeats 7]`` (from the repository root or after
``pip install -e .``). Not part of the tests.

One task for everyone: a 3-DOF minimum-jerk demonstration, 15 s sampled at dt = 1 ms
(15 001 samples), from (1.35, 0.0, 0.3) m to (1.0, 0.2, 0.5) m, encoded on 50 kernels with
alpha_z = 48, beta_z = 12. Measured, each as the best (and median) of ``--repeats`` runs:

- learning: ``Dmp.fit(t, y)`` / ``DMP.imitate(T, Y)``, derivatives by finite differences in both;
- closed-loop step: 15 000 calls of ``Dmp.step(dt)`` / ``DMP.step(y, yd)``, per call (ours also
  with both couplings given, and for 1 DOF);
- open loop: ``Dmp.rollout(dt)`` / ``DMP.open_loop()``, per step;
- a plain numpy loop of the same equations with explicit Euler steps, written out below.

movement_primitives (``pip install movement_primitives``; it is not a dependency of this
project) is optional: without it its rows are skipped. Its DMP is run with ``int_dt = dt``
(one integration step per call) and with each step function it offers: the Cython Euler and
RK4 ones when its extension is built, else the pure Python ones.

BLAS runs on one thread (``OPENBLAS_NUM_THREADS=1``, also for OpenMP and MKL) unless these
variables are set already: on a small machine shared with other work, a threaded BLAS waits for
busy cores and makes the learning times of both libraries several times slower and erratic. Run
e.g. ``OPENBLAS_NUM_THREADS=2 python bench/dmp_core.py`` to measure with threads.

Targets: our open-loop rollout and our learning at least 10x faster than movement_primitives,
our closed-loop step no slower than its fastest step.
"""

from __future__ import annotations

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # before numpy is imported; see the docstring

import argparse
import gc
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

# Run as a script from a checkout that is not installed: put the repository root on the path.
_ROOT = str(Path(__file__).resolve().parents[1])
if _ROOT not in sys.path:
    sys.path.append(_ROOT)

from controllers.dmp import Dmp, minimum_jerk  # noqa: E402

DT = 0.001
DURATION = 15.0
N_KERNELS = 50
START = np.array([1.35, 0.0, 0.3])
GOAL = np.array([1.0, 0.2, 0.5])
N_STEPS = int(round(DURATION / DT))


@dataclass
class Timing:
    """Best and median wall time of repeated runs, in seconds per run."""

    best: float
    median: float

    def per(self, count: int, scale: float) -> str:
        return f"{self.best / count * scale:8.2f} ({self.median / count * scale:7.2f})"


def measure(run: Callable[[], object], repeats: int) -> Timing:
    """Time ``run`` ``repeats`` times after one warm-up call, with the garbage collector off."""
    run()
    times = []
    gc.disable()
    try:
        for _ in range(repeats):
            start = time.perf_counter()
            run()
            times.append(time.perf_counter() - start)
    finally:
        gc.enable()
    return Timing(min(times), statistics.median(times))


def demonstration() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(N_STEPS + 1) * DT
    y, _, _ = minimum_jerk(START, GOAL, DURATION, t)
    return t, y


def rms_mm(path: np.ndarray, reference: np.ndarray) -> float:
    n = min(len(path), len(reference))
    return float(np.sqrt(np.mean((path[:n] - reference[:n]) ** 2)) * 1e3)


def numpy_euler_loop(dmp: Dmp, dt: float, n_steps: int) -> np.ndarray:
    """The same DMP equations, integrated by explicit Euler in a plain numpy loop."""
    centers, widths, weights = dmp.basis.centers, dmp.basis.widths, dmp.weights_
    alpha_z, beta_z, alpha_x, tau, goal = dmp.alpha_z, dmp.beta_z, dmp.alpha_x, dmp.tau, dmp.goal
    y, z, x = dmp.y0.copy(), np.zeros(dmp.n_dofs), 1.0
    path = np.empty((n_steps, dmp.n_dofs))
    for k in range(n_steps):
        psi = np.exp(-widths * (x - centers) ** 2)
        f = (weights @ psi) * (x / psi.sum())
        zd = (alpha_z * (beta_z * (goal - y) - z) + f) / tau
        y = y + z * (dt / tau)
        z = z + zd * dt
        x -= alpha_x * x / tau * dt
        path[k] = y
    return path


def closed_loop(dmp: Dmp, n_steps: int, **couplings: np.ndarray) -> np.ndarray:
    dmp.reset()
    path = np.empty((n_steps, dmp.n_dofs))
    for k in range(n_steps):
        path[k] = dmp.step(DT, **couplings)[0]
    return path


def movement_primitives_rows(t, y, repeats):
    """Rows for movement_primitives' DMP, or a reason why there are none."""
    try:
        from movement_primitives.dmp import DMP
        from movement_primitives.dmp._dmp import DMP_STEP_FUNCTIONS
    except ImportError as error:
        return [], f"movement_primitives not importable ({error}); its rows are skipped"
    import movement_primitives

    version = getattr(movement_primitives, "__version__", "?")
    cython = [name for name in ("euler-cython", "rk4-cython") if name in DMP_STEP_FUNCTIONS]
    step_functions = cython or ["euler", "rk4"]
    note = f"movement_primitives {version}, step functions: {', '.join(step_functions)}"
    if not cython:
        note += " (its Cython extension is not built: pure Python ones)"
    dmp = DMP(
        n_dims=3, execution_time=DURATION, dt=DT, n_weights_per_dim=N_KERNELS, int_dt=DT,
        alpha_y=48.0, beta_y=12.0,
    )
    learning = measure(lambda: dmp.imitate(t, y), repeats)
    rows = []
    for name in step_functions:
        def stepped(name=name):
            dmp.reset()
            position, velocity = dmp.start_y.copy(), dmp.start_yd.copy()
            path = np.empty((N_STEPS, 3))
            for k in range(N_STEPS):
                position, velocity = dmp.step(position, velocity, step_function=name)
                path[k] = position
            return path

        step = measure(stepped, repeats)
        open_loop = measure(lambda name=name: dmp.open_loop(step_function=name), repeats)
        _, open_path = dmp.open_loop(step_function=name)
        rows.append(
            (f"movement_primitives DMP, {name}", learning, step, open_loop,
             rms_mm(stepped(), y[1:]), rms_mm(open_path, y))
        )
    return rows, note


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="runs per measurement (best of)")
    repeats = parser.parse_args(argv).repeats

    t, y = demonstration()
    ours = Dmp(3, n_kernels=N_KERNELS)
    learning = measure(lambda: ours.fit(t, y), repeats)
    step = measure(lambda: closed_loop(ours, N_STEPS), repeats)
    rollout = measure(lambda: ours.rollout(DT), repeats)
    rows = [("coupled-dmp Dmp (exact ZOH)", learning, step, rollout,
             rms_mm(closed_loop(ours, N_STEPS), y[1:]), rms_mm(ours.rollout(DT).y, y[1:]))]
    zeros = np.zeros(3)
    coupled = measure(
        lambda: closed_loop(ours, N_STEPS, velocity_coupling=zeros, acceleration_coupling=zeros),
        repeats,
    )
    rows.append(("  same, step with C_v and C_a given", None, coupled, None, None, None))
    single = Dmp(1, n_kernels=N_KERNELS).fit(t, y[:, 0])
    rows.append(("  same, 1 DOF", None, measure(lambda: closed_loop(single, N_STEPS), repeats),
                 None, None, None))
    euler = measure(lambda: numpy_euler_loop(ours, DT, N_STEPS), repeats)
    rows.append(("plain numpy Euler loop", None, euler, euler, None,
                 rms_mm(numpy_euler_loop(ours, DT, N_STEPS), y[1:])))
    peer_rows, note = movement_primitives_rows(t, y, repeats)
    rows += peer_rows

    print(f"3-DOF min-jerk, {DURATION:g} s at dt = {DT * 1e3:g} ms ({N_STEPS} steps), "
          f"{N_KERNELS} kernels; best (median) of {repeats} runs; "
          f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}")
    print(note)
    header = (f"{'':40s} {'learning ms':>18s} {'step us/step':>18s} {'open loop us/step':>18s}"
              f" {'RMS mm step/open':>18s}")
    print(header)
    print("-" * len(header))
    blank = f"{'-':>18s}"
    for name, fit_time, step_time, open_time, step_rms, open_rms in rows:
        fit_text = fit_time.per(1, 1e3) if fit_time else blank
        step_text = step_time.per(N_STEPS, 1e6) if step_time else blank
        open_text = open_time.per(N_STEPS, 1e6) if open_time else blank
        rms_text = " / ".join("-" if v is None else f"{v:.4f}" for v in (step_rms, open_rms))
        print(f"{name:40s} {fit_text:>18s} {step_text:>18s} {open_text:>18s} {rms_text:>18s}")

    print()
    print(f"plain numpy Euler loop / our step: {euler.best / step.best:.2f}")
    if not peer_rows:
        return 0
    peer_learning = peer_rows[0][1]
    fastest_step = min(row[2].best for row in peer_rows)
    fastest_open = min(row[3].best for row in peer_rows)
    ratios = [
        ("learning", peer_learning.best / learning.best, 10.0),
        ("open loop (our rollout)", fastest_open / rollout.best, 10.0),
        ("closed-loop step (their fastest)", fastest_step / step.best, 1.0),
    ]
    print("ratios, movement_primitives / ours (best times):")
    for name, ratio, target in ratios:
        verdict = "meets" if ratio >= target else "MISSES"
        print(f"  {name:34s} {ratio:7.2f}x   target >= {target:g}x: {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
