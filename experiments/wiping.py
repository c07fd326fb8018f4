"""Wiping a surface with a rhythmic motion and a force (issue 26): the analysis of ``wipe-table``.

One arm's pad wipes a closed path (a circle) on a surface below it, its rhythmic DMP
(``motion.periodic``) coupled to the wrist force along the surface's normal only (one coupled
world axis) and learned by the ILC over the phase within a period. Name it in a scenario with
``task.analysis: wiping``.

Conventions: times in s since the epoch's start; positions of the tool's ``tool_tip`` in world
(m); forces are the environment's on the tool (N, world), along the normal positive when the
surface below pushes the pad up, tangential the norm of the in-plane components (friction). The
force figures are of the plant's true force (``<arm>.true_force_n``). The normal is the wiped
surface's (:func:`surface_normal`: the pressed box's top, turned as the box is; world z for
``wipe-table``, 5 deg off it for ``wipe-slope``), the normal force the true force along it, its
error against F_d along the coupled axis (the magnitude asked, 5 N), the tangential force the
norm of the rest. The in-plane path is compared in the plane of the world axes other than the
coupled one (x, y): the demonstration projected along z onto the surface; on a 5 deg slope that
differs from the distance within the surface by at most 1 - cos 5 deg = 0.4 %.

Periods: the DMP's phase is ``Omega t`` (it starts at 0 with the epoch and is never coupled), so
period ``i`` (from 1) is ``[(i - 1) T, i T)`` of the epoch's time, ``T = 1 / frequency_hz``
(``station.scenario.recorded.periodic_frequency_hz``). Every figure is given per period.

The demonstration, moved onto the task: the file's positions resampled and smoothed as the
planner fits them (``station.loop.task.fit_periodic_dmp``), relative to their first sample put
at the DMP's start (``<arm>.desired_position_m[0]``), and averaged over the demonstration's
whole periods at the same phase (the cycle the DMP is fitted to; the hand's variation between
the demonstrated periods averages out). Two in-plane path errors per period: ``phase`` (the
distance to the demonstration at the same phase, time lag included) and ``curve`` (the distance
to the nearest point of the demonstrated closed curve, the path's shape alone).

``epoch_metrics`` adds ``wiping_*`` keys (lists per period, and the judged figures);
``draw_figures`` draws ``<name>.png`` (force and path per period of the last epoch) and
``<name>_periods.png`` (the figures per period of every epoch); ``evaluate`` judges the
targets of issue 26 on the last epoch.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from pydrake.math import RollPitchYaw, RotationMatrix

from coupled_dmp.controllers.demonstration import prepare_demonstration
from coupled_dmp.experiments.contact import contact_arm
from coupled_dmp.experiments.plotting import (
    DESIRED_COLOUR,
    EPOCH_COLOUR,
    FINAL_COLOUR,
    save_figure,
)
from coupled_dmp.station.loop.task import pressed_box
from coupled_dmp.station.runs.results import saved_scenario
from coupled_dmp.station.scenario import Scenario
from coupled_dmp.station.scenario.recorded import motion_demonstrations, periodic_frequency_hz

SCENARIO_NAMES = ("wipe-table", "wipe-slope")
#: Largest true normal-force RMS error of a period from ``RMS_FROM_PERIOD`` on (N).
RMS_TARGET_N = 0.5
RMS_FROM_PERIOD = 5
#: Loss of contact: the true normal force at or below this (N), judged from ``CONTACT_FROM_PERIOD``.
CONTACT_FORCE_N = 0.5
CONTACT_FROM_PERIOD = 3
#: Largest in-plane path error (m) of a period from ``PATH_FROM_PERIOD`` on.
PATH_TARGET_M = 0.005
PATH_FROM_PERIOD = 3
#: No drift: the mean RMS error of the last ``DRIFT_WINDOW`` periods at most ``1 + DRIFT_RISE``
#: times that of the best ``DRIFT_WINDOW`` consecutive ones.
DRIFT_WINDOW = 10
DRIFT_RISE = 0.25

TARGETS: dict[str, str] = {
    name: (f"true normal-force RMS error < {RMS_TARGET_N:g} N in every period from the "
           f"{RMS_FROM_PERIOD}th; true normal force > {CONTACT_FORCE_N:g} N from period "
           f"{CONTACT_FROM_PERIOD} on; in-plane path within {PATH_TARGET_M * 1e3:g} mm of the "
           f"demonstration's from period {PATH_FROM_PERIOD} on; the last {DRIFT_WINDOW} periods' "
           f"mean RMS error within {100 * DRIFT_RISE:g} % of the best {DRIFT_WINDOW}'s")
    for name in SCENARIO_NAMES}

_AXIS_NAMES = "xyz"


def wiping_axes(scenario: Scenario, arm: str | None = None) -> tuple[str, int, tuple[int, int]]:
    """(arm, normal world axis, the two in-plane axes) of the scenario's wiping arm: ``arm``, or
    the first arm coupled to its environment."""
    if arm is None:
        arm, normal = contact_arm(scenario)
    else:
        coupling = scenario.task.arms[arm].coupling
        axes = np.flatnonzero(np.asarray(coupling.coupled_axes, dtype=bool))
        if coupling.mode != "environment" or axes.size != 1:
            raise ValueError(f"the wiping analysis needs task.arms.{arm}.coupling of mode "
                             f"'environment' on one axis, got mode {coupling.mode!r} on "
                             f"{coupling.coupled_axes}")
        normal = int(axes[0])
    if scenario.task.arms[arm].motion.periodic is None:
        raise ValueError(f"task.arms.{arm}.motion.periodic must be given for the wiping "
                         "analysis, got None (a discrete motion)")
    return arm, normal, tuple(index for index in range(3) if index != normal)


def surface_normal(scenario: Scenario, arm: str | None = None) -> np.ndarray:
    """The unit normal (world) of the wiped surface: the +z axis of the box whose footprint
    holds the wiping arm's ``motion.start_m`` (``station.loop.task.pressed_box``; with no
    ``start_m`` given, the scenario's first box), turned by that box's ``pose.rpy_deg``; world
    +z when there is no such box (the table). ``arm``: as for :func:`wiping_axes`."""
    arm, _, _ = wiping_axes(scenario, arm)
    start = scenario.task.arms[arm].motion.start_m
    if start is None:
        box = next(iter(scenario.boxes.values()), None)
    else:
        box = pressed_box(scenario, np.asarray(start, dtype=float))
    if box is None:
        return np.array([0.0, 0.0, 1.0])
    return RotationMatrix(RollPitchYaw(np.deg2rad(box.pose.rpy_deg))).matrix()[:, 2].copy()


def wiping_frequency_hz(scenario: Scenario, arm: str | None = None) -> float:
    """The wiping motion's frequency (Hz), as the planner takes it (``arm``: as for
    :func:`wiping_axes`)."""
    arm, _, _ = wiping_axes(scenario, arm)
    return periodic_frequency_hz(f"task.arms.{arm}.motion", scenario.task.arms[arm].motion)


def demonstrated_cycle(scenario: Scenario, start_m: np.ndarray, phases: np.ndarray,
                       arm: str | None = None) -> np.ndarray:
    """The demonstrated position (m, world), shape (n, 3), at ``phases`` (rad): the file's
    samples prepared as the planner fits them, relative to their first sample put at
    ``start_m`` (frame "relative"), averaged over the demonstration's whole periods at each
    phase (linear between samples). ``arm``: as for :func:`wiping_axes`."""
    arm, _, _ = wiping_axes(scenario, arm)
    motion = scenario.task.arms[arm].motion
    (recording,) = motion_demonstrations(motion)
    prepared = prepare_demonstration(recording, 1.0 / float(scenario.controller_rate_hz),
                                     float(motion.demonstration.smoothing_s))
    position = prepared.position
    if motion.demonstration.frame == "relative":
        position = position - position[0] + np.asarray(start_m, dtype=float)
    period = 1.0 / wiping_frequency_hz(scenario, arm)
    count = max(int(np.floor(prepared.t[-1] / period + 1e-9)), 1)
    query = np.mod(np.asarray(phases, dtype=float), 2.0 * np.pi) / (2.0 * np.pi) * period
    cycles = [np.column_stack([np.interp(query + k * period, prepared.t, position[:, axis])
                               for axis in range(3)]) for k in range(count)]
    return np.mean(cycles, axis=0)


def _normal_and_tangential(force: np.ndarray, unit_normal: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """The force (n, 3; N, world) along ``unit_normal`` and the norm of the rest (N)."""
    along = force @ unit_normal
    return along, np.linalg.norm(force - along[:, None] * unit_normal, axis=1)


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if values.size else float("nan")


def _curve_distance(points: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """Distance (m) of each point (n, 2) to the closed polyline ``curve`` (m, 2)."""
    start, end = curve, np.roll(curve, -1, axis=0)
    segment = end - start
    length2 = np.maximum(np.sum(segment**2, axis=1), 1e-18)
    relative = points[:, None, :] - start[None, :, :]
    fraction = np.clip(np.sum(relative * segment[None], axis=2) / length2, 0.0, 1.0)
    nearest = start[None] + fraction[..., None] * segment[None]
    return np.min(np.linalg.norm(points[:, None, :] - nearest, axis=2), axis=1)


def whole_periods(times: np.ndarray, period: float) -> int:
    """The whole periods (of ``period`` s) in an epoch sampled at ``times`` (s), its last
    sample counting for one sample period."""
    step = float(np.median(np.diff(times))) if times.size > 1 else 0.0
    return int(np.floor((times[-1] + step) / period + 1e-6))


def best_window_mean(values: list[float], window: int = DRIFT_WINDOW) -> float:
    """The smallest mean of ``window`` consecutive ``values`` (of all of them if fewer)."""
    array = np.asarray(values, dtype=float)
    if array.size <= window:
        return float(np.mean(array))
    means = np.convolve(array, np.ones(window) / window, mode="valid")
    return float(np.min(means))


def epoch_metrics(scenario: Scenario, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Wiping figures of one epoch from its arrays (the content of ``epoch_NNN.npz``).

    Per whole period of the epoch (lists, period 1 first; N, m): ``wiping_period_true_rms_
    force_error_N`` (true normal force - F_d), ``wiping_period_true_min_force_N``,
    ``wiping_period_true_mean_force_N``, ``wiping_period_path_phase_max_error_m`` and
    ``..._rms_error_m`` (in-plane, to the demonstration at the same phase),
    ``wiping_period_path_curve_max_error_m`` (to the demonstrated curve),
    ``wiping_period_true_tangential_rms_force_N``. And: ``wiping_frequency_hz``,
    ``wiping_periods``; the judged figures ``wiping_max_rms_force_error_from_N`` (largest
    period RMS error from ``RMS_FROM_PERIOD``), ``wiping_min_force_from_N`` (from
    ``CONTACT_FROM_PERIOD``), ``wiping_path_phase_max_error_from_m``,
    ``wiping_path_curve_max_error_from_m`` (from ``PATH_FROM_PERIOD``),
    ``wiping_last_ten_rms_N``, ``wiping_best_ten_rms_N`` and ``wiping_drift_ratio``
    (None where the epoch has too few periods); ``wiping_final_rms_force_error_N`` (the last
    period's).
    """
    per_period, count = period_figures(scenario, arrays)
    return {"wiping_frequency_hz": wiping_frequency_hz(scenario), "wiping_periods": count,
            **judged_figures(per_period)}


