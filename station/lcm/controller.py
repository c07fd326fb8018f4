"""The controllers and the ILC run against a robot over LCM: ``coupled-dmp run --lcm-url``.

The robot is ``coupled-dmp sim-hardware`` in another process or, with the same channels, a real
iiwa pair behind ``drake-iiwa-driver`` and a wrist sensor's own driver
(``coupled_dmp.station.lcm.robot`` lists the channels). This side sees only what a real arm
gives: the measured joints and velocities (``lcmt_iiwa_status``) and the wrist wrench
(``lcmt_force_torque``, tool frame).

:class:`RemoteStation` is a Diagram with the ports the in-process loop reads from the simulated
station (``<arm>.position_measured``, ``<arm>.state``, ``<arm>.wrench``, ``<arm>.tool_pose``,
``<arm>.true_force``; input ``<arm>.position``), made from those messages: the tool pose is the
forward kinematics of the measured joints on the arm's controller plant, the world-frame wrench
the sensor's reading turned by it. ``<arm>.true_force`` is the sensor's force (world): a real
robot has no other, so the "true" figures of an LCM run are the sensor's. Each arm runs the same
controller Diagram as in-process (``coupled_dmp.station.loop.arm_controller``: DMP, coupling, ILC,
differential IK on the measured joints and the tool-frame reading, sampled just before each
tick); its joint command is published at the controller rate. The sim side's moving average
takes the place of the in-process command filter.

:func:`run_lcm_epochs` runs the epochs, paced at real time:

1. wait for every arm's first status, and ``FIRST_COMMAND_DELAY_S`` more (a command within 0.25 s
   of the first status makes the real driver abort);
2. refuse to start (``ValueError``) if a measured start pose is more than ``START_TOLERANCE_RAD``
   from the scenario's initial joints, and (``LinkLostError``) if an arm's wrist reading has not
   come by then, before anything is commanded;
3. before each epoch, bring the arms to the initial joints by a minimum-jerk joint move from the
   measured ones (at most ``RETURN_SPEED_RAD_S`` on any joint, at least ``RETURN_MIN_S``), hold
   ``SETTLE_S``, then send the reset message (the sim side puts the free objects back);
4. start the IK and the tool-pose holds from the measured joints, run the epoch; the shared
   runner (``coupled_dmp.station.runs.epochs``) updates the ILC and saves the epoch as for an
   in-process run (``epoch_NNN.npz``, ``ilc_memory.npz``, ``summary.json``). The controller's
   clock follows the robot's: its tick ``k`` runs once the status stamped ``k`` periods after
   the epoch's start has arrived (and the wrist reading of that time, when the readings carry
   the robot's clock, as the simulated robot's do), and its command answers that status (the
   sim side waits for it, as the real driver's exchange is in lock-step).

Safety: the in-process run's blow-up check (:class:`~coupled_dmp.station.runs.epochs.EpochCheck`:
a non-finite signal, a wrist force beyond ``task.safety.max_force_n``, a joint too far from its
command, the differential IK lost) makes the arms hold their measured position (commanded for
``SETTLE_S``) and stops the run with :class:`~coupled_dmp.station.runs.epochs.BlowUpError`; a
status that stops coming for ``LINK_TIMEOUT_S`` stops it with :class:`LinkLostError`. Saved
epochs are kept in both cases.
Units: m, rad, s, N; frames: world unless named.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from drake import lcmt_force_torque, lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import IiwaCommandSender, IiwaStatusReceiver
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem
from pydrake.systems.primitives import Demultiplexer, Multiplexer

from coupled_dmp.station.lcm.robot import (
    RESET_CHANNEL,
    STAMP_TOLERANCE_US,
    arm_channels,
    command_bytes,
    publish,
    receive,
    subscribe,
)
from coupled_dmp.station.loop.arm_controller import ToolPose, WorldWrench
from coupled_dmp.station.loop.control_loop import (
    ArmLoop,
    StationSamples,
    add_arm_loop,
    other_arm,
)
from coupled_dmp.station.loop.task import ArmPlan, plan_task
from coupled_dmp.station.runs import epochs as runner
from coupled_dmp.station.runs import results
from coupled_dmp.station.runs.epochs import BlowUpError, EpochCheck, RunOptions
from coupled_dmp.station.scenario import Scenario

#: Largest difference between a measured start joint and the scenario's (rad) before a run.
START_TOLERANCE_RAD = 0.1
#: Fastest joint speed of the return move between epochs (rad/s), and its shortest duration (s).
RETURN_SPEED_RAD_S = 0.3
RETURN_MIN_S = 1.0
#: Hold after the return move and after a stop (s).
SETTLE_S = 0.5
#: A status older than this (s of wall time) means the link is lost.
LINK_TIMEOUT_S = 0.5
#: How long to wait for the first status (s), and how long after it the first command may go.
FIRST_STATUS_TIMEOUT_S = 10.0
FIRST_COMMAND_DELAY_S = 0.5
#: How long after the first statuses to wait for the first wrist readings (s).
SAME_CLOCK_WAIT_S = 0.2
#: The safety limits are checked every this long (s) of an epoch.
CHECK_S = 0.05
#: The holds sample the remote station this fraction of a controller period after the previous
#: tick, i.e. just before the next one (so a tick uses the newest status); the command of a tick
#: is published ``PUBLISH_PHASE`` of a period after it.
HOLD_PHASE = 0.98
PUBLISH_PHASE = 0.5
NUM_JOINTS = 7


class LinkLostError(RuntimeError):
    """The robot's status stopped coming (the sim process or the driver went away)."""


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


