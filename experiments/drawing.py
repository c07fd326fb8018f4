"""Drawing on the table with a force (issue 24): the analysis of ``draw-demonstration``.

One arm's pad draws a stroke on a surface below it with a desired normal force F_d, its DMP
coupled to the wrist force along the surface's normal only (``coupling.mode: environment``, one
coupled world axis, the normal) and that coupling learned by ILC; the stroke lies in the plane
of the other two world axes. Name it in a scenario with ``task.analysis: drawing``.

Conventions: times in s since the epoch's start; positions of the tool's ``tool_tip`` in world
(m); forces are the environment's force on the tool (N, world): along the normal positive when
the surface below pushes the pad up (F_d = +3 N on z for ``draw-demonstration``, as
``contact-force``'s +4 N), tangential the norm of the in-plane components (the friction, and
any in-plane push of the surface). The force figures are of the plant's true force on the tool
(``<arm>.true_force_n``: no sensor noise, bias or tool inertia); the wrist sensor's RMS error
is kept beside them.

The stroke of an epoch, over which the force and the path are judged, is the same in every
epoch and is found from the scenario alone (:func:`stroke_window`): from the first time the
desired normal force reaches its largest magnitude (the end of its ramp, 1 s for
``draw-demonstration``: the pad has landed by then) to the end of the motion
(``motion.duration_s``; the settle time after it is not part of the stroke).

The in-plane path error at a sample is the distance in the plane between the measured tool
position and the demonstration's at the same time (the demonstration the DMP is fitted to, from
the DMP's start ``<arm>.desired_position_m[0]``; ``coupled_dmp.station.loop.task
.demonstration``: for a recorded stroke, the file's moved onto the task's start, goal and
duration). It is given over the stroke and over the whole motion (from t = 0, the
landing included).

``epoch_metrics`` adds ``drawing_*`` keys to each epoch's record; ``draw_figures`` draws
``<scenario name>.png`` (the normal and tangential force over time and the in-plane path, per
epoch) and ``<scenario name>_epochs.png`` (the judged figures per epoch against the targets);
``TARGETS`` and ``evaluate`` state and check the targets of ``draw-demonstration``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from coupled_dmp.experiments.contact import contact_arm
from coupled_dmp.experiments.plotting import (
    DESIRED_COLOUR,
    EPOCH_COLOUR,
    FINAL_COLOUR,
    draw_epoch_curves,
    save_figure,
)
from coupled_dmp.experiments.targets import EPOCHS
from coupled_dmp.station.loop.task import demonstration, motion_goal
from coupled_dmp.station.runs.results import saved_scenario
from coupled_dmp.station.scenario import Scenario

SCENARIO_NAME = "draw-demonstration"
#: The epoch on which the normal-force target is judged (and up to which the others are).
TARGET_EPOCH = EPOCHS[SCENARIO_NAME]
#: Largest RMS error of the true normal force over the stroke at ``TARGET_EPOCH`` (N).
RMS_TARGET_N = 0.5
#: Largest distance in the plane between the measured and the demonstrated path (m), in every
#: epoch up to ``TARGET_EPOCH``, over the whole motion.
PATH_TARGET_M = 0.005
#: The true normal force must stay above this over the stroke (N): below it the pad has lost
#: contact ...
CONTACT_FORCE_N = 0.5
#: ... in every epoch from this one on (up to ``TARGET_EPOCH``).
CONTACT_FROM_EPOCH = 3
#: A true normal force above this (N) counts as touching, for ``drawing_true_onset_s``.
ONSET_FORCE_N = 0.1

#: The figures of an epoch record a sweep's table shows (``coupled_dmp.experiments.sweep``).
SWEEP_FIGURES = ("drawing_true_rms_force_error_N", "drawing_true_min_force_N",
                 "drawing_motion_path_max_error_m", "drawing_true_tangential_rms_force_N")
TARGETS: dict[str, str] = {
    SCENARIO_NAME: (
        f"RMS error of the true normal force over the stroke of epoch {TARGET_EPOCH} below "
        f"{RMS_TARGET_N} N (F_d = 3 N); the in-plane path within {PATH_TARGET_M * 1e3:g} mm "
        f"(largest distance over the motion) of the demonstration's in every epoch; the true "
        f"normal force above {CONTACT_FORCE_N} N over the whole stroke from epoch "
        f"{CONTACT_FROM_EPOCH} on"),
}
"""The target of the named drawing scenario, in words (for ``bench/experiments.py``)."""

_AXIS_NAMES = ("x", "y", "z")


# ---------------------------------------------------------------------- the scenario's stroke
def drawing_axes(scenario: Scenario) -> tuple[str, int, tuple[int, int]]:
    """(arm name, normal world axis 0-2, the two in-plane world axes) of the drawing arm: the
    arm coupled to its environment on exactly one axis (``contact.contact_arm``)."""
    arm, normal = contact_arm(scenario)
    plane = tuple(index for index in range(3) if index != normal)
    return arm, normal, (plane[0], plane[1])


def stroke_window(scenario: Scenario) -> tuple[float, float]:
    """(start, end) of the stroke (s), see the module docstring: the first time the desired
    normal force reaches its largest magnitude, and ``motion.duration_s``.

    Raises ``ValueError`` when F_d is zero along the normal throughout, or reaches its largest
    value only after the motion's end.
    """
    arm, normal, _ = drawing_axes(scenario)
    task = scenario.task.arms[arm]
    motion = task.motion
    schedule = task.coupling.desired_force
    breaks = np.asarray(schedule.breaks, dtype=float)
    values = np.abs(np.asarray(schedule.values_n, dtype=float).reshape(breaks.size, 3)[:, normal])
    if schedule.variable == "phase":
        with np.errstate(divide="ignore"):
            breaks = -float(motion.duration_s) / float(motion.alpha_x) * np.log(breaks)
        order = np.argsort(breaks)
        breaks, values = breaks[order], values[order]
    if not np.any(values > 0.0):
        raise ValueError("the drawing analysis needs a non-zero desired force along the normal "
                         f"({_AXIS_NAMES[normal]}), got F_d = 0 throughout")
    start = max(float(breaks[int(np.argmax(values))]), 0.0)
    end = float(motion.duration_s)
    if start >= end:
        raise ValueError(f"the desired force reaches its full value at {start:g} s, not before "
                         f"the motion's end at {end:g} s: no stroke to judge")
    return start, end


def demonstrated_path(scenario: Scenario, start_m: np.ndarray, times_s: np.ndarray
                      ) -> np.ndarray:
    """The drawing arm's demonstration (m, world), shape (n, 3), at ``times_s`` (s), from the
    DMP's start ``start_m`` to its goal (``coupled_dmp.station.loop.task.demonstration``): the
    minimum-jerk one, or the recorded ones moved onto the task (their mean), resampled at the
    controller rate as the planner fits them."""
    arm, _, _ = drawing_axes(scenario)
    motion = scenario.task.arms[arm].motion
    start = np.asarray(start_m, dtype=float)
    return demonstration(motion, start, motion_goal(motion, start),
                         np.asarray(times_s, dtype=float),
                         rate_hz=float(scenario.controller_rate_hz))[0]


# ---------------------------------------------------------------------- per epoch
def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def _path_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum()) if len(points) > 1 else 0.0


def epoch_metrics(scenario: Scenario, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Drawing figures of one epoch from its arrays (the content of ``epoch_NNN.npz``).

    Returns (JSON-able; forces in N, the true ones from the plant; lengths in m; times in s):

    - ``drawing_normal_axis`` ("z") and ``drawing_plane_axes`` ("xy");
    - ``drawing_stroke_start_s``, ``drawing_stroke_end_s``: the stroke (:func:`stroke_window`);
    - ``drawing_desired_force_N``: mean F_d along the normal over the stroke;
    - ``drawing_true_rms_force_error_N``: RMS of (true normal force - F_d) over the stroke, and
      ``drawing_rms_force_error_N`` the same of the wrist sensor's reading (the logged e);
    - ``drawing_true_mean_force_N``, ``drawing_true_min_force_N`` (the loss-of-contact figure),
      ``drawing_true_max_force_N``: of the true normal force over the stroke;
      ``drawing_true_peak_force_N``: its largest value over the whole epoch (the landing);
    - ``drawing_contact_kept``: the true normal force stayed above ``CONTACT_FORCE_N`` over the
      whole stroke; ``drawing_time_without_contact_s``: the stroke's time at or below it;
    - ``drawing_true_onset_s``: the first sample with a true normal force above
      ``ONSET_FORCE_N`` (the landing); None without one;
    - ``drawing_path_rms_error_m``, ``drawing_path_max_error_m``: RMS and largest in-plane
      distance between the measured and the demonstrated path over the stroke, and
      ``drawing_motion_path_rms_error_m``, ``drawing_motion_path_max_error_m`` over the whole
      motion (0 to ``motion.duration_s``);
    - ``drawing_path_length_m``, ``drawing_demonstration_length_m``: the in-plane length of the
      measured and of the demonstrated path over the stroke;
    - ``drawing_true_tangential_rms_force_N``, ``drawing_true_tangential_max_force_N``: the
      in-plane part of the true force (friction) over the stroke, and
      ``drawing_friction_ratio``, its mean over the mean normal force (None when that is not
      positive).
    """
    arm, normal, plane = drawing_axes(scenario)
    stroke_start, stroke_end = stroke_window(scenario)
    times = np.asarray(arrays["time_s"], dtype=float)
    sensor = np.asarray(arrays[f"{arm}.wrist_force_n"], dtype=float)[:, normal]
    error = np.asarray(arrays[f"{arm}.force_error_n"], dtype=float)[:, normal]
    desired = sensor - error
    true_force = np.asarray(arrays[f"{arm}.true_force_n"], dtype=float)
    true_normal = true_force[:, normal]
    tangential = np.linalg.norm(true_force[:, list(plane)], axis=1)
    measured = np.asarray(arrays[f"{arm}.measured_position_m"], dtype=float)
    start = np.asarray(arrays[f"{arm}.desired_position_m"], dtype=float)[0]
    demonstrated = demonstrated_path(scenario, start, times)
    distance = np.linalg.norm(measured[:, list(plane)] - demonstrated[:, list(plane)], axis=1)
    in_stroke = (times >= stroke_start - 1e-9) & (times <= stroke_end + 1e-9)
    in_motion = times <= stroke_end + 1e-9
    if not np.any(in_stroke):
        raise ValueError(f"the epoch's samples ({times[0]:g}-{times[-1]:g} s) do not reach the "
                         f"stroke ({stroke_start:g}-{stroke_end:g} s)")
    touching = np.flatnonzero(true_normal > ONSET_FORCE_N)
    period = float(np.median(np.diff(times))) if times.size > 1 else 0.0
    stroke_normal = true_normal[in_stroke]
    mean_normal = float(stroke_normal.mean())
    mean_tangential = float(tangential[in_stroke].mean())
    return {
        "drawing_normal_axis": _AXIS_NAMES[normal],
        "drawing_plane_axes": "".join(_AXIS_NAMES[index] for index in plane),
        "drawing_stroke_start_s": stroke_start,
        "drawing_stroke_end_s": stroke_end,
        "drawing_desired_force_N": float(desired[in_stroke].mean()),
        "drawing_true_rms_force_error_N": _rms(stroke_normal - desired[in_stroke]),
        "drawing_rms_force_error_N": _rms(error[in_stroke]),
        "drawing_true_mean_force_N": mean_normal,
        "drawing_true_min_force_N": float(stroke_normal.min()),
        "drawing_true_max_force_N": float(stroke_normal.max()),
        "drawing_true_peak_force_N": float(true_normal.max()),
        "drawing_contact_kept": bool(stroke_normal.min() > CONTACT_FORCE_N),
        "drawing_time_without_contact_s": float(
            np.count_nonzero(stroke_normal <= CONTACT_FORCE_N) * period),
        "drawing_true_onset_s": float(times[touching[0]]) if touching.size else None,
        "drawing_path_rms_error_m": _rms(distance[in_stroke]),
        "drawing_path_max_error_m": float(distance[in_stroke].max()),
        "drawing_motion_path_rms_error_m": _rms(distance[in_motion]),
        "drawing_motion_path_max_error_m": float(distance[in_motion].max()),
        "drawing_path_length_m": _path_length(measured[in_stroke][:, list(plane)]),
        "drawing_demonstration_length_m": _path_length(demonstrated[in_stroke][:, list(plane)]),
        "drawing_true_tangential_rms_force_N": _rms(tangential[in_stroke]),
        "drawing_true_tangential_max_force_N": float(tangential[in_stroke].max()),
        "drawing_friction_ratio": mean_tangential / mean_normal if mean_normal > 0.0 else None,
    }


