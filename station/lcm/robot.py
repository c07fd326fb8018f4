"""The simulated station as a robot behind Drake's iiwa driver interface, over LCM.

What a controller process sees of it is what it would see of a real iiwa pair run by
``drake-iiwa-driver`` with one command/status channel pair per arm, plus a wrist force/torque
sensor publishing ``lcmt_force_torque``; or, with ``driver="shared"``, of one driver run for
both arms (``kuka_driver --num_robots 2``): one command and one status of 14 joints on
``IIWA_COMMAND`` and ``IIWA_STATUS``, the scenario's first arm at joints 1-7, otherwise the same
(``coupled_dmp.station.lcm.channels``). Both arms then take each command at the same plant step.

- per arm ``<ARM>`` (the arm's name in upper case), on the one LCM bus given:
  - ``IIWA_COMMAND_<ARM>`` (``lcmt_iiwa_command``, in): joint positions (rad), decoded by Drake's
    ``IiwaCommandReceiver``. Until the first command arrives the arm holds the position it was
    measured at when the simulation started, as the driver does.
  - ``IIWA_STATUS_<ARM>`` (``lcmt_iiwa_status``, out, every ``STATUS_PERIOD_S``): the station's
    driver-named outputs (its ``SimIiwaDriver``'s) through Drake's ``IiwaStatusSender``: position
    commanded and measured, velocity estimated, torque commanded and measured (the same: the
    simulated motors deliver what is asked; Drake's sign of ``torque_measured`` is the opposite
    of the real iiwa's, Drake issue #13374) and torque external (N m). ``utime``: the simulated
    time (us), from 0.
  - ``WRIST_FT_<ARM>`` (``lcmt_force_torque``, out, every ``STATUS_PERIOD_S``): the wrist sensor's
    reading, the environment's wrench on the tool about its ``tool_tip``, expressed in the
    ``tool_tip`` frame T, as a real sensor reports in its own frame (N, N m; ``timestamp`` in us
    of simulated time, the status's clock).
- ``COUPLED_DMP_RESET`` (any payload, in): at the end of the status period it arrives in, what
  ``reset`` says (a controller sends it before each epoch, with its arms back at their start):
  - ``"objects"`` (the default): the free objects (boxes and bars no arm holds by a weld) back at
    the scenario's poses, at rest. The arms are not moved: a controller brings them back itself,
    as on a real robot. An object held by both arms stays in whatever stress the return move left
    it in, as it would on a real pair.
  - ``"station"``: the whole station back at the scenario's initial state, as the in-process
    harness starts every epoch: the arms at their initial joints at rest, the joint servos'
    integrals at zero, every object (a held bar too) at its pose, the wrist sensors' noise
    seeded as the in-process epoch of the same number (``sensor.seed`` + resets - 1). Like an
    operator re-seating a held bar between trials; a real robot offers nothing of the kind. Only
    when every arm is within ``RESET_TOLERANCE_RAD`` of its initial joints (a controller's return
    move puts it there); otherwise the objects alone, with a line on stderr.

:func:`run_sim_hardware` runs it in one of two modes:

- free-running (the default), as the real driver runs: the plant advances at the wall clock's
  pace (``realtime_rate``, 1 by default), a status and a wrist reading go out every
  ``STATUS_PERIOD_S`` whether or not a controller answers, and every plant step uses the newest
  command received by then (Drake's ``LcmInterfaceSystem`` hands the subscribers what has come
  before each step; the last command is held when none came). A late controller is simply late.
  A machine too slow to keep the pace runs as fast as it can, and a period it fell behind in is
  not made up later (the pacing starts again from there: no burst of statuses faster than real
  time); the achieved real-time factor is reported on exit (:class:`LcmStation`). Python's
  garbage is collected before the first status and at every reset message, and the rest frozen
  (``coupled_dmp.station.lcm.pauses.collect_at_rest``), so that a full pass of the collector in
  a status period scans only what was made since (about 1 ms).
- lock-step (``lock_step=True``, ``coupled-dmp sim-hardware --lock-step``), for deterministic
  tests only, not how a robot behaves: while a controller is commanding, after each status
  stamped ``t`` the station waits (up to ``ANSWER_TIMEOUT_S`` of wall time) until every arm's
  newest command is stamped ``t`` or later (``utime``: ``coupled-dmp run --lcm-url`` stamps each
  command with the status it answers), so that the answer to the status of ``t`` acts from the
  first plant step after ``t`` whatever the two processes' timing.

Commands arrive every 5 ms as steps; each arm's command passes through the same moving average
over one status period (:func:`coupled_dmp.station.loop.control_loop.add_command_filter`) that the
in-process loop applies over one controller period, so that the joint servo sees the same kind of
command as in the in-process runs.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from drake import lcmt_force_torque, lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import IiwaCommandReceiver, IiwaStatusSender
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import Demultiplexer, Multiplexer

from coupled_dmp.controllers.wrench import FORCE_T, TORQUE_T
from coupled_dmp.station.lcm.channels import (
    NUM_JOINTS,
    RESET_CHANNEL,
    SHARED_COMMAND_CHANNEL,
    SHARED_STATUS_CHANNEL,
    ArmChannels,
    DriverLayout,
    arm_channels,
    check_driver,
)
from coupled_dmp.station.lcm.pauses import collect_at_rest
from coupled_dmp.station.loop.control_loop import CommandFilter, add_command_filter
from coupled_dmp.station.scenario import Scenario
from coupled_dmp.station.world.station import (
    StationParts,
    make_station_parts,
    place_objects,
    set_initial_state,
)

#: Period of the status and wrench messages (s): the ``IiwaDriver`` default ``lcm_status_period``
#: and the real driver's 200 Hz.
STATUS_PERIOD_S = 0.005
#: Lock-step mode: wait for answers while a controller was heard within this long (s of wall
#: time), at most ``ANSWER_TIMEOUT_S`` (s of wall time) for each answer.
COMMANDED_WINDOW_S = 0.5
ANSWER_TIMEOUT_S = 0.25
#: Stamps within this many microseconds count as the same time.
STAMP_TOLERANCE_US = 500
#: What a reset message puts back (``run_sim_hardware``'s ``reset``; see the module docstring).
RESETS = ("objects", "station")
#: A ``reset="station"`` moves the arms to their initial joints only from this near (rad, each
#: joint): the controller's own start check (``controller.START_TOLERANCE_RAD``) allows as much.
RESET_TOLERANCE_RAD = 0.1


def command_bytes(q: np.ndarray, utime: int) -> bytes:
    """An encoded ``lcmt_iiwa_command`` of joint positions ``q`` (rad) stamped ``utime`` (us),
    no torques."""
    message = lcmt_iiwa_command()
    message.utime = int(utime)
    message.num_joints = len(q)
    message.joint_position = [float(v) for v in q]
    message.num_torques = 0
    message.joint_torque = []
    return message.encode()


def wrench_message(wrench: np.ndarray, time_s: float) -> lcmt_force_torque:
    """The ``lcmt_force_torque`` of the station's 12-vector ``<arm>.wrench`` ``wrench``: the force
    and torque in the tool frame T (N, N m), ``timestamp`` ``time_s`` (s) in us."""
    message = lcmt_force_torque()
    message.timestamp = int(round(time_s * 1e6))
    message.fx, message.fy, message.fz = (float(v) for v in wrench[FORCE_T])
    message.tx, message.ty, message.tz = (float(v) for v in wrench[TORQUE_T])
    return message


class WrenchPublisher(LeafSystem):
    """Publishes its input ``wrench`` (the station's 12-vector ``<arm>.wrench``) as an
    ``lcmt_force_torque`` (:func:`wrench_message`, stamped with the context time) on ``channel``
    of ``lcm`` every ``period_s`` (s) from time 0, as Drake's ``LcmPublisherSystem`` would.

    :meth:`silence` stops the messages for good (fault injection: a wrist sensor whose driver
    stopped while the robot's status still comes)."""

    def __init__(self, lcm: DrakeLcm, channel: str, period_s: float = STATUS_PERIOD_S) -> None:
        super().__init__()
        self._lcm, self._channel = lcm, channel
        self.silenced = False
        self._wrench = self.DeclareVectorInputPort("wrench", 12)
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._publish)

    def silence(self) -> None:
        """Publish nothing from now on."""
        self.silenced = True

    def _publish(self, context: Context) -> None:
        if not self.silenced:
            message = wrench_message(self._wrench.Eval(context), context.get_time())
            self._lcm.Publish(self._channel, message.encode())


@dataclass
class LcmStation:
    """The station behind its LCM interface (built by :func:`build_lcm_station`)."""

    diagram: Diagram
    station: StationParts
    scenario: Scenario
    command_filters: dict[str, CommandFilter] = field(default_factory=dict)
    wrench_publishers: dict[str, WrenchPublisher] = field(default_factory=dict)
    #: The channels of its arms (``coupled_dmp.station.lcm.channels``).
    layout: DriverLayout | None = None
    resets: int = 0
    #: Filled in by :func:`run_sim_hardware` when it returns: simulated and wall time (s) of the
    #: run, whether it was stopped by an interrupt, and whether it ran in lock-step.
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    interrupted: bool = False
    lock_step: bool = False

    @property
    def realtime_factor(self) -> float:
        """Simulated over wall time of the run (1: real time; NaN before it ran)."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0.0 else math.nan

    def set_initial_state(self, context: Context, sensor_seed: int | None = None) -> None:
        """The scenario's initial state (``station.set_initial_state``, the noise seeded
        ``sensor_seed``, default ``sensor.seed``), each arm's command filter at rest at its
        initial joints."""
        set_initial_state(self.station.diagram, context, self.scenario, sensor_seed)
        for arm_name, command_filter in self.command_filters.items():
            q0 = np.asarray(self.scenario.arms[arm_name].initial_positions_rad, dtype=float)
            command_filter.set_initial_value(context, q0)

    def reset_objects(self, context: Context) -> None:
        """The free objects back at the scenario's poses, at rest; the arms as they are."""
        plant = self.station.plant
        place_objects(self.station, plant.GetMyMutableContextFromRoot(context), self.scenario)
        self.resets += 1

    def reset_station(self, context: Context) -> bool:
        """The whole station at the scenario's initial state (``reset="station"`` of the module
        docstring), the sensors' noise seeded ``sensor.seed`` + the resets before this one.
        Only when every arm's measured joints are within ``RESET_TOLERANCE_RAD`` of its initial
        ones; else :meth:`reset_objects`. Returns whether the station was reset."""
        plant = self.station.plant
        plant_context = plant.GetMyContextFromRoot(context)
        for arm_name, arm in self.scenario.arms.items():
            instance = self.station.arms[arm_name].model_instance
            gap = np.abs(plant.GetPositions(plant_context, instance)
                         - np.asarray(arm.initial_positions_rad, dtype=float))
            if gap.max() > RESET_TOLERANCE_RAD:
                joint = int(np.argmax(gap))
                print(f"sim-hardware: reset of the objects only: the {arm_name} arm's joint "
                      f"{joint + 1} is {gap[joint]:.3f} rad from its initial position, more "
                      f"than {RESET_TOLERANCE_RAD} rad", file=sys.stderr, flush=True)
                self.reset_objects(context)
                return False
        self.set_initial_state(context, int(self.scenario.sensor.seed) + self.resets)
        self.resets += 1
        return True