class _RobotTime(LeafSystem):
    """``time`` (s): the robot's time of the epoch's first status plus the controller's time
    (its parameter ``start_s`` set at each epoch's start), the stamp of each command."""

    def __init__(self) -> None:
        super().__init__()
        self._start = self.DeclareNumericParameter(BasicVector([0.0]))
        self.DeclareVectorOutputPort("time", 1, self._calc)

    def set_start(self, context: Context, start_s: float) -> None:
        context.get_mutable_numeric_parameter(self._start).SetAtIndex(0, start_s)

    def _calc(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_numeric_parameter(self._start).GetAtIndex(0)
                          + context.get_time())


class RemoteStation(Diagram):
    """A Diagram named "station" with the simulated station's controller-facing ports, made from
    the robot's LCM messages (see the module docstring), for the arms of ``plans`` (each gives
    its arm's controller plant and tool frame); commands go out every ``period_s`` (s)."""

    def __init__(self, plans: dict[str, ArmPlan], lcm: DrakeLcm, period_s: float) -> None:
        super().__init__()
        builder = DiagramBuilder()
        interface = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
        self.stamp = builder.AddNamedSystem("stamp", _RobotTime())
        # Each arm's status receiver (measured joints, velocities, torques) and forward
        # kinematics.
        for arm_name, plan in plans.items():
            channels = arm_channels(arm_name)
            receiver = receive(builder, arm_name, "status", channels.status, lcmt_iiwa_status,
                               IiwaStatusReceiver(NUM_JOINTS), interface)
            state = builder.AddNamedSystem(f"{arm_name}.state", Multiplexer([NUM_JOINTS] * 2))
            builder.Connect(receiver.GetOutputPort("position_measured"), state.get_input_port(0))
            builder.Connect(receiver.GetOutputPort("velocity_estimated"), state.get_input_port(1))
            builder.ExportOutput(state.get_output_port(0), f"{arm_name}.state")
            builder.ExportOutput(receiver.GetOutputPort("position_measured"),
                                 f"{arm_name}.position_measured")
            pose = builder.AddNamedSystem(f"{arm_name}.tool_pose",
                                          ToolPose(plan.controller_plant, plan.tool_frame))
            builder.Connect(receiver.GetOutputPort("position_measured"), pose.get_input_port())
            builder.ExportOutput(pose.GetOutputPort("tool_pose"), f"{arm_name}.tool_pose")
            # lcmt_force_torque is made in Python on the sim side (and by a sensor's driver
            # in general): the Python serializer.
            wrench_message = subscribe(builder, f"{arm_name}.wrench_subscriber", channels.wrench,
                                       lcmt_force_torque, interface, use_cpp_serializer=False)
            reading = builder.AddNamedSystem(f"{arm_name}.reading", _ToolFrameReading())
            builder.Connect(wrench_message, reading.get_input_port())
            wrench = builder.AddNamedSystem(f"{arm_name}.wrench", WorldWrench())
            builder.Connect(reading.get_output_port(), wrench.GetInputPort("wrench_tool"))
            builder.Connect(pose.GetOutputPort("tool_pose"), wrench.GetInputPort("tool_pose"))
            builder.ExportOutput(wrench.GetOutputPort("wrench"), f"{arm_name}.wrench")
            # The "true" force of an LCM run is the sensor's, in world: force_W of the wrench.
            parts = builder.AddNamedSystem(f"{arm_name}.wrench_parts", Demultiplexer([3, 3, 6]))
            builder.Connect(wrench.GetOutputPort("wrench"), parts.get_input_port())
            builder.ExportOutput(parts.get_output_port(1), f"{arm_name}.true_force")
            sender = builder.AddNamedSystem(f"{arm_name}.command_sender",
                                            IiwaCommandSender(NUM_JOINTS))
            builder.ExportInput(sender.GetInputPort("position"), f"{arm_name}.position")
            # Each command is stamped with the robot's time of the status it answers.
            builder.Connect(self.stamp.get_output_port(), sender.GetInputPort("time"))
            # Half a period after each tick: the IK's output of that tick (a publish at the
            # tick itself would send the state before the tick's update, one period old).
            publish(builder, f"{arm_name}.command_publisher", sender.get_output_port(),
                    channels.command, lcmt_iiwa_command, interface, use_cpp_serializer=True,
                    period_s=period_s, offset_s=PUBLISH_PHASE * period_s)
        builder.BuildInto(self)
        self.set_name("station")


