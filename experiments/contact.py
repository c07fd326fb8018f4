"""Contact with the environment (Gams et al., IROS 2013, Section IV-A; Figs. 3 and 5).

The analysis of the task scenarios ``contact-box`` (F_d = 0: the contact force learned away over
10 epochs) and ``contact-force`` (F_d = 4 N once in contact, 9 epochs), and of any scenario with
one arm whose DMP is coupled to its wrist force (``coupling.mode: environment``) on exactly one
world axis. Name it in a scenario with ``task.analysis: contact``.

Conventions: times in s since the epoch's start, positions of the tool's ``tool_tip`` in world
(m), forces the environment's force on the tool along the coupled world axis (N), as the wrist
sensor read it: positive when the pad presses down on a box below it (the paper plots the same
contact as a negative force, "measured force is -4 N" in Fig. 5). The force error is the harness'
``e = F - F_d``, so the desired force of an epoch is recovered from its arrays as ``F - e``.

The planned start of the contact phase, the same in every epoch (``contact_planned_start_s``),
is

- the first break of the desired-force schedule at which F_d on the coupled axis becomes
  non-zero (``contact-force``: the force is to appear only after the impact), or, when F_d is
  zero throughout,
- the time at which the uncoupled motion (the minimum-jerk demonstration the DMP is fitted to,
  from the DMP's start, ``<arm>.desired_position_m[0]``, to its goal) reaches the top face of
  the box below the tool (``contact-box``: 9.81 s for 1.35 -> 1.0 m in 15 s and a top at 1.08 m).

The contact phase of an epoch, over which its contact figures are judged, runs from
``contact_phase_start_s`` to the end of the epoch: the earlier of the planned start and the
epoch's first true contact (``contact_true_onset_s``, the plant's force on the tool first above
``ONSET_FORCE_N``), so that a learned approach which strikes the box before the F_d step has its
impact counted. Without a true force in the arrays (folders written before it was logged) it is
the planned start. The RMS errors from the planned start are kept beside the judged ones
(``contact_planned_rms_force_error_N``, ``contact_true_planned_rms_force_error_N``).

``epoch_metrics`` adds ``contact_*`` keys to each epoch's record (they do not overwrite the
harness' own ``peak_force_N`` and ``rms_force_error_N``, which are over the whole epoch and all
axes); ``draw_figures`` draws ``<scenario name>.png`` (Fig. 3, or Fig. 5 with a non-zero F_d)
and ``<scenario name>_epochs.png`` (the figures per epoch against the targets); ``TARGETS`` and
``evaluate`` state and check the targets of the two named scenarios.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from pydrake.math import RollPitchYaw

from coupled_dmp.experiments.plotting import (
    DESIRED_COLOUR,
    EPOCH_COLOUR,
    FINAL_COLOUR,
    save_figure,
)
from coupled_dmp.experiments.targets import EPOCHS
from coupled_dmp.station.loop.task import demonstration, motion_goal
from coupled_dmp.station.runs.results import saved_scenario
from coupled_dmp.station.scenario import Scenario

#: A force along the coupled axis above this (N) counts as contact for ``contact_onset_s``.
ONSET_FORCE_N = 0.1
#: ``contact-box`` (and ``contact-box-stiff``): epoch whose peak force is compared with epoch 1's,
#: and the largest ratio; no epoch may peak above epoch 1.
PEAK_RATIO_EPOCH = EPOCHS["contact-box"]
PEAK_RATIO_TARGET = 0.25
PEAK_RATIO_SCENARIOS = ("contact-box", "contact-box-stiff")
#: ``contact-force``: epoch whose contact-phase RMS force error must stay below the target (N).
RMS_EPOCH = EPOCHS["contact-force"]
RMS_TARGET_N = 0.5
#: Simulated time shown before the contact phase in the zoomed panels (s).
ZOOM_BEFORE_S = 1.5

#: The figures of an epoch record a sweep's table shows (``coupled_dmp.experiments.sweep``).
SWEEP_FIGURES = ("contact_true_peak_force_N", "contact_true_rms_force_error_N",
                 "contact_true_mean_force_N", "contact_rms_force_error_N")
TARGETS: dict[str, str] = {
    "contact-box": (f"peak contact force of epoch {PEAK_RATIO_EPOCH} at most "
                    f"{PEAK_RATIO_TARGET:.0%} of epoch 1's, none above epoch 1's (F_d = 0; "
                    "Fig. 3)"),
    "contact-box-stiff": (f"as contact-box on the stiff box: epoch {PEAK_RATIO_EPOCH} at most "
                          f"{PEAK_RATIO_TARGET:.0%} of epoch 1's peak, none above it"),
    "contact-force": (f"RMS force error over the contact phase of epoch {RMS_EPOCH} below "
                      f"{RMS_TARGET_N} N (F_d = 4 N once in contact; Fig. 5)"),
}
"""The target of each named contact scenario, in words (for ``bench/experiments.py``)."""

_AXIS_NAMES = ("x", "y", "z")


# ---------------------------------------------------------------------- the scenario's contact
def contact_arm(scenario: Scenario) -> tuple[str, int]:
    """(arm name, coupled world axis 0-2) of the scenario's environment-coupled arm.

    Raises ``ValueError`` when no arm's coupling is ``environment`` or it couples other than
    exactly one axis.
    """
    for arm, task in scenario.task.arms.items():
        coupling = task.coupling
        if coupling.mode != "environment":
            continue
        axes = np.flatnonzero(np.asarray(coupling.coupled_axes, dtype=bool))
        if axes.size != 1:
            raise ValueError(
                f"the contact analysis needs exactly one coupled axis, got "
                f"task.arms.{arm}.coupling.coupled_axes = {coupling.coupled_axes}")
        return str(arm), int(axes[0])
    raise ValueError("the contact analysis needs an arm with task.arms.<arm>.coupling.mode "
                     "'environment', found none")


def box_top_below(scenario: Scenario, point_m: np.ndarray) -> float | None:
    """Height (m, world z) of the top face of the highest box whose footprint (its axis-aligned
    bounding box in x and y) holds ``point_m``'s x and y; None when there is none."""
    tops = []
    for box in scenario.boxes.values():
        centre = np.asarray(box.pose.xyz_m, dtype=float)
        rotation = RollPitchYaw(np.deg2rad(box.pose.rpy_deg)).ToRotationMatrix().matrix()
        half_extent = 0.5 * np.abs(rotation) @ np.asarray(box.size_xyz_m, dtype=float)
        if np.all(np.abs(np.asarray(point_m[:2], dtype=float) - centre[:2]) <= half_extent[:2]):
            tops.append(float(centre[2] + half_extent[2]))
    return max(tops) if tops else None


