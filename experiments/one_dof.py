"""The paper's one-DOF results, reproduced in simulation (Gams et al., IROS 2013).

Each function runs one figure or experiment and returns a plain dict of numbers and lists
(JSON-able). With ``series=True`` the dict also holds ``"series"``: the numpy time series the
plots in ``coupled_dmp.experiments.one_dof_figures`` are drawn from (not JSON-able; pop it first).

- ``fig1``: external limit, Eqs. (7)-(8).
- ``fig2``: force coupling at the velocity level, both levels, and the acceleration level only.
- ``fig11``: root locus of the coupled pair (Appendix).
- ``ilc_contact``: ILC against a box surface with F_d = 0 (Fig. 3), also with sensor noise and
  with Eq. (23) taken literally.
- ``ilc_desired_force``: ILC to a desired contact force of 4 N (Fig. 5).
- ``cooperative``: two coupled DMPs whose goals differ, learned to a common trajectory (Fig. 7).

Units: positions in m, forces in N, times in s. Every gain set is passed through
``coupled_dmp.controllers.stability.check_gains`` for its controller period before it runs.

Step size: Figs. 1 and 2 run at 1 ms. The ILC and cooperative runs default to 2 ms (7 500 steps
per 15 s epoch; the stretch before first contact runs open loop, see ``_contact_epochs``): at
1 ms their noise-free results agree with 2 ms within 1-2 % (docs/results.md lists both). The noisy
run depends on dt (white force noise per sample drives the position through the velocity-level
feedback, a jitter that grows like sqrt(dt)), so keep it at 2 ms or less. Fig. 2's gains need
dt below about 3 ms (``check_gains`` refuses larger ones).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from coupled_dmp.controllers.cooperative import CooperativeDMPs
from coupled_dmp.controllers.coupling import (
    ExternalLimit,
    ForceCoupling,
    virtual_environment_force,
)
from coupled_dmp.controllers.dmp import DMP, minimum_jerk
from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.stability import check_gains, root_locus
from coupled_dmp.controllers.validation import (
    require_finite,
    require_int_at_least,
    require_non_negative,
    require_positive,
)

N_KERNELS = 30
"""Kernels of every fitted DMP here."""

DEMO_DT = 0.001
"""Sample period of the minimum-jerk demonstrations (s)."""

# Fig. 1 and Fig. 2: 1.3 m -> 0.9 m in 5 s.
DESCENT = (1.3, 0.9, 5.0)
# Fig. 3 and Fig. 5: 1.35 m -> 1.0 m in 15 s against a box whose top is at 1.08 m.
APPROACH = (1.35, 1.0, 15.0)
BOX_SURFACE_M = 1.08
BOX_STIFFNESS_N_PER_M = 1000.0
# Cooperative pair: both start at 1.0 m, goals 1.3 m and 1.1 m (0.2 m apart), 5 s.
PAIR_START_M = 1.0
PAIR_GOALS_M = (1.3, 1.1)
PAIR_DURATION_S = 5.0


def fitted_dmp(start: float, goal: float, duration: float, n_kernels: int = N_KERNELS) -> DMP:
    """A one-DOF DMP fitted to the minimum-jerk path ``start -> goal`` (m) in ``duration`` s."""
    duration = require_positive("duration", duration)
    t = np.arange(0.0, duration + DEMO_DT / 2, DEMO_DT)
    return DMP(1, n_kernels=n_kernels).fit(t, *minimum_jerk(start, goal, duration, t))


def _steps(duration: float, dt: float) -> int:
    n_steps = int(round(duration / dt))
    if n_steps < 2:
        raise ValueError(f"dt must be well below the duration {duration} s, got {dt!r}")
    return n_steps


def _floats(values: np.ndarray | list[float]) -> list[float]:
    return [float(value) for value in values]


# ---------------------------------------------------------------------- Fig. 1
def fig1(dt: float = 0.001, gamma: float = 1e5, series: bool = False) -> dict[str, Any]:
    """External limit at 0.9 m on the 1.3 m -> 0.9 m, 5 s motion (Eqs. 7-8, gamma = 1e5).

    Returns ``min_y_m`` and ``final_y_m`` (after tau = 5 s), ``limit_m``, ``gap_m`` (how far
    short of the limit the motion comes to rest), ``uncoupled_final_y_m``, ``gamma``, ``dt_s``.
    """
    dt = require_positive("dt", dt)
    start, goal, duration = DESCENT
    limit_m = goal
    limit = ExternalLimit(limit_m, gamma=gamma)
    dmp = fitted_dmp(start, goal, duration)
    n_steps = _steps(duration, dt)
    dmp.reset()
    y = np.empty(n_steps + 1)
    y[0] = dmp.y[0]
    for k in range(n_steps):
        y[k + 1] = dmp.step(dt, limit(dmp.y))[0][0]
    uncoupled = np.concatenate([[start], dmp.rollout(dt).y[:, 0]])
    result: dict[str, Any] = {
        "min_y_m": float(y.min()),
        "final_y_m": float(y[-1]),
        "limit_m": limit_m,
        "gap_m": float(y.min() - limit_m),
        "uncoupled_final_y_m": float(uncoupled[-1]),
        "gamma": float(gamma),
        "dt_s": dt,
    }
    if series:
        result["series"] = {"t": dt * np.arange(n_steps + 1), "y": y, "y_uncoupled": uncoupled}
    return result


# ---------------------------------------------------------------------- Fig. 2
FIG2_SCHEMES = ("velocity", "velocity_acceleration", "acceleration")


def fig2(
    c: float = 0.5,
    c2: float = 30.0,
    stiffness: float = 1000.0,
    obstacle_m: float = 1.0,
    dt: float = 0.001,
    duration_factor: float = 2.0,
    series: bool = False,
) -> dict[str, Any]:
    """Force coupling against an obstacle at 1.0 m (k = 1000 N/m) on the Fig. 1 motion.

    Args:
        c: force gain (m/N). 0.5, the paper's ILC value: a moderate contact force (~2.3 N) and
            well inside the sampled-loop bound at 1 ms (c k < 1675 for c2 = 30, tau = 5 s).
        c2: acceleration-level gain (s), Fig. 2 uses 30.
        stiffness: obstacle stiffness k (N/m).
        obstacle_m: obstacle surface (m); free space above it.
        dt: controller period (s).
        duration_factor: run for this many tau so that the force settles (2: 10 s).

    Returns, for each of ``velocity``, ``velocity_acceleration``, ``acceleration``:
    ``peak_force_N``, ``final_force_N`` (at the end of the run), ``overshoot_N`` (peak minus
    final), ``max_penetration_m``; plus ``c``, ``c2``, ``stiffness_N_per_m``, ``obstacle_m``,
    ``duration_s``, ``dt_s``.
    """
    dt = require_positive("dt", dt)
    stiffness = require_non_negative("stiffness", stiffness)
    obstacle_m = require_finite("obstacle_m", obstacle_m)
    duration_factor = require_positive("duration_factor", duration_factor)
    start, goal, duration = DESCENT
    dmp = fitted_dmp(start, goal, duration)
    for scheme in FIG2_SCHEMES:
        check_gains(
            dmp.alpha_z, dmp.beta_z, dmp.tau, c, stiffness, c2 if scheme != "velocity" else 0.0,
            dt=dt, scheme=scheme, coupled_pair=False,
        )
    n_steps = _steps(duration_factor * duration, dt)
    result: dict[str, Any] = {
        "c": float(c),
        "c2": float(c2),
        "stiffness_N_per_m": stiffness,
        "obstacle_m": obstacle_m,
        "duration_s": n_steps * dt,
        "dt_s": dt,
    }
    curves = {}
    for scheme in FIG2_SCHEMES:
        scheme_c2 = c2 if scheme == "velocity_acceleration" else 0.0
        coupling = ForceCoupling(c, c2=scheme_c2, level=scheme)
        dmp.reset()
        y = np.empty(n_steps + 1)
        force = np.empty(n_steps + 1)
        for k in range(n_steps):
            y[k] = dmp.y[0]
            force[k] = virtual_environment_force(y[k], obstacle_m, stiffness)
            velocity_coupling, acceleration_coupling = coupling(force[k], dt)
            dmp.step(dt, velocity_coupling, acceleration_coupling)
        y[-1] = dmp.y[0]
        force[-1] = virtual_environment_force(y[-1], obstacle_m, stiffness)
        result[scheme] = {
            "peak_force_N": float(force.max()),
            "final_force_N": float(force[-1]),
            "overshoot_N": float(force.max() - force[-1]),
            "max_penetration_m": float(max(obstacle_m - y.min(), 0.0)),
        }
        curves[scheme] = {"y": y, "force": force}
    if series:
        result["series"] = {"t": dt * np.arange(n_steps + 1), **curves}
    return result


# ---------------------------------------------------------------------- Fig. 11
def fig11(
    alpha_z: float = 48.0,
    beta_z: float = 12.0,
    tau: float = 1.0,
    c2: float = 1.0,
    ck_max: float = 10000.0,
    n_points: int = 1001,
    series: bool = False,
) -> dict[str, Any]:
    """Root locus of the coupled pair for c k from 0 to 10000, c2 = 1, tau = 1 s.

    Returns ``velocity_acceleration_max_imag`` (derived matrix), ``..._paper`` (Eq. 27 as
    printed), ``acceleration_max_imag`` (rad/s), ``max_real`` of all poles (1/s, < 0: stable),
    and the sweep parameters.
    """
    n_points = require_int_at_least("n_points", n_points, 2)
    ck = np.linspace(0.0, require_positive("ck_max", ck_max), n_points)
    derived = root_locus(alpha_z, beta_z, tau, c2, ck, formula="derived")
    paper = root_locus(alpha_z, beta_z, tau, c2, ck, formula="paper")
    result: dict[str, Any] = {
        "velocity_acceleration_max_imag": derived.max_imag("velocity_acceleration"),
        "velocity_acceleration_max_imag_paper": paper.max_imag("velocity_acceleration"),
        "acceleration_max_imag": derived.max_imag("acceleration"),
        "max_real": float(
            max(np.max(derived.velocity_acceleration.real), np.max(derived.acceleration.real))
        ),
        "c2": float(c2),
        "tau_s": float(tau),
        "ck_max": float(ck_max),
    }
    if series:
        result["series"] = {
            "ck": ck,
            "velocity_acceleration": derived.velocity_acceleration,
            "velocity_acceleration_paper": paper.velocity_acceleration,
            "acceleration": derived.acceleration,
        }
    return result


# ---------------------------------------------------------------------- ILC against a surface
def contact_start_s(dt: float) -> float:
    """When the uncoupled Fig. 3 motion reaches the box surface (s): the F_d schedule's start."""
    start, goal, duration = APPROACH
    rollout = fitted_dmp(start, goal, duration).rollout(dt)
    below = np.flatnonzero(rollout.y[:, 0] <= BOX_SURFACE_M)
    return float(rollout.t[below[0]])


