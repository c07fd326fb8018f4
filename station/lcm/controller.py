"""The controllers and the ILC run against a robot over LCM: ``coupled-dmp run --lcm-url``.

The robot is ``coupled-dmp sim-hardware`` in another process or, with the same channels, a real
iiwa pair behind ``drake-iiwa-driver`` and a wrist sensor's own driver
(``coupled_dmp.station.lcm.robot`` lists the channels: one driver per arm, or with
``driver="shared"`` one for both, whose one command carries both arms' joints so that they act
together; ``coupled_dmp.station.lcm.channels``). This side sees only what a real arm
gives: the measured joints and velocities (``lcmt_iiwa_status``; its torques are not read) and
the wrist wrench (``lcmt_force_torque``, tool frame).

:class:`RemoteStation` is a Diagram with the ports the in-process loop reads from the simulated
station (``<arm>.position_measured``, ``<arm>.state``, ``<arm>.wrench``, ``<arm>.tool_pose``,
``<arm>.true_force``; input ``<arm>.position``), made from those messages: the tool pose is the
forward kinematics of the measured joints on the arm's controller plant, the world-frame wrench
the sensor's reading turned by it. ``<arm>.true_force`` is the sensor's force (world): a real
robot has no other, so the "true" figures of an LCM run are the sensor's. Each arm runs the same
controller Diagram as in-process (``coupled_dmp.station.loop.arm_controller``: DMP, coupling, ILC,
differential IK on the measured joints and the tool-frame reading, sampled just before each
tick). The in-process command filter's part is played by the ramp below and the robot's own
smoothing (the simulated robot's moving average over one status period).

The robot runs on its own clock, as the real driver does (200 Hz; it uses the newest command it
has, a late one is simply late), and the controller measures itself against the period.
:func:`run_lcm_epochs` runs the epochs:

1. wait for every arm's first status, then until every arm's status is stamped > 0
   (``drake-iiwa-driver`` stamps -1 until its clock filter has synced, about 200 statuses, then
   host time in us; ``CLOCK_SYNC_TIMEOUT_S``), and until ``FIRST_COMMAND_DELAY_S`` after the
   first status (a command within 0.25 s of it makes the real driver abort);
2. refuse to start (``ValueError``) if a measured start pose is more than ``START_TOLERANCE_RAD``
   from the scenario's initial joints, and (``LinkLostError``) if an arm's wrist reading has not
   come by then, before anything is commanded;
3. before each epoch, bring the arms to the initial joints by a minimum-jerk joint move from the
   measured ones (at most ``RETURN_SPEED_RAD_S`` on any joint, at least ``RETURN_MIN_S``), hold
   ``SETTLE_S``, then send the reset message (the sim side puts the free objects back). These
   moves, and every hold, answer each status with one command, but are timed by the wall clock
   (``time.monotonic()``), never by the stamps: the move's time advances by one status period
   per command and never runs more than ``MOVE_LEAD_PERIODS`` periods ahead of the wall-clock
   time since the move's first command, so that no joint is commanded faster than the bound
   (one status period per command at most) whatever the stamps do. At the start, with the
   arms at rest, the process's garbage is collected and the rest frozen out of later collections
   (``collect_at_rest``), so that a full pass of the collector in a tick scans only what was
   made since (about 1 ms, where the whole process takes 60-80 ms);
4. start the IK and the tool-pose holds from the measured joints and run the epoch on the
   robot's clock: the epoch's time 0 is the stamp of the newest status at its start, and
   controller tick ``k`` (period ``1 / controller_rate_hz``) belongs to the status stamped ``k``
   periods later (to within half a status period). Each tick waits for the newest status (and,
   when the wrist readings carry the robot's clock, as the simulated robot's do, for the reading
   of its time) and answers it: the controller's Simulator advances to the tick of that status
   and its command, stamped with the status's ``utime``, is published at once. With a
   controller period of n > 1 status periods (``ramp_steps``: the carries' 100 Hz against the
   robot's 200 Hz) the command is spread over the period as the in-process command filter
   spreads it: the tick sends the first of n equal steps from the command sent before, and the
   next n - 1 statuses are answered with the others (stamped with theirs), each a status period
   of the wall clock after the one before but at most ``RAMP_SLACK_S`` into its status period,
   so that the robot follows the same straight ramp between controller samples. Without it the
   robot would take each command within one of its cycles and hold it through the next: a
   velocity square wave at the controller's rate, which the carry's wrists read as a 100 Hz
   ripple of about 2 N (measured on the sim's wrench messages, 2026-12-25). When the next
   tick's status comes before a ramp's last steps went out, its target goes out at once, before
   the next tick is computed. When the
   controller has fallen behind, the statuses it did not get to are skipped, not answered: the
   Simulator still runs their ticks (the DMP, the ILC and the logs stay on the robot's clock)
   with the newest measurements, but only the newest tick's command is sent, so the latency
   stays bounded (``skipped_ticks``). The shared runner (``coupled_dmp.station.runs.epochs``)
   updates the ILC and saves the epoch as for an in-process run (``epoch_NNN.npz``,
   ``ilc_memory.npz``, ``summary.json``).

The timing of each epoch goes into its record in ``summary.json`` (the loop's ``epoch_extras``):
``ticks`` (the epoch's controller ticks), ``skipped_ticks``, ``late_ticks`` (a command published
more than one controller period after its status arrived), ``latency_worst_ms`` and
``latency_p99_ms`` (status arrival -> command published, over the answered ticks),
``compute_mean_ms``, ``compute_p99_ms`` and ``compute_worst_ms`` (the controller's own work per
answered tick: its Simulator's advance and the publish). A status's arrival is when this
process's LCM handling delivers it: it is looked for while waiting and between the steps of the
controller's Simulator, so a status that comes during a long computation counts from a little
later than it came. A tick whose computation takes more than half the period gives a
:class:`ControllerTimingWarning` (once per epoch).

Safety: the in-process run's blow-up check (:class:`~coupled_dmp.station.runs.epochs.EpochCheck`:
a non-finite signal, a wrist force beyond ``task.safety.max_force_n``, a joint too far from its
command, the differential IK lost), ``max_missed_periods`` controller periods in a row without a
timely answer (skipped, or answered late; :class:`ControllerTooSlowError`) and a wrist reading
that stops while the statuses still come (none for ``WRENCH_TIMEOUT_S``, at any time once
connected; :class:`WristReadingLostError`) make the arms hold their measured position (commanded
for ``SETTLE_S``) and stop the run; a status that stops coming for ``LINK_TIMEOUT_S``, or whose
stamps stop advancing, stops it with :class:`LinkLostError`. Saved epochs are kept in every case.
Units: m, rad, s, N; frames: world unless named.
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from drake import lcmt_force_torque, lcmt_iiwa_status
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import IiwaStatusReceiver
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem
from pydrake.systems.primitives import Demultiplexer, Multiplexer, PassThrough

from coupled_dmp.station.lcm.channels import (
    NUM_JOINTS,
    RESET_CHANNEL,
    SHARED_COMMAND_CHANNEL,
    SHARED_STATUS_CHANNEL,
    DriverLayout,
    arm_channels,
    check_driver,
)
from coupled_dmp.station.lcm.pauses import collect_at_rest
from coupled_dmp.station.lcm.robot import (
    STAMP_TOLERANCE_US,
    STATUS_PERIOD_S,
    command_bytes,
    receive,
    subscribe,
)
from coupled_dmp.station.loop.arm_controller import ToolPose, WorldWrench, WristTare
from coupled_dmp.station.loop.control_loop import (
    ArmLoop,
    StationSamples,
    add_arm_loop,
    other_arm,
)
from coupled_dmp.station.loop.task import ArmPlan, plan_task, with_demonstrations
from coupled_dmp.station.runs import epochs as runner
from coupled_dmp.station.runs import results
from coupled_dmp.station.runs.epochs import BlowUpError, EpochAnalysis, EpochCheck, RunOptions
from coupled_dmp.station.scenario import Scenario

#: Largest difference between a measured start joint and the scenario's (rad) before a run.
START_TOLERANCE_RAD = 0.1
#: Fastest joint speed of the return move between epochs (rad/s), and its shortest duration (s).
RETURN_SPEED_RAD_S = 0.3
RETURN_MIN_S = 1.0
#: Hold after the return move and after a stop (s).
SETTLE_S = 0.5
#: A status older than this (s of wall time) means the link is lost; so do statuses whose stamps
#: have not advanced for as long.
LINK_TIMEOUT_S = 0.5
#: How long to wait for the first status (s), for a status stamped > 0 after it (s), and how long
#: after it the first command may go (s).
FIRST_STATUS_TIMEOUT_S = 10.0
CLOCK_SYNC_TIMEOUT_S = 10.0
FIRST_COMMAND_DELAY_S = 0.5
#: How long after the first statuses stamped > 0 to wait for the first wrist readings (s).
SAME_CLOCK_WAIT_S = 0.2
#: A wrist reading older than this (s of wall time), with at least ``WRENCH_TIMEOUT_STATUSES``
#: statuses of that arm come since it, stops the run (ten status periods, five statuses: a
#: sensor's driver that stopped, while the robot's status still comes; a stall of the whole
#: link, after which the status and the reading of a period come together, is not one, nor is
#: a message or two lost on a loaded machine).
WRENCH_TIMEOUT_S = 10 * STATUS_PERIOD_S
WRENCH_TIMEOUT_STATUSES = 5
#: The controller periods in a row without a timely answer after which the run stops (the
#: default of ``run_lcm_epochs(max_missed_periods=...)`` and ``run --max-missed-periods``).
MAX_MISSED_PERIODS = 20
#: A ramp's later step goes out a status period after the one before, but at most this long
#: (s) after its status period's start as the tick's status arrival counts it (so that it does
#: not race the next tick's status; see ``_RemoteLoop._continue_ramp``).
RAMP_SLACK_S = 0.6 * STATUS_PERIOD_S
#: The moves' time runs at most this many status periods ahead of the wall clock (the start of
#: a move is counted from its first command, which answers a status that came a little earlier).
MOVE_LEAD_PERIODS = 2
#: The safety limits are checked every this long (s) of an epoch.
CHECK_S = 0.05
#: The holds sample the remote station this fraction of a controller period after the previous
#: tick, i.e. just before the next one (so a tick uses the newest status); the command of a tick
#: is taken ``PUBLISH_PHASE`` of a period after it (the IK's output of that tick: at the tick
#: itself the state before the tick's update would be read, one period old).
HOLD_PHASE = 0.98
PUBLISH_PHASE = 0.5


class LinkLostError(RuntimeError):
    """The robot's status stopped coming (the sim process or the driver went away), or its
    stamps stopped advancing, or a wrist reading is missing."""


class WristReadingLostError(LinkLostError):
    """An arm's wrist reading stopped coming while its status still comes (the sensor's driver
    stopped); the arms were told to hold."""


class ControllerTooSlowError(RuntimeError):
    """The controller missed ``max_missed_periods`` controller periods in a row (skipped them,
    or answered late); the arms were told to hold."""


class ControllerTimingWarning(RuntimeWarning):
    """A tick's computation took more than half the controller period."""


