"""The result folder of a run: its file names, how each is written and read.

A run's folder holds, per completed epoch ``NNN`` (1-based, three digits), ``epoch_NNN.npz`` (the
epoch's samples, :func:`epoch_arrays`) and, when asked for, ``epoch_NNN.html`` (an offline Meshcat
replay); ``ilc_memory.npz`` (every arm's ILC memory, :func:`memory_arrays`); and
``summary.json`` (the scenario, the task and one record per completed epoch). Every file is
written atomically; ``summary.json`` is written last and is what says an epoch is complete.
While a run writes into the folder it holds ``.lock`` (:class:`RunLock`); a file that cannot be
read back is refused naming it (:class:`CorruptResultError`).
"""

from __future__ import annotations

import fcntl
import json
import os
import tempfile
import time
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_load_typed

from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.periodic_ilc import PeriodicILCMemory
from coupled_dmp.controllers.wrench import FORCE_W, TORQUE_W
from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.scenario import Scenario

SUMMARY_FILE = "summary.json"
MEMORY_FILE = "ilc_memory.npz"
EPOCH_FILE = "epoch_{:03d}.npz"
EPOCH_GLOB = "epoch_*.npz"
#: Held by the run writing into the folder (see :class:`RunLock`).
LOCK_FILE = ".lock"
REPLAY_FILE = "epoch_{:03d}.html"


def epoch_path(out_dir: str | os.PathLike[str], epoch: int) -> Path:
    """``out_dir/epoch_NNN.npz`` of epoch ``epoch`` (1-based)."""
    return Path(out_dir) / EPOCH_FILE.format(int(epoch))


def replay_path(out_dir: str | os.PathLike[str], epoch: int) -> Path:
    """``out_dir/epoch_NNN.html``, the replay of epoch ``epoch`` (1-based)."""
    return Path(out_dir) / REPLAY_FILE.format(int(epoch))


def saved_files(out_dir: str | os.PathLike[str]) -> list[str]:
    """Names of the result files already in ``out_dir`` (summary, memory, epochs), sorted."""
    out = Path(out_dir)
    fixed = [name for name in (SUMMARY_FILE, MEMORY_FILE) if (out / name).exists()]
    return fixed + sorted(path.name for path in out.glob(EPOCH_GLOB))


# ---------------------------------------------------------------------- one run at a time
class FolderInUseError(RuntimeError):
    """Another run holds the result folder's lock."""


class RunLock:
    """An exclusive lock on a result folder for the life of one run.

    ``flock`` on ``out_dir/.lock`` (the run's pid and start time written in it), taken without
    waiting: a second run into the same folder is refused at once with
    :class:`FolderInUseError`. The operating system releases it when the process ends in any
    way, SIGKILL included; :meth:`release` (or leaving the ``with`` block) also removes the file.
    """

    def __init__(self, out_dir: str | os.PathLike[str]):
        self.path = Path(out_dir) / LOCK_FILE
        self._handle: Any = None

    def acquire(self) -> RunLock:
        """Take the lock; :class:`FolderInUseError` naming the holder if another run has it."""
        while self._handle is None:
            handle = open(self.path, "a+", encoding="utf-8")
            try:
                fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.seek(0)
                holder = handle.read().strip() or "unknown"
                handle.close()
                raise FolderInUseError(
                    f"{self.path.parent} is in use by another run ({holder}); wait for it to "
                    "end or choose another folder; nothing was changed") from None
            try:
                same = os.fstat(handle.fileno()).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False  # the holder removed it between our open and our lock
            if not same:
                handle.close()
                continue
            handle.seek(0)
            handle.truncate()
            handle.write(f"pid {os.getpid()}, started {time.strftime('%Y-%m-%d %H:%M:%S')}")
            handle.flush()
            self._handle = handle
        return self

    def release(self) -> None:
        """Remove the lock file and release the lock (nothing when not held)."""
        if self._handle is not None:
            self.path.unlink(missing_ok=True)
            self._handle.close()
            self._handle = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc_info: object) -> None:
        self.release()


# ---------------------------------------------------------------------- writing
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


def write_text(path: Path, text: str) -> None:
    """``text`` to ``path``, atomically."""
    _write_atomic(path, lambda stream: stream.write(text), mode="w")


def save_json(path: Path, document: dict[str, Any]) -> None:
    """``document`` as indented JSON to ``path``, atomically (NaN and infinities refused)."""
    _write_atomic(path, lambda stream: json.dump(document, stream, indent=1, allow_nan=False),
                  mode="w")


#: The kinds of ILC memory a memory file holds, by the name saved under ``<name>.kind``.
MEMORY_KINDS: dict[str, type[ILCMemory] | type[PeriodicILCMemory]] = {
    "ILCMemory": ILCMemory,
    "PeriodicILCMemory": PeriodicILCMemory,
}


