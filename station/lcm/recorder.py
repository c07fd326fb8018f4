"""A demonstration recorded from a robot over LCM: ``coupled-dmp record``.

For a teach-in on a real iiwa in hand-guiding mode (or ``coupled-dmp sim-hardware``): listen to an
arm's status channel (``IIWA_STATUS_<ARM>``, ``lcmt_iiwa_status``; with ``driver="shared"``, its
part of the one status of every arm on ``IIWA_STATUS``, ``coupled_dmp.station.lcm.channels``),
and write the tool pose of every status as a demonstration CSV
(``coupled_dmp.controllers.demonstration``: header ``t,x,y,z,qw,qx,qy,qz``). Nothing is
commanded: the recorder only listens.

What is recorded, per status:

- ``t`` (s): ``(utime - first utime) * 1e-6``, the robot's own clock (the status stamps), from the
  first status stamped > 0. ``drake-iiwa-driver`` stamps -1 until its clock filter has synced
  (about 200 statuses, 1 s); those statuses are waited out (said once on stderr; a status
  stamped 0, as ``sim-hardware``'s first, at its time 0, is skipped without a word). A status
  stamped no later than the last recorded one (a repeat, or a clock stepped back) is skipped.
- the pose of the tool's ``tool_tip`` frame T in world, ``X_WT``: the forward kinematics of the
  status's ``joint_position_measured`` on the arm's controller plant (the arm alone, its base
  and tool as the scenario gives them: ``make_controller_plant``), so the scenario must match
  the robot's mounting. Position ``x, y, z`` (m), orientation a unit quaternion ``w, x, y, z``
  with its sign chosen so that consecutive samples lie on one hemisphere (no sign flips; the
  first sample has ``w >= 0``).

The recording lasts ``duration_s`` of status time: every new status with ``t <= duration_s``
(to within a microsecond). Statuses that come faster than the recorder handles them are lost
(Drake's LCM keeps the newest message of a channel between two handlings); the times say where,
and :class:`RecordingSummary` counts the missed status periods.

Failures, each before anything is written (the file is written once, at the end, through a
temporary file in the same folder, so that a partial file never lies at ``out_path``):

- no status within ``status_timeout_s`` (s of wall time), statuses stamped <= 0 for
  ``clock_sync_timeout_s``, or no new status for ``link_timeout_s`` during the recording:
  :class:`RecordingError` naming the channel and the URL;
- a status with a joint count other than the layout's (7 for one driver per arm; 7 per arm of
  the scenario for a shared one: ``drake-iiwa-driver --num_robots 2`` sends both arms in one
  14-joint message) or with a joint value that is not finite: :class:`RecordingError`;
- fewer than ``MIN_FILE_SAMPLES`` statuses recorded (an interrupt right after the start):
  :class:`RecordingError`.

A recording ends early, short of the duration, when the stamps jump forward by more than what is
left of it (a clock stepped forward): its last row is the last status before the jump.

An interrupt (Ctrl-C: ``KeyboardInterrupt``, or ``should_stop()`` returning True, which
``coupled-dmp record`` sets on SIGINT and SIGTERM) ends the recording early, as an operator ends
a teach-in: the samples recorded so far are written (the comment says it was interrupted, and
when). Units: s, m; frames: world.
"""

from __future__ import annotations

import datetime
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from coupled_dmp.controllers.demonstration import MIN_FILE_SAMPLES, write_demonstration_csv
from coupled_dmp.station.lcm.channels import NUM_JOINTS, DriverLayout
from coupled_dmp.station.lcm.robot import STATUS_PERIOD_S
from coupled_dmp.station.scenario import Scenario
from coupled_dmp.station.world.station import make_controller_plant, tool_model_name