def check_max_missed_periods(value: Any, name: str = "max_missed_periods") -> int:
    """``value`` if it is an integer >= 1, else ``ValueError`` naming ``name`` and the value."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return value


class _ToolFrameReading(LeafSystem):
    """The sensor's ``lcmt_force_torque`` -> ``wrench_tool`` ``[torque_T, force_T]`` (6; N m, N;
    tool frame T), the layout the controllers' ``wrench`` input reads."""

    def __init__(self) -> None:
        super().__init__()
        self._message = self.DeclareAbstractInputPort(
            "lcmt_force_torque", AbstractValue.Make(lcmt_force_torque()))
        self.DeclareVectorOutputPort("wrench_tool", 6, self._calc)

    def _calc(self, context: Context, output: BasicVector) -> None:
        message = self._message.Eval(context)
        output.SetFromVector([message.tx, message.ty, message.tz,
                              message.fx, message.fy, message.fz])


class RemoteStation(Diagram):
    """A Diagram named "station" with the simulated station's controller-facing ports, made from
    the robot's LCM messages (see the module docstring), for the arms of ``plans`` (each gives
    its arm's controller plant and tool frame), their statuses on the channels of ``layout``
    (default: one driver per arm). Its ``<arm>.position`` inputs are the joint commands (rad);
    the epoch loop publishes them (:meth:`command`), the Diagram does not."""

    def __init__(self, plans: dict[str, ArmPlan], lcm: DrakeLcm,
                 reads_tool_weight: bool = True, layout: DriverLayout | None = None) -> None:
        super().__init__()
        layout = DriverLayout(tuple(plans)) if layout is None else layout
        builder = DiagramBuilder()
        interface = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
        self._commands: dict[str, PassThrough] = {}
        #: Per arm the tare of the reading behind ``<arm>.wrench`` and ``<arm>.true_force``
        #: (set with the controllers', :meth:`tare`).
        self.tares: dict[str, WristTare] = {}
        # Each arm's measured joints and velocities (the torques are not read): its status
        # receiver's, or its part of the shared driver's status.
        joints: dict[str, tuple[Any, Any]] = {}
        if layout.shared:
            receiver = receive(builder, "arms", "status", SHARED_STATUS_CHANNEL,
                               lcmt_iiwa_status, IiwaStatusReceiver(layout.joints), interface)
            split = {}
            for port_name in ("position_measured", "velocity_estimated"):
                split[port_name] = builder.AddNamedSystem(
                    f"arms.{port_name}", Demultiplexer([NUM_JOINTS] * len(layout.arms)))
                builder.Connect(receiver.GetOutputPort(port_name),
                                split[port_name].get_input_port())
            for arm_name in plans:
                i = layout.arms.index(arm_name)
                joints[arm_name] = (split["position_measured"].get_output_port(i),
                                    split["velocity_estimated"].get_output_port(i))
        else:
            for arm_name in plans:
                receiver = receive(builder, arm_name, "status", arm_channels(arm_name).status,
                                   lcmt_iiwa_status, IiwaStatusReceiver(NUM_JOINTS), interface)
                joints[arm_name] = (receiver.GetOutputPort("position_measured"),
                                    receiver.GetOutputPort("velocity_estimated"))
        # Each arm's state and forward kinematics.
        for arm_name, plan in plans.items():
            position_measured, velocity_estimated = joints[arm_name]
            state = builder.AddNamedSystem(f"{arm_name}.state", Multiplexer([NUM_JOINTS] * 2))
            builder.Connect(position_measured, state.get_input_port(0))
            builder.Connect(velocity_estimated, state.get_input_port(1))
            builder.ExportOutput(state.get_output_port(0), f"{arm_name}.state")
            builder.ExportOutput(position_measured, f"{arm_name}.position_measured")
            pose = builder.AddNamedSystem(f"{arm_name}.tool_pose",
                                          ToolPose(plan.controller_plant, plan.tool_frame))
            builder.Connect(position_measured, pose.get_input_port())
            builder.ExportOutput(pose.GetOutputPort("tool_pose"), f"{arm_name}.tool_pose")
            # lcmt_force_torque is made in Python on the sim side (and by a sensor's driver
            # in general): the Python serializer.
            wrench_message = subscribe(builder, f"{arm_name}.wrench_subscriber",
                                       layout.wrench_channel(arm_name), lcmt_force_torque,
                                       interface, use_cpp_serializer=False)
            reading = builder.AddNamedSystem(f"{arm_name}.reading", _ToolFrameReading())
            builder.Connect(wrench_message, reading.get_input_port())
            # The raw reading, as the simulated station's <arm>.wrench (the controllers tare it).
            wrench = builder.AddNamedSystem(f"{arm_name}.wrench", WorldWrench())
            builder.Connect(reading.get_output_port(), wrench.GetInputPort("wrench_tool"))
            builder.Connect(pose.GetOutputPort("tool_pose"), wrench.GetInputPort("tool_pose"))
            builder.ExportOutput(wrench.GetOutputPort("wrench"), f"{arm_name}.wrench")
            # The "true" force of an LCM run is the sensor's, tared as the controllers tare
            # theirs (offset and tool weight out), in world: force_W of that wrench.
            tare = builder.AddNamedSystem(f"{arm_name}.tare", WristTare(
                plan.controller_plant, plan.tool_frame, reads_tool_weight))
            builder.Connect(reading.get_output_port(), tare.GetInputPort("wrench_tool"))
            builder.Connect(pose.GetOutputPort("tool_pose"), tare.GetInputPort("tool_pose"))
            self.tares[arm_name] = tare
            tared = builder.AddNamedSystem(f"{arm_name}.tared_wrench", WorldWrench())
            builder.Connect(tare.GetOutputPort("wrench_tool"), tared.GetInputPort("wrench_tool"))
            builder.Connect(pose.GetOutputPort("tool_pose"), tared.GetInputPort("tool_pose"))
            parts = builder.AddNamedSystem(f"{arm_name}.wrench_parts", Demultiplexer([3, 3, 6]))
            builder.Connect(tared.GetOutputPort("wrench"), parts.get_input_port())
            builder.ExportOutput(parts.get_output_port(1), f"{arm_name}.true_force")
            command = builder.AddNamedSystem(f"{arm_name}.command", PassThrough(NUM_JOINTS))
            builder.ExportInput(command.get_input_port(), f"{arm_name}.position")
            self._commands[arm_name] = command
        builder.BuildInto(self)
        self.set_name("station")

    def tare(self, arm_name: str, root_context: Context, offset: np.ndarray) -> None:
        """Take ``offset`` (6; ``[torque_T, force_T]``, the controller's tare) out of arm
        ``arm_name``'s reading behind ``<arm>.wrench`` and ``<arm>.true_force``."""
        tare = self.tares[arm_name]
        tare.set_offset(tare.GetMyMutableContextFromRoot(root_context), offset)

    def command(self, arm_name: str, root_context: Context) -> np.ndarray:
        """The joint command (rad) of arm ``arm_name`` in ``root_context`` (the root's)."""
        command = self._commands[arm_name]
        return command.get_output_port().Eval(command.GetMyContextFromRoot(root_context))