def _contact_epochs(
    memory: ILCMemory,
    n_epochs: int,
    dt: float,
    desired_force: np.ndarray,
    noise_sigma: float = 0.0,
    seed: int = 0,
) -> dict[str, np.ndarray]:
    """Run ``n_epochs`` of the approach against the box with the ILC coupling at velocity level.

    Sample k is the state at t_k = k dt: position ``y``, true force ``force``, and the measured
    error ``e = F + noise - F_d`` from which the coupling held over step k is computed.

    Lean loop: the feed-forward ``F_c`` of an epoch is evaluated once, at that epoch's phases (the
    phase schedule is the same in every epoch). Until the tool first reaches the surface the
    force is zero, so the coupling is known in advance and that stretch (two thirds of the
    epoch) runs open loop through ``DMP.rollout``, which equals stepping to round-off; from the
    first sample at or below the surface the loop is closed step by step.
    """
    start, goal, duration = APPROACH
    dmp = fitted_dmp(start, goal, duration)
    check_gains(
        dmp.alpha_z, dmp.beta_z, dmp.tau, memory.c, BOX_STIFFNESS_N_PER_M, 0.0, dt=dt,
        scheme="velocity", coupled_pair=False,
    )
    n_steps = _steps(duration, dt)
    times = dt * np.arange(n_steps)
    phases = np.exp(-dmp.alpha_x * times / dmp.tau)
    rng = np.random.default_rng(seed)
    positions = np.empty((n_epochs, n_steps + 1))
    forces = np.empty((n_epochs, n_steps + 1))
    for epoch in range(n_epochs):
        feedforward = memory.learned(phases)[:, 0]
        noise = noise_sigma * rng.standard_normal(n_steps) if noise_sigma > 0.0 else 0.0
        free_errors = noise - desired_force
        free_coupling = memory.c * free_errors + feedforward
        open_loop = dmp.rollout(dt, velocity_coupling=free_coupling[:, None])
        free_y = np.concatenate([dmp.y0, open_loop.y[:, 0]])
        touching = np.flatnonzero(free_y[:n_steps] <= BOX_SURFACE_M)
        first = int(touching[0]) if touching.size else n_steps
        y, force = positions[epoch], forces[epoch]
        errors = np.array(free_errors, copy=True)
        y[: first + 1] = free_y[: first + 1]
        force[: first + 1] = virtual_environment_force(
            y[: first + 1], BOX_SURFACE_M, BOX_STIFFNESS_N_PER_M
        )
        dmp.reset()
        if first > 0:
            # Continue from the open-loop state at t_first (tau y' = z + C_v gives z).
            dmp.y = open_loop.y[first - 1].copy()
            dmp.z = dmp.tau * open_loop.yd[first - 1] - free_coupling[first - 1]
            dmp.x = float(open_loop.x[first - 1])
            dmp.t = float(open_loop.t[first - 1])
        # The closed stretch on floats (``DMP.advance``: ``step``'s arithmetic without numpy's
        # per-call cost); F = k max(surface - y, 0) as ``virtual_environment_force``.
        state_y, state_z, state_x = dmp.y.tolist(), dmp.z.tolist(), dmp.x
        c, learned, free = memory.c, feedforward.tolist(), np.broadcast_to(
            free_errors, (n_steps,)).tolist()
        no_acceleration = [0.0]
        for k in range(first, n_steps):
            y_k = state_y[0]
            force_k = BOX_STIFFNESS_N_PER_M * max(BOX_SURFACE_M - y_k, 0.0)
            error_k = force_k + free[k]
            y[k], force[k], errors[k] = y_k, force_k, error_k
            state_y, state_z, state_x, _ = dmp.advance(
                dt, state_y, state_z, state_x, [c * error_k + learned[k]], no_acceleration)
        if first < n_steps:
            y[-1] = state_y[0]
            force[-1] = virtual_environment_force(y[-1], BOX_SURFACE_M, BOX_STIFFNESS_N_PER_M)
        memory.update(phases, errors, times)
    return {"t": dt * np.arange(n_steps + 1), "y": positions, "force": forces}