#: Default waits (s of wall time): for the first status, for a status stamped > 0 after it, and
#: for a new status during the recording.
STATUS_TIMEOUT_S = 10.0
CLOCK_SYNC_TIMEOUT_S = 10.0
LINK_TIMEOUT_S = 0.5
#: The shortest recording (s): ``MIN_FILE_SAMPLES`` statuses.
SHORTEST_DURATION_S = (MIN_FILE_SAMPLES - 1) * STATUS_PERIOD_S
#: The LCM is polled this often (s). Drake's ``HandleSubscriptions`` keeps Python's GIL while it
#: waits, so a blocking wait would stall the process's other threads (e.g. a GUI, or a test's
#: stand-in driver): the recorder handles what has come and sleeps, GIL released, in between.
POLL_S = 0.001


class RecordingError(RuntimeError):
    """No usable status: none came, the robot's clock did not sync, the link was lost, or a
    status did not fit the arm; nothing was written."""


@dataclass(frozen=True)
class RecordingSummary:
    """What :func:`record_demonstration` recorded.

    Attributes:
        path: the CSV written.
        samples: rows written (one per recorded status).
        duration_s: ``t`` of the last row (s of status time).
        first_utime: the stamp of the first recorded status (us); row ``k`` is the status stamped
            ``first_utime + round(t_k * 1e6)``.
        missed_periods: status periods without a recorded status between the first and the last
            row (statuses lost, or not sent), counted at the driver's ``STATUS_PERIOD_S``.
        skipped_statuses: statuses skipped during the recording for a stamp no later than the
            last recorded one (a repeat, a clock stepped back, or stamped <= 0 again).
        waited_for_clock: whether statuses stamped < 0 came first and were waited out.
        interrupted: whether the recording was ended early by an interrupt.
        channel, lcm_url: where it listened.
    """

    path: Path
    samples: int
    duration_s: float
    first_utime: int
    missed_periods: int
    skipped_statuses: int
    waited_for_clock: bool
    interrupted: bool
    channel: str
    lcm_url: str


class ToolPoseKinematics:
    """The pose of arm ``arm_name``'s ``tool_tip`` frame in world from its joint positions, on
    the arm's controller plant (base and tool of ``scenario.arms[arm_name]``)."""

    def __init__(self, scenario: Scenario, arm_name: str) -> None:
        self.plant = make_controller_plant(arm_name, scenario.arms[arm_name])
        self.tool_frame = self.plant.GetFrameByName(
            "tool_tip", self.plant.GetModelInstanceByName(tool_model_name(arm_name)))
        self.context = self.plant.CreateDefaultContext()

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(p_WT, q_WT)``: the tool_tip's position (3; m) and orientation (4; unit quaternion
        w x y z, Drake's canonical sign w >= 0) in world at joint positions ``q`` (7; rad)."""
        self.plant.SetPositions(self.context, np.asarray(q, dtype=float))
        X_WT = self.tool_frame.CalcPoseInWorld(self.context)
        return X_WT.translation().copy(), X_WT.rotation().ToQuaternion().wxyz()


