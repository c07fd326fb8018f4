"""The simulated station as a robot behind Drake's iiwa driver interface, over LCM.

What a controller process sees of it is what it would see of a real iiwa pair run by
``drake-iiwa-driver`` with one command/status channel pair per arm, plus a wrist force/torque
sensor publishing ``lcmt_force_torque``:

- per arm ``<ARM>`` (the arm's name in upper case), on the one LCM bus given:
  - ``IIWA_COMMAND_<ARM>`` (``lcmt_iiwa_command``, in): joint positions (rad), decoded by Drake's
    ``IiwaCommandReceiver``. Until the first command arrives the arm holds the position it was
    measured at when the simulation started, as the driver does.
  - ``IIWA_STATUS_<ARM>`` (``lcmt_iiwa_status``, out, every ``STATUS_PERIOD_S``): the station's
    driver-named outputs (its ``SimIiwaDriver``'s) through Drake's ``IiwaStatusSender``: position
    commanded and measured, velocity estimated, torque commanded and measured (the same: the
    simulated motors deliver what is asked) and torque external (N m).
  - ``WRIST_FT_<ARM>`` (``lcmt_force_torque``, out, every ``STATUS_PERIOD_S``): the wrist sensor's
    reading, the environment's wrench on the tool about its ``tool_tip``, expressed in the
    ``tool_tip`` frame T, as a real sensor reports in its own frame (N, N m; ``timestamp`` in us
    of simulated time).
- ``COUPLED_DMP_RESET`` (any payload, in): put the free objects (boxes and bars no arm holds by a
  weld) back at the scenario's poses, at rest, at the end of the status period it arrives in.
  The arms are not moved: a controller brings them back itself, as on a real robot.

While a controller is commanding, the exchange is in lock-step as the real driver's is: after each
status stamped ``t`` the station waits (up to ``ANSWER_TIMEOUT_S`` of wall time) until every arm's
newest command is stamped ``t`` or later (``utime``: the controller stamps each command with the
status it answers), so that the answer to the status of ``t`` acts from the first plant step after
``t``.

Commands arrive every 5 ms as steps; each arm's command passes through the same moving average
over one status period (:func:`coupled_dmp.station.loop.control_loop.add_command_filter`) that the
in-process loop applies over one controller period, so that the joint servo sees the same kind of
command as in the in-process runs. :func:`run_sim_hardware` paces the simulation at real time.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from drake import lcmt_force_torque, lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import IiwaCommandReceiver, IiwaStatusSender
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem

from coupled_dmp.controllers.wrench import FORCE_T, TORQUE_T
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
#: Channel of the reset message.
RESET_CHANNEL = "COUPLED_DMP_RESET"
#: Lock-step with a controller while one was heard within this long (s of wall time), waiting
#: at most ``ANSWER_TIMEOUT_S`` (s of wall time) for each answer.
COMMANDED_WINDOW_S = 0.5
ANSWER_TIMEOUT_S = 0.25
#: Stamps within this many microseconds count as the same time.
STAMP_TOLERANCE_US = 500
#: Joints of one iiwa.
NUM_JOINTS = 7


@dataclass(frozen=True)
class ArmChannels:
    """The LCM channels of one arm."""

    command: str
    status: str
    wrench: str


def arm_channels(arm_name: str) -> ArmChannels:
    """The channels of arm ``arm_name`` (see the module docstring)."""
    suffix = arm_name.upper()
    return ArmChannels(f"IIWA_COMMAND_{suffix}", f"IIWA_STATUS_{suffix}", f"WRIST_FT_{suffix}")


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


class WrenchMessageSender(LeafSystem):
    """The 12-vector ``<arm>.wrench`` of the station as an ``lcmt_force_torque`` message: the
    force and torque in the tool frame T (N, N m), ``timestamp`` the context time in us."""

    def __init__(self) -> None:
        super().__init__()
        self._wrench = self.DeclareVectorInputPort("wrench", 12)
        self.DeclareAbstractOutputPort(
            "lcmt_force_torque", lambda: AbstractValue.Make(lcmt_force_torque()), self._calc)

    def _calc(self, context: Context, output: AbstractValue) -> None:
        wrench = self._wrench.Eval(context)
        message = lcmt_force_torque()
        message.timestamp = int(round(context.get_time() * 1e6))
        message.fx, message.fy, message.fz = (float(v) for v in wrench[FORCE_T])
        message.tx, message.ty, message.tz = (float(v) for v in wrench[TORQUE_T])
        output.set_value(message)


@dataclass
class LcmStation:
    """The station behind its LCM interface (built by :func:`build_lcm_station`)."""

    diagram: Diagram
    station: StationParts
    scenario: Scenario
    command_filters: dict[str, CommandFilter] = field(default_factory=dict)
    resets: int = 0

    def set_initial_state(self, context: Context) -> None:
        """The scenario's initial state (``station.set_initial_state``), each arm's command
        filter at rest at its initial joints."""
        set_initial_state(self.station.diagram, context, self.scenario)
        for arm_name, command_filter in self.command_filters.items():
            q0 = np.asarray(self.scenario.arms[arm_name].initial_positions_rad, dtype=float)
            command_filter.set_initial_value(context, q0)

    def reset_objects(self, context: Context) -> None:
        """The free objects back at the scenario's poses, at rest; the arms as they are."""
        plant = self.station.plant
        place_objects(self.station, plant.GetMyMutableContextFromRoot(context), self.scenario)
        self.resets += 1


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