def _onsets(t: np.ndarray, forces: np.ndarray) -> list[float | None]:
    onsets: list[float | None] = []
    for force in forces:
        touching = np.flatnonzero(force > 0.0)
        onsets.append(float(t[touching[0]]) if touching.size else None)
    return onsets


def ilc_contact(
    n_epochs: int = 10,
    dt: float = 0.002,
    q: float = 0.99,
    l: float = 1.0,  # noqa: E741 - the paper's symbol L
    c: float = 0.5,
    noise_sigma: float = 0.5,
    seed: int = 0,
    series: bool = False,
) -> dict[str, Any]:
    """Fig. 3: min-jerk 1.35 m -> 1.0 m in 15 s against a 1000 N/m box at 1.08 m, F_d = 0.

    Runs ``n_epochs`` three times: noise-free with ``update="error"``, with Gaussian force noise
    of ``noise_sigma`` N (seeded) on the measured force, and noise-free with ``update="derivative"``
    (Eq. 23 as printed). Peaks are of the true (noise-free) contact force.

    Returns ``peak_force_N``, ``peak_force_noisy_N``, ``peak_force_derivative_N`` (lists per
    epoch), ``final_force_N``, ``final_y_m`` and ``contact_onset_s`` (noise-free run, per epoch;
    None if no contact), ``final_y_derivative_m`` (where the derivative variant ends: it loses
    the contact altogether rather than learning to touch lightly), and the parameters.
    """
    n_epochs = require_int_at_least("n_epochs", n_epochs, 1)
    dt = require_positive("dt", dt)
    noise_sigma = require_non_negative("noise_sigma", noise_sigma)
    n_steps = _steps(APPROACH[2], dt)
    no_force = np.zeros(n_steps)

    def memory(update: str) -> ILCMemory:
        return ILCMemory(1, n_kernels=N_KERNELS, q=q, l=l, c=c, update=update)

    clean = _contact_epochs(memory("error"), n_epochs, dt, no_force)
    noisy = _contact_epochs(
        memory("error"), n_epochs, dt, no_force, noise_sigma=noise_sigma, seed=seed
    )
    derivative = _contact_epochs(memory("derivative"), n_epochs, dt, no_force)
    result: dict[str, Any] = {
        "peak_force_N": _floats(clean["force"].max(axis=1)),
        "peak_force_noisy_N": _floats(noisy["force"].max(axis=1)),
        "peak_force_derivative_N": _floats(derivative["force"].max(axis=1)),
        "final_force_N": _floats(clean["force"][:, -1]),
        "final_y_m": _floats(clean["y"][:, -1]),
        "contact_onset_s": _onsets(clean["t"], clean["force"]),
        "final_y_derivative_m": _floats(derivative["y"][:, -1]),
        "surface_m": BOX_SURFACE_M,
        "stiffness_N_per_m": BOX_STIFFNESS_N_PER_M,
        "q": float(q),
        "l": float(l),
        "c": float(c),
        "noise_sigma_N": noise_sigma,
        "seed": int(seed),
        "dt_s": dt,
    }
    if series:
        start, goal, duration = APPROACH
        t = clean["t"]
        result["series"] = {
            "t": t,
            "y_desired": minimum_jerk(start, goal, duration, t)[0][:, 0],
            "clean": clean,
            "noisy": noisy,
            "derivative": derivative,
        }
    return result