def headline(record: dict[str, Any]) -> dict[str, str]:
    """The drawing figures of an epoch record for the progress bar."""
    return {"rms e_n": f"{record['drawing_true_rms_force_error_N']:.3f} N",
            "min F_n": f"{record['drawing_true_min_force_N']:.2f} N",
            "path max": f"{record['drawing_motion_path_max_error_m'] * 1e3:.2f} mm"}


# ---------------------------------------------------------------------- targets
def _figure(records: list[dict[str, Any]], epoch: int, key: str) -> float:
    value = records[epoch - 1].get(key)
    if value is None:
        raise ValueError(f"epoch {epoch} of the summary has no {key!r}: was the run made with "
                         "task.analysis: drawing?")
    return float(value)


def evaluate(summary: dict[str, Any]) -> dict[str, tuple[float, str, bool]]:
    """The target of ``draw-demonstration``: {name: (figure reached, what it is, target met)};
    empty for any other scenario.

    The figure is the true normal force's RMS error over the stroke of epoch ``TARGET_EPOCH``
    (N; of the last epoch with fewer). The target is met when, with ``TARGET_EPOCH`` epochs run,
    that is below ``RMS_TARGET_N``, the largest in-plane path error over the motion of every
    epoch up to it is at most ``PATH_TARGET_M``, and the smallest true normal force over the
    stroke of every epoch from ``CONTACT_FROM_EPOCH`` to it is above ``CONTACT_FORCE_N``; the
    description gives all three.
    """
    name = summary.get("scenario_name")
    if name not in TARGETS:
        return {}
    records = list(summary.get("epochs", []))
    if not records:
        return {name: (0.0, "no completed epoch", False)}
    epoch = min(TARGET_EPOCH, len(records))
    rms = _figure(records, epoch, "drawing_true_rms_force_error_N")
    path = max(_figure(records, index, "drawing_motion_path_max_error_m")
               for index in range(1, epoch + 1))
    contact_epochs = range(CONTACT_FROM_EPOCH, epoch + 1)
    lowest = min((_figure(records, index, "drawing_true_min_force_N")
                  for index in contact_epochs), default=math.nan)
    rms_met = rms < RMS_TARGET_N
    path_met = path <= PATH_TARGET_M
    contact_met = bool(contact_epochs) and lowest > CONTACT_FORCE_N
    contact_text = (f"lowest true normal force over the stroke in epochs {CONTACT_FROM_EPOCH}-"
                    f"{epoch} {lowest:.3f} N ({'met' if contact_met else 'not met'})"
                    if contact_epochs else
                    f"no epoch from {CONTACT_FROM_EPOCH} on to judge the contact (not met)")
    description = (
        f"RMS error of the true normal force over the stroke of epoch {epoch} (N; wrist sensor "
        f"{_figure(records, epoch, 'drawing_rms_force_error_N'):.3f} N; "
        f"{'met' if rms_met else 'not met'}); largest in-plane path error over the motion in "
        f"epochs 1-{epoch} {path * 1e3:.2f} mm ({'met' if path_met else 'not met'}); "
        f"{contact_text}")
    met = epoch == TARGET_EPOCH and rms_met and path_met and contact_met
    return {name: (rms, description, bool(met))}


