"""The epoch runner every run goes through: in-process (``harness.run_epochs``) and over LCM
(``coupled_dmp.station.lcm.controller.run_lcm_epochs``).

:func:`run` takes the scenario, a :class:`RunOptions` and an :class:`EpochLoop`: the clock and
the link that differ between the two (a Drake ``Simulator`` over the simulated station, or the
controllers paced by a robot's LCM status). The runner does the rest, the same for both: it
checks the options, refuses a folder that holds results unless resuming (and a resume whose
scenario differs), holds the folder's lock (:class:`~coupled_dmp.station.runs.results.RunLock`),
loads the saved ILC memories, and per epoch starts the loop, runs it, ends every ILC's epoch,
reads the logs, makes the record (:func:`epoch_record`, plus the analysis' metrics) and saves
``epoch_NNN.npz``, ``ilc_memory.npz`` and ``summary.json`` (in that order: the summary says the
epoch is complete). :class:`EpochCheck` is the one blow-up check both loops call while an epoch
runs. Units: s, m, rad, N; frames: world unless named.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_data
from pydrake.geometry import Meshcat
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsStatus
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from coupled_dmp.controllers.wrench import FORCE_W
from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.loop.control_loop import LOG_SLICES, ArmLoop, read_arm_logs
from coupled_dmp.station.runs import results
from coupled_dmp.station.scenario import Scenario
from coupled_dmp.station.scenario.loading import upgrade_saved_scenario
from coupled_dmp.station.scenario.schema import SafetyConfig, arm_couplings, spring_coupling
from coupled_dmp.station.world.visualization import export_html, start_recording

#: Scenario keys that may differ between a saved run and its resumption.
IGNORED_ON_RESUME = ("description",)
#: Which epochs get an offline Meshcat replay (with a Meshcat): every one, the first and the
#: last, or none.
REPLAY_CHOICES = ("all", "ends", "none")

_FORCE_ROWS = slice(LOG_SLICES["wrench"].start + FORCE_W.start,
                    LOG_SLICES["wrench"].start + FORCE_W.stop)
_POSITION_ROWS = slice(LOG_SLICES["state"].start, LOG_SLICES["state"].start + NUM_ARM_JOINTS)


class EpochAnalysis(Protocol):
    """What an experiment adds to a run (``coupled_dmp.experiments.registry`` has them)."""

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


class ExistingResultsError(ValueError):
    """The result folder already holds a run, and resuming it was not asked for."""

    def __init__(self, out_dir: Path, existing: list[str]):
        self.out_dir, self.existing = out_dir, existing
        listed = ", ".join(existing[:3]) + (" ..." if len(existing) > 3 else "")
        super().__init__(f"out_dir {str(out_dir)!r} already holds results ({listed}): pass "
                         "resume=True to continue them, or choose another folder; nothing was "
                         "overwritten")


# ---------------------------------------------------------------------- the options
@dataclass(frozen=True)
class RunOptions:
    """How to run the epochs of a scenario, whatever runs them.

    ``epochs``: total number of epochs (>= 1), counting those a resumed run already has;
    ``out_dir``: the result folder (``coupled_dmp.station.runs.results``); ``resume``: continue
    the run saved there (without it a folder holding results is refused); ``quiet``: no progress
    bar; ``scenario_name``: saved in the summary and used in messages; ``analysis``: the
    experiment's metrics and headline (None: the generic force figures); ``replays``: which
    epochs get an offline Meshcat replay (one of ``REPLAY_CHOICES``), with ``meshcat`` only.
    ``start_weights``: the weights (per memory name, as ``ilc_memory.npz`` names them; m) the
    ILC memories start epoch 1 from instead of zeros (a skill's prediction,
    ``coupled_dmp.experiments.skills``), for a run with no epoch yet; ``start_record``: what the
    summary saves about them under ``skill``.
    """

    epochs: int
    out_dir: Path
    resume: bool = False
    quiet: bool = False
    scenario_name: str | None = None
    analysis: EpochAnalysis | None = None
    replays: str = "ends"
    meshcat: Meshcat | None = None
    start_weights: dict[str, np.ndarray] | None = None
    start_record: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "out_dir", Path(self.out_dir))

    @property
    def label(self) -> str:
        """The scenario's name in messages ("scenario" without one)."""
        return self.scenario_name or "scenario"

    def check(self) -> None:
        """``ValueError`` for a bad epoch count, ``replays`` or an ``out_dir`` that is a file."""
        if isinstance(self.epochs, bool) or not isinstance(self.epochs, int) or self.epochs < 1:
            raise ValueError(f"epochs must be an integer >= 1, got {self.epochs!r}")
        if self.replays not in REPLAY_CHOICES:
            raise ValueError(f"replays must be one of {', '.join(REPLAY_CHOICES)}, got "
                             f"{self.replays!r}")
        if self.out_dir.exists() and not self.out_dir.is_dir():
            raise ValueError(f"out_dir must be a folder, got the file {str(self.out_dir)!r}")

    def replayed(self, first: int) -> set[int]:
        """The epochs in ``first..epochs`` that get an offline replay (none without Meshcat)."""
        if self.meshcat is None:
            return set()
        if self.replays == "all":
            return set(range(first, self.epochs + 1))
        if self.replays == "ends":
            return {epoch for epoch in (1, self.epochs) if first <= epoch <= self.epochs}
        return set()


