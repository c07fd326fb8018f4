"""Cost of the DMP core against movement_primitives and a plain numpy Euler loop.

Run: ``python bench/dmp_core.py [--repeats 9]`` (from the repository root or after
``pip install -e .``). Not part of the tests.

One task for everyone: a 3-DOF minimum-jerk demonstration, 15 s sampled at dt = 1 ms
(15 001 samples), from (1.35, 0.0, 0.3) m to (1.0, 0.2, 0.5) m, encoded on 50 kernels with
alpha_z = 48, beta_z = 12. Measured, each as the best (and median) of ``--repeats`` runs, all
runs taken in turn (see ``measure``):

- learning: ``DMP.fit(t, y)`` / ``DMP.imitate(T, Y)``, derivatives by finite differences in both;
- closed-loop step: 15 000 calls of ``DMP.step(dt)`` / ``DMP.step(y, yd)``, per call (ours also
  with both couplings given, and for 1 DOF);
- open loop: ``DMP.rollout(dt)`` / ``DMP.open_loop()``, per step;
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

A second table runs the pose task: the same positions with an orientation turning 70 deg about
one axis (minimum jerk, 15 s), ``PoseDMP.fit`` / ``step(dt)`` against movement_primitives'
``CartesianDMP.imitate`` / ``step`` (its default RK4 and quaternion step functions). Targets:
learning at least 5x faster, the step no slower.

A third table runs a periodic task: a 3-DOF wiping rhythm at 0.5 Hz (a figure eight in x-y
with a pressing z that has a second harmonic), one period (2 s) sampled at 1 ms learned on 50
von Mises kernels, then 15 000 closed-loop steps (7.5 periods). ``PeriodicDMP.fit`` (frequency
given, derivatives by finite differences; also with the frequency estimated from 5 periods) and
``PeriodicDMP.step(dt)`` against pydmps' ``DMPs_rhythmic.imitate_path`` / ``step`` (run with
its period of 2 pi in its own time and dt = 2 pi / 2000, so that one period is 2000 steps, as
ours). pydmps (``pip install pydmps``) is not a dependency either: without it its rows are
skipped. Targets: learning at least 5x faster, the step no slower. ``--periodic-only`` runs just
this table.
"""

from __future__ import annotations

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # before numpy is imported; see the docstring

import argparse
import gc
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from coupled_dmp.controllers.dmp import DMP, minimum_jerk
from coupled_dmp.controllers.orientation import (
    PoseDMP,
    minimum_jerk_orientation,
    quaternion_exp,
    quaternion_multiply,
    rotation_vector_between,
)
from coupled_dmp.controllers.periodic import PeriodicDMP

DT = 0.001
DURATION = 15.0
N_KERNELS = 50
START = np.array([1.35, 0.0, 0.3])
GOAL = np.array([1.0, 0.2, 0.5])
N_STEPS = int(round(DURATION / DT))
#: The pose task's orientations: 70 deg about a tilted axis, over the same 15 s.
START_Q = quaternion_exp(np.array([0.1, -0.2, 0.3]))
GOAL_Q = quaternion_multiply(quaternion_exp(np.array([1.0, 2.0, -0.5]) / np.sqrt(5.25)
                                            * np.radians(70.0) / 2.0), START_Q)


@dataclass
class Timing:
    """Best and median wall time of repeated runs, in seconds per run."""

    best: float
    median: float

    def per(self, count: int, scale: float) -> str:
        return f"{self.best / count * scale:8.2f} ({self.median / count * scale:7.2f})"


def measure(runs: dict[str, Callable[[], object]], repeats: int) -> dict[str, Timing]:
    """Time every run ``repeats`` times, round-robin; each timed call follows an untimed one.

    Round-robin, so that a burst of load from other processes hits all runs alike rather than
    whichever happened to be measured at the time; the untimed call just before each timed one
    gives every run warm caches, as repeating it back to back (``timeit``) would. The garbage
    collector is off while timing.
    """
    times: dict[str, list[float]] = {name: [] for name in runs}
    gc.disable()
    try:
        for _ in range(repeats):
            for name, run in runs.items():
                run()
                start = time.perf_counter()
                run()
                times[name].append(time.perf_counter() - start)
    finally:
        gc.enable()
    return {name: Timing(min(t), statistics.median(t)) for name, t in times.items()}


@dataclass
class Row:
    """One table row: names of its runs in ``measure``'s result, and its errors vs the demo."""

    label: str
    learning: str | None = None
    step: str | None = None
    open_loop: str | None = None
    step_rms_mm: float | None = None
    open_loop_rms_mm: float | None = None