@dataclass
class _Link:
    """The newest status of every arm, and the time stamp of its newest wrist reading, from
    Python subscriptions beside the Diagram's.

    ``same_clock``: whether the wrist readings are stamped on the robot's clock (the simulated
    robot stamps both with its simulated time; a real sensor's driver has a clock of its own).
    If so, a tick waits for the reading of its status's time too, so that it never reads the
    previous one (the two messages of a period arrive microseconds apart)."""

    lcm: DrakeLcm
    arms: list[str]
    latest: dict[str, Any] = field(default_factory=dict)
    received_at: dict[str, float] = field(default_factory=dict)
    wrench_stamp: dict[str, int] = field(default_factory=dict)
    same_clock: bool = False
    subscriptions: list[Any] = field(default_factory=list)

    def __post_init__(self) -> None:
        for arm in self.arms:
            def on_status(data: bytes, arm: str = arm) -> None:
                self.latest[arm] = lcmt_iiwa_status.decode(data)
                self.received_at[arm] = time.monotonic()

            def on_wrench(data: bytes, arm: str = arm) -> None:
                self.wrench_stamp[arm] = int(lcmt_force_torque.decode(data).timestamp)
            channels = arm_channels(arm)
            self.subscriptions.append(self.lcm.Subscribe(channels.status, on_status))
            self.subscriptions.append(self.lcm.Subscribe(channels.wrench, on_wrench))

    def pump(self, timeout_s: float = 0.0) -> None:
        self.lcm.HandleSubscriptions(int(timeout_s * 1000))

    def measured(self, arm: str) -> np.ndarray:
        return np.asarray(self.latest[arm].joint_position_measured, dtype=float)

    def wait_first(self, timeout_s: float, url: str) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and len(self.latest) < len(self.arms):
            self.pump(0.05)
        missing = [arm for arm in self.arms if arm not in self.latest]
        if missing:
            raise LinkLostError(
                f"no status on {', '.join(arm_channels(a).status for a in missing)} within "
                f"{timeout_s:g} s on {url}: is `coupled-dmp sim-hardware` (or the driver) "
                f"running on that bus?")
        # Readings within a second of the statuses share their clock.
        deadline = time.monotonic() + SAME_CLOCK_WAIT_S
        while time.monotonic() < deadline and len(self.wrench_stamp) < len(self.arms):
            self.pump(0.01)
        self.same_clock = len(self.wrench_stamp) == len(self.arms) and all(
            abs(self.wrench_stamp[arm] - int(self.latest[arm].utime)) < 1_000_000
            for arm in self.arms)

    def wait_next(self, url: str) -> None:
        """Return as soon as a new status of the first arm arrives (``LinkLostError`` after
        ``LINK_TIMEOUT_S``)."""
        arm = self.arms[0]
        before = self.received_at.get(arm)
        deadline = time.monotonic() + LINK_TIMEOUT_S
        while self.received_at.get(arm) == before:
            if time.monotonic() > deadline:
                self.check(url)
            self.pump(0.001)

    def utime(self) -> int:
        """The robot's time stamp (us) of the first arm's newest status."""
        return int(self.latest[self.arms[0]].utime)

    def wait_status(self, utime: int, url: str) -> None:
        """Return once every arm's newest status (and, on the same clock, wrist reading) is
        stamped ``utime`` (us) or later (``LinkLostError`` when none comes for
        ``LINK_TIMEOUT_S``)."""
        deadline = time.monotonic() + LINK_TIMEOUT_S
        while any(int(self.latest[arm].utime) < utime - STAMP_TOLERANCE_US
                  or (self.same_clock and self.wrench_stamp[arm] < utime - STAMP_TOLERANCE_US)
                  for arm in self.arms):
            if time.monotonic() > deadline:
                self.check(url)
                deadline = time.monotonic() + LINK_TIMEOUT_S
            self.pump(0.001)

    def check(self, url: str) -> None:
        now = time.monotonic()
        for arm in self.arms:
            age = now - self.received_at[arm]
            if age > LINK_TIMEOUT_S:
                raise LinkLostError(
                    f"the link to the robot is lost: no {arm_channels(arm).status} for "
                    f"{age:.2f} s on {url} (the sim process or the driver stopped); the saved "
                    f"epochs are kept")