def memory_arrays(memories: dict[str, ILCMemory | PeriodicILCMemory],
                  epochs_completed: int) -> dict[str, np.ndarray]:
    """Every memory's ``to_arrays()`` under ``<name>.<key>``, its kind (the class name, a key of
    :data:`MEMORY_KINDS`) under ``<name>.kind``, the names under ``arms`` and
    ``epochs_completed``.

    What each kind stores: an ``ILCMemory`` its settings, ``weights`` and ``history`` (the
    weights after each update, one update per epoch); a ``PeriodicILCMemory`` its settings,
    ``weights``, ``history`` (the weights after each update: one per period with
    ``learn_per_period``, else one per epoch) and ``epoch_ends`` (the updates done by the end
    of each epoch), so that either is rebuilt as it was at the end of any saved epoch."""
    arrays: dict[str, np.ndarray] = {
        "arms": np.array(list(memories), dtype=str),
        "epochs_completed": np.array(epochs_completed),
    }
    kinds = {kind: name for name, kind in MEMORY_KINDS.items()}
    for arm, memory in memories.items():
        if type(memory) not in kinds:
            raise ValueError(f"memories[{arm!r}] must be one of {sorted(MEMORY_KINDS)}, got "
                             f"{type(memory).__name__}")
        arrays[f"{arm}.kind"] = np.array(kinds[type(memory)])
        for key, value in memory.to_arrays().items():
            arrays[f"{arm}.{key}"] = value
    return arrays


def load_memories(path: Path,
                  epochs_completed: int) -> dict[str, ILCMemory | PeriodicILCMemory]:
    """The memories saved by :func:`memory_arrays`, each rebuilt as the kind its
    ``<name>.kind`` says (a file saved before kinds were written holds ``ILCMemory`` only)
    and rolled back to its state at the end of epoch ``epochs_completed`` (a memory saved after
    an epoch the summary does not list yet is rolled back; ``load_state``).

    Raises :class:`CorruptResultError` naming ``path`` (and the memory) when it cannot be read,
    names an unknown kind, or does not hold every memory with at least ``epochs_completed``
    epochs.
    """
    arrays = _read_npz(path)
    if "arms" not in arrays:
        raise CorruptResultError(f"{path} holds no 'arms': not a coupled-dmp memory file; "
                                 "nothing was changed")
    memories: dict[str, ILCMemory | PeriodicILCMemory] = {}
    for arm in [str(name) for name in arrays["arms"]]:
        prefix = f"{arm}."
        saved = {key[len(prefix):]: value for key, value in arrays.items()
                 if key.startswith(prefix)}
        if "kind" not in saved and "kernel_width" in saved and "alpha_x" not in saved:
            # A periodic memory saved before kinds (and epoch ends) were written.
            raise CorruptResultError(
                f"{path}: the {arm} memory is a PeriodicILCMemory saved without its kind and "
                "epoch ends (before --resume restored periodic memories): it cannot be rolled "
                "back to an epoch; start a new run in an empty folder; nothing was changed")
        kind_name = str(saved.pop("kind")) if "kind" in saved else "ILCMemory"
        kind = MEMORY_KINDS.get(kind_name)
        if kind is None:
            raise CorruptResultError(f"{path}: the {arm} memory's kind {kind_name!r} is not one "
                                     f"of {sorted(MEMORY_KINDS)}; nothing was changed")
        try:
            memory = kind.from_arrays(saved)
        except ValueError as error:
            raise CorruptResultError(f"{path}: the {arm} memory ({kind_name}) cannot be "
                                     f"rebuilt ({error}); nothing was changed") from None
        if memory.n_epochs < epochs_completed:
            raise CorruptResultError(
                f"{path} holds {memory.n_epochs} epochs of the {arm} memory ({kind_name}), but "
                f"{SUMMARY_FILE} lists {epochs_completed} completed epochs; nothing was changed")
        memory.load_state(memory, epochs_completed)
        memories[arm] = memory
    return memories


# ---------------------------------------------------------------------- reading
class CorruptResultError(ValueError):
    """A result file that cannot be read back: truncated, corrupted, or not of this format."""


def read_json(path: Path) -> Any:
    """The JSON document of ``path``; :class:`CorruptResultError` naming it when it is not
    valid JSON (truncated or corrupted)."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise CorruptResultError(f"{path} cannot be read ({error}): truncated or corrupted; "
                                 "nothing was changed") from None


def read_summary(out_dir: str | Path) -> dict[str, Any]:
    """The ``summary.json`` of a result folder.

    Raises ``FileNotFoundError`` naming the folder when it holds none, and
    :class:`CorruptResultError` naming the file when it is not valid JSON or its epoch records
    are not numbered 1, 2, ... in order.
    """
    out = Path(out_dir)
    path = out / SUMMARY_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{out} holds no {SUMMARY_FILE}: not a coupled-dmp result folder")
    summary = read_json(path)
    records = summary.get("epochs") if isinstance(summary, dict) else None
    if not isinstance(records, list) or any(
            not isinstance(record, dict) or record.get("epoch") != number
            for number, record in enumerate(records, start=1)):
        raise CorruptResultError(f"{path} is not a coupled-dmp summary (it needs a list 'epochs' "
                                 "of records numbered 1, 2, ...); nothing was changed")
    return summary


def saved_scenario(summary: dict[str, Any]) -> Scenario:
    """The run's ``Scenario``, rebuilt from the resolved copy its ``summary.json`` holds."""
    return yaml_load_typed(schema=Scenario, data=yaml_dump(summary["scenario"]))