def period_figures(scenario: Scenario, arrays: dict[str, np.ndarray], arm: str | None = None
                   ) -> tuple[dict[str, list[float]], int]:
    """The per-period figures of :func:`epoch_metrics` for ``arm`` (as for
    :func:`wiping_axes`), keys without the ``wiping_period_`` prefix, and the whole periods."""
    arm, normal, plane = wiping_axes(scenario, arm)
    frequency = wiping_frequency_hz(scenario, arm)
    period = 1.0 / frequency
    times = np.asarray(arrays["time_s"], dtype=float)
    sensor = np.asarray(arrays[f"{arm}.wrist_force_n"], dtype=float)[:, normal]
    error = np.asarray(arrays[f"{arm}.force_error_n"], dtype=float)[:, normal]
    desired = sensor - error
    true_force = np.asarray(arrays[f"{arm}.true_force_n"], dtype=float)
    true_normal, tangential = _normal_and_tangential(true_force, surface_normal(scenario, arm))
    measured = np.asarray(arrays[f"{arm}.measured_position_m"], dtype=float)[:, list(plane)]
    start = np.asarray(arrays[f"{arm}.desired_position_m"], dtype=float)[0]
    phases = 2.0 * np.pi * frequency * times
    demonstrated = demonstrated_cycle(scenario, start, phases, arm)[:, list(plane)]
    curve = demonstrated_cycle(scenario, start, np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False),
                               arm)[:, list(plane)]
    phase_distance = np.linalg.norm(measured - demonstrated, axis=1)
    windows = period_windows(times, period)
    keys = ("true_rms_force_error_N", "true_min_force_N", "true_mean_force_N",
            "path_phase_max_error_m", "path_phase_rms_error_m", "path_curve_max_error_m",
            "true_tangential_rms_force_N")
    per_period: dict[str, list[float]] = {key: [] for key in keys}
    for inside in windows:
        per_period["true_rms_force_error_N"].append(
            _rms(true_normal[inside] - desired[inside]))
        per_period["true_min_force_N"].append(float(true_normal[inside].min()))
        per_period["true_mean_force_N"].append(float(true_normal[inside].mean()))
        per_period["path_phase_max_error_m"].append(float(phase_distance[inside].max()))
        per_period["path_phase_rms_error_m"].append(_rms(phase_distance[inside]))
        per_period["path_curve_max_error_m"].append(
            float(_curve_distance(measured[inside], curve).max()))
        per_period["true_tangential_rms_force_N"].append(_rms(tangential[inside]))
    return per_period, len(windows)