def publish(builder: DiagramBuilder, name: str, source: OutputPort, channel: str, lcm_type,
            interface: LcmInterfaceSystem, use_cpp_serializer: bool,
            period_s: float = STATUS_PERIOD_S, offset_s: float = 0.0) -> None:
    """Publish ``source`` on ``channel`` every ``period_s`` (s) from ``offset_s`` (s) through a
    publisher named ``name``; Drake's C++ message values need ``use_cpp_serializer``, Python
    ones not."""
    publisher = builder.AddNamedSystem(name, LcmPublisherSystem.Make(
        channel=channel, lcm_type=lcm_type, lcm=interface, publish_period=period_s,
        publish_offset=offset_s, use_cpp_serializer=use_cpp_serializer))
    builder.Connect(source, publisher.get_input_port())


def subscribe(builder: DiagramBuilder, name: str, channel: str, lcm_type,
              interface: LcmInterfaceSystem, use_cpp_serializer: bool) -> OutputPort:
    """The newest message on ``channel`` (a subscriber named ``name``); its output port."""
    subscriber = builder.AddNamedSystem(name, LcmSubscriberSystem.Make(
        channel=channel, lcm_type=lcm_type, lcm=interface,
        use_cpp_serializer=use_cpp_serializer))
    return subscriber.get_output_port()