# ---------------------------------------------------------------------- the loop's hooks
class EpochLoop(Protocol):
    """The clock and the link of a run: what the runner needs from the loop it drives.

    ``arms``: each arm's loop (its controller, ILC and log) inside the Diagram whose root
    context is ``context``. A loop may add figures to each epoch's record with an optional
    method ``epoch_extras(epoch) -> dict`` (called after ``run_epoch`` when the loop has it).
    """

    arms: dict[str, ArmLoop]
    context: Context

    def task_summary(self) -> dict[str, dict[str, Any]]:
        """The ``task`` block of ``summary.json``: per arm its resolved start and goal (m),
        initial joints (rad), controller rate (Hz), and what else the loop saves."""

    def sensor_seed(self, epoch: int) -> int:
        """The seed of the wrist sensors' noise recorded for epoch ``epoch`` (1-based)."""

    def start_epoch(self, epoch: int, sensor_seed: int) -> None:
        """Put the loop into the state epoch ``epoch`` starts from, its time 0, logs cleared."""

    def run_epoch(self, epoch: int) -> None:
        """Run the started epoch to its end, calling an :class:`EpochCheck` as it goes
        (``BlowUpError`` when it fails)."""

    def read_object_logs(self) -> dict[str, dict[str, np.ndarray]]:
        """The free objects' poses at the log's samples (``results.epoch_arrays``)."""

    def finish(self) -> None:
        """After the last epoch of a run that ended well (e.g. the arms back to the start)."""