def _stream(link: _Link, targets: dict[str, Any], duration_s: float, period_s: float,
            url: str) -> None:
    """Command ``targets[arm](s)`` (joint positions at ``s`` in [0, 1] of ``duration_s``), one
    command answering each status (stamped with it), on the robot's clock; ``period_s`` is the
    controller period the statuses are awaited at."""
    start = link.utime()
    step = round(period_s * 1e6)
    stamp = start
    while True:
        s = min(1.0, (stamp - start) / (1e6 * duration_s)) if duration_s > 0.0 else 1.0
        for arm, target in targets.items():
            link.lcm.Publish(arm_channels(arm).command, command_bytes(target(s), stamp))
        if s >= 1.0:
            return
        stamp += step
        link.wait_status(stamp, url)


def _minimum_jerk(start: np.ndarray, goal: np.ndarray):
    def at(s: float) -> np.ndarray:
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        return start + (goal - start) * blend
    return at


def _hold(link: _Link, period_s: float, url: str) -> None:
    """Hold every arm where it was last measured for ``SETTLE_S``."""
    held = {arm: (lambda s, q=link.measured(arm): q) for arm in link.arms}
    _stream(link, held, SETTLE_S, period_s, url)


def _return_to_start(link: _Link, plans: dict[str, ArmPlan], period_s: float, url: str) -> None:
    """A minimum-jerk joint move of every arm from its measured joints to the plan's initial
    ones (at most ``RETURN_SPEED_RAD_S``, at least ``RETURN_MIN_S``), then a hold of
    ``SETTLE_S``."""
    moves, length = {}, RETURN_MIN_S
    for name, plan in plans.items():
        q = link.measured(name)
        moves[name] = _minimum_jerk(q, plan.q0)
        # The minimum-jerk profile's peak speed is 1.875 times its mean.
        length = max(length, 1.875 * float(np.max(np.abs(plan.q0 - q))) / RETURN_SPEED_RAD_S)
    _stream(link, moves, length, period_s, url)
    _stream(link, {name: (lambda s, q=plan.q0: q) for name, plan in plans.items()}, SETTLE_S,
            period_s, url)