def ilc_desired_force(
    n_epochs: int = 9,
    desired_force: float = 4.0,
    dt: float = 0.002,
    q: float = 0.99,
    l: float = 1.0,  # noqa: E741 - the paper's symbol L
    c: float = 0.5,
    series: bool = False,
) -> dict[str, Any]:
    """Fig. 5: the Fig. 3 motion learning to press with F_d = 4 N once in contact.

    "Once in contact" is a schedule, the same in every epoch: F_d = 0 before the time the
    uncoupled motion reaches the surface (``contact_start_s``) and ``desired_force`` from then on.

    Returns ``rms_error_N`` (per epoch, RMS of F - F_d over the contact phase), ``final_force_N``
    (per epoch), ``contact_start_s``, ``desired_force_N`` and the parameters.
    """
    n_epochs = require_int_at_least("n_epochs", n_epochs, 1)
    dt = require_positive("dt", dt)
    desired_force = require_finite("desired_force", desired_force)
    n_steps = _steps(APPROACH[2], dt)
    onset = contact_start_s(dt)
    t_samples = dt * np.arange(n_steps)
    schedule = np.where(t_samples >= onset - dt / 2, desired_force, 0.0)
    memory = ILCMemory(1, n_kernels=N_KERNELS, q=q, l=l, c=c)
    run = _contact_epochs(memory, n_epochs, dt, schedule)
    t = run["t"]
    in_contact = t >= onset - dt / 2
    errors = run["force"][:, in_contact] - desired_force
    result: dict[str, Any] = {
        "rms_error_N": _floats(np.sqrt(np.mean(errors**2, axis=1))),
        "final_force_N": _floats(run["force"][:, -1]),
        "contact_start_s": onset,
        "desired_force_N": desired_force,
        "q": float(q),
        "l": float(l),
        "c": float(c),
        "dt_s": dt,
    }
    if series:
        start, goal, duration = APPROACH
        result["series"] = {
            **run,
            "y_desired": minimum_jerk(start, goal, duration, t)[0][:, 0],
            "desired_force": np.where(in_contact, desired_force, 0.0),
        }
    return result