# ---------------------------------------------------------------------- the blow-up check
class EpochCheck:
    """The blow-up check of one epoch: raise :class:`BlowUpError` when a controller sample
    logged since the previous call leaves the scenario's safety limits (``task.safety``).

    Checked on every new sample of every arm's log: finite signals, the wrist force magnitude
    (N) against ``max_force_n``, each joint's distance from its command (rad) against
    ``max_joint_tracking_error_rad``; at the call: the differential IK found a solution and its
    tool position is within ``max_ik_error_m`` (m) of the DMP's, and the plant's state (when
    there is one) is finite.
    """

    def __init__(self, arms: dict[str, ArmLoop], safety: SafetyConfig, epoch: int,
                 plant: MultibodyPlant | None = None, advice: str = "") -> None:
        self._arms, self._safety, self._epoch, self._plant = arms, safety, epoch, plant
        self._advice = advice
        self._checked: dict[str, int] = {}

    def _fail(self, message: str) -> BlowUpError:
        return BlowUpError(f"epoch {self._epoch}{message}{self._advice}")

    def __call__(self, context: Context) -> None:
        """Check the samples logged in ``context`` (the root's) since the previous call."""
        safety = self._safety
        for arm, loop in self._arms.items():
            log = loop.log.GetLog(loop.log.GetMyContextFromRoot(context))
            start = self._checked.get(arm, 0)
            if log.num_samples() <= start:
                continue
            logged = log.data()
            data = logged[:, start:]
            times = log.sample_times()[start:]
            self._checked[arm] = log.num_samples()
            finite = np.isfinite(data)
            if not finite.all():
                column = int(np.argmax(~finite.all(axis=0)))
                row = int(np.argmax(~finite[:, column]))
                signal = next(name for name, rows in LOG_SLICES.items()
                              if rows.start <= row < rows.stop)
                raise self._fail(f", {arm} arm: non-finite {signal} at t = "
                                 f"{times[column]:.3f} s")
            force = np.linalg.norm(data[_FORCE_ROWS], axis=0)
            if force.max() > safety.max_force_n:
                column = int(np.argmax(force > safety.max_force_n))
                raise self._fail(
                    f", {arm} arm: wrist force {force[column]:.1f} N at t = {times[column]:.3f} "
                    f"s exceeds task.safety.max_force_n = {safety.max_force_n} N")
            tracking = np.abs(data[_POSITION_ROWS] - data[LOG_SLICES["joint_command"]])
            if tracking.max() > safety.max_joint_tracking_error_rad:
                joint, column = np.unravel_index(int(np.argmax(tracking)), tracking.shape)
                raise self._fail(
                    f", {arm} arm: joint {joint + 1} is {tracking[joint, column]:.3f} rad from "
                    f"its command at t = {times[column]:.3f} s, beyond "
                    f"task.safety.max_joint_tracking_error_rad = "
                    f"{safety.max_joint_tracking_error_rad} rad")
            status = loop.controller.ik_status(context)
            if status is not None:
                if status == DifferentialInverseKinematicsStatus.kNoSolutionFound:
                    raise self._fail(
                        f", {arm} arm: differential IK found no solution at t = "
                        f"{context.get_time():.3f} s (desired tool position "
                        f"{np.round(data[LOG_SLICES['desired_position'], -1], 4).tolist()} m)")
            # The IK's state answers the DMP sample before the last one logged (or the last
            # one, depending on where the check fell in the controller period): the nearer.
            q_ik = loop.controller.ik_positions(context)
            ik_position = loop.plan.tool_positions(q_ik)[0]
            recent = logged[LOG_SLICES["desired_position"], -2:].T
            gaps = np.linalg.norm(recent - ik_position, axis=1)
            desired, gap = recent[int(np.argmin(gaps))], float(gaps.min())
            if gap > safety.max_ik_error_m:
                raise self._fail(
                    f", {arm} arm: the differential IK's tool position is {gap:.3f} m from the "
                    f"DMP's {np.round(desired, 4).tolist()} m at t = {context.get_time():.3f} "
                    f"s, beyond task.safety.max_ik_error_m = {safety.max_ik_error_m} m (the "
                    f"path leaves the arm's reach or its joint limits)")
        if self._plant is not None:
            plant_context = self._plant.GetMyContextFromRoot(context)
            if not np.all(np.isfinite(self._plant.GetPositionsAndVelocities(plant_context))):
                raise self._fail(f": the plant's state is not finite at t = "
                                 f"{context.get_time():.3f} s")