def read_results(out_dir: str | Path) -> tuple[dict[str, Any], list[dict[str, np.ndarray]]]:
    """:func:`read_summary` and every completed epoch's arrays (in epoch order) of a result
    folder.

    Raises ``FileNotFoundError`` naming the folder when it holds no ``summary.json``, or an epoch
    file that the summary lists; :class:`CorruptResultError` naming a file that cannot be read.
    """
    out = Path(out_dir)
    summary = read_summary(out)
    epochs = []
    for record in summary["epochs"]:
        path = epoch_path(out, record["epoch"])
        if not path.is_file():
            raise FileNotFoundError(f"{path} is listed in {SUMMARY_FILE} but missing")
        epochs.append(_check_epoch_arrays(path, _read_npz(path)))
    return summary, epochs


def _check_epoch_arrays(path: Path, arrays: dict[str, Any]) -> dict[str, np.ndarray]:
    """``arrays`` read from the epoch file ``path`` if they are an epoch's (:func:`epoch_arrays`:
    a one-dimensional ``time_s`` and arrays of one row per sample); else
    :class:`CorruptResultError` naming the file (a zip or ``.npz`` of something else)."""
    times = arrays.get("time_s")
    if not isinstance(times, np.ndarray) or times.ndim != 1:
        raise CorruptResultError(f"{path} holds no one-dimensional 'time_s': not a coupled-dmp "
                                 "epoch file, or corrupted; nothing was changed")
    for key, value in arrays.items():
        # NpzFile gives the raw bytes of a member that is not an .npy array.
        if not isinstance(value, np.ndarray) or value.ndim < 1 or len(value) != times.size:
            shape = value.shape if isinstance(value, np.ndarray) else type(value).__name__
            raise CorruptResultError(
                f"{path}: {key!r} is {shape}, not {times.size} samples as 'time_s': not a "
                "coupled-dmp epoch file, or corrupted; nothing was changed")
    return arrays


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` file ``path``; :class:`CorruptResultError` naming it when it
    is truncated or corrupted."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as error:
        raise CorruptResultError(f"{path} cannot be read ({error}): truncated or corrupted; "
                                 "nothing was changed") from None


# ---------------------------------------------------------------------- an epoch's arrays
def epoch_arrays(times: np.ndarray, signals: dict[str, dict[str, np.ndarray]],
                 objects: dict[str, dict[str, np.ndarray]] | None = None
                 ) -> dict[str, np.ndarray]:
    """The arrays of ``epoch_NNN.npz``: ``time_s`` (n,) and per arm (``<arm>.<name>``):
    ``phase`` (n,), ``desired_position_m`` and ``measured_position_m`` (n, 3, tool_tip in world),
    ``wrist_force_n`` and ``wrist_torque_nm`` (n, 3, the environment's wrench on the tool about
    tool_tip, world, as the controller read it), ``velocity_coupling_m`` and
    ``acceleration_coupling_m`` (n, 3, C_v and C_a), ``force_error_n`` (n, 3, e = F - F_d),
    ``learned_coupling_m`` (n, 3, F_c), ``joint_positions_rad``, ``joint_velocities_rad_s`` and
    ``joint_command_rad`` (n, 7), ``true_force_n`` (n, 3, the physical force on the tool from
    everything but the arm, world, from the plant: no noise, bias or tool inertia); per free
    object (``<object>.<name>``, from ``LoopParts.read_object_logs``): ``position_m`` (n, 3)
    and ``quaternion_wxyz`` (n, 4), its body frame in world. Sample k is at ``time_s[k]``,
    every controller period."""
    arrays = {"time_s": times}
    for arm, arm_signals in signals.items():
        state = arm_signals["state"]
        wrench = arm_signals["wrench"]
        arrays.update({
            f"{arm}.phase": arm_signals["phase"],
            f"{arm}.desired_position_m": arm_signals["desired_position"],
            f"{arm}.measured_position_m": arm_signals["measured_position"],
            f"{arm}.wrist_force_n": wrench[:, FORCE_W],
            f"{arm}.wrist_torque_nm": wrench[:, TORQUE_W],
            f"{arm}.velocity_coupling_m": arm_signals["velocity_coupling"],
            f"{arm}.acceleration_coupling_m": arm_signals["acceleration_coupling"],
            f"{arm}.force_error_n": arm_signals["force_error"],
            f"{arm}.learned_coupling_m": arm_signals["learned_coupling"],
            f"{arm}.joint_positions_rad": state[:, :NUM_ARM_JOINTS],
            f"{arm}.joint_velocities_rad_s": state[:, NUM_ARM_JOINTS:],
            f"{arm}.joint_command_rad": arm_signals["joint_command"],
            f"{arm}.true_force_n": arm_signals["true_force"],
        })
    for name, object_signals in (objects or {}).items():
        for key, values in object_signals.items():
            arrays[f"{name}.{key}"] = values
    return arrays
