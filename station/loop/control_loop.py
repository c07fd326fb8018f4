"""The closed loop: the station driven by one controller Diagram per arm, with logging.

:func:`build_diagram` wires, per arm with a task, its
:class:`~coupled_dmp.station.loop.arm_controller.ArmController` (DMP, coupling, ILC, differential
IK) to what a real arm gives, the station's ``<arm>.position_measured`` and the tool-frame half of
``<arm>.wrench`` (and, for the virtual spring, the other arm's ``position_measured``), which the
controller samples just before each of its ticks; its joint command (rad) goes through a moving
average over one controller period at the plant rate (the command path's smoothing, which over LCM
the simulated robot applies itself) to the station's ``<arm>.position``. The controllers run at
``Scenario.controller_rate_hz``, the plant at 1 kHz; each arm logs ``LOG_LAYOUT`` at the controller
rate, with the station's own state and physical force beside the controller's signals. Rates,
sampling and logs: ``docs/control_loop.md``. """

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    DiscreteTimeDelay,
    Integrator,
    LinearSystem,
    Multiplexer,
    VectorLogSink,
    ZeroOrderHold,
)

from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.systems.ilc_memory_system import ILCMemorySystem
from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.loop.arm_controller import (
    CONTROLLER_SIGNALS,
    ArmController,
    hold_offset,
)
from coupled_dmp.station.loop.controllers import build_controller
from coupled_dmp.station.loop.fused_controller import FusedArmController
from coupled_dmp.station.loop.task import ArmPlan, plan_task
from coupled_dmp.station.scenario import Scenario
from coupled_dmp.station.world.station import (
    StationParts,
    make_station_parts,
    set_initial_state,
    set_station_state,
)

#: The vector each arm's log records at the controller rate: (name, size), in order.
#: phase x; desired tool position y (m, world); measured arm state [q (rad), v (rad/s)];
#: wrist wrench [torque_W, force_W, torque_T, force_T] (N m, N) as the coupling read it;
#: couplings C_v, C_a (m); force error e = F - F_d (N, world, zero on uncoupled axes); learned
#: coupling F_c (m); joint command sent to the station (rad); the physical force on the tool
#: from everything but the arm (N, world; the station's ``<arm>.true_force``, held as the wrench).
LOG_LAYOUT: tuple[tuple[str, int], ...] = (
    ("phase", 1),
    ("desired_position", 3),
    ("state", 2 * NUM_ARM_JOINTS),
    ("wrench", 12),
    ("velocity_coupling", 3),
    ("acceleration_coupling", 3),
    ("force_error", 3),
    ("learned_coupling", 3),
    ("joint_command", NUM_ARM_JOINTS),
    ("true_force", 3),
)


#: Simulated time (s) the tare's still window starts at in its own context (after any epoch's end,
#: so that its sensor noise samples are not an epoch's).
TARE_TIME_S = 1.0e4


def _layout_slices() -> dict[str, slice]:
    slices, start = {}, 0
    for name, size in LOG_LAYOUT:
        slices[name] = slice(start, start + size)
        start += size
    return slices


#: Where each signal of ``LOG_LAYOUT`` lies in the logged vector.
LOG_SLICES: dict[str, slice] = _layout_slices()

T = TypeVar("T")