def demonstration() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(N_STEPS + 1) * DT
    y, _, _ = minimum_jerk(START, GOAL, DURATION, t)
    return t, y


def rms_mm(path: np.ndarray, reference: np.ndarray) -> float:
    n = min(len(path), len(reference))
    return float(np.sqrt(np.mean((path[:n] - reference[:n]) ** 2)) * 1e3)


def numpy_euler_loop(dmp: DMP, dt: float, n_steps: int) -> np.ndarray:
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


def closed_loop(dmp: DMP, n_steps: int, **couplings: np.ndarray) -> np.ndarray:
    dmp.reset()
    path = np.empty((n_steps, dmp.n_dofs))
    for k in range(n_steps):
        path[k] = dmp.step(DT, **couplings)[0]
    return path


def movement_primitives_runs(t, y):
    """Runs and rows for movement_primitives' DMP, and a note on what was found."""
    try:
        from movement_primitives.dmp import DMP
        from movement_primitives.dmp._dmp import DMP_STEP_FUNCTIONS
    except ImportError as error:
        return {}, [], f"movement_primitives not importable ({error}); its rows are skipped"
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
    dmp.imitate(t, y)

    def stepped(name):
        dmp.reset()
        position, velocity = dmp.start_y.copy(), dmp.start_yd.copy()
        path = np.empty((N_STEPS, 3))
        for k in range(N_STEPS):
            position, velocity = dmp.step(position, velocity, step_function=name)
            path[k] = position
        return path

    runs = {"mp learning": lambda: dmp.imitate(t, y)}
    rows = []
    for name in step_functions:
        runs[f"mp step {name}"] = lambda name=name: stepped(name)
        runs[f"mp open {name}"] = lambda name=name: dmp.open_loop(step_function=name)
        rows.append(Row(
            f"movement_primitives DMP, {name}", "mp learning", f"mp step {name}",
            f"mp open {name}", rms_mm(stepped(name), y[1:]),
            rms_mm(dmp.open_loop(step_function=name)[1], y),
        ))
    return runs, rows, note


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="runs per measurement (best of)")
    parser.add_argument("--periodic-only", action="store_true",
                        help="only the periodic table (PeriodicDMP against pydmps)")
    arguments = parser.parse_args(argv)
    repeats = arguments.repeats
    if arguments.periodic_only:
        periodic(repeats)
        return 0

    t, y = demonstration()
    ours = DMP(3, n_kernels=N_KERNELS).fit(t, y)
    single = DMP(1, n_kernels=N_KERNELS).fit(t, y[:, 0])
    zeros = np.zeros(3)
    runs = {
        "fit": lambda: ours.fit(t, y),
        "step": lambda: closed_loop(ours, N_STEPS),
        "step coupled": lambda: closed_loop(
            ours, N_STEPS, velocity_coupling=zeros, acceleration_coupling=zeros
        ),
        "step 1 DOF": lambda: closed_loop(single, N_STEPS),
        "rollout": lambda: ours.rollout(DT),
        "euler": lambda: numpy_euler_loop(ours, DT, N_STEPS),
    }
    rows = [
        Row("coupled-dmp DMP (exact ZOH)", "fit", "step", "rollout",
            rms_mm(closed_loop(ours, N_STEPS), y[1:]), rms_mm(ours.rollout(DT).y, y[1:])),
        Row("  same, step with C_v and C_a given", step="step coupled"),
        Row("  same, 1 DOF", step="step 1 DOF"),
        Row("plain numpy Euler loop", step="euler", open_loop="euler",
            open_loop_rms_mm=rms_mm(numpy_euler_loop(ours, DT, N_STEPS), y[1:])),
    ]
    peer_runs, peer_rows, note = movement_primitives_runs(t, y)
    runs.update(peer_runs)
    rows += peer_rows
    timings = measure(runs, repeats)

    print(f"3-DOF min-jerk, {DURATION:g} s at dt = {DT * 1e3:g} ms ({N_STEPS} steps), "
          f"{N_KERNELS} kernels; best (median) of {repeats} interleaved runs; "
          f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}")
    print(note)
    header = (f"{'':40s} {'learning ms':>18s} {'step us/step':>18s} {'open loop us/step':>18s}"
              f" {'RMS mm step/open':>18s}")
    print(header)
    print("-" * len(header))
    blank = f"{'-':>18s}"
    for row in rows:
        fit_text = timings[row.learning].per(1, 1e3) if row.learning else blank
        step_text = timings[row.step].per(N_STEPS, 1e6) if row.step else blank
        open_text = timings[row.open_loop].per(N_STEPS, 1e6) if row.open_loop else blank
        rms_text = " / ".join(
            "-" if v is None else f"{v:.4f}" for v in (row.step_rms_mm, row.open_loop_rms_mm)
        )
        print(f"{row.label:40s} {fit_text:>18s} {step_text:>18s} {open_text:>18s} {rms_text:>18s}")

    best = {name: timing.best for name, timing in timings.items()}
    print()
    print(f"plain numpy Euler loop / our step: {best['euler'] / best['step']:.2f}")
    if not peer_rows:
        pose(repeats)
        periodic(repeats)
        return 0
    ratios = [
        ("learning", best["mp learning"] / best["fit"], 10.0),
        ("open loop (our rollout)", min(best[r.open_loop] for r in peer_rows) / best["rollout"],
         10.0),
        ("closed-loop step (their fastest)",
         min(best[r.step] for r in peer_rows) / best["step"], 1.0),
    ]
    print("ratios, movement_primitives / ours (best times):")
    for name, ratio, target in ratios:
        verdict = "meets" if ratio >= target else "MISSES"
        print(f"  {name:34s} {ratio:7.2f}x   target >= {target:g}x: {verdict}")
    pose(repeats)
    periodic(repeats)
    return 0