# ---------------------------------------------------------------------- cooperative pair
LEADER_FOLLOWER = {"lf_1_1": (1.0, 1.0), "lf_0_1": (0.0, 1.0)}


def cooperative(
    n_epochs: int = 5,
    dt: float = 0.002,
    stiffness: float = 100.0,
    q: float = 0.99,
    l: float = 1.0,  # noqa: E741 - the paper's symbol L
    c: float = 0.5,
    series: bool = False,
) -> dict[str, Any]:
    """Two one-DOF DMPs, 1.0 m -> 1.3 m and 1.0 m -> 1.1 m in 5 s, learn to move together.

    A virtual spring of ``stiffness`` N/m with desired distance 0 couples them (Eq. 14); one
    ILC memory learns C_i, given to DMP 1 as l_f1 C_i and to DMP 2 as -l_f2 C_i. Run for
    both adapt (``lf_1_1``) and DMP 1 leads (``lf_0_1``).

    Returns per case ``max_distance_error_m`` (per epoch, max |y1 - y2 - d_d| over the last 20 %
    of the motion) and ``leader_max_change_m`` (max |y1 - y1 uncoupled| over all epochs; exactly
    0 when DMP 1 leads), plus the parameters.
    """
    n_epochs = require_int_at_least("n_epochs", n_epochs, 1)
    dt = require_positive("dt", dt)
    stiffness = require_non_negative("stiffness", stiffness)
    desired_distance = 0.0
    n_steps = _steps(PAIR_DURATION_S, dt)
    times = dt * np.arange(n_steps)
    result: dict[str, Any] = {
        "stiffness_N_per_m": stiffness,
        "desired_distance_m": desired_distance,
        "goals_m": list(PAIR_GOALS_M),
        "q": float(q),
        "l": float(l),
        "c": float(c),
        "dt_s": dt,
    }
    curves = {}
    for name, leader_follower in LEADER_FOLLOWER.items():
        dmp_1, dmp_2 = (fitted_dmp(PAIR_START_M, goal, PAIR_DURATION_S) for goal in PAIR_GOALS_M)
        check_gains(dmp_1.alpha_z, dmp_1.beta_z, dmp_1.tau, c, stiffness, 0.0, dt=dt,
                    scheme="velocity", coupled_pair=True)
        # The leader's own trajectory, stepped exactly as the pair steps it.
        reference = np.empty(n_steps + 1)
        dmp_1.reset()
        reference[0] = dmp_1.y[0]
        for k in range(n_steps):
            reference[k + 1] = dmp_1.step(dt)[0][0]
        pair = CooperativeDMPs(dmp_1, dmp_2, stiffness, desired_distance, c=c,
                               leader_follower=leader_follower)
        memory = ILCMemory(1, n_kernels=N_KERNELS, alpha_x=dmp_1.alpha_x, q=q, l=l, c=c)
        phases = np.exp(-dmp_1.alpha_x * times / dmp_1.tau)
        y_1 = np.empty((n_epochs, n_steps + 1))
        y_2 = np.empty((n_epochs, n_steps + 1))
        for epoch in range(n_epochs):
            feedforward = memory.learned(phases)[:, 0]
            errors = np.empty(n_steps)
            pair.reset()
            y_1[epoch, 0], y_2[epoch, 0] = pair.dmp_1.y[0], pair.dmp_2.y[0]
            for k in range(n_steps):
                first, _, second, _ = pair.step(dt, learned_coupling=feedforward[k])
                errors[k] = pair.error[0]
                y_1[epoch, k + 1], y_2[epoch, k + 1] = first[0], second[0]
            memory.update(phases, errors, times)
        t = dt * np.arange(n_steps + 1)
        late = t >= 0.8 * PAIR_DURATION_S
        distance_error = y_1 - y_2 - desired_distance
        result[name] = {
            "max_distance_error_m": _floats(np.max(np.abs(distance_error[:, late]), axis=1)),
            "leader_max_change_m": float(np.max(np.abs(y_1 - reference))),
        }
        curves[name] = {"y_1": y_1, "y_2": y_2}
        uncoupled_2 = np.concatenate([[PAIR_START_M], dmp_2.rollout(dt).y[:, 0]])
    if series:
        result["series"] = {
            "t": t,
            "y_1_uncoupled": reference,
            "y_2_uncoupled": uncoupled_2,
            **curves,
        }
    return result