def receive(builder: DiagramBuilder, arm_name: str, kind: str, channel: str, lcm_type,
            decoder: LeafSystem, interface: LcmInterfaceSystem) -> LeafSystem:
    """Drake's iiwa message on ``channel`` (C++ serializer) into ``decoder`` (an
    ``IiwaCommandReceiver`` or ``IiwaStatusReceiver``), named ``<arm>.<kind>_subscriber`` and
    ``<arm>.<kind>_receiver``; returns the decoder."""
    message = subscribe(builder, f"{arm_name}.{kind}_subscriber", channel, lcm_type, interface,
                        use_cpp_serializer=True)
    builder.AddNamedSystem(f"{arm_name}.{kind}_receiver", decoder)
    builder.Connect(message, decoder.get_input_port(0))
    return decoder


def build_lcm_station(scenario: Scenario, lcm: DrakeLcm, meshcat=None,
                      driver: str = "per-arm") -> LcmStation:
    """The station of ``scenario`` with every arm's driver interface on ``lcm`` (see the module
    docstring), its commands and statuses laid out as ``driver`` says
    (``coupled_dmp.station.lcm.channels``: one driver per arm, or one ``"shared"`` by every
    arm). ``scenario`` must be valid (``load_scenario`` validates it); its arms are iiwas of 7
    joints. The returned Diagram has no free input ports."""
    layout = DriverLayout(tuple(scenario.arms), check_driver(driver))
    builder = DiagramBuilder()
    interface = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    parts = make_station_parts(scenario, meshcat)
    station = builder.AddSystem(parts.diagram)
    plant_step = float(scenario.plant_config.time_step)
    taps = round(STATUS_PERIOD_S / plant_step)
    robot = LcmStation(None, parts, scenario, layout=layout)
    status_ports = ("position_commanded", "position_measured", "velocity_estimated",
                    "torque_commanded", "torque_measured", "torque_external")
    if layout.shared:
        # One receiver and one sender of 7 N joints; the arms' parts in the scenario's order.
        names = list(layout.arms)
        receiver = receive(builder, "arms", "command", SHARED_COMMAND_CHANNEL, lcmt_iiwa_command,
                           IiwaCommandReceiver(layout.joints), interface)
        measured = builder.AddNamedSystem("arms.held_position",
                                          Multiplexer([NUM_JOINTS] * len(names)))
        for i, arm_name in enumerate(names):
            builder.Connect(station.GetOutputPort(f"{arm_name}.position_measured"),
                            measured.get_input_port(i))
        builder.Connect(measured.get_output_port(), receiver.GetInputPort("position_measured"))
        split = builder.AddNamedSystem("arms.position", Demultiplexer([NUM_JOINTS] * len(names)))
        builder.Connect(receiver.GetOutputPort("position"), split.get_input_port())
        commands = {arm_name: split.get_output_port(i) for i, arm_name in enumerate(names)}
        status = builder.AddNamedSystem("arms.status_sender", IiwaStatusSender(layout.joints))
        for port_name in status_ports:
            joined = builder.AddNamedSystem(f"arms.{port_name}",
                                            Multiplexer([NUM_JOINTS] * len(names)))
            for i, arm_name in enumerate(names):
                builder.Connect(station.GetOutputPort(f"{arm_name}.{port_name}"),
                                joined.get_input_port(i))
            builder.Connect(joined.get_output_port(), status.GetInputPort(port_name))
        publish(builder, "arms.status_publisher", status.get_output_port(),
                SHARED_STATUS_CHANNEL, lcmt_iiwa_status, interface, use_cpp_serializer=True)
    else:
        commands = {}
        for arm_name in scenario.arms:
            channels = arm_channels(arm_name)
            receiver = receive(builder, arm_name, "command", channels.command,
                               lcmt_iiwa_command, IiwaCommandReceiver(NUM_JOINTS), interface)
            builder.Connect(station.GetOutputPort(f"{arm_name}.position_measured"),
                            receiver.GetInputPort("position_measured"))
            commands[arm_name] = receiver.GetOutputPort("position")
            status = builder.AddNamedSystem(f"{arm_name}.status_sender",
                                            IiwaStatusSender(NUM_JOINTS))
            for port_name in status_ports:
                builder.Connect(station.GetOutputPort(f"{arm_name}.{port_name}"),
                                status.GetInputPort(port_name))
            publish(builder, f"{arm_name}.status_publisher", status.get_output_port(),
                    channels.status, lcmt_iiwa_status, interface, use_cpp_serializer=True)
    for arm_name in scenario.arms:
        position = commands[arm_name]
        if taps > 1:
            command_filter = add_command_filter(builder, position, taps, plant_step,
                                                f"{arm_name}.command_filter")
            robot.command_filters[arm_name] = command_filter
            position = command_filter.output
        builder.Connect(position, station.GetInputPort(f"{arm_name}.position"))
        wrench = builder.AddNamedSystem(f"{arm_name}.wrench_publisher",
                                        WrenchPublisher(lcm, layout.wrench_channel(arm_name)))
        builder.Connect(station.GetOutputPort(f"{arm_name}.wrench"), wrench.get_input_port())
        robot.wrench_publishers[arm_name] = wrench
    robot.diagram = builder.Build()
    robot.diagram.set_name("lcm_station")
    return robot