def pose(repeats: int) -> None:
    """The pose task (position and orientation) against movement_primitives' CartesianDMP."""
    try:
        from movement_primitives.dmp import CartesianDMP
    except ImportError as error:
        print(f"\npose DMP: movement_primitives' CartesianDMP not importable ({error}); skipped")
        return
    t, y = demonstration()
    q = minimum_jerk_orientation(START_Q, GOAL_Q, DURATION, t)[0]
    ours = PoseDMP(n_kernels=N_KERNELS).fit(t, y, q)
    theirs = CartesianDMP(execution_time=DURATION, dt=DT, n_weights_per_dim=N_KERNELS,
                          int_dt=DT, alpha_y=48.0, beta_y=12.0)
    demonstrated = np.hstack([y, q])
    theirs.imitate(t, demonstrated)

    def our_steps() -> np.ndarray:
        ours.reset()
        path = np.empty((N_STEPS, 4))
        for k in range(N_STEPS):
            path[k] = ours.step(DT)[1]
        return path

    def their_steps() -> np.ndarray:
        theirs.reset()
        state, velocity = theirs.start_y.copy(), np.zeros(6)
        path = np.empty((N_STEPS, 4))
        for k in range(N_STEPS):
            state, velocity = theirs.step(state, velocity)
            path[k] = state[3:]
        return path

    timings = measure({"our fit": lambda: ours.fit(t, y, q),
                       "their fit": lambda: theirs.imitate(t, demonstrated),
                       "our step": our_steps, "their step": their_steps}, repeats)
    errors = {name: np.degrees(np.linalg.norm(rotation_vector_between(path, q[1:]), axis=1))
              for name, path in (("ours", our_steps()), ("theirs", their_steps()))}
    print(f"\npose DMP (3-DOF position + unit-quaternion orientation, the same task, 70 deg "
          f"about one axis in {DURATION:g} s); best (median) of {repeats}")
    print(f"{'':40s} {'learning ms':>18s} {'step us/step':>18s} {'RMS deg step':>14s}")
    print(f"{'coupled-dmp PoseDMP':40s} {timings['our fit'].per(1, 1e3):>18s} "
          f"{timings['our step'].per(N_STEPS, 1e6):>18s} "
          f"{np.sqrt(np.mean(errors['ours'] ** 2)):14.4f}")
    print(f"{'movement_primitives CartesianDMP':40s} {timings['their fit'].per(1, 1e3):>18s} "
          f"{timings['their step'].per(N_STEPS, 1e6):>18s} "
          f"{np.sqrt(np.mean(errors['theirs'] ** 2)):14.4f}")
    learning = timings["their fit"].best / timings["our fit"].best
    step = timings["their step"].best / timings["our step"].best
    print(f"ratios, CartesianDMP / ours: learning {learning:.2f}x (target >= 5x: "
          f"{'meets' if learning >= 5.0 else 'MISSES'}), step {step:.2f}x (target >= 1x: "
          f"{'meets' if step >= 1.0 else 'MISSES'})")


PERIODIC_HZ = 0.5
PERIODIC_SAMPLES = 2000  # one period at DT


