"""Wiping with both arms (issue 26's bimanual task): the analysis of ``wipe-bimanual``.

Both pads wipe one board, each arm's rhythmic DMP (``motion.periodic``) coupled to its wrist
force along the board's normal (``coupling``, mode ``environment``, one axis) and learned over
the phase within a period. The follower (the arm whose ``second_coupling`` is a
``virtual_spring`` with ``leader_follower`` > 0) is also coupled in the board's plane to the
leader's measured tool position, ``d_d = p_follower - p_leader`` the spring's desired
distance, and learns that coupling too (its own ILC memory, ``second_ilc``). Name it in a
scenario with ``task.analysis: wiping-bimanual``.

Conventions are :mod:`coupled_dmp.experiments.wiping`'s (times in s from the epoch's start,
tool-tip positions in world, m; the environment's force on each tool, N, world; the plant's
true force; period ``i`` from 1 is ``[(i - 1) T, i T)``, both arms at one frequency). Per arm,
the single-arm figures of ``wiping.period_figures`` (normal force per period, in-plane path to
that arm's own demonstration). Judged: both arms' normal force (the RMS, contact and drift
targets of ``wiping``), the leader's in-plane path against its demonstration, and the
follower's place relative to the leader: ``|p_f - p_l - d_d|`` on the spring's axes, measured
positions, its largest value per period (``relative``). The follower's path against its own
demonstration is reported but not judged: the spring is there to take it off that path.

``epoch_metrics`` adds ``wiping_*`` keys (each arm's figures under ``wiping_arms``, the
relative error per period, and the judged figures over both arms); ``draw_figures`` draws
``<name>.png`` (both arms' force per period over the phase; both paths, the follower's moved
by ``-d_d`` onto the leader's) and ``<name>_periods.png`` (the figures per period of every
epoch); ``evaluate`` judges the targets on the last epoch.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from coupled_dmp.experiments import wiping
from coupled_dmp.experiments.plotting import DESIRED_COLOUR, EPOCH_COLOUR, FINAL_COLOUR, save_figure
from coupled_dmp.station.runs.results import saved_scenario
from coupled_dmp.station.scenario import Scenario

SCENARIO_NAMES = ("wipe-bimanual",)
#: Largest distance (m) of the follower from its place relative to the leader, per period from
#: ``RELATIVE_FROM_PERIOD`` on: it is learned as the force is.
RELATIVE_TARGET_M = wiping.PATH_TARGET_M
RELATIVE_FROM_PERIOD = wiping.RMS_FROM_PERIOD

TARGETS: dict[str, str] = {
    name: (f"both arms: true normal-force RMS error < {wiping.RMS_TARGET_N:g} N in every period "
           f"from the {wiping.RMS_FROM_PERIOD}th, true normal force > "
           f"{wiping.CONTACT_FORCE_N:g} N from period {wiping.CONTACT_FROM_PERIOD} on, the last "
           f"{wiping.DRIFT_WINDOW} periods' mean RMS error within {100 * wiping.DRIFT_RISE:g} % "
           f"of the best {wiping.DRIFT_WINDOW}'s; the leader's in-plane path within "
           f"{wiping.PATH_TARGET_M * 1e3:g} mm of its demonstration from period "
           f"{wiping.PATH_FROM_PERIOD} on; the follower within {RELATIVE_TARGET_M * 1e3:g} mm of "
           f"its place relative to the leader from period {RELATIVE_FROM_PERIOD} on")
    for name in SCENARIO_NAMES}


def bimanual_arms(scenario: Scenario) -> tuple[str, str]:
    """(leader, follower) of a bimanual wiping scenario: the follower's ``second_coupling`` is
    the virtual spring with ``leader_follower`` > 0; both arms wipe (``wiping.wiping_axes``).
    ``ValueError`` naming what is missing otherwise."""
    followers = [arm for arm, task in scenario.task.arms.items()
                 if task.second_coupling is not None
                 and task.second_coupling.mode == "virtual_spring"
                 and float(task.second_coupling.leader_follower) > 0.0]
    if len(scenario.task.arms) != 2 or len(followers) != 1:
        raise ValueError(
            "the wiping-bimanual analysis needs two arms, exactly one of them following the "
            "other through task.arms.<arm>.second_coupling (mode 'virtual_spring', "
            f"leader_follower > 0); got arms {sorted(scenario.task.arms)}, followers "
            f"{followers}")
    (follower,) = followers
    (leader,) = [arm for arm in scenario.task.arms if arm != follower]
    for arm in (leader, follower):
        wiping.wiping_axes(scenario, arm)
    frequencies = {arm: wiping.wiping_frequency_hz(scenario, arm) for arm in (leader, follower)}
    if not np.isclose(frequencies[leader], frequencies[follower], rtol=1e-9, atol=0.0):
        raise ValueError(
            "the wiping-bimanual analysis needs both arms at one frequency (give "
            "task.arms.<arm>.motion.periodic.frequency_hz), got "
            + ", ".join(f"{arm} {value:.9g} Hz" for arm, value in frequencies.items()))
    return leader, follower


def relative_error(scenario: Scenario, arrays: dict[str, np.ndarray]) -> np.ndarray:
    """``|p_f - p_l - d_d|`` (m), shape (n,), on the spring's coupled axes, from the measured
    tool positions of the follower f and the leader l."""
    return _relative_error(scenario, arrays, *bimanual_arms(scenario))


def _relative_error(scenario: Scenario, arrays: dict[str, np.ndarray], leader: str,
                    follower: str) -> np.ndarray:
    """:func:`relative_error` for the arms ``bimanual_arms`` gave."""
    spring = scenario.task.arms[follower].second_coupling
    axes = np.asarray(spring.coupled_axes, dtype=bool)
    offset = (np.asarray(arrays[f"{follower}.measured_position_m"], dtype=float)
              - np.asarray(arrays[f"{leader}.measured_position_m"], dtype=float)
              - np.asarray(spring.desired_distance_m, dtype=float))
    return np.linalg.norm(offset[:, axes], axis=1)


def epoch_metrics(scenario: Scenario, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Bimanual wiping figures of one epoch from its arrays (``epoch_NNN.npz``).

    ``wiping_arms``: per arm, ``wiping.judged_figures`` of its periods (the ``wiping_period_*``
    lists and the judged ``wiping_*`` figures). ``wiping_period_relative_max_error_m`` and
    ``..._rms_error_m``: the follower's distance from its place relative to the leader, per
    period. Judged over both arms: ``wiping_max_rms_force_error_from_N`` (the larger),
    ``wiping_min_force_from_N`` (the lower), ``wiping_drift_ratio`` (the larger; None with too
    few periods), ``wiping_final_rms_force_error_N`` (the larger); the leader's
    ``wiping_path_phase_max_error_from_m`` and ``wiping_path_curve_max_error_from_m``;
    ``wiping_relative_max_error_from_m`` (from ``RELATIVE_FROM_PERIOD``; None with fewer
    periods). And ``wiping_frequency_hz``, ``wiping_periods``, ``wiping_leader``,
    ``wiping_follower``.
    """
    leader, follower = bimanual_arms(scenario)
    frequency = wiping.wiping_frequency_hz(scenario, leader)
    arms: dict[str, dict[str, Any]] = {}
    count = 0
    for arm in (leader, follower):
        per_period, count = wiping.period_figures(scenario, arrays, arm)
        arms[arm] = wiping.judged_figures(per_period)
    times = np.asarray(arrays["time_s"], dtype=float)
    distance = _relative_error(scenario, arrays, leader, follower)
    windows = wiping.period_windows(times, 1.0 / frequency)
    relative_max = [float(distance[inside].max()) for inside in windows]
    relative_rms = [float(np.sqrt(np.mean(distance[inside] ** 2))) for inside in windows]
    later = relative_max[RELATIVE_FROM_PERIOD - 1:]

    def over_arms(key: str, reduce: Any) -> float | None:
        values = [arms[arm][key] for arm in (leader, follower)]
        return None if any(value is None for value in values) else float(reduce(values))

    return {
        "wiping_frequency_hz": frequency,
        "wiping_periods": count,
        "wiping_leader": leader,
        "wiping_follower": follower,
        "wiping_arms": arms,
        "wiping_period_relative_max_error_m": relative_max,
        "wiping_period_relative_rms_error_m": relative_rms,
        "wiping_relative_max_error_from_m": max(later) if later else None,
        "wiping_max_rms_force_error_from_N": over_arms("wiping_max_rms_force_error_from_N", max),
        "wiping_min_force_from_N": over_arms("wiping_min_force_from_N", min),
        "wiping_drift_ratio": over_arms("wiping_drift_ratio", max),
        "wiping_final_rms_force_error_N": over_arms("wiping_final_rms_force_error_N", max),
        "wiping_path_phase_max_error_from_m":
            arms[leader]["wiping_path_phase_max_error_from_m"],
        "wiping_path_curve_max_error_from_m":
            arms[leader]["wiping_path_curve_max_error_from_m"],
    }