# ---------------------------------------------------------------------- figures
def draw_figures(out_dir: Path, summary: dict[str, Any],
                 epochs: list[dict[str, np.ndarray]]) -> list[Path]:
    """Draw the force and path per epoch and the per-epoch figures from a result folder's
    ``summary.json`` and epoch arrays; write ``<name>.png`` and ``<name>_epochs.png`` into
    ``out_dir`` (``<name>``: the summary's scenario name, else "drawing")."""
    if not epochs:
        raise ValueError("the result folder holds no completed epoch: nothing to draw")
    out = Path(out_dir)
    scenario = saved_scenario(summary)
    name = summary.get("scenario_name") or "drawing"
    arm, normal, plane = drawing_axes(scenario)
    stroke_start, stroke_end = stroke_window(scenario)
    normal_name = _AXIS_NAMES[normal]
    plane_names = [_AXIS_NAMES[index] for index in plane]
    times = [np.asarray(epoch["time_s"], dtype=float) for epoch in epochs]
    true_forces = [np.asarray(epoch[f"{arm}.true_force_n"], dtype=float) for epoch in epochs]
    normals = [force[:, normal] for force in true_forces]
    tangentials = [np.linalg.norm(force[:, list(plane)], axis=1) for force in true_forces]
    last = epochs[-1]
    desired = (np.asarray(last[f"{arm}.wrist_force_n"], dtype=float)[:, normal]
               - np.asarray(last[f"{arm}.force_error_n"], dtype=float)[:, normal])
    start = np.asarray(epochs[0][f"{arm}.desired_position_m"], dtype=float)[0]
    longest = times[int(np.argmax([t[-1] for t in times]))]
    in_motion = longest <= stroke_end + 1e-9
    demonstrated = demonstrated_path(scenario, start, longest[in_motion])
    paths = [np.asarray(epoch[f"{arm}.measured_position_m"], dtype=float)[t <= stroke_end + 1e-9]
             for epoch, t in zip(epochs, times, strict=True)]

    figure = Figure(figsize=(8.0, 12.0), layout="constrained")
    force_axes, tangential_axes, path_axes = figure.subplots(
        3, 1, gridspec_kw={"height_ratios": [1.0, 0.8, 1.5]})
    draw_epoch_curves(force_axes, times, normals, "true normal force")
    force_axes.plot(times[-1], desired, color="k", ls=":", lw=1.5, label="desired force F_d")
    force_axes.axhline(CONTACT_FORCE_N, color="0.4", ls="-.", lw=1.0,
                       label=f"loss of contact ({CONTACT_FORCE_N:g} N)")
    draw_epoch_curves(tangential_axes, times, tangentials, "true tangential force")
    for axes in (force_axes, tangential_axes):
        axes.axvspan(stroke_start, stroke_end, color="0.9", zorder=0,
                     label=f"stroke ({stroke_start:g}-{stroke_end:g} s)")
        axes.legend(fontsize=8)
    force_axes.set(xlabel="time t (s)",
                   ylabel=f"F_{normal_name} (N, environment on tool)",
                   title=f"{name}: true normal force, {len(epochs)} epochs (+: pad pushed up)")
    tangential_axes.set(xlabel="time t (s)",
                        ylabel=f"|F_{''.join(plane_names)}| (N)",
                        title="tangential (friction) force per epoch")
    path_axes.plot(demonstrated[:, plane[0]], demonstrated[:, plane[1]], color=DESIRED_COLOUR,
                   lw=4.0, alpha=0.5, label="demonstration")
    draw_epoch_curves(path_axes, [path[:, plane[0]] for path in paths],
                      [path[:, plane[1]] for path in paths], "measured path")
    path_axes.plot(*start[list(plane)], "o", color="k", label="start")
    path_axes.set(xlabel=f"{plane_names[0]} (m, world)", ylabel=f"{plane_names[1]} (m, world)",
                  title="the tool tip's path in the plane of the surface, per epoch, 0-"
                        f"{stroke_end:g} s", aspect="equal")
    path_axes.legend(fontsize=8)
    written = [save_figure(figure, out / f"{name}.png")]

    records = summary.get("epochs", [])
    numbers = np.arange(1, len(records) + 1)

    def series(key: str, scale: float = 1.0) -> list[float]:
        return [np.nan if record.get(key) is None else scale * float(record[key])
                for record in records]

    per_epoch = Figure(figsize=(8.0, 8.0), layout="constrained")
    error_axes, contact_axes, path_error_axes = per_epoch.subplots(3, 1, sharex=True)
    error_axes.plot(numbers, series("drawing_true_rms_force_error_N"), "s-", color=EPOCH_COLOUR,
                    label="true normal force")
    error_axes.plot(numbers, series("drawing_rms_force_error_N"), "s--", color=EPOCH_COLOUR,
                    alpha=0.6, label="wrist sensor")
    error_axes.axhline(RMS_TARGET_N, color=FINAL_COLOUR, ls=":", lw=1.0,
                       label=f"target {RMS_TARGET_N:g} N (epoch {TARGET_EPOCH})")
    error_axes.set(ylabel="RMS error (N)", yscale="log",
                   title=f"{name}: normal-force error over the stroke per epoch")
    contact_axes.plot(numbers, series("drawing_true_min_force_N"), "o-", color=EPOCH_COLOUR,
                      label="lowest true normal force over the stroke")
    contact_axes.plot(numbers, series("drawing_true_tangential_rms_force_N"), "^-",
                      color="tab:purple", label="RMS tangential force over the stroke")
    contact_axes.axhline(CONTACT_FORCE_N, color=FINAL_COLOUR, ls=":", lw=1.0,
                         label=f"loss of contact ({CONTACT_FORCE_N:g} N; target from epoch "
                               f"{CONTACT_FROM_EPOCH})")
    contact_axes.set(ylabel="force (N)")
    path_error_axes.plot(numbers, series("drawing_motion_path_max_error_m", 1e3), "o-",
                         color=EPOCH_COLOUR, label="largest, over the motion")
    path_error_axes.plot(numbers, series("drawing_path_rms_error_m", 1e3), "s--",
                         color=EPOCH_COLOUR, alpha=0.6, label="RMS, over the stroke")
    path_error_axes.axhline(PATH_TARGET_M * 1e3, color=FINAL_COLOUR, ls=":", lw=1.0,
                            label=f"target {PATH_TARGET_M * 1e3:g} mm")
    path_error_axes.set(xlabel="epoch", ylabel="in-plane path error (mm)")
    for axes in (error_axes, contact_axes, path_error_axes):
        axes.legend(fontsize=8)
    written.append(save_figure(per_epoch, out / f"{name}_epochs.png"))
    return written


__all__ = [
    "TARGETS",
    "demonstrated_path",
    "draw_figures",
    "drawing_axes",
    "epoch_metrics",
    "evaluate",
    "headline",
    "stroke_window",
]