def uncoupled_motion(scenario: Scenario, start_m: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """The contact arm's uncoupled motion (m, world), shape (n, 3), at ``times_s`` (s): the
    minimum-jerk demonstration from ``start_m`` to the goal (``motion.goal_m``, or the start
    plus ``motion.displacement_m``) in ``motion.duration_s``, through ``motion.via_m`` at
    ``motion.via_time_s`` when the scenario has one
    (``coupled_dmp.station.loop.task.demonstration``)."""
    arm, _ = contact_arm(scenario)
    motion = scenario.task.arms[arm].motion
    return demonstration(motion, start_m, motion_goal(motion, start_m),
                         np.asarray(times_s, dtype=float))[0]


def contact_phase_start(scenario: Scenario, start_m: np.ndarray) -> tuple[float, str]:
    """(start of the contact phase by the scenario alone (s), how it was found): the F_d step
    or the uncoupled motion's arrival at the box top, see the module docstring.

    Raises ``ValueError`` when F_d is zero throughout and the uncoupled motion never reaches a
    box top below the tool.
    """
    arm, axis = contact_arm(scenario)
    task = scenario.task.arms[arm]
    schedule = task.coupling.desired_force
    motion = task.motion
    breaks = np.asarray(schedule.breaks, dtype=float)
    values = np.asarray(schedule.values_n, dtype=float).reshape(breaks.size, 3)[:, axis]
    if schedule.variable == "phase":
        with np.errstate(divide="ignore"):
            breaks = -float(motion.duration_s) / float(motion.alpha_x) * np.log(breaks)
        order = np.argsort(breaks)
        breaks, values = breaks[order], values[order]
    nonzero = np.flatnonzero(values != 0.0)
    if nonzero.size:
        index = int(nonzero[0])
        if schedule.interpolation == "linear" and index > 0:
            index -= 1  # the ramp towards the first non-zero value starts at the break before
        return max(float(breaks[index]), 0.0), "desired-force schedule"
    top = box_top_below(scenario, start_m)
    if top is None or axis != 2:
        raise ValueError(
            "the contact analysis needs a non-zero desired force or a box below the tool with "
            f"coupling on z, got F_d = 0 throughout, axis {_AXIS_NAMES[axis]}, box top {top}")
    duration = float(motion.duration_s)
    times = np.linspace(0.0, duration, round(duration * 1000.0) + 1)
    path = uncoupled_motion(scenario, start_m, times)[:, 2]
    reached = np.flatnonzero(path <= top)
    if not reached.size:
        raise ValueError(f"the uncoupled motion never reaches the box top at {top:.4f} m "
                         f"(its lowest point is {path.min():.4f} m)")
    first = int(reached[0])
    if first == 0:
        return 0.0, "uncoupled motion reaches the box top"
    # Linear interpolation between the two samples around the crossing (1 ms apart).
    z0, z1 = path[first - 1], path[first]
    t_cross = times[first - 1] + (z0 - top) / (z0 - z1) * (times[first] - times[first - 1])
    return float(t_cross), "uncoupled motion reaches the box top"


# ---------------------------------------------------------------------- per epoch
def _rms(values: np.ndarray) -> float | None:
    """RMS of ``values``; None for none."""
    return float(np.sqrt(np.mean(values**2))) if values.size else None


def epoch_metrics(scenario: Scenario, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Contact figures of one epoch from its arrays (the content of ``epoch_NNN.npz``).

    Returns (JSON-able; force F along the coupled axis, N; e = F - F_d; times in s):

    - ``contact_axis``: "x", "y" or "z";
    - ``contact_planned_start_s`` and ``contact_planned_source``: the planned start of the
      contact phase and how it was found (the F_d step, or the uncoupled motion at the box top);
    - ``contact_phase_start_s`` and ``contact_phase_source``: the start of the judged contact
      phase, the earlier of the planned start and ``contact_true_onset_s`` (the source is then
      "first true contact"), see the module docstring;
    - ``contact_peak_force_N``: max |F| over the whole epoch, at ``contact_peak_time_s``;
    - ``contact_onset_s``: the first sample with F > ``ONSET_FORCE_N``, None without one;
    - ``contact_rms_force_error_N``: RMS of e over the judged contact phase, and
      ``contact_planned_rms_force_error_N`` the same from the planned start;
    - ``contact_mean_force_N``, ``contact_desired_force_N``: mean F and mean F_d over the judged
      contact phase;
    - ``contact_final_force_N``: F at the last sample;
    - ``contact_box_top_m`` and ``contact_penetration_m``: the box top below the tool and the
      deepest measured tool position below it (>= 0; None without a box below, or off z);
    - ``contact_true_peak_force_N``, ``contact_true_mean_force_N``,
      ``contact_true_rms_force_error_N``: the peak over the epoch, and the mean and the RMS error
      (against the same F_d) over the judged contact phase, of the physical force on the tool
      (``<arm>.true_force_n``, from the plant: no sensor noise, bias or tool inertia);
      ``contact_true_planned_rms_force_error_N``: that RMS error from the planned start; and
      ``contact_true_onset_s``, its first sample above ``ONSET_FORCE_N`` (the sensor's onset can
      come earlier: it reads the tool's inertia as force); None when the arrays hold no true
      force (result folders written before it was logged).
    """
    arm, axis = contact_arm(scenario)
    times = np.asarray(arrays["time_s"], dtype=float)
    force = np.asarray(arrays[f"{arm}.wrist_force_n"], dtype=float)[:, axis]
    error = np.asarray(arrays[f"{arm}.force_error_n"], dtype=float)[:, axis]
    measured = np.asarray(arrays[f"{arm}.measured_position_m"], dtype=float)
    start = np.asarray(arrays[f"{arm}.desired_position_m"], dtype=float)[0]
    planned_start, planned_source = contact_phase_start(scenario, start)
    true_key = f"{arm}.true_force_n"
    true_force = (np.asarray(arrays[true_key], dtype=float)[:, axis]
                  if true_key in arrays and force.size else None)
    true_onset = None
    if true_force is not None:
        true_touching = np.flatnonzero(true_force > ONSET_FORCE_N)
        true_onset = float(times[true_touching[0]]) if true_touching.size else None
    phase_start, source = planned_start, planned_source
    if true_onset is not None and true_onset < planned_start:
        phase_start, source = true_onset, "first true contact"
    in_phase = times >= phase_start - 1e-9
    in_planned = times >= planned_start - 1e-9
    touching = np.flatnonzero(force > ONSET_FORCE_N)
    peak = int(np.argmax(np.abs(force))) if force.size else 0
    top = box_top_below(scenario, start)
    penetration = None
    if top is not None and axis == 2:
        penetration = float(max(top - float(measured[:, 2].min(initial=np.inf)), 0.0))

    def mean(values: np.ndarray) -> float | None:
        return float(values.mean()) if values.size else None

    true_figures: dict[str, float | None] = dict.fromkeys(
        ("contact_true_peak_force_N", "contact_true_mean_force_N",
         "contact_true_rms_force_error_N", "contact_true_planned_rms_force_error_N",
         "contact_true_onset_s"))
    if true_force is not None:
        true_error = true_force - (force - error)
        true_figures = {
            "contact_true_peak_force_N": float(np.abs(true_force).max()),
            "contact_true_mean_force_N": mean(true_force[in_phase]),
            "contact_true_rms_force_error_N": _rms(true_error[in_phase]),
            "contact_true_planned_rms_force_error_N": _rms(true_error[in_planned]),
            "contact_true_onset_s": true_onset,
        }

    return {
        "contact_axis": _AXIS_NAMES[axis],
        "contact_planned_start_s": planned_start,
        "contact_planned_source": planned_source,
        "contact_phase_start_s": phase_start,
        "contact_phase_source": source,
        "contact_peak_force_N": float(abs(force[peak])) if force.size else 0.0,
        "contact_peak_time_s": float(times[peak]) if force.size else None,
        "contact_onset_s": float(times[touching[0]]) if touching.size else None,
        "contact_rms_force_error_N": _rms(error[in_phase]),
        "contact_planned_rms_force_error_N": _rms(error[in_planned]),
        "contact_mean_force_N": mean(force[in_phase]),
        "contact_desired_force_N": mean(force[in_phase] - error[in_phase]),
        "contact_final_force_N": float(force[-1]) if force.size else None,
        "contact_box_top_m": top,
        "contact_penetration_m": penetration,
        **true_figures,
    }


def headline(record: dict[str, Any]) -> dict[str, str]:
    """The contact figures of an epoch record for the progress bar."""
    return {"peak F": f"{record['contact_peak_force_N']:.3f} N",
            "contact rms e": f"{record['contact_rms_force_error_N'] or 0.0:.3f} N"}


# ---------------------------------------------------------------------- targets
def _metric(records: list[dict[str, Any]], epoch: int, key: str) -> float:
    record = records[epoch - 1]
    if record.get(key) is None:
        raise ValueError(f"epoch {record.get('epoch', epoch)} of the summary has no {key!r}: "
                         "was the run made with task.analysis: contact?")
    return float(record[key])


def evaluate(summary: dict[str, Any]) -> dict[str, tuple[float | bool, str, bool]]:
    """The target of the summary's scenario, if it is one of ``TARGETS``: {name: (figure
    reached, what it is, target met)}; empty for any other scenario.

    ``contact-box`` and ``contact-box-stiff``: the peak contact force of epoch
    ``PEAK_RATIO_EPOCH`` over epoch 1's (met when at most ``PEAK_RATIO_TARGET`` and no epoch
    peaks above epoch 1); ``contact-force``: the RMS force error over the judged contact phase
    (from the earlier of the first true contact and the F_d step, see the module docstring) of
    epoch ``RMS_EPOCH`` (N; met when below ``RMS_TARGET_N``), the figure from the planned start
    beside it in the description. With fewer epochs the last one is
    reported and the target is not met. Both are judged on the true force (``contact_true_*``,
    from the plant), and on the sensor's figures only for result folders that hold no true
    force (written before it was logged); the description says which.
    """
    name = summary.get("scenario_name")
    if name not in TARGETS:
        return {}
    records = list(summary.get("epochs", []))
    if not records:
        return {name: (0.0, "no completed epoch", False)}
    true = all(record.get("contact_true_peak_force_N") is not None for record in records)
    prefix, source = ("contact_true_", "true force") if true else ("contact_", "wrist sensor")
    if name in PEAK_RATIO_SCENARIOS:
        epoch = min(PEAK_RATIO_EPOCH, len(records))
        first = _metric(records, 1, f"{prefix}peak_force_N")
        last = _metric(records, epoch, f"{prefix}peak_force_N")
        highest = max(_metric(records, index, f"{prefix}peak_force_N")
                      for index in range(1, epoch + 1))
        ratio = last / first if first > 0.0 else math.inf
        description = (f"peak contact force ({source}) of epoch {epoch} over epoch 1's "
                       f"({last:.3f} N / {first:.3f} N; wrist sensor "
                       f"{_metric(records, epoch, 'contact_peak_force_N'):.3f} N / "
                       f"{_metric(records, 1, 'contact_peak_force_N'):.3f} N; highest "
                       f"{highest:.3f} N)")
        met = epoch == PEAK_RATIO_EPOCH and ratio <= PEAK_RATIO_TARGET and highest <= first
        return {name: (ratio if math.isfinite(ratio) else float(last), description, bool(met))}
    epoch = min(RMS_EPOCH, len(records))
    rms = _metric(records, epoch, f"{prefix}rms_force_error_N")
    record = records[epoch - 1]
    planned = record.get(f"{prefix}planned_rms_force_error_N")
    planned_text = ("" if planned is None else
                    f"; {planned:.3f} N from the planned start at "
                    f"{float(record['contact_planned_start_s']):.3f} s")
    judged_from = record.get("contact_phase_start_s")
    from_text = "" if judged_from is None else f" from {float(judged_from):.3f} s"
    description = (f"RMS force error over the contact phase{from_text} of epoch {epoch} (N; "
                   f"{source}; wrist sensor "
                   f"{_metric(records, epoch, 'contact_rms_force_error_N'):.3f} N"
                   f"{planned_text})")
    return {name: (rms, description, bool(epoch == RMS_EPOCH and rms < RMS_TARGET_N))}


# ---------------------------------------------------------------------- figures
def _epoch_curves(axes: Any, times: list[np.ndarray], curves: list[np.ndarray],
                  label: str) -> None:
    """Every epoch in blue, fading in with the epoch; the final one red and dotted."""
    count = len(curves)
    for index, (t, curve) in enumerate(zip(times[:-1], curves[:-1], strict=True)):
        alpha = 0.25 + 0.75 * index / max(count - 1, 1)
        axes.plot(t, curve, color=EPOCH_COLOUR, alpha=alpha, lw=1.0,
                  label=f"{label}, epochs 1-{count - 1}" if index == 0 else None)
    axes.plot(times[-1], curves[-1], color=FINAL_COLOUR, ls=":", lw=2.0,
              label=f"{label}, epoch {count} (final)")




def draw_figures(out_dir: Path, summary: dict[str, Any],
                 epochs: list[dict[str, np.ndarray]]) -> list[Path]:
    """Draw Fig. 3 (F_d = 0) or Fig. 5 (a non-zero F_d) and the per-epoch figures from a result
    folder's ``summary.json`` and epoch arrays; write ``<name>.png`` and ``<name>_epochs.png``
    into ``out_dir`` (``<name>``: the summary's scenario name, else "contact")."""
    if not epochs:
        raise ValueError("the result folder holds no completed epoch: nothing to draw")
    out = Path(out_dir)
    scenario = saved_scenario(summary)
    name = summary.get("scenario_name") or "contact"
    arm, axis = contact_arm(scenario)
    axis_name = _AXIS_NAMES[axis]
    records = summary.get("epochs", [])
    times = [np.asarray(epoch["time_s"], dtype=float) for epoch in epochs]
    start = np.asarray(epochs[0][f"{arm}.desired_position_m"], dtype=float)[0]
    phase_start, _ = contact_phase_start(scenario, start)
    top = box_top_below(scenario, start)
    positions = [np.asarray(epoch[f"{arm}.measured_position_m"], dtype=float)[:, axis]
                 for epoch in epochs]
    forces = [np.asarray(epoch[f"{arm}.wrist_force_n"], dtype=float)[:, axis] for epoch in epochs]
    desired_force = forces[-1] - np.asarray(epochs[-1][f"{arm}.force_error_n"],
                                            dtype=float)[:, axis]
    longest = times[int(np.argmax([t[-1] for t in times]))]
    original = uncoupled_motion(scenario, start, longest)[:, axis]
    with_force = bool(np.any(desired_force != 0.0))
    figure_label = "Fig. 5" if with_force else "Fig. 3"
    goal = (f"F_d = {np.max(np.abs(desired_force)):g} N once in contact" if with_force
            else "F_d = 0")

    figure = Figure(figsize=(8.0, 9.5), layout="constrained")
    whole, zoom, force_axes = figure.subplots(3, 1)
    whole.plot(longest, original, color=DESIRED_COLOUR, lw=2.0,
               label="original desired (uncoupled minimum jerk)")
    _epoch_curves(whole, times, positions, "performed")
    zoom.plot(longest, original, color=DESIRED_COLOUR, lw=2.0, label="original desired")
    _epoch_curves(zoom, times, positions, "performed")
    for axes in (whole, zoom):
        if top is not None and axis == 2:
            axes.axhline(top, color="k", ls="-.", lw=1.0, label=f"box top ({top:.3f} m)")
        axes.axvline(phase_start, color="0.5", ls="--", lw=1.0,
                     label=f"contact phase from {phase_start:.2f} s")
    whole.set(xlabel="time t (s)", ylabel=f"tool position {axis_name} (m, world)",
              title=f"{name}: {figure_label} on the simulated iiwa, {goal}, "
                    f"{len(epochs)} epochs")
    whole.legend(fontsize=8)
    window_start = max(phase_start - ZOOM_BEFORE_S, 0.0)
    shown = [p[t >= window_start] for t, p in zip(times, positions, strict=True)]
    low = min(float(values.min()) for values in shown if values.size)
    high = max(float(values.max()) for values in shown if values.size)
    if top is not None and axis == 2:
        low, high = min(low, top), max(min(high, top + 0.01), top)
    margin = max(0.1 * (high - low), 2e-4)
    zoom.set(xlim=(window_start, longest[-1]), ylim=(low - margin, high + margin),
             xlabel="time t (s)", ylabel=f"tool position {axis_name} (m, world)",
             title="the same, around the contact")
    zoom.legend(fontsize=8)
    _epoch_curves(force_axes, times, forces, "measured force")
    true_key = f"{arm}.true_force_n"
    if true_key in epochs[-1]:
        force_axes.plot(times[-1], np.asarray(epochs[-1][true_key], dtype=float)[:, axis],
                        color="tab:green", lw=1.0, alpha=0.8,
                        label=f"true force, epoch {len(epochs)} (plant)")
    force_axes.plot(times[-1], desired_force, color="k", ls=":", lw=1.5, label="desired force")
    force_axes.axvline(phase_start, color="0.5", ls="--", lw=1.0)
    force_axes.set(xlim=(window_start, longest[-1]), xlabel="time t (s)",
                   ylabel=f"wrist force F_{axis_name} (N, environment on tool)",
                   title="measured force per epoch, true force of the last (positive: the box "
                         "pushes the pad up)")
    force_axes.legend(fontsize=8)
    paths = [save_figure(figure, out / f"{name}.png")]

    numbers = np.arange(1, len(records) + 1)
    peaks = [record.get("contact_peak_force_N") for record in records]
    errors = [record.get("contact_rms_force_error_N") for record in records]
    onsets = [record.get("contact_onset_s") for record in records]
    per_epoch = Figure(figsize=(8.0, 6.0), layout="constrained")
    top_axes, bottom_axes = per_epoch.subplots(2, 1, sharex=True)
    top_axes.plot(numbers, [np.nan if p is None else p for p in peaks], "o-",
                  color=EPOCH_COLOUR, label="peak contact force |F| (N)")
    top_axes.plot(numbers, [np.nan if e is None else e for e in errors], "s-",
                  color="tab:purple", label="RMS force error over the contact phase (N)")
    true_peaks = [record.get("contact_true_peak_force_N") for record in records]
    true_errors = [record.get("contact_true_rms_force_error_N") for record in records]
    if any(value is not None for value in true_peaks + true_errors):
        top_axes.plot(numbers, [np.nan if p is None else p for p in true_peaks], "o--",
                      color=EPOCH_COLOUR, alpha=0.6, label="the same, true force (plant)")
        top_axes.plot(numbers, [np.nan if e is None else e for e in true_errors], "s--",
                      color="tab:purple", alpha=0.6, label="the same, true force (plant)")
    if peaks and peaks[0] and not with_force:
        top_axes.axhline(PEAK_RATIO_TARGET * peaks[0], color=EPOCH_COLOUR, ls=":", lw=1.0,
                         label=f"{PEAK_RATIO_TARGET:.0%} of epoch 1's peak (contact-box target)")
    if with_force:
        top_axes.axhline(RMS_TARGET_N, color="tab:purple", ls=":", lw=1.0,
                         label=f"{RMS_TARGET_N:g} N (contact-force target)")
    top_axes.set(ylabel="force (N)", yscale="log",
                 title=f"{name}: peak force and contact-phase force error per epoch")
    top_axes.legend(fontsize=8)
    bottom_axes.plot(numbers, [np.nan if o is None else o for o in onsets], "o-",
                     color=EPOCH_COLOUR,
                     label=f"contact onset (first F > {ONSET_FORCE_N:g} N)")
    true_onsets = [record.get("contact_true_onset_s") for record in records]
    if any(value is not None for value in true_onsets):
        bottom_axes.plot(numbers, [np.nan if o is None else o for o in true_onsets], "o--",
                         color=EPOCH_COLOUR, alpha=0.6, label="the same, true force (plant)")
    bottom_axes.axhline(phase_start, color="0.5", ls="--", lw=1.0,
                        label="the uncoupled motion reaches the box top"
                        if not with_force else "desired force switched on")
    bottom_axes.set(xlabel="epoch", ylabel="time t (s)")
    bottom_axes.legend(fontsize=8)
    paths.append(save_figure(per_epoch, out / f"{name}_epochs.png"))
    return paths


__all__ = [
    "TARGETS",
    "box_top_below",
    "contact_arm",
    "contact_phase_start",
    "draw_figures",
    "epoch_metrics",
    "evaluate",
    "uncoupled_motion",
]