def wiping(t: np.ndarray) -> np.ndarray:
    """The periodic task's positions (m), (n, 3): a figure eight in x-y about (0.6, 0.0) m and a
    pressing z about 0.3 m with a second harmonic."""
    w = 2 * np.pi * PERIODIC_HZ * t
    return np.stack([0.6 + 0.1 * np.sin(w), 0.05 * np.sin(2 * w),
                     0.3 + 0.01 * np.cos(w) + 0.005 * np.sin(2 * w + 0.4)], axis=1)


def periodic(repeats: int) -> None:
    """The periodic task against pydmps' DMPs_rhythmic."""
    t = np.arange(PERIODIC_SAMPLES + 1) * DT  # one period, both ends
    y = wiping(t)
    t_five = np.arange(5 * PERIODIC_SAMPLES + 1) * DT
    y_five = wiping(t_five)
    ours = PeriodicDMP(3, n_kernels=N_KERNELS).fit(t, y, frequency_hz=PERIODIC_HZ)
    estimated = PeriodicDMP(3, n_kernels=N_KERNELS)
    reference = wiping(np.arange(1, N_STEPS + 1) * DT)

    def our_steps() -> np.ndarray:
        ours.reset()
        path = np.empty((N_STEPS, 3))
        for k in range(N_STEPS):
            path[k] = ours.step(DT)[0]
        return path

    runs = {"our fit": lambda: ours.fit(t, y, frequency_hz=PERIODIC_HZ),
            "our fit estimated": lambda: estimated.fit(t_five, y_five),
            "our step": our_steps}
    try:
        from pydmps.dmp_rhythmic import DMPs_rhythmic
    except ImportError as error:
        theirs, note = None, f"pydmps not importable ({error}); its rows are skipped"
    else:
        from importlib.metadata import PackageNotFoundError, version

        try:
            note = f"pydmps {version('pydmps')}"
        except PackageNotFoundError:
            note = "pydmps (version unknown)"
        theirs = DMPs_rhythmic(n_dmps=3, n_bfs=N_KERNELS, dt=2 * np.pi / PERIODIC_SAMPLES,
                               ay=np.full(3, 48.0), by=np.full(3, 12.0))
        demonstrated = y[:-1].T.copy()  # one period, without the repeated end

        def their_steps() -> np.ndarray:
            theirs.reset_state()
            path = np.empty((N_STEPS, 3))
            for k in range(N_STEPS):
                path[k] = theirs.step()[0]
            return path

        theirs.imitate_path(demonstrated)
        runs["their fit"] = lambda: theirs.imitate_path(demonstrated)
        runs["their step"] = their_steps
    timings = measure(runs, repeats)
    estimated.fit(t_five, y_five)
    print(f"\nperiodic DMP (3-DOF wiping rhythm at {PERIODIC_HZ:g} Hz, one period of "
          f"{PERIODIC_SAMPLES} samples learned, {N_KERNELS} kernels, {N_STEPS} steps of "
          f"{DT * 1e3:g} ms); best (median) of {repeats}; {note}")
    print(f"{'':40s} {'learning ms':>18s} {'step us/step':>18s} {'RMS mm step':>14s}")
    print(f"{'coupled-dmp PeriodicDMP':40s} {timings['our fit'].per(1, 1e3):>18s} "
          f"{timings['our step'].per(N_STEPS, 1e6):>18s} "
          f"{rms_mm(our_steps(), reference):14.4f}")
    print(f"{'  same, 5 periods, frequency estimated':40s} "
          f"{timings['our fit estimated'].per(1, 1e3):>18s} {'-':>18s} {'-':>14s}"
          f"   ({estimated.frequency_hz:.6f} Hz)")
    if theirs is None:
        return
    print(f"{'pydmps DMPs_rhythmic':40s} {timings['their fit'].per(1, 1e3):>18s} "
          f"{timings['their step'].per(N_STEPS, 1e6):>18s} "
          f"{rms_mm(their_steps(), reference):14.4f}")
    learning = timings["their fit"].best / timings["our fit"].best
    step = timings["their step"].best / timings["our step"].best
    print(f"ratios, DMPs_rhythmic / ours: learning {learning:.2f}x (target >= 5x: "
          f"{'meets' if learning >= 5.0 else 'MISSES'}), step {step:.2f}x (target >= 1x: "
          f"{'meets' if step >= 1.0 else 'MISSES'})")


if __name__ == "__main__":
    raise SystemExit(main())