def period_windows(times: np.ndarray, period: float) -> list[np.ndarray]:
    """The samples (boolean masks over ``times``, s) of each whole period of ``period`` s."""
    return [(times >= index * period - 1e-9) & (times < (index + 1) * period - 1e-9)
            for index in range(whole_periods(times, period))]


def judged_figures(per_period: dict[str, list[float]]) -> dict[str, Any]:
    """The per-period figures (of :func:`period_figures`) with the ``wiping_period_`` prefix
    and the judged figures of :func:`epoch_metrics` from them."""

    def from_period(key: str, first: int, reduce: Any) -> float | None:
        values = per_period[key][first - 1:]
        return float(reduce(values)) if values else None

    rms = per_period["true_rms_force_error_N"]
    enough = len(rms) >= DRIFT_WINDOW
    last_ten = float(np.mean(rms[-DRIFT_WINDOW:])) if enough else None
    best_ten = best_window_mean(rms) if enough else None
    record: dict[str, Any] = {
        **{f"wiping_period_{key}": values for key, values in per_period.items()},
        "wiping_max_rms_force_error_from_N": from_period("true_rms_force_error_N",
                                                         RMS_FROM_PERIOD, max),
        "wiping_min_force_from_N": from_period("true_min_force_N", CONTACT_FROM_PERIOD, min),
        "wiping_path_phase_max_error_from_m": from_period("path_phase_max_error_m",
                                                          PATH_FROM_PERIOD, max),
        "wiping_path_curve_max_error_from_m": from_period("path_curve_max_error_m",
                                                          PATH_FROM_PERIOD, max),
        "wiping_last_ten_rms_N": last_ten,
        "wiping_best_ten_rms_N": best_ten,
        "wiping_drift_ratio": (last_ten / best_ten if enough and best_ten > 0.0 else None),
        "wiping_final_rms_force_error_N": rms[-1] if rms else None,
    }
    return record