# ---------------------------------------------------------------------- epoch records
def _spring_pair(scenario: Scenario) -> tuple[str, str, np.ndarray, np.ndarray] | None:
    """(arm, other, d_d of arm, coupled axes) of the first virtual spring, if any."""
    for arm, task in scenario.task.arms.items():
        spring = spring_coupling(task)
        if spring is not None:
            (other,) = [name for name in scenario.arms if name != arm]
            return (arm, other, np.asarray(spring.desired_distance_m, dtype=float),
                    np.asarray(spring.coupled_axes, dtype=bool))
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
        true_error = error
        for _, coupling in [] if task is None else arm_couplings(task):
            if coupling.mode in ("environment", "measured_force"):
                # e = F - F_d on the coupled axes (zero elsewhere): F_d = F - e there.
                axes = np.asarray(coupling.coupled_axes, dtype=bool)
                true_error = np.where(axes, true_force - (measured - error), true_error)
        tracking = np.abs(arm_signals["state"][:, :NUM_ARM_JOINTS] - arm_signals["joint_command"])
        arms[arm] = {
            "peak_force_N": _peak_norm(measured),
            "rms_force_error_N": _rms_norm(error),
            "true_peak_force_N": _peak_norm(true_force),
            "true_rms_force_error_N": _rms_norm(true_error),
            "final_position_m": arm_signals["measured_position"][-1].tolist(),
            "max_tracking_error_rad": float(tracking.max(initial=0.0)),
        }
    coupled = [arm for arm, task in scenario.task.arms.items() if arm_couplings(task)]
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


def wrist_offsets(arms: dict[str, ArmLoop], context: Context) -> dict[str, dict[str, list]]:
    """Each arm's wrist-sensor offset that the epoch's tare set (``ArmController.tare``), for the
    epoch's record: ``torque_T_nm`` and ``force_T_n`` (3 each; tool frame T)."""
    offsets = {}
    for name, arm in arms.items():
        offset = arm.controller.wrist_offset(context)
        offsets[name] = {"torque_T_nm": offset[:3].tolist(), "force_T_n": offset[3:].tolist()}
    return offsets


def headline(record: dict[str, Any]) -> dict[str, str]:
    """The headline of an epoch record without an experiment analysis: the wrist force figures
    and, with a virtual spring, the distance error."""
    postfix = {"peak |F|": f"{record['peak_force_N']:.2f} N",
               "rms e": f"{record['rms_force_error_N']:.3f} N"}
    if "max_distance_error_m" in record:
        postfix["max d err"] = f"{record['max_distance_error_m'] * 1000:.2f} mm"
    return postfix


# ---------------------------------------------------------------------- resuming
def resolved_scenario(scenario: Scenario) -> dict[str, Any]:
    """``scenario`` as the mapping ``summary.json`` saves (None fields left out)."""
    return yaml_load_data(yaml_dump_typed(scenario))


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