@dataclass(frozen=True)
class _ArmStatus:
    """What the loop reads of one arm's status: its stamp (us) and measured joints (rad)."""

    utime: int
    joint_position_measured: tuple[float, ...]

    @classmethod
    def of(cls, message: lcmt_iiwa_status, joints: slice) -> _ArmStatus:
        """The arm's part ``joints`` of status ``message``."""
        return cls(int(message.utime), tuple(message.joint_position_measured[joints]))


@dataclass
class _Link:
    """The newest status of every arm, with when it came (``time.monotonic()``) and how many came,
    and the stamp and arrival of the newest wrist reading, from Python subscriptions beside the
    Diagram's; the watchdogs on them (:meth:`check`).

    ``same_clock``: whether the wrist readings are stamped on the robot's clock (the simulated
    robot stamps both with its simulated time; a real sensor's driver has a clock of its own).
    If so, a tick waits for the reading of its status's time too, so that it never reads the
    previous one (the two messages of a period arrive microseconds apart).
    ``watch_wrench``: whether :meth:`check` stops on a wrist reading that stopped.
    ``answered``: each arm's status count when a command last answered its newest status
    (``_stream``): a status counted after it has not been answered yet.
    ``layout``: the channels (default: one driver per arm); with a shared driver every arm's
    status is its part of the one status message, and :meth:`publish` sends one command for
    all. ``layout_error``: a status whose size does not fit the layout (raised by
    :meth:`check`)."""

    lcm: DrakeLcm
    arms: list[str]
    url: str
    layout: DriverLayout | None = None
    latest: dict[str, Any] = field(default_factory=dict)
    received_at: dict[str, float] = field(default_factory=dict)
    count: dict[str, int] = field(default_factory=dict)
    wrench_stamp: dict[str, int] = field(default_factory=dict)
    wrench_at: dict[str, float] = field(default_factory=dict)
    since_wrench: dict[str, int] = field(default_factory=dict)
    first_status_at: float = math.nan
    # The wrist readings ``[torque_T, force_T]`` of a tare's window, by arm, while one runs.
    tare_readings: dict[str, list[list[float]]] | None = None
    answered: dict[str, int] = field(default_factory=dict)
    same_clock: bool = False
    watch_wrench: bool = False
    subscriptions: list[Any] = field(default_factory=list)
    layout_error: str | None = None

    def __post_init__(self) -> None:
        if self.layout is None:
            self.layout = DriverLayout(tuple(self.arms))
        layout = self.layout
        # Every status channel, with the arms whose joints it carries.
        carried: dict[str, list[str]] = {}
        for arm in self.arms:
            carried.setdefault(layout.status_channel(arm), []).append(arm)
        for channel, arms in carried.items():

            def on_status(data: bytes, channel: str = channel, arms: list[str] = arms) -> None:
                now = time.monotonic()
                message = lcmt_iiwa_status.decode(data)
                if message.num_joints != layout.joints:
                    self.layout_error = (
                        f"a status on {channel} of {message.num_joints} joints, where the "
                        f"driver layout {layout.driver!r} has {layout.joints} ({layout.describe()}"
                        f"): start the controller and the robot with the same --driver")
                    return
                for arm in arms:
                    self.latest[arm] = _ArmStatus.of(message, layout.joint_slice(arm))
                    self.received_at[arm] = now
                    self.count[arm] += 1
                    self.since_wrench[arm] += 1
                if math.isnan(self.first_status_at):
                    self.first_status_at = now
            self.subscriptions.append(self.lcm.Subscribe(channel, on_status))
        for arm in self.arms:
            self.count[arm] = 0
            self.since_wrench[arm] = 0

            def on_wrench(data: bytes, arm: str = arm) -> None:
                message = lcmt_force_torque.decode(data)
                if self.tare_readings is not None:
                    self.tare_readings[arm].append([message.tx, message.ty, message.tz,
                                                    message.fx, message.fy, message.fz])
                self.wrench_stamp[arm] = int(message.timestamp)
                self.wrench_at[arm] = time.monotonic()
                self.since_wrench[arm] = 0
            self.subscriptions.append(self.lcm.Subscribe(layout.wrench_channel(arm), on_wrench))

    def publish(self, commands: dict[str, np.ndarray], stamps: dict[str, int]) -> None:
        """Send every arm's joint command ``commands[arm]`` (rad), stamped ``stamps[arm]``
        (us): one message per arm, or with a shared driver one for all (every arm of the
        layout must have a command; stamped with the first arm's stamp)."""
        if self.layout.shared:
            q = np.concatenate([commands[arm] for arm in self.layout.arms])
            self.lcm.Publish(SHARED_COMMAND_CHANNEL, command_bytes(q, stamps[self.layout.arms[0]]))
            return
        for arm, q in commands.items():
            self.lcm.Publish(self.layout.command_channel(arm), command_bytes(q, stamps[arm]))

    def status_channels(self, arms: list[str]) -> str:
        """The status channels of ``arms``, for messages."""
        return ", ".join(self.layout.status_channels(arms))

    def pump(self, timeout_s: float = 0.0) -> None:
        self.lcm.HandleSubscriptions(int(round(timeout_s * 1000)))

    def measured(self, arm: str) -> np.ndarray:
        return np.asarray(self.latest[arm].joint_position_measured, dtype=float)

    def utime(self, arm: str | None = None) -> int:
        """The time stamp (us) of the newest status of ``arm`` (the first arm's by default)."""
        return int(self.latest[self.arms[0] if arm is None else arm].utime)

    def wait_first(self, timeout_s: float) -> None:
        """Every arm's first status within ``timeout_s`` (``LinkLostError`` if not)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and len(self.latest) < len(self.arms):
            self.pump(0.05)
        if self.layout_error is not None:
            raise ValueError(self.layout_error + "; nothing was commanded")
        missing = [arm for arm in self.arms if arm not in self.latest]
        if missing:
            raise LinkLostError(
                f"no status on {self.status_channels(missing)} within {timeout_s:g} s on "
                f"{self.url}: is `coupled-dmp sim-hardware` (or the driver) running on that "
                f"bus, with the same --driver ({self.layout.describe()})?")

    def wait_synced(self, timeout_s: float) -> None:
        """Every arm's newest status stamped > 0 within ``timeout_s`` (``LinkLostError`` if
        not): ``drake-iiwa-driver`` stamps -1 until its clock filter has synced."""
        deadline = time.monotonic() + timeout_s
        while any(self.utime(arm) <= 0 for arm in self.arms):
            if time.monotonic() > deadline:
                unsynced = [arm for arm in self.arms if self.utime(arm) <= 0]
                raise LinkLostError(
                    f"{self.status_channels(unsynced)} still stamped "
                    f"utime = {self.utime(unsynced[0])} (<= 0) {timeout_s:g} s after the first "
                    f"status on {self.url}: the robot's clock has not synced (drake-iiwa-driver "
                    f"stamps -1 until it has); nothing was commanded")
            self.check()
            self.pump(0.01)

    def detect_clock(self) -> None:
        """Wait ``SAME_CLOCK_WAIT_S`` for every arm's wrist reading; readings within a second
        of the statuses share their clock."""
        deadline = time.monotonic() + SAME_CLOCK_WAIT_S
        while time.monotonic() < deadline and len(self.wrench_stamp) < len(self.arms):
            self.pump(0.01)
        self.same_clock = len(self.wrench_stamp) == len(self.arms) and all(
            abs(self.wrench_stamp[arm] - self.utime(arm)) < 1_000_000 for arm in self.arms)

    def wait_new(self, after: dict[str, int]) -> None:
        """Return once every arm has a status newer than the ``after[arm]``-th (checking the
        watchdogs while waiting)."""
        while any(self.count[arm] <= after[arm] for arm in self.arms):
            self.check()
            self.pump(0.001)

    def wait_status(self, utime: int, tolerance_us: int = STAMP_TOLERANCE_US) -> None:
        """Return once every arm's newest status (and, on the same clock, wrist reading) is
        stamped ``utime - tolerance_us`` (us) or later (checking the watchdogs)."""
        since = time.monotonic()
        while True:
            behind = [arm for arm in self.arms if self.utime(arm) < utime - tolerance_us]
            behind_readings = [arm for arm in self.arms if self.same_clock
                               and self.wrench_stamp[arm] < utime - tolerance_us]
            if not behind and not behind_readings:
                return
            self.check()
            channels = (self.layout.status_channels(behind)
                        + [self.layout.wrench_channel(arm) for arm in behind_readings])
            self.check_stalled(since, f"nothing stamped {utime} us or later on "
                                      f"{', '.join(channels)}")
            self.pump(0.001)

    def check(self) -> None:
        """``LinkLostError`` when an arm's status is older than ``LINK_TIMEOUT_S``;
        :class:`WristReadingLostError` when watching the readings and one stopped."""
        if self.layout_error is not None:
            raise LinkLostError(f"the link to the robot is lost: {self.layout_error}; the "
                                f"saved epochs are kept")
        now = time.monotonic()
        for arm in self.arms:
            age = now - self.received_at[arm]
            if age > LINK_TIMEOUT_S:
                raise LinkLostError(
                    f"the link to the robot is lost: no {self.layout.status_channel(arm)} for "
                    f"{age:.2f} s on {self.url} (the sim process or the driver stopped); the "
                    f"saved epochs are kept")
        if self.watch_wrench:
            for arm in self.arms:
                age = now - self.wrench_at[arm]
                if age > WRENCH_TIMEOUT_S and self.since_wrench[arm] >= WRENCH_TIMEOUT_STATUSES:
                    raise WristReadingLostError(
                        f"no wrist reading on {self.layout.wrench_channel(arm)} for {age:.3f} s "
                        f"while {self.layout.status_channel(arm)} still comes, on {self.url} "
                        f"(the sensor's "
                        f"driver stopped?): the arms hold their position; the saved epochs "
                        f"are kept")

    def check_stalled(self, since: float, waiting_for: str) -> None:
        """``LinkLostError`` when what was awaited since ``since`` (``time.monotonic()``),
        described by ``waiting_for``, has not come within ``LINK_TIMEOUT_S`` although messages
        still come (stamps that stopped advancing)."""
        waited = time.monotonic() - since
        if waited > LINK_TIMEOUT_S:
            raise LinkLostError(
                f"the link to the robot is lost: {waiting_for} for {waited:.2f} s on {self.url} "
                f"although messages still come (their stamps stopped advancing); the saved "
                f"epochs are kept")


def _stream(link: _Link, targets: dict[str, Any], duration_s: float) -> None:
    """Command ``targets[arm](s)`` (joint positions at ``s`` in [0, 1] of ``duration_s`` s), one
    command answering each arm's newest status (stamped with it), timed by the wall clock: the
    move's time advances by one status period per command and never runs more than
    ``MOVE_LEAD_PERIODS`` periods ahead of the wall-clock time since the first command."""
    step_us = round(STATUS_PERIOD_S * 1e6)
    lead_us = MOVE_LEAD_PERIODS * step_us
    # What came while this process was busy elsewhere (an epoch's bookkeeping and analysis
    # between its ticks and the next move take a second or more): the newest status, and no
    # watchdog taking this process's own pause for a lost link.
    link.pump(0.0)
    start = time.monotonic()
    elapsed_us = 0
    while True:
        s = min(1.0, elapsed_us / (1e6 * duration_s)) if duration_s > 0.0 else 1.0
        answered = dict(link.count)
        link.publish({arm: target(s) for arm, target in targets.items()},
                     {arm: link.utime(arm) for arm in targets})
        link.answered = answered
        if s >= 1.0:
            return
        link.wait_new(answered)
        wall_us = int((time.monotonic() - start) * 1e6)
        elapsed_us = min(elapsed_us + step_us, wall_us + lead_us)


def _minimum_jerk(start: np.ndarray, goal: np.ndarray):
    def at(s: float) -> np.ndarray:
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        return start + (goal - start) * blend
    return at


def _hold(link: _Link) -> None:
    """Hold every arm where it was last measured for ``SETTLE_S``, whatever the wrist readings
    do (the hold after a stop); a link lost meanwhile ends it quietly (the stop's own error is
    the one to report)."""
    held = {arm: (lambda s, q=link.measured(arm): q) for arm in link.arms}
    watching, link.watch_wrench = link.watch_wrench, False
    try:
        _stream(link, held, SETTLE_S)
    except LinkLostError:
        pass
    finally:
        link.watch_wrench = watching


def _return_to_start(link: _Link, plans: dict[str, ArmPlan]) -> None:
    """A minimum-jerk joint move of every arm from its measured joints to the plan's initial
    ones (at most ``RETURN_SPEED_RAD_S``, at least ``RETURN_MIN_S``), then a hold of
    ``SETTLE_S``; on a wrist reading lost meanwhile, the arms hold where they are."""
    moves, length = {}, RETURN_MIN_S
    for name, plan in plans.items():
        q = link.measured(name)
        moves[name] = _minimum_jerk(q, plan.q0)
        # The minimum-jerk profile's peak speed is 1.875 times its mean.
        length = max(length, 1.875 * float(np.max(np.abs(plan.q0 - q))) / RETURN_SPEED_RAD_S)
    try:
        _stream(link, moves, length)
        _stream(link, {name: (lambda s, q=plan.q0: q) for name, plan in plans.items()},
                SETTLE_S)
    except WristReadingLostError:
        _hold(link)
        raise


def _tare_window(link: _Link, plans: dict[str, ArmPlan], tare_s: float
                 ) -> dict[str, np.ndarray]:
    """Hold every arm at its plan's initial joints for ``tare_s`` (s, wall clock) and return
    every wrist reading ``[torque_T, force_T]`` (n x 6) that came meanwhile, by arm; a
    ``WristReadingLostError`` when an arm's came not at all."""
    link.tare_readings = {name: [] for name in plans}
    try:
        _stream(link, {name: (lambda s, q=plan.q0: q) for name, plan in plans.items()}, tare_s)
        readings = link.tare_readings
    finally:
        link.tare_readings = None
    silent = [link.layout.wrench_channel(name) for name, values in readings.items()
              if not values]
    if silent:
        raise WristReadingLostError(
            f"no wrist reading on {', '.join(silent)} for {tare_s:g} s (the tare's window): "
            f"is the sensor's driver publishing lcmt_force_torque there?")
    return {name: np.array(values) for name, values in readings.items()}