def continuous_quaternion(q: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """``q`` or ``-q`` (the same rotation), whichever lies on ``previous``'s hemisphere; ``q``
    with ``w >= 0`` when there is no previous one."""
    reference = np.array([1.0, 0.0, 0.0, 0.0]) if previous is None else previous
    return -q if float(np.dot(q, reference)) < 0.0 else q


def check_out_path(out_path: str | Path, overwrite: bool = False, name: str = "out_path"
                   ) -> Path:
    """``out_path`` as a Path if a recording may be written there: a ``.csv`` name in a folder
    that exists, not a folder, not an existing file unless ``overwrite``; else ``ValueError``
    naming ``name`` and the path."""
    path = Path(out_path)
    if path.suffix.lower() != ".csv":
        raise ValueError(f"{name} must name a .csv file (the demonstration CSV), got "
                         f"{str(path)!r}")
    if path.is_dir():
        raise ValueError(f"{name} must be a file, got the folder {str(path)!r}")
    folder = path.parent
    if not folder.is_dir():
        raise ValueError(f"{name} {str(path)!r}: its folder {str(folder)!r} does not exist")
    if path.exists() and not overwrite:
        hint = "pass --force to replace it" if name.startswith("--") else (
            "overwrite=True replaces it")
        raise ValueError(f"{name} {str(path)!r} already exists ({hint})")
    return path


def _check_seconds(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0 (s), got {value!r}")
    return float(value)


def record_demonstration(
    scenario: Scenario,
    arm_name: str,
    lcm_url: str,
    duration_s: float,
    out_path: str | Path,
    *,
    scenario_name: str | None = None,
    overwrite: bool = False,
    status_timeout_s: float = STATUS_TIMEOUT_S,
    clock_sync_timeout_s: float = CLOCK_SYNC_TIMEOUT_S,
    link_timeout_s: float = LINK_TIMEOUT_S,
    lcm: DrakeLcm | None = None,
    should_stop: Callable[[], bool] | None = None,
    quiet: bool = False,
    driver: str = "per-arm",
) -> RecordingSummary:
    """Record arm ``arm_name``'s tool pose from its status on ``lcm_url`` (or on ``lcm``) for
    ``duration_s`` s of status time into the demonstration CSV ``out_path`` (see the module
    docstring for what is recorded, in which frame, and the failures).

    Args:
        scenario: gives the arm's base pose and tool (its controller plant): it must match the
            robot's mounting, or the poses are in a wrong world frame.
        arm_name: an arm of ``scenario``; its channel is ``IIWA_STATUS_<ARM>`` (with a
            shared driver, ``IIWA_STATUS``, the arm's joints at its place among the scenario's
            arms).
        lcm_url: the LCM bus (named in errors and in the file's comment).
        duration_s: how long to record (s of status time, > 0).
        out_path: the CSV to write (a ``.csv`` in an existing folder; an existing file only
            with ``overwrite``).
        scenario_name: the scenario's name, for the file's comment.
        status_timeout_s, clock_sync_timeout_s, link_timeout_s: the waits (s of wall time) for
            the first status, for a status stamped > 0 after it, and for each new status during
            the recording.
        lcm: an LCM instance to use instead of one made from ``lcm_url`` (tests).
        should_stop: polled between statuses; True ends the recording as an interrupt does.
        quiet: no lines on stderr (waiting, clock sync, done).
        driver: the robot's channels, ``"per-arm"`` or ``"shared"``
            (``coupled_dmp.station.lcm.channels``).

    Returns:
        The :class:`RecordingSummary`.

    Raises:
        ValueError: a bad argument (an unknown arm or driver, a duration or timeout that is
            not > 0, an ``out_path`` that may not be written), before anything is listened to.
        RecordingError: see the module docstring; nothing written.
    """
    if arm_name not in scenario.arms:
        raise ValueError(f"arm_name {arm_name!r} is not an arm of the scenario (its arms: "
                         f"{', '.join(scenario.arms)})")
    layout = DriverLayout(tuple(scenario.arms), driver)
    duration_s = _check_seconds("duration_s", duration_s)
    status_timeout_s = _check_seconds("status_timeout_s", status_timeout_s)
    clock_sync_timeout_s = _check_seconds("clock_sync_timeout_s", clock_sync_timeout_s)
    link_timeout_s = _check_seconds("link_timeout_s", link_timeout_s)
    if duration_s < SHORTEST_DURATION_S:
        raise ValueError(f"duration_s must be at least {SHORTEST_DURATION_S:g} s "
                         f"({MIN_FILE_SAMPLES} statuses of {STATUS_PERIOD_S:g} s), got "
                         f"{duration_s!r}")
    out_path = check_out_path(out_path, overwrite)
    scenario_name = scenario_name or "(unnamed)"
    kinematics = ToolPoseKinematics(scenario, arm_name)
    if kinematics.plant.num_positions() != NUM_JOINTS:
        raise ValueError(f"the controller plant of arm {arm_name!r} has "
                         f"{kinematics.plant.num_positions()} positions, expected {NUM_JOINTS}")
    channel = layout.status_channel(arm_name)
    joints = layout.joint_slice(arm_name)
    lcm = DrakeLcm(lcm_url) if lcm is None else lcm
    stop = should_stop or (lambda: False)
    where = f"{channel} on {lcm_url}"

    def say(text: str) -> None:
        if not quiet:
            print(text, file=sys.stderr, flush=True)

    # Drake's LCM hands over the newest message of the channel at each handling: the callback
    # only keeps it, the loop below does the work. (A subscription cannot be undone from Python:
    # after the recording the callback ignores what comes, should ``lcm`` be handled on.)
    pending: list[lcmt_iiwa_status] = []
    listening = [True]

    def on_status(data: bytes) -> None:
        if listening[0]:
            pending.append(lcmt_iiwa_status.decode(data))

    lcm.Subscribe(channel, on_status)
    utimes: list[int] = []
    positions: list[np.ndarray] = []
    orientations: list[np.ndarray] = []
    skipped = 0
    waited_for_clock = False
    interrupted = False
    duration_us = round(duration_s * 1e6)
    say(f"waiting for {where} (up to {status_timeout_s:g} s)")
    started = time.monotonic()
    first_status_at = math.nan
    last_new_at = math.nan
    done = False
    try:
        while not done:
            if stop():
                interrupted = True
                break
            lcm.HandleSubscriptions(0)
            if not pending:
                time.sleep(POLL_S)
                lcm.HandleSubscriptions(0)
            now = time.monotonic()
            messages, pending[:] = list(pending), []
            for message in messages:
                if math.isnan(first_status_at):
                    first_status_at = now
                _check_joints(message, where, layout)
                if message.utime <= 0:
                    if utimes:
                        skipped += 1  # the clock lost once it had synced: not a new status
                        continue
                    # sim-hardware's status of time 0 is stamped 0: skipped without a word.
                    if message.utime < 0 and not waited_for_clock:
                        waited_for_clock = True
                        say(f"{channel} stamped utime = {message.utime} (<= 0): waiting for the "
                            f"robot's clock to sync (drake-iiwa-driver stamps -1 until it has)")
                    continue
                if utimes and message.utime <= utimes[-1]:
                    skipped += 1
                    continue
                elapsed_us = message.utime - utimes[0] if utimes else 0
                if elapsed_us > duration_us + 1:
                    done = True  # the first status after the duration: not recorded
                    break
                if not utimes:
                    say(f"recording {channel} for {duration_s:g} s")
                position, orientation = kinematics.pose(
                    message.joint_position_measured[joints])
                utimes.append(int(message.utime))
                positions.append(position)
                orientations.append(continuous_quaternion(
                    orientation, orientations[-1] if orientations else None))
                last_new_at = now
                if elapsed_us >= duration_us - 1:
                    done = True
                    break
            if not done:
                _check_waits(now, started, first_status_at, last_new_at, bool(utimes),
                             status_timeout_s, clock_sync_timeout_s, link_timeout_s, where,
                             utimes)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        listening[0] = False
    recorded_s = (utimes[-1] - utimes[0]) * 1e-6 if utimes else 0.0
    if len(utimes) < MIN_FILE_SAMPLES:
        ended = "interrupted" if interrupted else "ended"
        raise RecordingError(f"{ended} after {len(utimes)} statuses on {where}, fewer than "
                             f"the {MIN_FILE_SAMPLES} a demonstration needs; nothing written")
    t = (np.array(utimes, dtype=np.int64) - utimes[0]) * 1e-6
    steps = np.diff(np.array(utimes, dtype=np.int64))
    missed = int(np.sum(np.maximum(np.round(steps / (STATUS_PERIOD_S * 1e6)) - 1, 0)))
    date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    comment = [
        f"coupled-dmp record: arm {arm_name}, scenario {scenario_name}, {lcm_url}, {date}",
        f"tool_tip pose in world (m; unit quaternion w x y z): forward kinematics of "
        f"joint_position_measured of {channel} on the arm's controller plant",
        f"t (s) = (utime - {utimes[0]}) * 1e-6; {len(utimes)} statuses, {missed} status "
        f"periods missed, {skipped} repeated stamps skipped",
    ]
    if interrupted:
        comment.append(f"interrupted at t = {recorded_s:.3f} s of the {duration_s:g} s asked")
    _write_atomically(out_path, t, np.array(positions), np.array(orientations),
                      "\n".join(comment))
    say(f"wrote {out_path}: {len(utimes)} samples over {recorded_s:.3f} s"
        + (" (interrupted)" if interrupted else ""))
    return RecordingSummary(out_path, len(utimes), recorded_s, utimes[0], missed, skipped,
                            waited_for_clock, interrupted, channel, lcm_url)


def _check_joints(message: lcmt_iiwa_status, where: str, layout: DriverLayout) -> None:
    """``RecordingError`` for a status whose size does not fit ``layout`` or that is not
    finite."""
    count = len(message.joint_position_measured)
    if message.num_joints != layout.joints or count != layout.joints:
        expected = (f"expected {layout.joints} for the {len(layout.arms)} arms behind one "
                    f"driver (--driver shared)" if layout.shared else
                    f"expected {NUM_JOINTS} for one iiwa (a drake-iiwa-driver run with "
                    f"--num_robots 2 sends both arms in one message: record it with --driver "
                    f"shared)")
        raise RecordingError(
            f"a status on {where} with num_joints = {message.num_joints} "
            f"({count} measured joint positions), {expected}; nothing written")
    if not all(math.isfinite(value) for value in message.joint_position_measured):
        raise RecordingError(f"a status on {where} stamped {message.utime} with a measured "
                             f"joint position that is not finite "
                             f"{list(message.joint_position_measured)}; nothing written")


def _check_waits(now: float, started: float, first_status_at: float, last_new_at: float,
                 recording: bool, status_timeout_s: float, clock_sync_timeout_s: float,
                 link_timeout_s: float, where: str, utimes: list[int]) -> None:
    """``RecordingError`` when a wait of the module docstring ran out."""
    if math.isnan(first_status_at):
        if now - started > status_timeout_s:
            raise RecordingError(
                f"no status on {where} within {status_timeout_s:g} s: is the robot's driver "
                f"(or coupled-dmp sim-hardware) running on that bus, with that arm? nothing "
                f"written")
        return
    if not recording:
        if now - first_status_at > clock_sync_timeout_s:
            raise RecordingError(
                f"every status on {where} still stamped utime <= 0 {clock_sync_timeout_s:g} s "
                f"after the first: the robot's clock has not synced (drake-iiwa-driver stamps "
                f"-1 until it has); nothing written")
        return
    if now - last_new_at > link_timeout_s:
        raise RecordingError(
            f"the link to the robot is lost: no new status on {where} for "
            f"{now - last_new_at:.2f} s, at t = {(utimes[-1] - utimes[0]) * 1e-6:.3f} s of the "
            f"recording; nothing written")


def _write_atomically(path: Path, t: np.ndarray, position: np.ndarray, orientation: np.ndarray,
                      comment: str) -> None:
    """The CSV written to a temporary file beside ``path``, then renamed onto it."""
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".csv",
                                         dir=path.parent)
    os.close(handle)
    try:
        write_demonstration_csv(temporary, t, position, orientation, comment)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


__all__ = ["CLOCK_SYNC_TIMEOUT_S", "LINK_TIMEOUT_S", "POLL_S", "SHORTEST_DURATION_S",
           "STATUS_TIMEOUT_S",
           "RecordingError", "RecordingSummary", "ToolPoseKinematics", "check_out_path",
           "continuous_quaternion", "record_demonstration"]