def run_sim_hardware(scenario: Scenario, lcm_url: str, duration_s: float = math.inf,
                     realtime_rate: float = 1.0, meshcat=None, lcm: DrakeLcm | None = None,
                     lock_step: bool = False,
                     wrench_stops_after_s: float | None = None,
                     reset: str = "objects", driver: str = "per-arm") -> LcmStation:
    """Run the station of ``scenario`` behind its LCM interface on ``lcm_url`` (or on ``lcm``)
    for ``duration_s`` of simulated time (until interrupted when infinite), paced at
    ``realtime_rate`` against the wall clock (0: as fast as it goes); free objects are put back
    on a reset message (``reset="station"``: the whole station, see the module docstring).
    Free-running by default, in lock-step with a controller with ``lock_step`` (for
    deterministic tests; see the module docstring). ``driver``: the channels' layout, one
    driver per arm (``"per-arm"``) or one for all (``"shared"``;
    ``coupled_dmp.station.lcm.channels``).

    ``wrench_stops_after_s`` (fault injection, for tests): the wrist readings stop this many
    seconds of simulated time after the first command arrives (the statuses go on).

    Returns the station with the run's figures (``sim_time_s``, ``wall_time_s``,
    ``realtime_factor``, ``resets``); an interrupt (Ctrl-C, ``KeyboardInterrupt``) ends the run
    the same way, with ``interrupted`` set.

    Raises ``ValueError`` naming the argument for a duration or rate that is not a number >= 0
    (a duration must be > 0), a ``lock_step`` that is not a bool, a ``wrench_stops_after_s``
    that is not None or a number >= 0, a ``reset`` not in ``RESETS`` or a ``driver`` not in
    ``DRIVERS``, before anything is built."""
    if not (isinstance(duration_s, (int, float)) and duration_s > 0.0):
        raise ValueError(f"duration_s must be a number > 0 (s), got {duration_s!r}")
    if not (isinstance(realtime_rate, (int, float)) and math.isfinite(realtime_rate)
            and realtime_rate >= 0.0):
        raise ValueError(f"realtime_rate must be a finite number >= 0, got {realtime_rate!r}")
    if not isinstance(lock_step, bool):
        raise ValueError(f"lock_step must be True or False, got {lock_step!r}")
    if wrench_stops_after_s is not None and not (
            isinstance(wrench_stops_after_s, (int, float)) and math.isfinite(wrench_stops_after_s)
            and wrench_stops_after_s >= 0.0):
        raise ValueError(f"wrench_stops_after_s must be None or a number >= 0 (s), got "
                         f"{wrench_stops_after_s!r}")
    if reset not in RESETS:
        raise ValueError(f"reset must be one of {', '.join(RESETS)}, got {reset!r}")
    check_driver(driver)
    lcm = DrakeLcm(lcm_url) if lcm is None else lcm
    robot = build_lcm_station(scenario, lcm, meshcat, driver)
    robot.lock_step = lock_step
    requested = []
    subscriptions = [lcm.Subscribe(RESET_CHANNEL, lambda payload: requested.append(time.time()))]
    commands = _CommandWatch(lcm, robot.layout, subscriptions)
    simulator = Simulator(robot.diagram)
    context = simulator.get_mutable_context()
    robot.set_initial_state(context)
    simulator.set_target_realtime_rate(realtime_rate)
    # Before the first status and the pacing's start: the pause delays nothing.
    collect_at_rest()
    # The wall clock from before Initialize(), where Drake's pacing starts.
    start_s, wall_start = context.get_time(), time.monotonic()
    simulator.Initialize()
    # The pacing's origin: moved up to now after a period the simulation fell behind in.
    paced_s, paced_wall = start_s, wall_start
    first_command_s = None
    step = 0
    try:
        while context.get_time() < duration_s:
            step += 1
            # Each status period ends with the status sent (the publishers fire at its end).
            simulator.AdvanceTo(min(duration_s, step * STATUS_PERIOD_S))
            now_s = context.get_time()
            if lock_step:
                commands.wait_for_answer(int(round(now_s * 1e6)))
            if requested:
                requested.clear()
                if reset == "station":
                    robot.reset_station(context)
                else:
                    robot.reset_objects(context)
                # The controller sends the reset with its arms at rest, before its tare.
                collect_at_rest()
            if first_command_s is None and commands.heard_any:
                first_command_s = now_s
            if (wrench_stops_after_s is not None and first_command_s is not None
                    and now_s - first_command_s >= wrench_stops_after_s):
                for publisher in robot.wrench_publishers.values():
                    publisher.silence()
            if realtime_rate > 0.0:
                wall = time.monotonic()
                if (wall - paced_wall) * realtime_rate - (now_s - paced_s) > STATUS_PERIOD_S:
                    # More than a period behind: go on from here rather than catch up in a
                    # burst of statuses faster than real time (a robot does not).
                    simulator.ResetStatistics()
                    paced_s, paced_wall = now_s, wall
    except KeyboardInterrupt:
        robot.interrupted = True
    finally:
        subscriptions.clear()
        robot.sim_time_s = context.get_time() - start_s
        robot.wall_time_s = time.monotonic() - wall_start
    return robot