def build_lcm_station(scenario: Scenario, lcm: DrakeLcm, meshcat=None) -> LcmStation:
    """The station of ``scenario`` with every arm's driver interface on ``lcm`` (see the module
    docstring). ``scenario`` must be valid (``load_scenario`` validates it); its arms are iiwas
    of 7 joints. The returned Diagram has no free input ports."""
    builder = DiagramBuilder()
    interface = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    parts = make_station_parts(scenario, meshcat)
    station = builder.AddSystem(parts.diagram)
    plant_step = float(scenario.plant_config.time_step)
    taps = round(STATUS_PERIOD_S / plant_step)
    robot = LcmStation(None, parts, scenario)
    for arm_name in scenario.arms:
        channels = arm_channels(arm_name)
        receiver = receive(builder, arm_name, "command", channels.command, lcmt_iiwa_command,
                           IiwaCommandReceiver(NUM_JOINTS), interface)
        builder.Connect(station.GetOutputPort(f"{arm_name}.position_measured"),
                        receiver.GetInputPort("position_measured"))
        position = receiver.GetOutputPort("position")
        if taps > 1:
            command_filter = add_command_filter(builder, position, taps, plant_step,
                                                f"{arm_name}.command_filter")
            robot.command_filters[arm_name] = command_filter
            position = command_filter.output
        builder.Connect(position, station.GetInputPort(f"{arm_name}.position"))

        status = builder.AddNamedSystem(f"{arm_name}.status_sender", IiwaStatusSender(NUM_JOINTS))
        for port_name in ("position_commanded", "position_measured", "velocity_estimated",
                          "torque_commanded", "torque_measured", "torque_external"):
            builder.Connect(station.GetOutputPort(f"{arm_name}.{port_name}"),
                            status.GetInputPort(port_name))
        publish(builder, f"{arm_name}.status_publisher", status.get_output_port(),
                 channels.status, lcmt_iiwa_status, interface, use_cpp_serializer=True)

        wrench = builder.AddNamedSystem(f"{arm_name}.wrench_sender", WrenchMessageSender())
        builder.Connect(station.GetOutputPort(f"{arm_name}.wrench"), wrench.get_input_port())
        # The message is made in Python, so it is serialized by the Python serializer.
        publish(builder, f"{arm_name}.wrench_publisher", wrench.get_output_port(),
                 channels.wrench, lcmt_force_torque, interface, use_cpp_serializer=False)
    robot.diagram = builder.Build()
    robot.diagram.set_name("lcm_station")
    return robot


def run_sim_hardware(scenario: Scenario, lcm_url: str, duration_s: float = math.inf,
                     realtime_rate: float = 1.0, meshcat=None,
                     lcm: DrakeLcm | None = None) -> LcmStation:
    """Run the station of ``scenario`` behind its LCM interface on ``lcm_url`` (or on ``lcm``)
    for ``duration_s`` of simulated time (until interrupted when infinite), paced at
    ``realtime_rate`` (0: as fast as it goes). Free objects are put back on a reset message.

    Raises ``ValueError`` naming the argument for a duration or rate that is not a number >= 0
    (a duration must be > 0), before anything is built."""
    if not (isinstance(duration_s, (int, float)) and duration_s > 0.0):
        raise ValueError(f"duration_s must be a number > 0 (s), got {duration_s!r}")
    if not (isinstance(realtime_rate, (int, float)) and math.isfinite(realtime_rate)
            and realtime_rate >= 0.0):
        raise ValueError(f"realtime_rate must be a finite number >= 0, got {realtime_rate!r}")
    lcm = DrakeLcm(lcm_url) if lcm is None else lcm
    robot = build_lcm_station(scenario, lcm, meshcat)
    requested = []
    subscriptions = [lcm.Subscribe(RESET_CHANNEL, lambda payload: requested.append(time.time()))]
    commands = _CommandWatch(lcm, list(scenario.arms), subscriptions)
    simulator = Simulator(robot.diagram)
    context = simulator.get_mutable_context()
    robot.set_initial_state(context)
    simulator.set_target_realtime_rate(realtime_rate)
    simulator.Initialize()
    step = 0
    try:
        while context.get_time() < duration_s:
            step += 1
            # Each status period ends with the status sent (the publishers fire at its end).
            simulator.AdvanceTo(min(duration_s, step * STATUS_PERIOD_S))
            commands.wait_for_answer(int(round(context.get_time() * 1e6)))
            if requested:
                requested.clear()
                robot.reset_objects(context)
    finally:
        subscriptions.clear()
    return robot


class _CommandWatch:
    """Lock-step with a controller, as the real driver's 200 Hz exchange is: after the status
    stamped ``t``, wait up to ``ANSWER_TIMEOUT_S`` of wall time until every arm's newest command
    is stamped ``t`` or later (``coupled-dmp run --lcm-url`` stamps each command with the status
    it answers), while commands are coming (one heard within the last ``COMMANDED_WINDOW_S``);
    without a controller the station runs on, holding the last command. The real-time pacing
    makes up for the wait."""

    def __init__(self, lcm: DrakeLcm, arms: list[str], subscriptions: list) -> None:
        self._lcm = lcm
        self._stamps = dict.fromkeys(arms, -1)
        self._heard = -math.inf
        for arm in arms:
            subscriptions.append(lcm.Subscribe(arm_channels(arm).command,
                                               lambda payload, arm=arm: self._note(arm, payload)))

    def _note(self, arm: str, payload: bytes) -> None:
        self._stamps[arm] = lcmt_iiwa_command.decode(payload).utime
        self._heard = time.monotonic()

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
