"""The epoch harness: run a scenario's task epoch after epoch, learn the coupling, save each one.

:func:`run_epochs` plans the task and builds the control loop once, then per epoch resets the
loop to the scenario's initial state with the memories learned so far, simulates the whole motion
(checking every ``CHECK_INTERVAL_S`` for a blow-up, :class:`BlowUpError`), updates every ILC
memory and saves the epoch into the result folder (``coupled_dmp.station.runs.results``). A run
killed mid-epoch loses only that epoch; ``resume=True`` continues after the last complete one.

Noise: epoch ``n`` (1-based) seeds the wrist sensors with ``sensor.seed + n - 1``, so an
interrupted and resumed run gives the same memories as an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_data
from pydrake.geometry import Meshcat
from pydrake.math import RollPitchYaw
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsStatus
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from coupled_dmp.controllers.wrench import FORCE_W
from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.loop.control_loop import LOG_SLICES, LoopParts, build_diagram
from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.runs import results
from coupled_dmp.station.scenario import Scenario
from coupled_dmp.station.world.visualization import export_html, start_recording

#: Simulated time between two blow-up checks (s).
CHECK_INTERVAL_S = 0.1
#: Scenario keys that may differ between a saved run and its resumption.
IGNORED_ON_RESUME = ("description",)

_FORCE_ROWS = slice(LOG_SLICES["wrench"].start + FORCE_W.start,
                    LOG_SLICES["wrench"].start + FORCE_W.stop)
_POSITION_ROWS = slice(LOG_SLICES["state"].start, LOG_SLICES["state"].start + NUM_ARM_JOINTS)


#: Which epochs get an offline Meshcat replay (with a Meshcat): every one, the first and the
#: last, or none.
REPLAY_CHOICES = ("all", "ends", "none")


class EpochAnalysis(Protocol):
    """What an experiment adds to the harness (``coupled_dmp.experiments.registry`` has them)."""

    def epoch_metrics(self, scenario: Scenario,
                      arrays: dict[str, np.ndarray]) -> dict[str, Any]:
        """JSON-able figures of one epoch from its saved arrays, merged into its record."""

    def headline(self, record: dict[str, Any]) -> dict[str, str]:
        """The experiment's own headline figures of an epoch record, as short labelled strings
        (shown on the progress bar)."""


class BlowUpError(RuntimeError):
    """An epoch was stopped: its simulation failed or left the scenario's safety limits.

    The files of the epochs completed before it are left as they were.
    """


# ---------------------------------------------------------------------- epoch results
def _spring_pair(scenario: Scenario) -> tuple[str, str, np.ndarray, np.ndarray] | None:
    """(arm, other, d_d of arm, coupled axes) of the first virtual spring, if any."""
    for arm, task in scenario.task.arms.items():
        if task.coupling.mode == "virtual_spring":
            (other,) = [name for name in scenario.arms if name != arm]
            return (arm, other, np.asarray(task.coupling.desired_distance_m, dtype=float),
                    np.asarray(task.coupling.coupled_axes, dtype=bool))
    return None


def _peak_norm(vectors: np.ndarray) -> float:
    """Largest Euclidean norm of the rows of ``vectors`` (n, 3); 0 for none."""
    return float(np.linalg.norm(vectors, axis=1).max(initial=0.0))


def _rms_norm(vectors: np.ndarray) -> float:
    """RMS over the rows of ``vectors`` (n, 3) of their Euclidean norms; 0 for none."""
    return float(np.sqrt(np.mean(np.sum(vectors**2, axis=1)))) if len(vectors) else 0.0


def epoch_record(scenario: Scenario, epoch: int, sim_time_s: float, wall_time_s: float,
                 sensor_seed: int, times: np.ndarray,
                 signals: dict[str, dict[str, np.ndarray]]) -> dict[str, Any]:
    """The summary of one epoch (JSON-able; forces in N, lengths in m, angles in rad).

    ``peak_force_N``: largest wrist force magnitude of any arm; ``rms_force_error_N``: the
    largest, over the coupled arms, RMS over the epoch of |e| (e = F - F_d on the coupled axes;
    0 without coupling). ``true_peak_force_N`` and ``true_rms_force_error_N``: the same from the
    physical force on the tool (``true_force``, from the plant: no noise, bias, sampling or tool
    inertia), with F_d as the coupling used it; for a virtual spring, whose error is the spring's
    force and reads no sensor, the true error is the logged one. Per arm (``arms``): the same
    four, ``final_position_m`` (measured) and ``max_tracking_error_rad``. With a virtual
    spring: ``max_distance_error_m`` and ``rms_distance_error_m`` (|p - p_other - d_d| on its
    coupled axes, measured positions) and ``final_distance_error_m`` (per axis).
    """
    arms: dict[str, Any] = {}
    for arm, arm_signals in signals.items():
        measured = arm_signals["wrench"][:, FORCE_W]
        error = arm_signals["force_error"]
        true_force = arm_signals["true_force"]
        task = scenario.task.arms.get(arm)
        if task is not None and task.coupling.mode in ("environment", "measured_force"):
            # e = F - F_d on the coupled axes (zero elsewhere): F_d = F - e there.
            axes = np.asarray(task.coupling.coupled_axes, dtype=bool)
            true_error = np.where(axes, true_force - (measured - error), 0.0)
        else:
            true_error = error
        tracking = np.abs(arm_signals["state"][:, :NUM_ARM_JOINTS] - arm_signals["joint_command"])
        arms[arm] = {
            "peak_force_N": _peak_norm(measured),
            "rms_force_error_N": _rms_norm(error),
            "true_peak_force_N": _peak_norm(true_force),
            "true_rms_force_error_N": _rms_norm(true_error),
            "final_position_m": arm_signals["measured_position"][-1].tolist(),
            "max_tracking_error_rad": float(tracking.max(initial=0.0)),
        }
    coupled = [arm for arm, task in scenario.task.arms.items() if task.coupling.mode != "none"]
    record: dict[str, Any] = {
        "epoch": epoch,
        "sim_time_s": float(sim_time_s),
        "wall_time_s": float(wall_time_s),
        "peak_force_N": max(entry["peak_force_N"] for entry in arms.values()),
        "rms_force_error_N": max((arms[arm]["rms_force_error_N"] for arm in coupled),
                                 default=0.0),
        "true_peak_force_N": max(entry["true_peak_force_N"] for entry in arms.values()),
        "true_rms_force_error_N": max((arms[arm]["true_rms_force_error_N"] for arm in coupled),
                                      default=0.0),
        "sensor_seed": int(sensor_seed),
        "samples": int(times.size),
        "arms": arms,
    }
    pair = _spring_pair(scenario)
    if pair is not None:
        arm, other, desired, axes = pair
        first = signals[arm]["measured_position"] if arm in signals else None
        second = signals[other]["measured_position"] if other in signals else None
        if first is not None and second is not None:
            distance_error = (first - second - desired)[:, axes]
            norms = np.linalg.norm(distance_error, axis=1)
            record["max_distance_error_m"] = float(norms.max())
            record["rms_distance_error_m"] = float(np.sqrt(np.mean(norms**2)))
            record["final_distance_error_m"] = (first[-1] - second[-1] - desired).tolist()
    return record


def headline(record: dict[str, Any]) -> dict[str, str]:
    """The headline of an epoch record without an experiment analysis: the wrist force figures
    and, with a virtual spring, the distance error."""
    postfix = {"peak |F|": f"{record['peak_force_N']:.2f} N",
               "rms e": f"{record['rms_force_error_N']:.3f} N"}
    if "max_distance_error_m" in record:
        postfix["max d err"] = f"{record['max_distance_error_m'] * 1000:.2f} mm"
    return postfix


# ---------------------------------------------------------------------- resuming
def _flatten(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        flat: dict[str, Any] = {}
        for key, value in node.items():
            flat.update(_flatten(value, f"{prefix}.{key}" if prefix else str(key)))
        return flat if flat else {prefix: {}}
    return {prefix: node}


def scenario_differences(saved: dict[str, Any], current: dict[str, Any]) -> list[str]:
    """Dotted keys whose values differ between two resolved scenarios (``IGNORED_ON_RESUME``
    left out), each as ``key: saved -> current``."""
    old, new = _flatten(saved), _flatten(current)
    lines = []
    for key in sorted(set(old) | set(new)):
        if key.split(".")[0] in IGNORED_ON_RESUME:
            continue
        if old.get(key, "<absent>") != new.get(key, "<absent>"):
            lines.append(f"{key}: {old.get(key, '<absent>')!r} -> {new.get(key, '<absent>')!r}")
    return lines


class ExistingResultsError(ValueError):
    """The result folder already holds a run, and resuming it was not asked for."""

    def __init__(self, out_dir: Path, existing: list[str]):
        self.out_dir, self.existing = out_dir, existing
        listed = ", ".join(existing[:3]) + (" ..." if len(existing) > 3 else "")
        super().__init__(f"out_dir {str(out_dir)!r} already holds results ({listed}): pass "
                         "resume=True to continue them, or choose another folder; nothing was "
                         "overwritten")


def _previous_results(out_dir: Path, resolved: dict[str, Any], scenario_name: str | None,
                      resume: bool) -> list[dict[str, Any]]:
    """The saved epoch records to continue from (empty for a fresh run).

    Raises before anything runs: :class:`ExistingResultsError` for saved results without
    ``resume``; ``ValueError`` for a saved scenario other than this one.
    """
    if not resume:
        existing = results.saved_files(out_dir)
        if existing:
            raise ExistingResultsError(out_dir, existing)
        return []
    if not (out_dir / results.SUMMARY_FILE).exists():
        return []
    summary = results.read_summary(out_dir)
    differences = scenario_differences(summary.get("scenario", {}), resolved)
    saved_name = summary.get("scenario_name")
    if scenario_name is not None and saved_name is not None and saved_name != scenario_name:
        differences.insert(0, f"scenario name: {saved_name!r} -> {scenario_name!r}")
    if differences:
        listed = "; ".join(differences[:8])
        more = f"; and {len(differences) - 8} more" if len(differences) > 8 else ""
        raise ValueError(
            f"cannot resume the run in {str(out_dir)!r}: its scenario differs from this one "
            f"({listed}{more}); resume with the saved scenario or use another folder")
    return list(summary.get("epochs", []))


# ---------------------------------------------------------------------- blow-up checks
def _check_new_samples(parts: LoopParts, context: Context, checked: dict[str, int],
                       epoch: int) -> None:
    """Raise ``BlowUpError`` if a controller sample logged since the last check leaves the
    scenario's safety limits; updates ``checked`` (samples checked per arm)."""
    safety = parts.scenario.task.safety
    for arm, loop in parts.arms.items():
        log = loop.log.GetLog(loop.log.GetMyContextFromRoot(context))
        start = checked.get(arm, 0)
        if log.num_samples() <= start:
            continue
        logged = log.data()
        data = logged[:, start:]
        times = log.sample_times()[start:]
        checked[arm] = log.num_samples()
        finite = np.isfinite(data)
        if not finite.all():
            column = int(np.argmax(~finite.all(axis=0)))
            row = int(np.argmax(~finite[:, column]))
            signal = next(name for name, rows in LOG_SLICES.items()
                          if rows.start <= row < rows.stop)
            raise BlowUpError(
                f"epoch {epoch}, {arm} arm: non-finite {signal} at t = {times[column]:.3f} s")
        force = np.linalg.norm(data[_FORCE_ROWS], axis=0)
        if force.max() > safety.max_force_n:
            column = int(np.argmax(force > safety.max_force_n))
            raise BlowUpError(
                f"epoch {epoch}, {arm} arm: wrist force {force[column]:.1f} N at t = "
                f"{times[column]:.3f} s exceeds task.safety.max_force_n = {safety.max_force_n} N")
        tracking = np.abs(data[_POSITION_ROWS] - data[LOG_SLICES["joint_command"]])
        if tracking.max() > safety.max_joint_tracking_error_rad:
            joint, column = np.unravel_index(int(np.argmax(tracking)), tracking.shape)
            raise BlowUpError(
                f"epoch {epoch}, {arm} arm: joint {joint + 1} is {tracking[joint, column]:.3f} rad "
                f"from its command at t = {times[column]:.3f} s, beyond "
                f"task.safety.max_joint_tracking_error_rad = "
                f"{safety.max_joint_tracking_error_rad} rad")
        ik_context = loop.diff_ik.GetMyContextFromRoot(context)
        if ik_context.num_discrete_state_groups() > 1:
            status = int(ik_context.get_discrete_state(1).GetAtIndex(0))
            if status == int(DifferentialInverseKinematicsStatus.kNoSolutionFound):
                raise BlowUpError(
                    f"epoch {epoch}, {arm} arm: differential IK found no solution at t = "
                    f"{context.get_time():.3f} s (desired tool position "
                    f"{np.round(data[LOG_SLICES['desired_position'], -1], 4).tolist()} m)")
        # The IK's state answers the DMP sample before the last one logged (or the last one,
        # depending on where the chunk ended in the controller period): the nearer of the two.
        q_ik = ik_context.get_discrete_state(0).value()
        ik_position = loop.plan.tool_positions(q_ik)[0]
        recent = logged[LOG_SLICES["desired_position"], -2:].T
        gaps = np.linalg.norm(recent - ik_position, axis=1)
        desired, gap = recent[int(np.argmin(gaps))], float(gaps.min())
        if gap > safety.max_ik_error_m:
            raise BlowUpError(
                f"epoch {epoch}, {arm} arm: the differential IK's tool position is {gap:.3f} m "
                f"from the DMP's {np.round(desired, 4).tolist()} m at t = "
                f"{context.get_time():.3f} s, beyond task.safety.max_ik_error_m = "
                f"{safety.max_ik_error_m} m (the path leaves the arm's reach or its joint limits)")
    plant = parts.station.plant
    state = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context))
    if not np.all(np.isfinite(state)):
        raise BlowUpError(f"epoch {epoch}: the plant's state is not finite at t = "
                          f"{context.get_time():.3f} s")