def ramp_steps(period_s: float) -> int:
    """The status periods in a controller period of ``period_s`` (s) when it is a whole number
    of at least 2 of them (the LCM loop then ramps each command over the period), else 1."""
    ratio = period_s / STATUS_PERIOD_S
    steps = round(ratio)
    return steps if steps >= 2 and abs(ratio - steps) < 1e-6 else 1


@dataclass
class _Ramp:
    """A tick's commands spread over its controller period: from ``starts`` (the commands sent
    before) to ``targets`` in equal steps, the first answering the status stamped ``tick_us``
    (us), which came at ``arrived_at``, and sent at ``published_at`` (both
    ``time.monotonic()``), ``step`` of them sent so far."""

    starts: dict[str, np.ndarray]
    targets: dict[str, np.ndarray]
    tick_us: int
    published_at: float
    arrived_at: float
    step: int = 1

    def at(self, step: int, steps: int) -> dict[str, np.ndarray]:
        """The commands of step ``step`` of ``steps`` (the targets themselves at the last)."""
        if step >= steps:
            return dict(self.targets)
        return {name: start + (self.targets[name] - start) * (step / steps)
                for name, start in self.starts.items()}


@dataclass
class _Loop:
    diagram: Diagram
    remote: RemoteStation
    arms: dict[str, ArmLoop]