def headline(record: dict[str, Any]) -> dict[str, str]:
    """The bimanual wiping figures of an epoch record for the progress bar."""
    shown = wiping.headline(record)
    relative = (record.get("wiping_period_relative_max_error_m") or [None])[-1]
    shown["last period |p_f - p_l - d_d|"] = ("-" if relative is None
                                              else f"{relative * 1e3:.2f} mm")
    return shown


def evaluate(summary: dict[str, Any]) -> dict[str, tuple[float, str, bool]]:
    """The targets on the last epoch of a ``wipe-bimanual`` run: {name: (the larger arm's
    largest period RMS error from ``wiping.RMS_FROM_PERIOD`` (N), what was reached, all
    targets met)}; empty for any other scenario."""
    name = summary.get("scenario_name")
    if name not in TARGETS:
        return {}
    records = list(summary.get("epochs", []))
    if not records:
        return {name: (0.0, "no completed epoch", False)}
    record = records[-1]
    rms = record.get("wiping_max_rms_force_error_from_N")
    relative = record.get("wiping_relative_max_error_from_m")
    if rms is None or relative is None:
        return {name: (float("nan"), f"fewer than {wiping.RMS_FROM_PERIOD} periods", False)}
    lowest = record["wiping_min_force_from_N"]
    path = record["wiping_path_phase_max_error_from_m"]
    drift = record.get("wiping_drift_ratio")
    checks = {"rms": rms < wiping.RMS_TARGET_N, "contact": lowest > wiping.CONTACT_FORCE_N,
              "path": path <= wiping.PATH_TARGET_M, "relative": relative <= RELATIVE_TARGET_M,
              "drift": drift is not None and drift <= 1.0 + wiping.DRIFT_RISE}

    def verdict(key: str) -> str:
        return "met" if checks[key] else "not met"

    arms = record["wiping_arms"]
    per_arm = ", ".join(
        f"{arm} {arms[arm]['wiping_max_rms_force_error_from_N']:.3f} N / "
        f"{arms[arm]['wiping_min_force_from_N']:.3f} N"
        for arm in (record["wiping_leader"], record["wiping_follower"]))
    drift_text = ("too few periods for the drift" if drift is None else
                  f"the larger arm's last {wiping.DRIFT_WINDOW} / best {wiping.DRIFT_WINDOW} "
                  f"periods' mean RMS error {drift:.3f} ({verdict('drift')})")
    description = (
        f"epoch {len(records)}, {record['wiping_periods']} periods: largest true normal-force "
        f"RMS error of a period from the {wiping.RMS_FROM_PERIOD}th {rms:.3f} N "
        f"({verdict('rms')}); lowest true normal force from period "
        f"{wiping.CONTACT_FROM_PERIOD} {lowest:.3f} N ({verdict('contact')}) (RMS / lowest per "
        f"arm: {per_arm}); the leader's largest in-plane path error from period "
        f"{wiping.PATH_FROM_PERIOD} {path * 1e3:.2f} mm ({verdict('path')}); the follower's "
        f"largest distance from its place relative to the leader from period "
        f"{RELATIVE_FROM_PERIOD} {relative * 1e3:.2f} mm ({verdict('relative')}); {drift_text}")
    return {name: (float(rms), description, all(checks.values()))}