def _simulate_epoch(simulator: Simulator, parts: LoopParts, epoch: int) -> None:
    """Advance one reset epoch to its end, checking for blow-ups every ``CHECK_INTERVAL_S``."""
    context = simulator.get_mutable_context()
    end = parts.epoch_duration_s
    checked: dict[str, int] = {}
    t = 0.0
    while t < end:
        t = min(t + CHECK_INTERVAL_S, end)
        try:
            simulator.AdvanceTo(t)
        except Exception as error:  # Drake's or a controller's; the epoch cannot go on.
            raise BlowUpError(f"epoch {epoch}: the simulation failed at t = "
                              f"{context.get_time():.3f} s: {error}") from error
        _check_new_samples(parts, context, checked, epoch)


# ---------------------------------------------------------------------- the harness
def _replay_epochs(replays: str, first: int, last: int) -> set[int]:
    """The epochs in ``first..last`` that get an offline replay under ``replays``."""
    if replays == "all":
        return set(range(first, last + 1))
    if replays == "ends":
        return {epoch for epoch in (1, last) if first <= epoch <= last}
    return set()


def run_epochs(
    scenario: Scenario,
    epochs: int,
    out_dir: str | os.PathLike[str],
    meshcat: Meshcat | None = None,
    resume: bool = False,
    quiet: bool = False,
    scenario_name: str | None = None,
    analysis: EpochAnalysis | None = None,
    replays: str = "ends",
) -> list[dict[str, Any]]:
    """Run ``scenario``'s task until ``epochs`` epochs are complete; save after each one.

    Args:
        scenario: a validated scenario with a task (``Scenario.task.arms``), as
            ``load_scenario`` returns it; not modified.
        epochs: total number of epochs (>= 1), counting those a resumed run already has.
        out_dir: the result folder (created if needed), see ``coupled_dmp.station.runs.results``.
        meshcat: live view; with it, offline HTML replays of the epochs ``replays`` names.
        resume: continue the run saved in ``out_dir``; without it, a folder that holds results
            is refused (:class:`ExistingResultsError`).
        quiet: no progress bar.
        scenario_name: the scenario's name, saved in the summary and used in messages.
        analysis: the experiment's per-epoch metrics (merged into each record) and headline
            (shown on the progress bar); None: the generic force figures only.
        replays: ``"all"``, ``"ends"`` (the first and the last epoch) or ``"none"``.

    Returns:
        The records of all completed epochs (those of the saved run first), as in
        ``summary.json``.

    Raises:
        ValueError: bad ``epochs``, ``out_dir`` or ``replays``, a task whose gains or path are
            refused, a resume that does not match, or a saved file that cannot be read
            (``results.CorruptResultError``); all before anything is simulated or written.
        results.FolderInUseError: another run holds ``out_dir``'s lock.
        BlowUpError: an epoch left the safety limits or its simulation failed; the files of the
            completed epochs stay as they were.
    """
    label = scenario_name or "scenario"
    if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs < 1:
        raise ValueError(f"epochs must be an integer >= 1, got {epochs!r}")
    if replays not in REPLAY_CHOICES:
        raise ValueError(f"replays must be one of {', '.join(REPLAY_CHOICES)}, got {replays!r}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir must be a folder, got the file {str(out)!r}")
    resolved = yaml_load_data(yaml_dump_typed(scenario))
    with contextlib.ExitStack() as held:
        if out.exists():
            held.enter_context(results.RunLock(out))
            _previous_results(out, resolved, scenario_name, resume)
        plans = plan_task(scenario, label)
        diagram, parts = build_diagram(scenario, meshcat, label, plans)
        if not out.exists():
            out.mkdir(parents=True, exist_ok=True)
            held.enter_context(results.RunLock(out))
        return _run_locked(scenario, epochs, out, meshcat, resume, quiet, scenario_name, label,
                           analysis, replays, resolved, plans, diagram, parts)