@dataclass
class _Loop:
    diagram: Diagram
    remote: RemoteStation
    arms: dict[str, ArmLoop]


def _build(scenario: Scenario, plans: dict[str, ArmPlan], lcm: DrakeLcm) -> _Loop:
    period = 1.0 / float(scenario.controller_rate_hz)
    builder = DiagramBuilder()
    remote = builder.AddSystem(RemoteStation(plans, lcm, period))
    samples = StationSamples(builder, remote, period, HOLD_PHASE * period)
    # The same controller Diagrams as in-process; no command filter (the robot smooths).
    arms = {name: add_arm_loop(builder, remote, samples, scenario, plan,
                               other_arm(plans, name), 1, period, HOLD_PHASE * period)
            for name, plan in plans.items()}
    diagram = builder.Build()
    return _Loop(diagram, remote, arms)


class _RemoteLoop:
    """The :class:`~coupled_dmp.station.runs.epochs.EpochLoop` over LCM: the controllers'
    Diagram paced by the robot's status (its clock), the robot reached through ``link``."""

    def __init__(self, scenario: Scenario, plans: dict[str, ArmPlan], lcm: DrakeLcm,
                 lcm_url: str) -> None:
        self.scenario, self.plans, self.lcm, self.lcm_url = scenario, plans, lcm, lcm_url
        self.loop = _build(scenario, plans, lcm)
        self.link = _Link(lcm, list(plans))
        self.period = 1.0 / float(scenario.controller_rate_hz)
        self.duration = max(float(plan.task.motion.duration_s) for plan in plans.values()) + (
            float(scenario.task.settle_time_s))
        self.simulator = Simulator(self.loop.diagram)
        self.context = self.simulator.get_mutable_context()
        self.arms = self.loop.arms
        self._base_us = 0

    def connect(self) -> None:
        """Steps 1 and 2 of the module docstring: the first statuses and readings, the start
        pose; ``ValueError`` or ``LinkLostError`` before anything is commanded."""
        link, url = self.link, self.lcm_url
        link.wait_first(FIRST_STATUS_TIMEOUT_S, url)
        # drake-iiwa-driver aborts on a command that comes within 0.25 s of its first status.
        quiet_until = time.monotonic() + FIRST_COMMAND_DELAY_S
        while time.monotonic() < quiet_until:
            link.pump(0.01)
        for name, plan in self.plans.items():
            gap = np.abs(link.measured(name) - plan.q0)
            if gap.max() > START_TOLERANCE_RAD:
                joint = int(np.argmax(gap))
                raise ValueError(
                    f"{name} arm: measured joint {joint + 1} is {gap[joint]:.3f} rad from the "
                    f"scenario's initial position (arms.{name}.initial_positions_rad), more "
                    f"than {START_TOLERANCE_RAD} rad: move the arm near it first; nothing was "
                    f"commanded")
        silent = [arm_channels(name).wrench for name in self.plans
                  if name not in link.wrench_stamp]
        if silent:
            raise LinkLostError(
                f"no wrist reading on {', '.join(silent)} within {FIRST_COMMAND_DELAY_S:g} s of "
                f"the first status on {url}: the force coupling and the force limit need it (is "
                f"the sensor's driver publishing lcmt_force_torque there?); nothing was "
                f"commanded")

    def task_summary(self) -> dict[str, dict[str, Any]]:
        return {arm: {"start_m": plan.start_m.tolist(), "goal_m": plan.goal_m.tolist(),
                      "initial_positions_rad": plan.q0.tolist(),
                      "controller_rate_hz": float(self.scenario.controller_rate_hz),
                      "lcm_url": self.lcm_url}
                for arm, plan in self.plans.items()}

    def sensor_seed(self, epoch: int) -> int:
        # The noise is the robot's own (the sim side seeds it); the scenario's seed is recorded.
        return int(self.scenario.sensor.seed)

    def start_epoch(self, epoch: int, sensor_seed: int) -> None:
        """Step 3 and the start of step 4: the return move, the reset message, every state to
        its default and each controller from the measured joints (its IK and held joints at
        them, the DMP at its start, the ILC showing its current weights), the logs cleared."""
        link, loop, context = self.link, self.loop, self.context
        _return_to_start(link, self.plans, self.period, self.lcm_url)
        self.lcm.Publish(RESET_CHANNEL, b"reset")
        link.pump(0.0)
        link.wait_next(self.lcm_url)
        self._base_us = link.utime()
        context.SetTime(0.0)
        loop.diagram.SetDefaultContext(context)
        measured = {name: link.measured(name) for name in link.arms}
        for name, arm in loop.arms.items():
            arm.controller.start_epoch(context, measured[name], other_arm(measured, name))
            arm.log.GetMutableLog(arm.log.GetMyMutableContextFromRoot(context)).Clear()
        loop.remote.stamp.set_start(loop.remote.stamp.GetMyMutableContextFromRoot(context),
                                    self._base_us * 1e-6)
        # The controller's time follows the robot's: tick k runs once the status of k periods
        # after the epoch's start has come (the robot paces the run at real time).
        self.simulator.set_target_realtime_rate(0.0)
        self.simulator.Initialize()

    def run_epoch(self, epoch: int) -> None:
        """The epoch's ticks, the safety limits checked every ``CHECK_S``; on a blow-up the
        arms hold their measured position for ``SETTLE_S`` before ``BlowUpError`` goes on."""
        period = self.period
        ticks = round(self.duration / period)
        check_every = max(1, round(CHECK_S / period))
        check = EpochCheck(self.arms, self.scenario.task.safety, epoch,
                           advice="; the arms hold their position")
        try:
            for tick in range(ticks + 1):
                # Tick k, run once the robot's status of k periods in has come, ends with its
                # command sent half a period later.
                self.link.wait_status(self._base_us + round(tick * period * 1e6), self.lcm_url)
                self.simulator.AdvanceTo((tick + PUBLISH_PHASE) * period)
                if tick % check_every == 0 or tick == ticks:
                    check(self.context)
        except BlowUpError:
            _hold(self.link, period, self.lcm_url)
            raise

    def read_object_logs(self) -> dict[str, dict[str, np.ndarray]]:
        return {}  # a robot over LCM reports no object poses

    def finish(self) -> None:
        # Back to the start, so that the next run finds the arms where it begins.
        _return_to_start(self.link, self.plans, self.period, self.lcm_url)