@dataclass
class CommandFilter:
    """The moving average of a vector over its last ``taps`` samples, every ``time_step``.

    Recursive, in C++: ``y_j = y_{j-1} + (u_j - u_{j-taps}) / taps``, a ``DiscreteTimeDelay``
    supplying the old sample and a ``LinearSystem`` accumulator (state ``y_{j-1}``, direct
    feedthrough of ``u_j``); the same numbers as the plain mean to round-off, at a cost that does
    not grow with ``taps``. Build with :func:`add_command_filter`.
    """

    # Delay line of the input.
    delay: DiscreteTimeDelay
    # The accumulator, whose output is the mean.
    accumulator: LinearSystem

    @property
    def output(self) -> OutputPort:
        """The mean (same unit as the input)."""
        return self.accumulator.get_output_port()

    def set_initial_value(self, root_context: Context, value: np.ndarray) -> None:
        """Start at rest: every remembered sample and the mean equal ``value``."""
        delay_state = self.delay.GetMyMutableContextFromRoot(
            root_context).get_mutable_discrete_state_vector()
        delay_state.SetFromVector(np.tile(value, delay_state.size() // np.size(value)))
        self.accumulator.GetMyMutableContextFromRoot(
            root_context).get_mutable_discrete_state_vector().SetFromVector(value)


@dataclass
class CommandRamp:
    """The command ramped over each controller period: a C++ ``Integrator`` of the fused
    controller's ``position_rate``, (u_k - u_{k-1}) / period from each update on, so that it
    goes from u_{k-1} at t_k to u_k at t_{k+1} (to round-off). At the plant's steps it is the
    :class:`CommandFilter`'s moving average; only the driver's continuous states (its PID's
    integral) read it between steps, one plant step later than the filter's. Build with
    :func:`add_command_ramp`."""

    # The integrator, whose state is the command (rad).
    integrator: Integrator

    @property
    def output(self) -> OutputPort:
        """The ramped command (rad)."""
        return self.integrator.get_output_port()

    def set_initial_value(self, root_context: Context, value: np.ndarray) -> None:
        """Start at rest at ``value`` (rad)."""
        self.integrator.set_integral_value(
            self.integrator.GetMyMutableContextFromRoot(root_context), value)


def add_command_ramp(builder: DiagramBuilder, rate: OutputPort, name: str) -> CommandRamp:
    """Add a :class:`CommandRamp` integrating ``rate`` (rad/s), named ``name``."""
    integrator = builder.AddNamedSystem(name, Integrator(rate.size()))
    builder.Connect(rate, integrator.get_input_port())
    return CommandRamp(integrator)


def add_command_filter(builder: DiagramBuilder, source: OutputPort, taps: int,
                       time_step: float, name: str) -> CommandFilter:
    """Add a :class:`CommandFilter` of ``taps`` (>= 2) samples of ``source``, every
    ``time_step`` (s), its systems named ``<name>.delay`` etc."""
    if taps < 2:
        raise ValueError(f"taps must be >= 2, got {taps}")
    size = source.size()
    # The accumulator's update at step j already sees u_j; the delay's output then is u_{j-taps}
    # with taps - 1 steps of delay.
    delay = builder.AddNamedSystem(f"{name}.delay", DiscreteTimeDelay(time_step, taps - 1, size))
    pair = builder.AddNamedSystem(f"{name}.pair", Multiplexer([size, size]))
    identity = np.eye(size)
    difference = np.hstack([identity, -identity]) / taps
    accumulator = builder.AddNamedSystem(
        f"{name}.accumulator", LinearSystem(identity, difference, identity, difference, time_step))
    builder.Connect(source, delay.get_input_port())
    builder.Connect(source, pair.get_input_port(0))
    builder.Connect(delay.get_output_port(), pair.get_input_port(1))
    builder.Connect(pair.get_output_port(0), accumulator.get_input_port())
    return CommandFilter(delay, accumulator)


@dataclass
class ArmLoop:
    """The systems of one arm's loop inside the Diagram of :func:`build_diagram`."""

    # The resolved task (DMP, start, orientation, controller plant).
    plan: ArmPlan
    # The arm's controller Diagram (DMP, coupling, ILC, IK) on the measured signals.
    controller: ArmController | FusedArmController
    # The smoothing between the controller and the station (the Diagram form's moving average,
    # the fused form's ramp); None at the plant rate.
    command_filter: CommandFilter | CommandRamp | None
    # The log of ``LOG_LAYOUT``.
    log: VectorLogSink

    @property
    def ilc(self) -> ILCMemorySystem | None:
        """The ILC; None without learning."""
        return self.controller.ilc

    def memories(self) -> dict[str, ILCMemory]:
        """Every memory of this arm by the name it is saved under: ``<arm>`` for the force
        coupling's, ``<arm>_second`` for the second coupling's (``task.second_coupling``),
        ``<arm>_torque`` for the torque coupling's."""
        named = {self.plan.name: self.ilc, f"{self.plan.name}_second": self.controller.second_ilc,
                 f"{self.plan.name}_torque": self.controller.torque_ilc}
        return {key: system.memory for key, system in named.items() if system is not None}

    def learning_systems(self) -> list[ILCMemorySystem]:
        """The arm's ILC systems."""
        return self.controller.learning_systems()


@dataclass
class LoopParts:
    """Handles into the Diagram of :func:`build_diagram` (or of a builder given to
    :func:`add_control_loop`), and the start of an epoch."""

    # The whole Diagram the loop is in (its root); None until built.
    diagram: Diagram | None
    # The scenario it was built from.
    scenario: Scenario
    # The station inside it, with its handles.
    station: StationParts
    # The loops of the arms with a task, by arm name.
    arms: dict[str, ArmLoop]
    # Initial joint positions held by the arms without a task (rad), by arm name.
    holding: dict[str, np.ndarray] = field(default_factory=dict)
    # The holds sampling the station's outputs for the logs, by port name ("<arm>.true_force").
    samplers: dict[str, ZeroOrderHold] = field(default_factory=dict)
    # Logs of the free objects' states ``<object>.state`` at the controller rate, by object name.
    object_logs: dict[str, VectorLogSink] = field(default_factory=dict)
    # The station alone in a context of its own, for the tare's still window (made when first
    # needed).
    _tare_simulator: Simulator | None = field(default=None, repr=False)
    # The last still window's readings by arm (n x 6) and the joints measured at its end, with
    # the noise seed they were drawn with (None: a noise-free sensor, whose window does not
    # depend on the seed): ``tare`` simulates the window again only for another seed.
    _tare_window: tuple[int | None, dict[str, np.ndarray], dict[str, np.ndarray]] | None = field(
        default=None, repr=False)

    @property
    def rate_hz(self) -> float:
        """Controller rate (Hz)."""
        return float(self.scenario.controller_rate_hz)

    @property
    def epoch_duration_s(self) -> float:
        """Simulated time of one epoch: the longest DMP duration plus the settle time (s)."""
        longest = max(float(loop.plan.task.motion.duration_s) for loop in self.arms.values())
        return longest + float(self.scenario.task.settle_time_s)

    def start_epoch(self, context: Context, sensor_seed: int | None = None) -> None:
        """Put the whole loop into the state an epoch starts from, at time 0.

        Resets every state to its default, then the station to the scenario's initial state
        (arms at rest at ``initial_positions_rad``, objects at their poses; sensor noise seed
        ``sensor_seed``, default the scenario's), each controller from the arms' measured joints
        (:meth:`~coupled_dmp.station.loop.arm_controller.ArmController.start_epoch`: IK and held
        joints at them, DMP at its start, couplings cleared, ILC showing the memory's current
        weights) and each command filter at them; clears the logs. Call
        ``simulator.Initialize()`` afterwards.

        Args:
            context: the root context of ``diagram``.
            sensor_seed: seed of the wrist sensors' noise for this epoch.
        """
        context.SetTime(0.0)
        self.diagram.SetDefaultContext(context)
        set_initial_state(self.diagram, context, self.scenario, sensor_seed)
        station = self.station.diagram
        station_context = station.GetMyContextFromRoot(context)
        measured = {arm_name: station.GetOutputPort(f"{arm_name}.position_measured").Eval(
            station_context).copy() for arm_name in self.scenario.arms}
        for name, loop in self.arms.items():
            q = measured[name]
            loop.controller.start_epoch(context, q, other_arm(measured, name))
            if loop.command_filter is not None:
                loop.command_filter.set_initial_value(context, q)
            loop.log.GetMutableLog(loop.log.GetMyMutableContextFromRoot(context)).Clear()
        for log in self.object_logs.values():
            log.GetMutableLog(log.GetMyMutableContextFromRoot(context)).Clear()
        if float(self.scenario.task.tare_s) > 0.0:
            self.tare(context, sensor_seed)

    def tare(self, context: Context, sensor_seed: int | None = None) -> dict[str, np.ndarray]:
        """Tare every arm's wrist reading as a lab does before a trial: the station alone, in a
        context of its own, in the scenario's initial state with every arm holding its initial
        joints, is simulated for ``task.tare_s``; every reading the sensor makes in that still
        window (tool frame; at ``sensor.sample_rate_hz``, or at each plant step) is averaged
        and, less the tool's weight, set as each controller's offset (``ArmController.tare``) in
        ``context`` (the root's); their spread is the noise the ILCs' noise gain uses. The
        window's sensor noise is drawn from times ``TARE_TIME_S`` on, apart from any epoch's.
        The window is simulated again only for a new noise seed: a noise-free sensor's (the
        same readings before every epoch) is simulated once and kept. Returns the offsets
        ``[torque_T (N m), force_T (N)]`` by arm."""
        # The window starts from the scenario's initial state every time, so that a noise-free
        # sensor reads the same window before every epoch: it is simulated once and its readings
        # kept (the offsets are set in ``context`` each time all the same).
        key = sensor_seed if self.station.sensors.has_noise else None
        if self._tare_window is None or self._tare_window[0] != key:
            self._tare_window = (key, *self._simulate_tare_window(sensor_seed))
        _, readings, measured = self._tare_window
        offsets = {}
        for name, loop in self.arms.items():
            offsets[name] = loop.controller.tare(context, readings[name], measured[name])
        return offsets

    def _simulate_tare_window(self, sensor_seed: int | None
                              ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The tare's still window (see :meth:`tare`), simulated: every arm's readings in it
        (n x 6, ``[torque_T, force_T]``) and its joints measured at its end (rad), by arm."""
        station = self.station.diagram
        if self._tare_simulator is None:
            self._tare_simulator = Simulator(station)
            ApplySimulatorConfig(self.scenario.simulator_config, self._tare_simulator)
        simulator = self._tare_simulator
        tare_context = simulator.get_mutable_context()
        set_station_state(station, tare_context, self.scenario, sensor_seed)
        tare_context.SetTime(TARE_TIME_S)
        for arm_name, arm in self.scenario.arms.items():
            station.GetInputPort(f"{arm_name}.position").FixValue(
                tare_context, np.asarray(arm.initial_positions_rad, dtype=float))
        simulator.Initialize()
        # Every reading the sensor makes in the window: at its sample rate, or at every plant
        # step when it has none.
        sensor_rate = float(self.scenario.sensor.sample_rate_hz) or (
            1.0 / float(self.scenario.plant_config.time_step))
        period = 1.0 / sensor_rate
        samples = max(1, round(float(self.scenario.task.tare_s) * sensor_rate))
        readings: dict[str, list[np.ndarray]] = {name: [] for name in self.arms}
        for k in range(1, samples + 1):
            simulator.AdvanceTo(TARE_TIME_S + k * period)
            for name in self.arms:
                wrench = station.GetOutputPort(f"{name}.wrench").Eval(tare_context)
                readings[name].append(np.array(wrench[6:12]))
        measured = {name: np.array(station.GetOutputPort(f"{name}.position_measured").Eval(
            tare_context)) for name in self.arms}
        return {name: np.array(rows) for name, rows in readings.items()}, measured

    def read_logs(self, context: Context) -> tuple[np.ndarray, dict[str, dict[str, np.ndarray]]]:
        """The epoch's samples so far: times t (s), shape (n,), and per arm the ``LOG_LAYOUT``
        signals, each of shape (n, size) (``phase`` of shape (n,)), plus ``measured_position``
        (n, 3): the tool position p_WT (m) from the logged joint positions."""
        return read_arm_logs(self.arms, context)

    def read_object_logs(self, context: Context) -> dict[str, dict[str, np.ndarray]]:
        """The free objects' poses at the same samples as :meth:`read_logs`: per object name
        ``position_m`` (n, 3) and ``quaternion_wxyz`` (n, 4) of its body frame in world."""
        objects = {}
        for name, log in self.object_logs.items():
            data = log.GetLog(log.GetMyContextFromRoot(context)).data().T
            objects[name] = {"position_m": data[:, 4:7].copy(),
                             "quaternion_wxyz": data[:, 0:4].copy()}
        return objects


def read_arm_logs(arms: dict[str, ArmLoop], context: Context
                  ) -> tuple[np.ndarray, dict[str, dict[str, np.ndarray]]]:
    """The samples so far of every arm's log in ``context`` (the root's): see
    :meth:`LoopParts.read_logs`."""
    times = np.zeros(0)
    signals: dict[str, dict[str, np.ndarray]] = {}
    for name, loop in arms.items():
        log = loop.log.GetLog(loop.log.GetMyContextFromRoot(context))
        times = log.sample_times().copy()
        arm_signals = split_log(log.data().T)
        arm_signals["measured_position"] = loop.plan.tool_positions(
            arm_signals["state"][:, :NUM_ARM_JOINTS])
        signals[name] = arm_signals
    return times, signals


def split_log(data: np.ndarray) -> dict[str, np.ndarray]:
    """Split rows of a log of ``LOG_LAYOUT`` (shape (n, 52)) into its named signals."""
    signals = {}
    for name, rows in LOG_SLICES.items():
        block = data[:, rows]
        signals[name] = block[:, 0].copy() if name == "phase" else block.copy()
    return signals


class StationSamples:
    """Vector outputs of the station (the simulated one, or any Diagram with its ports, such as
    ``lcm_controller.RemoteStation``) sampled for the logs, each through one ``ZeroOrderHold``
    at the controller rate, added when first asked for."""

    def __init__(self, builder: DiagramBuilder, station: Diagram, period: float, offset: float):
        self._builder, self._station = builder, station
        self._period, self._offset = period, offset
        self.holds: dict[str, ZeroOrderHold] = {}

    def port(self, port_name: str) -> OutputPort:
        """The held vector output ``port_name`` (e.g. "<arm>.true_force")."""
        hold = self.holds.get(port_name)
        if hold is None:
            source = self._station.GetOutputPort(port_name)
            model = ZeroOrderHold(self._period, source.size(), self._offset)
            hold = self._builder.AddNamedSystem(f"{port_name}.hold", model)
            self._builder.Connect(source, hold.get_input_port())
            self.holds[port_name] = hold
        return hold.get_output_port()


def build_diagram(
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    label: str = "scenario",
    plans: dict[str, ArmPlan] | None = None,
    *,
    ramp_commands: bool = False,
) -> tuple[Diagram, LoopParts]:
    """Build the closed loop of ``scenario`` (see the module docstring) as a Diagram of its own.

    Args:
        scenario: a valid scenario with a task (as ``load_scenario`` returns it), not modified.
        meshcat: draw the station into it
            (``coupled_dmp.station.world.visualization.add_visualization``).
        label: the scenario's name, for error messages.
        plans: the task already resolved by ``coupled_dmp.station.loop.task.plan_task`` (which
            checks gains and reachability); resolved here when omitted.
        ramp_commands: smooth a fused controller's commands with the :class:`CommandRamp` (a
            C++ integrator; cheaper, but a stiff impact comes out differently,
            docs/control_loop.md); False (the default): with the :class:`CommandFilter`, as the
            Diagram form's and ``sim-hardware``'s (a moving average updated at every plant step).

    Returns:
        The Diagram (no free input ports) and its :class:`LoopParts`.

    Raises:
        ValueError: a task whose gains or path are refused (``plan_task``), before anything is
            built.
    """
    builder = DiagramBuilder()
    parts = add_control_loop(builder, scenario, meshcat, label, plans,
                             ramp_commands=ramp_commands)
    parts.diagram = builder.Build()
    parts.diagram.set_name("coupled_dmp_loop")
    return parts.diagram, parts


def add_control_loop(
    builder: DiagramBuilder,
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    label: str = "scenario",
    plans: dict[str, ArmPlan] | None = None,
    *,
    ramp_commands: bool = False,
) -> LoopParts:
    """Add the station and every arm's loop of ``scenario`` to a builder of the caller's own.

    The caller may add systems of its own and connect them to the station's output ports
    (``parts.station.diagram.GetOutputPort("left.wrench")``, ...), then builds the Diagram and
    sets ``parts.diagram`` to it before :meth:`LoopParts.start_epoch`. Arguments as for
    :func:`build_diagram`; returns the :class:`LoopParts` with ``diagram`` None.
    """
    if plans is None:
        plans = plan_task(scenario, label)
    rate_hz = float(scenario.controller_rate_hz)
    period = 1.0 / rate_hz
    plant_step = float(scenario.plant_config.time_step)
    taps = round(period / plant_step)
    station_parts = make_station_parts(scenario, meshcat)
    station = builder.AddSystem(station_parts.diagram)
    offset = hold_offset(period, plant_step)
    samples = StationSamples(builder, station, period, offset)
    holding = {}
    for arm_name, arm in scenario.arms.items():
        if arm_name not in plans:
            q0 = np.asarray(arm.initial_positions_rad, dtype=float)
            hold = builder.AddNamedSystem(f"{arm_name}.hold", ConstantVectorSource(q0))
            builder.Connect(hold.get_output_port(),
                            station.GetInputPort(f"{arm_name}.position"))
            holding[arm_name] = q0
    loops = {}
    for arm_name, plan in plans.items():
        loops[arm_name] = add_arm_loop(builder, station, samples, scenario, plan,
                                       other_arm(plans, arm_name), taps, plant_step, offset,
                                       ramp_commands=ramp_commands)
    object_logs = {}
    for object_name in station_parts.free_bodies:
        object_logs[object_name] = builder.AddNamedSystem(
            f"{object_name}.log", VectorLogSink(13, period))
        builder.Connect(station.GetOutputPort(f"{object_name}.state"),
                        object_logs[object_name].get_input_port())
    return LoopParts(None, scenario, station_parts, loops, holding, samples.holds, object_logs)


def add_arm_loop(
    builder: DiagramBuilder,
    station: Diagram,
    samples: StationSamples,
    scenario: Scenario,
    plan: ArmPlan,
    other_plan: ArmPlan | None,
    taps: int,
    plant_step: float,
    hold_offset_s: float,
    *,
    ramp_commands: bool = False,
) -> ArmLoop:
    """Add one arm's loop for ``plan``: its controller (``build_controller``: inputs sampled
    ``hold_offset_s`` s after each tick; ``other_plan`` the other arm's, for the virtual spring)
    on ``station``'s ``<arm>.position_measured`` and the tool-frame half of ``<arm>.wrench``,
    commanding ``<arm>.position`` smoothed when ``taps`` > 1 (through the :class:`CommandFilter`
    at ``plant_step`` s; a fused controller's through the :class:`CommandRamp` with
    ``ramp_commands``), and the log (``true_force`` through ``samples``)."""
    name = plan.name
    rate_hz = float(scenario.controller_rate_hz)
    controller = builder.AddSystem(build_controller(scenario, plan, other_plan, hold_offset_s))
    builder.Connect(station.GetOutputPort(f"{name}.position_measured"),
                    controller.GetInputPort("position_measured"))
    wrench_halves = builder.AddNamedSystem(f"{name}.wrench_halves", Demultiplexer([6, 6]))
    builder.Connect(station.GetOutputPort(f"{name}.wrench"), wrench_halves.get_input_port())
    builder.Connect(wrench_halves.get_output_port(1), controller.GetInputPort("wrench"))
    if controller.reads_other_arm:
        builder.Connect(station.GetOutputPort(f"{other_plan.name}.position_measured"),
                        controller.GetInputPort("other_position_measured"))
    command = controller.GetOutputPort("position")
    command_filter = None
    if taps > 1 and ramp_commands and controller.HasOutputPort("position_rate"):
        command_filter = add_command_ramp(builder, controller.GetOutputPort("position_rate"),
                                          f"{name}.command_ramp")
        command = command_filter.output
    elif taps > 1:
        command_filter = add_command_filter(builder, command, taps, plant_step,
                                            f"{name}.command_filter")
        command = command_filter.output
    builder.Connect(command, station.GetInputPort(f"{name}.position"))

    sizes = [size for _, size in LOG_LAYOUT]
    mux = builder.AddNamedSystem(f"{name}.log_signals", Multiplexer(sizes))
    sources = {signal_name: controller.GetOutputPort(signal_name)
               for signal_name, _ in CONTROLLER_SIGNALS}
    sources["state"] = station.GetOutputPort(f"{name}.state")
    sources["joint_command"] = command
    sources["true_force"] = samples.port(f"{name}.true_force")
    for index, (signal_name, _) in enumerate(LOG_LAYOUT):
        builder.Connect(sources[signal_name], mux.get_input_port(index))
    log = builder.AddNamedSystem(f"{name}.log", VectorLogSink(sum(sizes), 1.0 / rate_hz))
    builder.Connect(mux.get_output_port(0), log.get_input_port())
    return ArmLoop(plan, controller, command_filter, log)


def other_arm(per_arm: dict[str, T], name: str) -> T | None:
    """The value of ``per_arm`` (keyed by arm name: plans, measured joints, ...) for the arm
    other than ``name``, None when there is no single other arm."""
    others = [value for arm_name, value in per_arm.items() if arm_name != name]
    return others[0] if len(others) == 1 else None