def draw_figures(out_dir: Path, summary: dict[str, Any],
                 epochs: list[dict[str, np.ndarray]]) -> list[Path]:
    """Draw ``<name>.png`` (the last epoch: each arm's true normal force per period over the
    phase; the in-plane paths, the follower's moved by ``-d_d`` onto the leader's, with both
    demonstrations moved likewise) and ``<name>_periods.png`` (per period of every epoch: each
    arm's RMS error and lowest force, the leader's path error, the follower's relative
    error)."""
    if not epochs:
        raise ValueError("the result folder holds no completed epoch: nothing to draw")
    out = Path(out_dir)
    scenario = saved_scenario(summary)
    name = summary.get("scenario_name") or "wiping-bimanual"
    leader, follower = bimanual_arms(scenario)
    period = 1.0 / wiping.wiping_frequency_hz(scenario, leader)
    shift = np.asarray(scenario.task.arms[follower].second_coupling.desired_distance_m, float)
    last = epochs[-1]
    times = np.asarray(last["time_s"], dtype=float)
    windows = wiping.period_windows(times, period)
    count = len(windows)
    colours = [EPOCH_COLOUR] * max(count - 1, 0) + [FINAL_COLOUR]

    figure = Figure(figsize=(8.0, 13.0), layout="constrained")
    leader_axes, follower_axes, path_axes = figure.subplots(
        3, 1, gridspec_kw={"height_ratios": [1.0, 1.0, 1.6]})
    _, _, plane = wiping.wiping_axes(scenario, leader)
    for arm, axes in ((leader, leader_axes), (follower, follower_axes)):
        normal_axis = wiping.wiping_axes(scenario, arm)[1]
        true_force = np.asarray(last[f"{arm}.true_force_n"], dtype=float)
        normal = true_force @ wiping.surface_normal(scenario, arm)
        desired = (np.asarray(last[f"{arm}.wrist_force_n"], dtype=float)[:, normal_axis]
                   - np.asarray(last[f"{arm}.force_error_n"], dtype=float)[:, normal_axis])
        for index, inside in enumerate(windows):
            phase = (times[inside] - index * period) / period * 360.0
            label = f"period {index + 1}" if index in (0, count - 1) else None
            axes.plot(phase, normal[inside], color=colours[index],
                      alpha=0.15 + 0.85 * (index + 1) / count, lw=1.0, label=label)
        axes.axhline(float(np.max(desired)), color="k", ls=":", lw=1.5, label="desired force F_d")
        axes.axhline(wiping.CONTACT_FORCE_N, color="0.4", ls="-.", lw=1.0,
                     label=f"loss of contact ({wiping.CONTACT_FORCE_N:g} N)")
        role = "leader" if arm == leader else "follower"
        axes.set(xlabel="phase within the period (deg)",
                 ylabel="F along the board's normal (N)",
                 title=f"{name}: {arm} arm ({role}), true normal force per period, "
                       f"epoch {len(epochs)}")
        axes.legend(fontsize=8)
    # The paths in the board's plane; the follower's moved by -d_d onto the leader's.
    for arm, moved, style in ((leader, np.zeros(3), "-"), (follower, shift, "--")):
        measured = np.asarray(last[f"{arm}.measured_position_m"], dtype=float) - moved
        start = np.asarray(last[f"{arm}.desired_position_m"], dtype=float)[0]
        curve = wiping.demonstrated_cycle(scenario, start, np.linspace(0.0, 2.0 * np.pi, 361),
                                          arm) - moved
        path_axes.plot(curve[:, plane[0]], curve[:, plane[1]], color=DESIRED_COLOUR,
                       ls=style, lw=3.0, alpha=0.45, label=f"{arm}'s demonstration")
        final = windows[-1]
        path_axes.plot(measured[final, plane[0]], measured[final, plane[1]],
                       color=FINAL_COLOUR if arm == leader else "tab:purple", ls=style, lw=1.2,
                       label=f"{arm}, period {count}")
    axis_names = "xyz"
    path_axes.set(xlabel=f"{axis_names[plane[0]]} (m, world)",
                  ylabel=f"{axis_names[plane[1]]} (m, world)",
                  title=f"in-plane paths, the {follower}'s moved by -d_d = ("
                        + ", ".join(f"{0.0 - float(v) + 0.0:g}" for v in shift) + ") m",
                  aspect="equal")
    path_axes.legend(fontsize=8)
    written = [save_figure(figure, out / f"{name}.png")]

    per_period = Figure(figsize=(8.0, 10.0), layout="constrained")
    error_axes, contact_axes, path_error_axes, relative_axes = per_period.subplots(
        4, 1, sharex=True)
    for number, record in enumerate(summary.get("epochs", []), start=1):
        for arm, marker in ((leader, "s-"), (follower, "^--")):
            figures = record["wiping_arms"][arm]
            periods = np.arange(1, len(figures["wiping_period_true_rms_force_error_N"]) + 1)
            label = f"epoch {number}, {arm}"
            error_axes.plot(periods, figures["wiping_period_true_rms_force_error_N"], marker,
                            ms=3, label=label)
            contact_axes.plot(periods, figures["wiping_period_true_min_force_N"], marker, ms=3,
                              label=label)
        leader_figures = record["wiping_arms"][leader]
        periods = np.arange(1, len(leader_figures["wiping_period_path_phase_max_error_m"]) + 1)
        path_error_axes.plot(periods, 1e3 * np.asarray(
            leader_figures["wiping_period_path_phase_max_error_m"]), "o-", ms=3,
            label=f"epoch {number}, {leader}, same phase")
        relative_axes.plot(periods, 1e3 * np.asarray(
            record["wiping_period_relative_max_error_m"]), "o-", ms=3, label=f"epoch {number}")
    error_axes.axhline(wiping.RMS_TARGET_N, color=FINAL_COLOUR, ls=":", lw=1.0,
                       label=f"target {wiping.RMS_TARGET_N:g} N (from period "
                             f"{wiping.RMS_FROM_PERIOD})")
    error_axes.set(ylabel="true normal-force RMS error (N)", yscale="log",
                   title=f"{name}: per period")
    contact_axes.axhline(wiping.CONTACT_FORCE_N, color=FINAL_COLOUR, ls=":", lw=1.0,
                         label=f"loss of contact ({wiping.CONTACT_FORCE_N:g} N)")
    contact_axes.set(ylabel="lowest true normal force (N)")
    path_error_axes.axhline(wiping.PATH_TARGET_M * 1e3, color=FINAL_COLOUR, ls=":", lw=1.0,
                            label=f"target {wiping.PATH_TARGET_M * 1e3:g} mm")
    path_error_axes.set(ylabel="leader's largest path error (mm)")
    relative_axes.axhline(RELATIVE_TARGET_M * 1e3, color=FINAL_COLOUR, ls=":", lw=1.0,
                          label=f"target {RELATIVE_TARGET_M * 1e3:g} mm (from period "
                                f"{RELATIVE_FROM_PERIOD})")
    relative_axes.set(xlabel="period", ylabel="largest |p_f - p_l - d_d| (mm)", yscale="log")
    for axes in (error_axes, contact_axes, path_error_axes, relative_axes):
        axes.legend(fontsize=7)
    written.append(save_figure(per_period, out / f"{name}_periods.png"))
    return written


__all__ = [
    "TARGETS",
    "bimanual_arms",
    "draw_figures",
    "epoch_metrics",
    "evaluate",
    "headline",
    "relative_error",
]