def _build(scenario: Scenario, plans: dict[str, ArmPlan], lcm: DrakeLcm,
           layout: DriverLayout) -> _Loop:
    period = 1.0 / float(scenario.controller_rate_hz)
    builder = DiagramBuilder()
    remote = builder.AddSystem(RemoteStation(plans, lcm, scenario.sensor.reads_tool_weight,
                                             layout))
    samples = StationSamples(builder, remote, period, HOLD_PHASE * period)
    # The same controller Diagrams as in-process; no command filter (the robot smooths).
    arms = {name: add_arm_loop(builder, remote, samples, scenario, plan,
                               other_arm(plans, name), 1, period, HOLD_PHASE * period)
            for name, plan in plans.items()}
    diagram = builder.Build()
    return _Loop(diagram, remote, arms)


def driver_layout(scenario: Scenario, driver: str) -> DriverLayout:
    """The channels of ``scenario``'s arms behind ``driver`` drivers
    (``coupled_dmp.station.lcm.channels``); ``ValueError`` naming the value for a ``driver`` not
    in ``DRIVERS``, and for a shared driver when an arm of the station has no task (the shared
    driver's one command carries every arm's joints)."""
    layout = DriverLayout(tuple(scenario.arms), check_driver(driver))
    idle = [arm for arm in scenario.arms if arm not in scenario.task.arms]
    if layout.shared and idle:
        raise ValueError(
            f"driver 'shared' sends one command for every arm of the station, but arms "
            f"{', '.join(idle)} have no task (task.arms.<arm>): run them with driver 'per-arm'")
    return layout