def run_lcm_epochs(scenario: Scenario, epochs: int, out_dir: str | Path, lcm_url: str,
                   scenario_name: str | None = None, quiet: bool = False,
                   lcm: DrakeLcm | None = None) -> list[dict[str, Any]]:
    """Run ``scenario``'s task for ``epochs`` epochs against the robot on ``lcm_url`` (see the
    module docstring) through the shared runner (``coupled_dmp.station.runs.epochs``); returns
    the epoch records (as ``summary.json`` holds them). ``quiet``: no progress bar.

    Raises:
        ValueError: a bad epoch count, a folder that already holds results, gains or paths the
            task's checks refuse, a measured start pose far from the scenario's; before anything
            is commanded.
        LinkLostError: no status at the start, or the status stopped.
        BlowUpError: a safety limit was passed (the arms were told to hold).
    """
    options = RunOptions(epochs=epochs, out_dir=Path(out_dir), quiet=quiet,
                         scenario_name=scenario_name, replays="none")
    options.check()
    out = options.out_dir
    if out.exists() and results.saved_files(out):
        raise ValueError(f"--out {str(out)!r} already holds results; an LCM run starts a new "
                         "folder (choose another --out)")

    def make_loop() -> _RemoteLoop:
        # The controller answers each status with the command computed from it (the ticks
        # follow the robot's status), so the force is no older than in-process: the same gain
        # check.
        plans = plan_task(scenario, options.label)
        remote = _RemoteLoop(scenario, plans, DrakeLcm(lcm_url) if lcm is None else lcm,
                             lcm_url)
        remote.connect()
        return remote

    return runner.run(scenario, options, make_loop)


__all__ = ["LinkLostError", "RemoteStation", "run_lcm_epochs"]