def headline(record: dict[str, Any]) -> dict[str, str]:
    """The wiping figures of an epoch record for the progress bar."""
    final = record.get("wiping_final_rms_force_error_N")
    lowest = record.get("wiping_min_force_from_N")
    return {"last period rms e_n": "-" if final is None else f"{final:.3f} N",
            "min F_n": "-" if lowest is None else f"{lowest:.2f} N"}


def evaluate(summary: dict[str, Any]) -> dict[str, tuple[float, str, bool]]:
    """The targets of issue 26 on the last epoch of a ``wipe-*`` run: {name: (largest period
    RMS error from ``RMS_FROM_PERIOD`` (N), what was reached, all targets met)}; empty for any
    other scenario. The path target is judged on the same-phase error (time lag included); the
    curve error is reported beside it."""
    name = summary.get("scenario_name")
    if name not in TARGETS:
        return {}
    records = list(summary.get("epochs", []))
    if not records:
        return {name: (0.0, "no completed epoch", False)}
    record = records[-1]
    rms = record.get("wiping_max_rms_force_error_from_N")
    if rms is None:
        return {name: (float("nan"), f"fewer than {RMS_FROM_PERIOD} periods", False)}
    lowest = record["wiping_min_force_from_N"]
    path = record["wiping_path_phase_max_error_from_m"]
    curve = record["wiping_path_curve_max_error_from_m"]
    drift = record.get("wiping_drift_ratio")
    checks = {"rms": rms < RMS_TARGET_N, "contact": lowest > CONTACT_FORCE_N,
              "path": path <= PATH_TARGET_M,
              "drift": drift is not None and drift <= 1.0 + DRIFT_RISE}

    def verdict(key: str) -> str:
        return "met" if checks[key] else "not met"

    drift_text = ("too few periods for the drift" if drift is None else
                  f"last {DRIFT_WINDOW} / best {DRIFT_WINDOW} periods' mean RMS error "
                  f"{drift:.3f} ({verdict('drift')})")
    description = (
        f"epoch {len(records)}, {record['wiping_periods']} periods: largest true normal-force "
        f"RMS error of a period from the {RMS_FROM_PERIOD}th {rms:.3f} N ({verdict('rms')}); "
        f"lowest true normal force from period {CONTACT_FROM_PERIOD} {lowest:.3f} N "
        f"({verdict('contact')}); largest in-plane path error from period {PATH_FROM_PERIOD} "
        f"{path * 1e3:.2f} mm at the same phase ({verdict('path')}; to the curve "
        f"{curve * 1e3:.2f} mm); {drift_text}")
    return {name: (float(rms), description, all(checks.values()))}