def _percentile_ms(values: list[float], q: float) -> float:
    return float(np.percentile(values, q) * 1e3) if values else 0.0


@dataclass
class _EpochTiming:
    """The timing figures of one epoch (the lists in s)."""

    ticks: int = 0
    skipped: int = 0
    late: int = 0
    latencies: list[float] = field(default_factory=list)
    computes: list[float] = field(default_factory=list)

    def record(self) -> dict[str, Any]:
        return {
            "ticks": self.ticks,
            "skipped_ticks": self.skipped,
            "late_ticks": self.late,
            "latency_worst_ms": max(self.latencies, default=0.0) * 1e3,
            "latency_p99_ms": _percentile_ms(self.latencies, 99),
            "compute_mean_ms": float(np.mean(self.computes) * 1e3) if self.computes else 0.0,
            "compute_p99_ms": _percentile_ms(self.computes, 99),
            "compute_worst_ms": max(self.computes, default=0.0) * 1e3,
        }


class _RemoteLoop:
    """The :class:`~coupled_dmp.station.runs.epochs.EpochLoop` over LCM: the controllers'
    Diagram on the robot's clock, the robot reached through ``link``."""

    def __init__(self, scenario: Scenario, plans: dict[str, ArmPlan], lcm: DrakeLcm,
                 lcm_url: str, max_missed_periods: int = MAX_MISSED_PERIODS,
                 quiet: bool = True, driver: str = "per-arm") -> None:
        self.scenario, self.plans, self.lcm, self.lcm_url = scenario, plans, lcm, lcm_url
        self.max_missed_periods, self.quiet = max_missed_periods, quiet
        self.layout = driver_layout(scenario, driver)
        self.loop = _build(scenario, plans, lcm, self.layout)
        self.link = _Link(lcm, list(plans), lcm_url, self.layout)
        self.period = 1.0 / float(scenario.controller_rate_hz)
        self.duration = max(float(plan.task.motion.duration_s) for plan in plans.values()) + (
            float(scenario.task.settle_time_s))
        self.simulator = Simulator(self.loop.diagram)
        self.context = self.simulator.get_mutable_context()
        self.arms = self.loop.arms
        self._base_us = 0
        # The first tare's offset of each arm that holds an object, by arm name.
        self._held_offsets: dict[str, np.ndarray] = {}
        self._timing: dict[int, _EpochTiming] = {}
        self.ramp_steps = ramp_steps(self.period)
        # The command last sent to each arm, and the ramp of the newest tick (see _publish).
        self._sent: dict[str, np.ndarray] = {}
        self._ramp: _Ramp | None = None

    def connect(self) -> None:
        """Steps 1 and 2 of the module docstring: the first statuses, the robot's clock, the
        first readings, the start pose; ``ValueError`` or ``LinkLostError`` before anything is
        commanded."""
        link, url = self.link, self.lcm_url
        if not self.quiet:
            channels = link.status_channels(list(self.plans))
            print(f"waiting for the robot: {channels} on {url} ({self.layout.describe()})",
                  file=sys.stderr, flush=True)
        link.wait_first(FIRST_STATUS_TIMEOUT_S)
        link.wait_synced(CLOCK_SYNC_TIMEOUT_S)
        # drake-iiwa-driver aborts on a command that comes within 0.25 s of its first status.
        while time.monotonic() < link.first_status_at + FIRST_COMMAND_DELAY_S:
            link.pump(0.01)
        link.detect_clock()
        for name, plan in self.plans.items():
            gap = np.abs(link.measured(name) - plan.q0)
            if gap.max() > START_TOLERANCE_RAD:
                joint = int(np.argmax(gap))
                raise ValueError(
                    f"{name} arm: measured joint {joint + 1} is {gap[joint]:.3f} rad from the "
                    f"scenario's initial position (arms.{name}.initial_positions_rad), more "
                    f"than {START_TOLERANCE_RAD} rad: move the arm near it first; nothing was "
                    f"commanded")
        silent = [self.layout.wrench_channel(name) for name in self.plans
                  if name not in link.wrench_stamp]
        if silent:
            raise LinkLostError(
                f"no wrist reading on {', '.join(silent)} within {FIRST_COMMAND_DELAY_S:g} s of "
                f"the first status on {url}: the force coupling and the force limit need it (is "
                f"the sensor's driver publishing lcmt_force_torque there?); nothing was "
                f"commanded")
        link.watch_wrench = True

    def task_summary(self) -> dict[str, dict[str, Any]]:
        return with_demonstrations(
            {arm: {"start_m": plan.start_m.tolist(), "goal_m": plan.goal_m.tolist(),
                   "initial_positions_rad": plan.q0.tolist(),
                   "controller_rate_hz": float(self.scenario.controller_rate_hz),
                   "lcm_url": self.lcm_url, "driver": self.layout.driver,
                   "max_missed_periods": self.max_missed_periods}
             for arm, plan in self.plans.items()}, self.plans)

    def sensor_seed(self, epoch: int) -> int:
        # The noise is the robot's own (the sim side seeds it); the scenario's seed is recorded.
        return int(self.scenario.sensor.seed)

    def start_epoch(self, epoch: int, sensor_seed: int) -> None:
        """Step 3 and the start of step 4: the return move, the reset message, every state to
        its default and each controller from the measured joints (its IK and held joints at
        them, the DMP at its start, the ILC showing its current weights), the logs cleared; the
        epoch's time 0 is the newest status's stamp once all that is done."""
        link, loop, context = self.link, self.loop, self.context
        _return_to_start(link, self.plans)
        collect_at_rest()
        answered = dict(link.count)
        self.lcm.Publish(RESET_CHANNEL, b"reset")
        link.wait_new(answered)
        tare_s = float(self.scenario.task.tare_s)
        readings = None
        if tare_s > 0.0:
            readings = _tare_window(link, self.plans, tare_s)
            # The window's last hold answered the newest status: the epoch starts at the next
            # one, which no command has answered yet (else, the epoch's time 0 at a status the
            # robot already acted on, a lock-step sim would not wait for the epoch's first
            # command, and the first tick could come one status late: skipped_ticks 1).
            link.wait_new(link.answered)
        context.SetTime(0.0)
        loop.diagram.SetDefaultContext(context)
        measured = {name: link.measured(name) for name in link.arms}
        for name, arm in loop.arms.items():
            arm.controller.start_epoch(context, measured[name], other_arm(measured, name))
            if readings is not None:
                if name in self._held_offsets:
                    # An arm that holds an object keeps the offset of the run's first tare: at
                    # its later rests the object is in whatever stress the return move left it,
                    # which a tare would take for the sensor's offset.
                    offset = self._held_offsets[name]
                    arm.controller.set_wrist_offset(context, offset, measured[name])
                else:
                    offset = arm.controller.tare(context, readings[name], measured[name])
                    if self.scenario.arms[name].hold is not None:
                        self._held_offsets[name] = offset
                loop.remote.tare(name, context, offset)
            arm.log.GetMutableLog(arm.log.GetMyMutableContextFromRoot(context)).Clear()
        # The controller's time follows the robot's: its ticks run on the statuses' stamps.
        self.simulator.set_target_realtime_rate(0.0)
        self.simulator.Initialize()
        link.pump(0.0)
        self._base_us = link.utime()
        # The holds before the epoch commanded the initial joints: the first ramp starts there.
        self._sent = {name: np.asarray(plan.q0, dtype=float) for name, plan in self.plans.items()}
        self._ramp = None

    def run_epoch(self, epoch: int) -> None:
        """The epoch's ticks (step 4 of the module docstring), the safety limits checked every
        ``CHECK_S``; on a blow-up, a wrist reading lost or too many missed periods the arms hold
        their measured position for ``SETTLE_S`` before the error goes on."""
        period = self.period
        ticks = round(self.duration / period)
        check_every = max(1, round(CHECK_S / period))
        check = EpochCheck(self.arms, self.scenario.task.safety, epoch,
                           advice="; the arms hold their position")
        timing = self._timing[epoch] = _EpochTiming(ticks=ticks + 1)
        try:
            self._run_ticks(epoch, ticks, check, check_every, timing)
        except (BlowUpError, WristReadingLostError, ControllerTooSlowError):
            _hold(self.link)
            raise

    def _tick_of(self, utime: int) -> int:
        """The controller tick the robot's status stamped ``utime`` (us) belongs to: the last
        one due by then, to within half a status period."""
        tolerance_us = 0.5 * min(self.period, STATUS_PERIOD_S) * 1e6
        return math.floor((utime - self._base_us + tolerance_us) / (self.period * 1e6))

    def _run_ticks(self, epoch: int, ticks: int, check: EpochCheck, check_every: int,
                   timing: _EpochTiming) -> None:
        link, period = self.link, self.period
        period_us = period * 1e6
        missed, last, last_check, warned = 0, -1, -check_every, False
        while last < ticks:
            # The newest status of a later tick than the last one answered.
            since = time.monotonic()
            while self._tick_of(link.utime()) <= last:
                self._continue_ramp()
                link.check()
                link.check_stalled(since, f"no {self.layout.status_channel(link.arms[0])} of tick "
                                          f"{last + 1} or later (newest utime {link.utime()})")
                link.pump(0.001)
            # The other arms' statuses (and readings on the robot's clock) of that time; when a
            # newer status came meanwhile, it is the one answered.
            tick = min(ticks, self._tick_of(link.utime()))
            while True:
                link.wait_status(round(self._base_us + tick * period_us),
                                 round(0.5 * min(period, STATUS_PERIOD_S) * 1e6))
                newest = min(ticks, self._tick_of(link.utime()))
                if newest == tick:
                    break
                tick = newest
            self._finish_ramp()
            arrived = link.received_at[link.arms[0]]
            answered = {name: link.utime(name) for name in link.arms}
            started = time.monotonic()
            self._advance(tick)
            self._start_ramp({name: np.array(self.loop.remote.command(name, self.context),
                                             dtype=float) for name in link.arms}, answered)
            published = time.monotonic()
            compute, latency = published - started, published - arrived
            skipped = tick - last - 1
            late = latency > period
            timing.skipped += skipped
            timing.late += int(late)
            timing.latencies.append(latency)
            timing.computes.append(compute)
            if compute > 0.5 * period and not warned:
                warned = True
                warnings.warn(ControllerTimingWarning(
                    f"epoch {epoch}: a controller tick took {compute * 1e3:.1f} ms to compute, "
                    f"more than half the {period * 1e3:g} ms period (t = {tick * period:.3f} s); "
                    f"commands risk coming late"), stacklevel=2)
            missed += skipped + int(late)
            if missed >= self.max_missed_periods:
                raise ControllerTooSlowError(
                    f"epoch {epoch}: the controller missed {missed} periods of "
                    f"{period * 1e3:g} ms in a row (skipped or answered late) by t = "
                    f"{tick * period:.3f} s, the limit being max_missed_periods "
                    f"(--max-missed-periods) = {self.max_missed_periods}: it is too slow for "
                    f"the robot's rate (latest latency {latency * 1e3:.1f} ms, computation "
                    f"{compute * 1e3:.1f} ms); the arms hold their position; the saved epochs "
                    f"are kept")
            if not late:
                missed = 0
            last = tick
            if tick - last_check >= check_every or tick == ticks:
                last_check = tick
                check(self.context)

    def _publish(self, values: dict[str, np.ndarray], stamps: dict[str, int]) -> None:
        self.link.publish(values, stamps)
        self._sent.update(values)

    def _start_ramp(self, targets: dict[str, np.ndarray], answered: dict[str, int]) -> None:
        """Tick's commands ``targets``, answering the statuses stamped ``answered``: with
        ``ramp_steps`` n > 1 (a controller period of n status periods) the first of n equal steps
        from the command last sent to them, the rest answering the next n - 1 statuses
        (:meth:`_continue_ramp`); else the targets themselves."""
        ramp = _Ramp(dict(self._sent), targets, answered[self.link.arms[0]], 0.0,
                     self.link.received_at[self.link.arms[0]])
        self._publish(ramp.at(1, self.ramp_steps), answered)
        ramp.published_at = time.monotonic()
        self._ramp = ramp if self.ramp_steps > 1 else None

    def _continue_ramp(self) -> None:
        """The ramp's next step, once every arm's status of its time has come and a status
        period of the wall clock has passed since the step before went out: so that the steps
        act one robot cycle apart however long the tick's own computation took (answered at
        once, the step after a slow tick would act only a fraction of a cycle after it)."""
        ramp, link = self._ramp, self.link
        if ramp is None or ramp.step >= self.ramp_steps:
            return
        # A status period after the step before, but early enough in the controller period
        # not to race the next tick's status (which comes a period after the tick's).
        due = min(ramp.published_at + ramp.step * STATUS_PERIOD_S,
                  ramp.arrived_at + ramp.step * STATUS_PERIOD_S + RAMP_SLACK_S)
        if time.monotonic() < due:
            return
        due_us = ramp.tick_us + ramp.step * STATUS_PERIOD_S * 1e6
        if any(link.utime(name) < due_us - STAMP_TOLERANCE_US for name in link.arms):
            return
        ramp.step += 1
        self._publish(ramp.at(ramp.step, self.ramp_steps),
                      {name: link.utime(name) for name in link.arms})

    def _finish_ramp(self) -> None:
        """The rest of the ramp at once, when the next tick's status came before its last
        steps went out (a tick that computed for more than a status period): its target, so
        that the next ramp starts from there and takes no bigger step than its own. Stamped
        with the ramp's own tick, not the newest status (which the next tick answers)."""
        ramp = self._ramp
        if ramp is None or ramp.step >= self.ramp_steps:
            return
        ramp.step = self.ramp_steps
        self._publish(ramp.at(ramp.step, self.ramp_steps),
                      dict.fromkeys(ramp.targets, ramp.tick_us))

    def _advance(self, tick: int) -> None:
        """The controller's Simulator to the command of tick ``tick``."""
        self.simulator.AdvanceTo((tick + PUBLISH_PHASE) * self.period)

    def epoch_extras(self, epoch: int) -> dict[str, Any]:
        """The timing figures of epoch ``epoch`` for its record (see the module docstring)."""
        return self._timing[epoch].record()

    def read_object_logs(self) -> dict[str, dict[str, np.ndarray]]:
        return {}  # a robot over LCM reports no object poses

    def finish(self) -> None:
        # Back to the start, so that the next run finds the arms where it begins.
        _return_to_start(self.link, self.plans)