class _CommandWatch:
    """The commands heard, and in lock-step mode the wait for them: after the status stamped
    ``t``, wait up to ``ANSWER_TIMEOUT_S`` of wall time until every command channel's newest
    command is stamped ``t`` or later (``coupled-dmp run --lcm-url`` stamps each command with
    the status it answers), while commands are coming (one heard within the last
    ``COMMANDED_WINDOW_S``); without a controller the station runs on, holding the last
    command."""

    def __init__(self, lcm: DrakeLcm, layout: DriverLayout, subscriptions: list) -> None:
        self._lcm = lcm
        # By command channel: one per arm, or the shared driver's one.
        channels = list(dict.fromkeys(layout.command_channel(arm) for arm in layout.arms))
        self._stamps = dict.fromkeys(channels, -1)
        self._heard = -math.inf
        self.heard_any = False
        for channel in channels:
            subscriptions.append(lcm.Subscribe(
                channel, lambda payload, channel=channel: self._note(channel, payload)))

    def _note(self, channel: str, payload: bytes) -> None:
        self._stamps[channel] = lcmt_iiwa_command.decode(payload).utime
        self._heard = time.monotonic()
        self.heard_any = True

    def wait_for_answer(self, status_utime: int) -> None:
        """Wait for the answers to the status stamped ``status_utime`` (us)."""
        if time.monotonic() - self._heard > COMMANDED_WINDOW_S:
            return
        deadline = time.monotonic() + ANSWER_TIMEOUT_S
        # Time stamps are whole microseconds, rounded one way or the other: a tolerance.
        while any(stamp < status_utime - STAMP_TOLERANCE_US for stamp in self._stamps.values()):
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return
            self._lcm.HandleSubscriptions(max(1, int(remaining * 1000)))


__all__ = ["ArmChannels", "DriverLayout", "LcmStation", "NUM_JOINTS", "RESETS", "RESET_CHANNEL",
           "STATUS_PERIOD_S", "WrenchPublisher", "arm_channels", "build_lcm_station",
           "command_bytes", "run_sim_hardware", "wrench_message"]
