"""The epoch harness: run a scenario's task epoch after epoch, learn the coupling, save each one.

:func:`run_epochs` builds the closed loop once (``station.diagram.build_diagram``, after the
task's gain and reachability checks in ``station.task.plan_task``) and then, for each epoch:

1. resets the whole loop to the scenario's initial state (``LoopParts.reset_epoch``: arms and
   objects at their initial poses at rest, DMPs at their starts, IK and filters at the initial
   joints, logs cleared) with the ILC memories as learned so far;
2. simulates the whole motion (the longest DMP plus ``task.settle_time_s``) in chunks of
   ``CHECK_INTERVAL_S``, checking the new controller samples after each chunk for a blow-up
   (:class:`BlowUpError`: a non-finite state, a wrist force beyond ``task.safety.max_force_n``,
   a joint further than ``max_joint_tracking_error_rad`` from its command, differential IK
   without a solution or more than ``max_ik_error_m`` from the DMP);
3. updates every ILC memory from the epoch's samples (``IlcMemorySystem.end_epoch``);
4. writes, each atomically (a temporary file in the same folder, then ``os.replace``):
   ``epoch_NNN.npz`` (the epoch's samples, see :func:`epoch_arrays`), ``ilc_memory.npz``
   (every arm's memory, ``IlcMemory.to_arrays`` with keys ``<arm>.<key>``) and ``summary.json``
   (scenario name, the resolved scenario (Drake's ``yaml_dump_typed``, as a mapping), the
   resolved task, and one record per completed epoch, see :func:`epoch_record`); with Meshcat,
   also ``epoch_NNN.html``, an offline replay of the epoch.

``summary.json`` is written last: it is what says an epoch is complete. A run killed mid-epoch
therefore loses only that epoch, and ``resume=True`` continues after the last epoch the summary
lists, with the memories as they were after it (``ilc_memory.npz`` carries each memory's history,
so a memory saved just before the kill is cut back to the summary's epoch). Resuming with a
scenario other than the saved one is an error naming the keys that differ.

Noise: epoch ``n`` (1-based) seeds the wrist sensors with ``sensor.seed + n - 1``: fresh noise
every epoch, the same in every run of the same scenario, so an interrupted and resumed run gives
the same memories as an uninterrupted one.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_data
from pydrake.geometry import Meshcat
from pydrake.math import RollPitchYaw
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsStatus
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from controllers.ilc import IlcMemory
from station.analysis import epoch_metrics
from station.diagram import LOG_SLICES, NUM_JOINTS, LoopParts, build_diagram
from station.scenario import Scenario, validate_scenario
from station.task import plan_task

SUMMARY_FILE = "summary.json"
MEMORY_FILE = "ilc_memory.npz"
EPOCH_FILE = "epoch_{:03d}.npz"
REPLAY_FILE = "epoch_{:03d}.html"
#: Simulated time between two blow-up checks (s).
CHECK_INTERVAL_S = 0.1
#: Scenario keys that may differ between a saved run and its resumption.
IGNORED_ON_RESUME = ("description",)

_FORCE_ROWS = slice(LOG_SLICES["wrench"].start + 3, LOG_SLICES["wrench"].start + 6)
_POSITION_ROWS = slice(LOG_SLICES["state"].start, LOG_SLICES["state"].start + NUM_JOINTS)


class BlowUpError(RuntimeError):
    """An epoch was stopped: its simulation failed or left the scenario's safety limits.

    The files of the epochs completed before it are left as they were.
    """


# ---------------------------------------------------------------------- saving
def _write_atomic(path: Path, write: Callable[[Any], None], mode: str = "wb") -> None:
    """Write ``path`` through a temporary file in its folder and ``os.replace``."""
    handle, temp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, mode) as stream:
            write(stream)
        os.chmod(temp_name, 0o644)  # mkstemp's 0600 is for the temporary file only
        os.replace(temp_name, path)
    except BaseException:
        Path(temp_name).unlink(missing_ok=True)
        raise


def save_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """``np.savez`` of ``arrays`` to ``path``, atomically."""
    _write_atomic(path, lambda stream: np.savez(stream, **arrays))


def save_json(path: Path, document: dict[str, Any]) -> None:
    """``document`` as indented JSON to ``path``, atomically (NaN and infinities refused)."""
    _write_atomic(path, lambda stream: json.dump(document, stream, indent=1, allow_nan=False),
                  mode="w")


def memory_arrays(memories: dict[str, IlcMemory], epochs_completed: int) -> dict[str, np.ndarray]:
    """Every arm's ``IlcMemory.to_arrays()`` under ``<arm>.<key>``, with the arm names and
    ``epochs_completed``."""
    arrays: dict[str, np.ndarray] = {
        "arms": np.array(list(memories), dtype=str),
        "epochs_completed": np.array(epochs_completed),
    }
    for arm, memory in memories.items():
        for key, value in memory.to_arrays().items():
            arrays[f"{arm}.{key}"] = value
    return arrays


def load_memories(path: Path, epochs_completed: int) -> dict[str, IlcMemory]:
    """The memories saved by :func:`memory_arrays`, each cut back to ``epochs_completed``
    updates (a memory saved after an epoch the summary does not list yet is rolled back)."""
    with np.load(path, allow_pickle=False) as stored:
        arrays = {key: stored[key] for key in stored.files}
    memories = {}
    for arm in [str(name) for name in arrays["arms"]]:
        prefix = f"{arm}."
        memory = IlcMemory.from_arrays(
            {key[len(prefix):]: value for key, value in arrays.items() if key.startswith(prefix)})
        if memory.n_epochs < epochs_completed:
            raise ValueError(
                f"{path} holds {memory.n_epochs} updates of the {arm} arm's memory, but "
                f"{SUMMARY_FILE} lists {epochs_completed} completed epochs")
        memory.history_ = memory.history_[:epochs_completed + 1]
        memory.weights_ = memory.history_[-1].copy()
        memories[arm] = memory
    return memories


# ---------------------------------------------------------------------- epoch results
def epoch_arrays(times: np.ndarray, signals: dict[str, dict[str, np.ndarray]],
                 objects: dict[str, dict[str, np.ndarray]] | None = None
                 ) -> dict[str, np.ndarray]:
    """The arrays of ``epoch_NNN.npz``: ``time_s`` (n,) and per arm (``<arm>.<name>``):
    ``phase`` (n,), ``desired_position_m`` and ``measured_position_m`` (n, 3, tool_tip in world),
    ``wrist_force_n`` and ``wrist_torque_nm`` (n, 3, the environment's wrench on the tool about
    tool_tip, world, as the controller read it), ``velocity_coupling_m`` and
    ``acceleration_coupling_m`` (n, 3, C_v and C_a), ``force_error_n`` (n, 3, e = F - F_d),
    ``learned_coupling_m`` (n, 3, F_c), ``joint_positions_rad``, ``joint_velocities_rad_s`` and
    ``joint_command_rad`` (n, 7); per free object (``<object>.<name>``, from
    ``LoopParts.read_object_logs``): ``position_m`` (n, 3) and ``quaternion_wxyz`` (n, 4), its
    body frame in world. Sample k is at ``time_s[k]``, every controller period."""
    arrays = {"time_s": times}
    for arm, arm_signals in signals.items():
        state = arm_signals["state"]
        wrench = arm_signals["wrench"]
        arrays.update({
            f"{arm}.phase": arm_signals["phase"],
            f"{arm}.desired_position_m": arm_signals["desired_position"],
            f"{arm}.measured_position_m": arm_signals["measured_position"],
            f"{arm}.wrist_force_n": wrench[:, 3:6],
            f"{arm}.wrist_torque_nm": wrench[:, 0:3],
            f"{arm}.velocity_coupling_m": arm_signals["velocity_coupling"],
            f"{arm}.acceleration_coupling_m": arm_signals["acceleration_coupling"],
            f"{arm}.force_error_n": arm_signals["force_error"],
            f"{arm}.learned_coupling_m": arm_signals["learned_coupling"],
            f"{arm}.joint_positions_rad": state[:, :NUM_JOINTS],
            f"{arm}.joint_velocities_rad_s": state[:, NUM_JOINTS:],
            f"{arm}.joint_command_rad": arm_signals["joint_command"],
        })
    for name, object_signals in (objects or {}).items():
        for key, values in object_signals.items():
            arrays[f"{name}.{key}"] = values
    return arrays


def _spring_pair(scenario: Scenario) -> tuple[str, str, np.ndarray, np.ndarray] | None:
    """(arm, other, d_d of arm, coupled axes) of the first virtual spring, if any."""
    for arm, task in scenario.task.arms.items():
        if task.coupling.mode == "virtual_spring":
            (other,) = [name for name in scenario.arms if name != arm]
            return (arm, other, np.asarray(task.coupling.desired_distance_m, dtype=float),
                    np.asarray(task.coupling.coupled_axes, dtype=bool))
    return None


def epoch_record(scenario: Scenario, epoch: int, sim_time_s: float, wall_time_s: float,
                 sensor_seed: int, times: np.ndarray,
                 signals: dict[str, dict[str, np.ndarray]]) -> dict[str, Any]:
    """The summary of one epoch (JSON-able; forces in N, lengths in m, angles in rad).

    ``peak_force_N``: largest wrist force magnitude of any arm; ``rms_force_error_N``: the
    largest, over the coupled arms, RMS over the epoch of |e| (e = F - F_d on the coupled axes;
    0 without coupling). Per arm (``arms``): the same two, ``final_position_m`` (measured) and
    ``max_tracking_error_rad``. With a virtual spring: ``max_distance_error_m`` and
    ``rms_distance_error_m`` (|p - p_other - d_d| on its coupled axes, measured positions) and
    ``final_distance_error_m`` (per axis).
    """
    arms: dict[str, Any] = {}
    for arm, arm_signals in signals.items():
        force = np.linalg.norm(arm_signals["wrench"][:, 3:6], axis=1)
        error = np.linalg.norm(arm_signals["force_error"], axis=1)
        tracking = np.abs(arm_signals["state"][:, :NUM_JOINTS] - arm_signals["joint_command"])
        arms[arm] = {
            "peak_force_N": float(force.max(initial=0.0)),
            "rms_force_error_N": float(np.sqrt(np.mean(error**2))) if error.size else 0.0,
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


def _postfix(record: dict[str, Any]) -> dict[str, str]:
    postfix = {"peak": f"{record['peak_force_N']:.2f} N",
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


def _previous_results(out_dir: Path, resolved: dict[str, Any], scenario_name: str | None,
                      resume: bool) -> tuple[list[dict[str, Any]], Path | None]:
    """The saved epoch records to continue from (empty for a fresh run) and the memory file.

    Raises ``ValueError`` before anything runs: saved results without ``resume``, or a saved
    scenario other than this one.
    """
    summary_path = out_dir / SUMMARY_FILE
    if not resume:
        existing = [path.name for path in (summary_path, out_dir / MEMORY_FILE)
                    if path.exists()] + sorted(path.name for path in out_dir.glob("epoch_*.npz"))
        if existing:
            raise ValueError(
                f"out_dir {str(out_dir)!r} already holds results ({', '.join(existing[:3])}"
                f"{' ...' if len(existing) > 3 else ''}): pass resume=True (--resume) to continue "
                "them, or choose another folder; nothing was overwritten")
        return [], None
    if not summary_path.exists():
        return [], None
    with open(summary_path, encoding="utf-8") as stream:
        summary = json.load(stream)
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
    records = list(summary.get("epochs", []))
    memory_path = out_dir / MEMORY_FILE
    return records, memory_path if memory_path.exists() else None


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
def run_epochs(
    scenario: Scenario,
    epochs: int,
    out_dir: str | os.PathLike[str],
    meshcat: Meshcat | None = None,
    resume: bool = False,
    quiet: bool = False,
    scenario_name: str | None = None,
) -> list[dict[str, Any]]:
    """Run ``scenario``'s task until ``epochs`` epochs are complete; save after each one.

    Args:
        scenario: a scenario with a task (``Scenario.task.arms``); not modified.
        epochs: total number of epochs (>= 1), counting those a resumed run already has.
        out_dir: folder of the results (created if needed); see the module docstring.
        meshcat: live view, and one offline HTML replay per epoch (``epoch_NNN.html``).
        resume: continue the run saved in ``out_dir``; without it, a folder that holds results
            is refused.
        quiet: no progress bar.
        scenario_name: the scenario's name, saved in the summary and used in messages.

    Returns:
        The records of all completed epochs (those of the saved run first), as in
        ``summary.json``.

    Raises:
        ValueError: a bad scenario, task, gains, path, ``epochs`` or ``out_dir``, or a resume
            that does not match; all before anything is simulated.
        BlowUpError: an epoch left the safety limits or its simulation failed; the files of the
            completed epochs stay as they were.
    """
    label = scenario_name or "scenario"
    if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs < 1:
        raise ValueError(f"epochs must be an integer >= 1, got {epochs!r}")
    validate_scenario(scenario, label)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir must be a folder, got the file {str(out)!r}")
    resolved = yaml_load_data(yaml_dump_typed(scenario))
    records, memory_path = (_previous_results(out, resolved, scenario_name, resume)
                            if out.exists() else ([], None))
    plans = plan_task(scenario, label)
    diagram, parts = build_diagram(scenario, meshcat, label, plans)
    memories = {arm: loop.memory for arm, loop in parts.arms.items() if loop.memory is not None}
    if records and memories:
        if memory_path is None:
            raise ValueError(f"cannot resume the run in {str(out)!r}: {SUMMARY_FILE} lists "
                             f"{len(records)} epochs but {MEMORY_FILE} is missing")
        for arm, saved in load_memories(memory_path, len(records)).items():
            if arm in memories:
                memories[arm].weights_ = saved.weights_
                memories[arm].history_ = saved.history_
    out.mkdir(parents=True, exist_ok=True)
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
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    first = len(records) + 1
    with threadpool_limits(limits=1, user_api="blas"), tqdm(
        total=epochs, initial=min(len(records), epochs), file=sys.stderr, disable=quiet,
        unit="epoch", desc=label, dynamic_ncols=True,
    ) as bar:
        if records:
            bar.set_postfix(_postfix(records[-1]))
        for epoch in range(first, epochs + 1):
            seed = int(scenario.sensor.seed) + epoch - 1
            parts.reset_epoch(context, sensor_seed=seed)
            simulator.Initialize()
            if meshcat is not None:
                from station.visualization import start_recording

                start_recording(meshcat)
            wall = time.perf_counter()
            bar.set_description(f"{label} epoch {epoch}")
            try:
                _simulate_epoch(simulator, parts, epoch)
            except BaseException:
                if meshcat is not None:
                    meshcat.StopRecording()
                raise
            wall = time.perf_counter() - wall
            for loop in parts.arms.values():
                if loop.ilc is not None:
                    loop.ilc.end_epoch(loop.ilc.GetMyMutableContextFromRoot(context))
            times, signals = parts.read_logs(context)
            record = epoch_record(scenario, epoch, context.get_time(), wall, seed, times,
                                  signals)
            arrays = epoch_arrays(times, signals, parts.read_object_logs(context))
            record.update(epoch_metrics(scenario, arrays))
            save_npz(out / EPOCH_FILE.format(epoch), arrays)
            if memories:
                save_npz(out / MEMORY_FILE, memory_arrays(memories, epoch))
            if meshcat is not None:
                from station.visualization import export_html

                export_html(meshcat, out / REPLAY_FILE.format(epoch))
            records.append(record)
            save_json(out / SUMMARY_FILE, summary)
            bar.set_postfix(_postfix(record))
            bar.update(1)
    return records


__all__ = [
    "BlowUpError",
    "epoch_arrays",
    "epoch_record",
    "load_memories",
    "memory_arrays",
    "run_epochs",
    "scenario_differences",
]