def previous_results(out_dir: Path, resolved: dict[str, Any], scenario_name: str | None,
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
    # A folder saved by an earlier version may hold deprecated keys: compared in today's form.
    saved = upgrade_saved_scenario(summary.get("scenario", {}))
    differences = scenario_differences(saved, resolved)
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


# ---------------------------------------------------------------------- the runner
def run(scenario: Scenario, options: RunOptions,
        make_loop: Callable[[], EpochLoop]) -> list[dict[str, Any]]:
    """Run ``scenario``'s epochs as ``options`` say on the loop ``make_loop()`` builds.

    Everything that can be refused is, before anything runs or is written: the options
    (``ValueError``), saved results without ``resume`` (:class:`ExistingResultsError`), a
    resume whose scenario differs (``ValueError``), a folder another run holds
    (``results.FolderInUseError``), and whatever ``make_loop`` refuses (it is called once the
    folder, if it exists, is locked, and before a missing one is made). Returns the records of
    all completed epochs, as ``summary.json`` holds them.
    """
    options.check()
    out = options.out_dir
    resolved = resolved_scenario(scenario)
    with contextlib.ExitStack() as held:
        if out.exists():
            held.enter_context(results.RunLock(out))
            previous_results(out, resolved, options.scenario_name, options.resume)
        loop = make_loop()
        if not out.exists():
            out.mkdir(parents=True, exist_ok=True)
            held.enter_context(results.RunLock(out))
        return _run_locked(scenario, options, resolved, loop)


def _start_from(options: RunOptions, memories: dict[str, Any],
                records: list[dict[str, Any]]) -> None:
    """Start each memory from ``options.start_weights``; ``ValueError`` (nothing run) for a
    run that already has epochs or memories that do not match."""
    out = options.out_dir
    if records:
        raise ValueError(f"cannot start the run in {str(out)!r} from a skill: it already has "
                         f"{len(records)} epochs and a skill starts epoch 1; resume without "
                         "--skill, or use another folder")
    given, present = set(options.start_weights), set(memories)
    if given != present:
        raise ValueError(f"the skill's memories {sorted(given)} are not this run's "
                         f"{sorted(present)} (ilc_memory.npz's names)")
    for name, weights in options.start_weights.items():
        try:
            memories[name].start_from(weights)
        except ValueError as error:
            raise ValueError(f"the skill's memory {name!r}: {error}") from None


def _run_locked(scenario: Scenario, options: RunOptions, resolved: dict[str, Any],
                loop: EpochLoop) -> list[dict[str, Any]]:
    """The epochs of :func:`run`, run while this process holds the folder's lock."""
    out, meshcat = options.out_dir, options.meshcat
    # Read again under the lock: it is what another run can no longer change.
    records = previous_results(out, resolved, options.scenario_name, options.resume)
    memories = {name: memory for arm in loop.arms.values()
                for name, memory in arm.memories().items()}
    if records and memories:
        memory_path = out / results.MEMORY_FILE
        if not memory_path.exists():
            raise ValueError(f"cannot resume the run in {str(out)!r}: {results.SUMMARY_FILE} "
                             f"lists {len(records)} epochs but {results.MEMORY_FILE} is missing")
        saved_memories = results.load_memories(memory_path, len(records))
        for name, saved in saved_memories.items():
            if name in memories and type(saved) is not type(memories[name]):
                raise results.CorruptResultError(
                    f"{memory_path}: the {name} memory is a {type(saved).__name__}, but this "
                    f"scenario's is a {type(memories[name]).__name__}; nothing was changed")
        for name, saved in saved_memories.items():
            if name in memories:
                memories[name].load_state(saved)
    summary: dict[str, Any] = {"scenario_name": options.scenario_name, "scenario": resolved,
                               "task": loop.task_summary(), "epochs": records}
    if options.start_weights is not None:
        _start_from(options, memories, records)
        summary["skill"] = options.start_record
    show = options.analysis.headline if options.analysis is not None else headline
    first = len(records) + 1
    replayed = options.replayed(first)
    with threadpool_limits(limits=1, user_api="blas"), tqdm(
        total=options.epochs, initial=min(len(records), options.epochs), file=sys.stderr,
        disable=options.quiet, unit="epoch", desc=options.label, dynamic_ncols=True,
    ) as bar:
        if records:
            bar.set_postfix(show(records[-1]))
        for epoch in range(first, options.epochs + 1):
            seed = loop.sensor_seed(epoch)
            loop.start_epoch(epoch, seed)
            if epoch in replayed:
                start_recording(meshcat)
            wall = time.perf_counter()
            bar.set_description(f"{options.label} epoch {epoch}")
            try:
                loop.run_epoch(epoch)
            except BaseException:
                if epoch in replayed:
                    meshcat.StopRecording()
                raise
            wall = time.perf_counter() - wall
            context = loop.context
            for arm in loop.arms.values():
                for ilc in arm.learning_systems():
                    ilc.end_epoch(ilc.GetMyMutableContextFromRoot(context))
            times, signals = read_arm_logs(loop.arms, context)
            record = epoch_record(scenario, epoch, context.get_time(), wall, seed, times,
                                  signals)
            if float(scenario.task.tare_s) > 0.0:
                record["wrist_offset"] = wrist_offsets(loop.arms, context)
            arrays = results.epoch_arrays(times, signals, loop.read_object_logs())
            if options.analysis is not None:
                record.update(options.analysis.epoch_metrics(scenario, arrays))
            extras = getattr(loop, "epoch_extras", None)
            if extras is not None:
                record.update(extras(epoch))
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
        loop.finish()
    return records


__all__ = [
    "BlowUpError",
    "EpochAnalysis",
    "EpochCheck",
    "EpochLoop",
    "ExistingResultsError",
    "REPLAY_CHOICES",
    "RunOptions",
    "epoch_record",
    "headline",
    "previous_results",
    "resolved_scenario",
    "run",
    "scenario_differences",
]