# ---------------------------------------------------------------------- all of them
FIGURES: dict[str, Callable[..., dict[str, Any]]] = {
    "fig1": fig1,
    "fig2": fig2,
    "fig11": fig11,
    "ilc_contact": ilc_contact,
    "ilc_desired_force": ilc_desired_force,
    "cooperative": cooperative,
}
"""Every experiment by its key in ``all_figures``; each takes ``series`` as a keyword."""

STEPPED = ("ilc_contact", "ilc_desired_force", "cooperative")
"""The experiments whose controller period ``all_figures(dt=...)`` sets."""


def all_figures(
    series: bool = False,
    dt: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, dict[str, Any]]:
    """Run every experiment; keys ``fig1``, ``fig2``, ``fig11``, ``ilc_contact``,
    ``ilc_desired_force``, ``cooperative``.

    Args:
        series: also return the time series (not JSON-able).
        dt: controller period (s) of the ILC and cooperative runs, their default (2 ms) if None.
        progress: called with each key after that experiment finished.
    """
    if dt is not None:
        dt = require_positive("dt", dt)
    results = {}
    for name, run in FIGURES.items():
        options: dict[str, Any] = {"series": series}
        if dt is not None and name in STEPPED:
            options["dt"] = dt
        results[name] = run(**options)
        if progress is not None:
            progress(name)
    return results