def run_lcm_epochs(scenario: Scenario, epochs: int, out_dir: str | Path, lcm_url: str,
                   scenario_name: str | None = None, quiet: bool = False,
                   lcm: DrakeLcm | None = None,
                   max_missed_periods: int = MAX_MISSED_PERIODS,
                   start_weights: dict[str, np.ndarray] | None = None,
                   start_record: dict[str, Any] | None = None,
                   driver: str = "per-arm",
                   analysis: EpochAnalysis | None = None) -> list[dict[str, Any]]:
    """Run ``scenario``'s task for ``epochs`` epochs against the robot on ``lcm_url`` (see the
    module docstring) through the shared runner (``coupled_dmp.station.runs.epochs``); returns
    the epoch records (as ``summary.json`` holds them, with the timing figures). ``quiet``: no
    progress bar and no line while waiting for the robot; ``max_missed_periods``: the controller
    periods in a row without a timely answer after which the run stops; ``start_weights`` and
    ``start_record``: the ILC memories' weights for epoch 1 (a skill's) and what the summary
    saves of them (``coupled_dmp.station.runs.epochs.RunOptions``); ``driver``: the robot's
    channels, one driver per arm (``"per-arm"``) or one shared by every arm (``"shared"``,
    ``coupled_dmp.station.lcm.channels``), as the robot runs them; ``analysis``: an
    experiment's figures of each epoch from its saved arrays, merged into its record as
    in-process (``coupled_dmp.experiments.registry.analysis_for``; over LCM the "true" forces
    are the wrist sensors').

    Raises:
        ValueError: a bad epoch count, ``max_missed_periods`` (an integer >= 1) or ``driver``
            (see :func:`driver_layout`), a folder that already holds results, gains or paths
            the task's checks refuse, a measured start pose far from the scenario's, statuses
            that do not fit the driver's layout; before anything is commanded.
        LinkLostError: no status at the start, a robot clock that does not sync, no wrist
            reading at the start, or the status stopped; :class:`WristReadingLostError`: a wrist
            reading stopped while the statuses came (the arms were told to hold).
        ControllerTooSlowError: ``max_missed_periods`` missed in a row (the arms were told to
            hold).
        BlowUpError: a safety limit was passed (the arms were told to hold).
    """
    check_max_missed_periods(max_missed_periods)
    driver_layout(scenario, driver)
    options = RunOptions(epochs=epochs, out_dir=Path(out_dir), quiet=quiet,
                         scenario_name=scenario_name, replays="none",
                         start_weights=start_weights, start_record=start_record,
                         analysis=analysis)
    options.check()
    out = options.out_dir
    if out.exists() and results.saved_files(out):
        raise ValueError(f"--out {str(out)!r} already holds results; an LCM run starts a new "
                         "folder (choose another --out)")

    def make_loop() -> _RemoteLoop:
        # The gain check is the in-process one: each tick answers the status it read. A robot
        # that does not wait (the real driver, free-running sim-hardware) applies the answer
        # only when it comes, its latency later (the timing figures), which that check does
        # not model.
        plans = plan_task(scenario, options.label)
        remote = _RemoteLoop(scenario, plans, DrakeLcm(lcm_url) if lcm is None else lcm,
                             lcm_url, max_missed_periods, quiet, driver)
        remote.connect()
        return remote

    return runner.run(scenario, options, make_loop)


__all__ = ["ControllerTimingWarning", "ControllerTooSlowError", "LinkLostError",
           "MAX_MISSED_PERIODS", "RemoteStation", "WristReadingLostError",
           "check_max_missed_periods", "driver_layout", "run_lcm_epochs"]