def _run_locked(scenario: Scenario, epochs: int, out: Path, meshcat: Meshcat | None,
                resume: bool, quiet: bool, scenario_name: str | None, label: str,
                analysis: EpochAnalysis | None, replays: str, resolved: dict[str, Any],
                plans: dict[str, Any], diagram: Any, parts: LoopParts) -> list[dict[str, Any]]:
    """The epochs of :func:`run_epochs`, run while this process holds ``out``'s lock."""
    # Read again under the lock: it is what another run can no longer change.
    records = _previous_results(out, resolved, scenario_name, resume)
    memories = {name: memory for loop in parts.arms.values()
                for name, memory in loop.memories().items()}
    if records and memories:
        memory_path = out / results.MEMORY_FILE
        if not memory_path.exists():
            raise ValueError(f"cannot resume the run in {str(out)!r}: {results.SUMMARY_FILE} "
                             f"lists {len(records)} epochs but {results.MEMORY_FILE} is missing")
        for name, saved in results.load_memories(memory_path, len(records)).items():
            if name in memories:
                memories[name].load_state(saved)
    summary: dict[str, Any] = {
        "scenario_name": scenario_name,
        "scenario": resolved,
        "task": {arm: {"start_m": plan.start_m.tolist(), "goal_m": plan.goal_m.tolist(),
                       "orientation_rpy_deg": np.rad2deg(
                           RollPitchYaw(plan.orientation).vector()).tolist(),
                       "initial_positions_rad": plan.q0.tolist(),
                       "controller_rate_hz": parts.rate_hz,
                       "epoch_duration_s": parts.epoch_duration_s}
                 for arm, plan in plans.items()},
        "epochs": records,
    }
    show = analysis.headline if analysis is not None else headline
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    first = len(records) + 1
    replayed = _replay_epochs(replays, first, epochs) if meshcat is not None else set()
    with threadpool_limits(limits=1, user_api="blas"), tqdm(
        total=epochs, initial=min(len(records), epochs), file=sys.stderr, disable=quiet,
        unit="epoch", desc=label, dynamic_ncols=True,
    ) as bar:
        if records:
            bar.set_postfix(show(records[-1]))
        for epoch in range(first, epochs + 1):
            seed = int(scenario.sensor.seed) + epoch - 1
            parts.start_epoch(context, sensor_seed=seed)
            simulator.Initialize()
            if epoch in replayed:
                start_recording(meshcat)
            wall = time.perf_counter()
            bar.set_description(f"{label} epoch {epoch}")
            try:
                _simulate_epoch(simulator, parts, epoch)
            except BaseException:
                if epoch in replayed:
                    meshcat.StopRecording()
                raise
            wall = time.perf_counter() - wall
            for loop in parts.arms.values():
                for ilc in loop.learning_systems():
                    ilc.end_epoch(ilc.GetMyMutableContextFromRoot(context))
            times, signals = parts.read_logs(context)
            record = epoch_record(scenario, epoch, context.get_time(), wall, seed, times,
                                  signals)
            arrays = results.epoch_arrays(times, signals, parts.read_object_logs(context))
            if analysis is not None:
                record.update(analysis.epoch_metrics(scenario, arrays))
            results.save_npz(results.epoch_path(out, epoch), arrays)
            if memories:
                results.save_npz(out / results.MEMORY_FILE,
                                 results.memory_arrays(memories, epoch))
            if epoch in replayed:
                export_html(meshcat, results.replay_path(out, epoch))
            records.append(record)
            results.save_json(out / results.SUMMARY_FILE, summary)
            bar.set_postfix(show(record))
            bar.update(1)
    return records


__all__ = [
    "BlowUpError",
    "EpochAnalysis",
    "ExistingResultsError",
    "REPLAY_CHOICES",
    "epoch_record",
    "headline",
    "run_epochs",
    "scenario_differences",
]