def draw_figures(out_dir: Path, summary: dict[str, Any],
                 epochs: list[dict[str, np.ndarray]]) -> list[Path]:
    """Draw ``<name>.png`` (the last epoch's true normal and tangential force per period over
    the phase, and its in-plane path per period against the demonstration) and
    ``<name>_periods.png`` (per period of every epoch: RMS error, lowest force, path error)."""
    if not epochs:
        raise ValueError("the result folder holds no completed epoch: nothing to draw")
    out = Path(out_dir)
    scenario = saved_scenario(summary)
    name = summary.get("scenario_name") or "wiping"
    arm, normal, plane = wiping_axes(scenario)
    frequency = wiping_frequency_hz(scenario)
    period = 1.0 / frequency
    last = epochs[-1]
    times = np.asarray(last["time_s"], dtype=float)
    true_force = np.asarray(last[f"{arm}.true_force_n"], dtype=float)
    true_normal, tangential = _normal_and_tangential(true_force, surface_normal(scenario))
    desired = (np.asarray(last[f"{arm}.wrist_force_n"], dtype=float)[:, normal]
               - np.asarray(last[f"{arm}.force_error_n"], dtype=float)[:, normal])
    measured = np.asarray(last[f"{arm}.measured_position_m"], dtype=float)
    start = np.asarray(last[f"{arm}.desired_position_m"], dtype=float)[0]
    curve = demonstrated_cycle(scenario, start, np.linspace(0.0, 2.0 * np.pi, 361))
    count = whole_periods(times, period)

    figure = Figure(figsize=(8.0, 12.0), layout="constrained")
    force_axes, tangential_axes, path_axes = figure.subplots(
        3, 1, gridspec_kw={"height_ratios": [1.0, 0.8, 1.5]})
    colours = [EPOCH_COLOUR] * max(count - 1, 0) + [FINAL_COLOUR]
    for index in range(count):
        inside = (times >= index * period - 1e-9) & (times < (index + 1) * period - 1e-9)
        phase = (times[inside] - index * period) / period * 360.0
        alpha = 0.15 + 0.85 * (index + 1) / count
        label = f"period {index + 1}" if index in (0, count - 1) else None
        force_axes.plot(phase, true_normal[inside], color=colours[index], alpha=alpha,
                        lw=1.0, label=label)
        tangential_axes.plot(phase, tangential[inside], color=colours[index], alpha=alpha,
                             lw=1.0, label=label)
        path_axes.plot(measured[inside, plane[0]], measured[inside, plane[1]],
                       color=colours[index], alpha=alpha, lw=1.0, label=label)
    force_axes.axhline(float(np.max(desired)), color="k", ls=":", lw=1.5,
                       label="desired force F_d")
    force_axes.axhline(CONTACT_FORCE_N, color="0.4", ls="-.", lw=1.0,
                       label=f"loss of contact ({CONTACT_FORCE_N:g} N)")
    force_axes.set(xlabel="phase within the period (deg)",
                   ylabel="F along the surface's normal (N, environment on tool)",
                   title=f"{name}: true normal force per period, epoch {len(epochs)}")
    tangential_axes.set(xlabel="phase within the period (deg)", ylabel="tangential force (N)",
                        title="true tangential (friction) force per period")
    path_axes.plot(curve[:, plane[0]], curve[:, plane[1]], color=DESIRED_COLOUR, lw=4.0,
                   alpha=0.5, label="demonstration (moved onto the task)")
    path_axes.set(xlabel=f"{_AXIS_NAMES[plane[0]]} (m, world)",
                  ylabel=f"{_AXIS_NAMES[plane[1]]} (m, world)",
                  title="the tool tip's path in the surface's plane, per period", aspect="equal")
    for axes in (force_axes, tangential_axes, path_axes):
        axes.legend(fontsize=8)
    written = [save_figure(figure, out / f"{name}.png")]

    per_period = Figure(figsize=(8.0, 8.0), layout="constrained")
    error_axes, contact_axes, path_error_axes = per_period.subplots(3, 1, sharex=True)
    for number, record in enumerate(summary.get("epochs", []), start=1):
        rms = record.get("wiping_period_true_rms_force_error_N") or []
        periods = np.arange(1, len(rms) + 1)
        label = f"epoch {number}"
        error_axes.plot(periods, rms, "s-", ms=3, label=label)
        contact_axes.plot(periods, record["wiping_period_true_min_force_N"], "o-", ms=3,
                          label=label)
        path_error_axes.plot(periods, 1e3 * np.asarray(
            record["wiping_period_path_phase_max_error_m"]), "o-", ms=3,
            label=f"{label}, same phase")
        path_error_axes.plot(periods, 1e3 * np.asarray(
            record["wiping_period_path_curve_max_error_m"]), "^--", ms=3,
            label=f"{label}, to the curve")
    error_axes.axhline(RMS_TARGET_N, color=FINAL_COLOUR, ls=":", lw=1.0,
                       label=f"target {RMS_TARGET_N:g} N (from period {RMS_FROM_PERIOD})")
    error_axes.set(ylabel="true normal-force RMS error (N)", yscale="log",
                   title=f"{name}: per period")
    contact_axes.axhline(CONTACT_FORCE_N, color=FINAL_COLOUR, ls=":", lw=1.0,
                         label=f"loss of contact ({CONTACT_FORCE_N:g} N)")
    contact_axes.set(ylabel="lowest true normal force (N)")
    path_error_axes.axhline(PATH_TARGET_M * 1e3, color=FINAL_COLOUR, ls=":", lw=1.0,
                            label=f"target {PATH_TARGET_M * 1e3:g} mm")
    path_error_axes.set(xlabel="period", ylabel="largest in-plane path error (mm)")
    for axes in (error_axes, contact_axes, path_error_axes):
        axes.legend(fontsize=7)
    written.append(save_figure(per_period, out / f"{name}_periods.png"))
    return written


__all__ = [
    "TARGETS",
    "best_window_mean",
    "demonstrated_cycle",
    "draw_figures",
    "epoch_metrics",
    "evaluate",
    "headline",
    "surface_normal",
    "wiping_axes",
    "wiping_frequency_hz",
]
