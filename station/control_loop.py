"""The closed loop: the station driven by one coupled DMP per arm, with ILC and logging.

:func:`build_diagram` wires, per arm with a task, ``DMPSystem`` (desired tool pose X_WT, world)
-> differential IK -> a moving average of the joint command (rad) -> the station's
``<arm>.position``, with ``CouplingSystem`` and ``ILCMemorySystem`` reading the station's
``<arm>.wrench`` and tool poses through holds sampled just before each controller sample. The
controllers run at ``Scenario.controller_rate_hz``, the plant at 1 kHz; each arm logs
``LOG_LAYOUT`` at the controller rate. Rates, sampling and logs: ``docs/control_loop.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsIntegrator
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import (
    ConstantVectorSource,
    DiscreteTimeDelay,
    LinearSystem,
    Multiplexer,
    VectorLogSink,
    ZeroOrderHold,
)

from coupled_dmp.controllers.coupling import ForceCoupling, ObstacleAvoidance, level_c2
from coupled_dmp.controllers.force_sources import (
    ForceSchedule,
    MeasuredForce,
    MeasuredTorque,
    VirtualSpring,
)
from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.systems.coupling_system import CouplingSystem
from coupled_dmp.controllers.systems.dmp_system import DMPSystem
from coupled_dmp.controllers.systems.ilc_memory_system import ILCMemorySystem
from coupled_dmp.controllers.systems.pose_dmp_system import PoseDMPSystem
from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.kinematics import add_differential_ik
from coupled_dmp.station.scenario import ArmTaskConfig, Scenario
from coupled_dmp.station.station import (
    StationParts,
    make_station_parts,
    set_initial_state,
)
from coupled_dmp.station.task import ArmPlan, plan_task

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


def _layout_slices() -> dict[str, slice]:
    slices, start = {}, 0
    for name, size in LOG_LAYOUT:
        slices[name] = slice(start, start + size)
        start += size
    return slices


#: Where each signal of ``LOG_LAYOUT`` lies in the logged vector.
LOG_SLICES: dict[str, slice] = _layout_slices()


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
    # The DMP.
    dmp: DMPSystem
    # Drake's DifferentialInverseKinematicsIntegrator at the controller rate.
    diff_ik: DifferentialInverseKinematicsIntegrator
    # The moving average between IK and station; None at the plant rate.
    command_filter: CommandFilter | None
    # The coupling; None for an arm that is neither coupled nor avoiding obstacles.
    coupling: CouplingSystem | None
    # The ILC; None without learning.
    ilc: ILCMemorySystem | None
    # The log of ``LOG_LAYOUT``.
    log: VectorLogSink
    # With a pose DMP: the orientation's coupling to the measured torque, and its ILC.
    torque_coupling: CouplingSystem | None = None
    torque_ilc: ILCMemorySystem | None = None

    @property
    def memory(self) -> ILCMemory | None:
        """The ILC's memory (weights carried from epoch to epoch), None without learning."""
        return None if self.ilc is None else self.ilc.memory

    def memories(self) -> dict[str, ILCMemory]:
        """Every memory of this arm by the name it is saved under: ``<arm>`` for the force
        coupling's, ``<arm>_torque`` for the torque coupling's."""
        named = {self.plan.name: self.ilc, f"{self.plan.name}_torque": self.torque_ilc}
        return {key: system.memory for key, system in named.items() if system is not None}

    def learning_systems(self) -> list[ILCMemorySystem]:
        """The arm's ILC systems."""
        return [system for system in (self.ilc, self.torque_ilc) if system is not None]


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
    # The holds sampling the station's outputs for the controllers, by port name
    # ("<arm>.wrench", "<arm>.tool_pose").
    samplers: dict[str, ZeroOrderHold] = field(default_factory=dict)
    # Logs of the free objects' states ``<object>.state`` at the controller rate, by object name.
    object_logs: dict[str, VectorLogSink] = field(default_factory=dict)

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
        ``sensor_seed``, default the scenario's), the tool-pose holds to the initial tool poses,
        each DMP to its start, each coupling's previous value, each IK and filter to the arm's
        initial joint positions; clears the logs and lets each ILC output the memory's current
        weights. Call ``simulator.Initialize()`` afterwards.

        Args:
            context: the root context of ``diagram``.
            sensor_seed: seed of the wrist sensors' noise for this epoch.
        """
        context.SetTime(0.0)
        self.diagram.SetDefaultContext(context)
        set_initial_state(self.diagram, context, self.scenario, sensor_seed)
        station = self.station.diagram
        station_context = station.GetMyContextFromRoot(context)
        for port_name, hold in self.samplers.items():
            if port_name.endswith(".tool_pose"):
                pose = station.GetOutputPort(port_name).Eval(station_context)
                hold.GetMyMutableContextFromRoot(context).get_mutable_abstract_state(
                    0).set_value(pose)
        for loop in self.arms.values():
            q0 = loop.plan.q0
            loop.dmp.start_epoch(loop.dmp.GetMyMutableContextFromRoot(context),
                                       loop.plan.start_m)
            for coupling in (loop.coupling, loop.torque_coupling):
                if coupling is not None:
                    coupling.start_epoch(coupling.GetMyMutableContextFromRoot(context))
            loop.diff_ik.SetPositions(loop.diff_ik.GetMyMutableContextFromRoot(context), q0)
            if loop.command_filter is not None:
                loop.command_filter.set_initial_value(context, q0)
            loop.log.GetMutableLog(loop.log.GetMyMutableContextFromRoot(context)).Clear()
            for ilc in loop.learning_systems():
                ilc.start_epoch(ilc.GetMyMutableContextFromRoot(context))
        for log in self.object_logs.values():
            log.GetMutableLog(log.GetMyMutableContextFromRoot(context)).Clear()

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


#: How far (in plant steps) the holds sample before each controller sample.
HOLD_LEAD = 1e-3


def hold_offset_s(period: float, plant_step: float) -> float:
    """Offset (s) of the holds sampling the station for controllers of ``period`` (s):
    ``HOLD_LEAD`` plant steps (``plant_step``, s) before each controller sample, or 0 at the
    plant's own rate (see the module docstring)."""
    if period <= plant_step * (1.0 + 1e-9):
        return 0.0
    return period - HOLD_LEAD * plant_step


class StationSamples:
    """The station outputs the controllers read (of the simulated station, or of any Diagram
    with its ports, such as ``lcm_controller.RemoteStation``), each through one
    ``ZeroOrderHold`` at the controller rate, added when first asked for (an unread wrench costs
    nothing)."""

    def __init__(self, builder: DiagramBuilder, station: Diagram, period: float, offset: float):
        self._builder, self._station = builder, station
        self._period, self._offset = period, offset
        self.holds: dict[str, ZeroOrderHold] = {}

    def port(self, port_name: str) -> OutputPort:
        """The held ``port_name`` ("<arm>.wrench", "<arm>.true_force" or "<arm>.tool_pose")."""
        hold = self.holds.get(port_name)
        if hold is None:
            source = self._station.GetOutputPort(port_name)
            if port_name.endswith(".tool_pose"):
                model = ZeroOrderHold(self._period, AbstractValue.Make(RigidTransform()),
                                      self._offset)
            else:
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
) -> tuple[Diagram, LoopParts]:
    """Build the closed loop of ``scenario`` (see the module docstring) as a Diagram of its own.

    Args:
        scenario: a valid scenario with a task (as ``load_scenario`` returns it), not modified.
        meshcat: draw the station into it (``coupled_dmp.station.visualization.add_visualization``).
        label: the scenario's name, for error messages.
        plans: the task already resolved by ``coupled_dmp.station.task.plan_task`` (which checks
            gains and reachability); resolved here when omitted.

    Returns:
        The Diagram (no free input ports) and its :class:`LoopParts`.

    Raises:
        ValueError: a task whose gains or path are refused (``plan_task``), before anything is
            built.
    """
    builder = DiagramBuilder()
    parts = add_control_loop(builder, scenario, meshcat, label, plans)
    parts.diagram = builder.Build()
    parts.diagram.set_name("coupled_dmp_loop")
    return parts.diagram, parts


def add_control_loop(
    builder: DiagramBuilder,
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    label: str = "scenario",
    plans: dict[str, ArmPlan] | None = None,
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
    samples = StationSamples(builder, station, period, hold_offset_s(period, plant_step))
    zeros = builder.AddNamedSystem("zeros", ConstantVectorSource(np.zeros(3))).get_output_port()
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
        loops[arm_name] = add_arm_loop(builder, station, samples, scenario, plan, taps,
                                        plant_step, zeros)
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
    taps: int,
    plant_step: float,
    zeros: OutputPort,
) -> ArmLoop:
    """Add one arm's loop for ``plan`` (DMP, IK, command filter when ``taps`` > 1 at
    ``plant_step`` s, coupling, ILC, log) reading ``station``'s ports through ``samples`` and
    commanding its ``<arm>.position``; ``zeros`` is a 3-vector source of zeros."""
    name = plan.name
    task = plan.task
    rate_hz = float(scenario.controller_rate_hz)
    if plan.pose_dmp is None:
        dmp = builder.AddNamedSystem(f"{name}.dmp",
                                     DMPSystem(plan.dmp, rate_hz, orientation=plan.orientation))
    else:
        dmp = builder.AddNamedSystem(f"{name}.dmp", PoseDMPSystem(plan.pose_dmp, rate_hz))
    diff_ik = add_differential_ik(builder, plan.controller_plant, plan.tool_frame_name,
                                  1.0 / rate_hz, plan.q0, name=f"{name}.diff_ik")
    builder.Connect(dmp.GetOutputPort("pose"), diff_ik.GetInputPort("X_AE_desired"))
    command = diff_ik.GetOutputPort("joint_positions")
    command_filter = None
    if taps > 1:
        command_filter = add_command_filter(builder, command, taps, plant_step,
                                            f"{name}.command_filter")
        command = command_filter.output
    builder.Connect(command, station.GetInputPort(f"{name}.position"))

    coupling = _coupling_system(scenario, task, rate_hz)
    ilc = None
    if coupling is None:
        for port_name in ("velocity_coupling", "acceleration_coupling"):
            builder.Connect(zeros, dmp.GetInputPort(port_name))
        coupling_outputs = [zeros, zeros, zeros]
    else:
        builder.AddNamedSystem(f"{name}.coupling", coupling)
        _connect_coupling_inputs(builder, samples, coupling, dmp, scenario, name)
        for port_name in ("velocity_coupling", "acceleration_coupling"):
            builder.Connect(coupling.GetOutputPort(port_name), dmp.GetInputPort(port_name))
        coupling_outputs = [coupling.GetOutputPort(port_name) for port_name in (
            "velocity_coupling", "acceleration_coupling", "error")]
        if task.ilc.enabled:
            ilc = _add_ilc(builder, f"{name}.ilc", task, float(task.coupling.c), rate_hz, dmp,
                           coupling)

    torque_coupling, torque_ilc = (_add_torque_coupling(builder, samples, dmp, task, name,
                                                        rate_hz)
                                   if plan.pose_dmp is not None else (None, None))

    sizes = [size for _, size in LOG_LAYOUT]
    mux = builder.AddNamedSystem(f"{name}.log_signals", Multiplexer(sizes))
    sources = [
        dmp.GetOutputPort("phase"),
        dmp.GetOutputPort("position"),
        station.GetOutputPort(f"{name}.state"),
        samples.port(f"{name}.wrench"),
        *coupling_outputs,
        zeros if ilc is None else ilc.GetOutputPort("learned_coupling"),
        command,
        samples.port(f"{name}.true_force"),
    ]
    for index, source in enumerate(sources):
        builder.Connect(source, mux.get_input_port(index))
    log = builder.AddNamedSystem(f"{name}.log", VectorLogSink(sum(sizes), 1.0 / rate_hz))
    builder.Connect(mux.get_output_port(0), log.get_input_port())
    return ArmLoop(plan, dmp, diff_ik, command_filter, coupling, ilc, log, torque_coupling,
                   torque_ilc)


def _add_torque_coupling(builder: DiagramBuilder, samples: StationSamples, dmp: PoseDMPSystem,
                         task: ArmTaskConfig, name: str, rate_hz: float
                         ) -> tuple[CouplingSystem, ILCMemorySystem | None]:
    """The orientation's coupling to the measured wrist torque (and its ILC) of a pose DMP."""
    rotation = task.orientation_coupling
    coupling = builder.AddNamedSystem(f"{name}.torque_coupling", CouplingSystem(
        ForceCoupling(float(rotation.c), level_c2(rotation.level, rotation.c2),
                      level=rotation.level, n_dofs=3),
        rate_hz, MeasuredTorque(),
        desired_force=np.asarray(rotation.desired_torque_nm, dtype=float),
        coupled_axes=np.asarray(rotation.coupled_axes, dtype=bool),
        learned_coupling=rotation.learn))
    builder.Connect(samples.port(f"{name}.wrench"), coupling.GetInputPort("wrench"))
    for port_name in ("velocity_coupling", "acceleration_coupling"):
        builder.Connect(coupling.GetOutputPort(port_name),
                        dmp.GetInputPort(f"angular_{port_name}"))
    ilc = (_add_ilc(builder, f"{name}.torque_ilc", task, float(rotation.c), rate_hz, dmp,
                    coupling) if rotation.learn else None)
    return coupling, ilc


def _add_ilc(builder: DiagramBuilder, system_name: str, task: ArmTaskConfig, c: float,
             rate_hz: float, dmp: DMPSystem | PoseDMPSystem,
             coupling: CouplingSystem) -> ILCMemorySystem:
    """An ILCMemorySystem (the arm's ``ilc`` settings, gain ``c``) learning ``coupling``'s
    error over ``dmp``'s phase and feeding the learned term back to it."""
    memory = ILCMemory(3, n_kernels=task.ilc.n_kernels, alpha_x=task.motion.alpha_x,
                       q=task.ilc.q, l=task.ilc.l, c=c, update=task.ilc.update,
                       q_filter_hz=task.ilc.q_filter_hz)
    ilc = builder.AddNamedSystem(system_name, ILCMemorySystem(memory, rate_hz))
    builder.Connect(dmp.GetOutputPort("phase"), ilc.GetInputPort("phase"))
    builder.Connect(coupling.GetOutputPort("error"), ilc.GetInputPort("error"))
    builder.Connect(ilc.GetOutputPort("learned_coupling"),
                    coupling.GetInputPort("learned_coupling"))
    return ilc


def _coupling_system(scenario: Scenario, task: ArmTaskConfig,
                     rate_hz: float) -> CouplingSystem | None:
    """The arm's CouplingSystem, or None when it is neither coupled nor avoiding obstacles."""
    coupling = task.coupling
    avoidance = None
    if task.obstacle_avoidance.enabled:
        config = task.obstacle_avoidance
        names = config.obstacles or list(scenario.obstacles)
        centres = np.array([scenario.obstacles[obstacle].position_m for obstacle in names],
                           dtype=float)
        avoidance = ObstacleAvoidance(centres, gamma=config.gamma, beta=config.beta,
                                      distance_decay=config.distance_decay_per_m)
    if coupling.mode == "none":
        if avoidance is None:
            return None
        # Obstacle avoidance alone: a coupling with no coupled axis and c = 0 adds only C_a.
        return CouplingSystem(ForceCoupling(0.0, 0.0, level="velocity", n_dofs=3), rate_hz,
                              MeasuredForce(), coupled_axes=np.zeros(3, dtype=bool),
                              obstacle_avoidance=avoidance)
    schedule = coupling.desired_force
    desired_force = ForceSchedule(np.asarray(schedule.breaks, dtype=float),
                                  np.asarray(schedule.values_n, dtype=float),
                                  variable=schedule.variable,
                                  interpolation=schedule.interpolation)
    if coupling.mode == "virtual_spring":
        source = VirtualSpring(float(coupling.stiffness_n_per_m),
                               np.asarray(coupling.desired_distance_m, dtype=float))
    else:
        source = MeasuredForce()
    c2 = level_c2(coupling.level, coupling.c2)
    return CouplingSystem(
        ForceCoupling(float(coupling.c), c2, level=coupling.level, n_dofs=3),
        rate_hz,
        source,
        desired_force=desired_force,
        coupled_axes=np.asarray(coupling.coupled_axes, dtype=bool),
        leader_follower=float(coupling.leader_follower),
        learned_coupling=task.ilc.enabled,
        obstacle_avoidance=avoidance,
    )


def _connect_coupling_inputs(builder: DiagramBuilder, samples: StationSamples,
                             coupling: CouplingSystem, dmp: DMPSystem, scenario: Scenario,
                             name: str) -> None:
    """Connect the inputs ``coupling`` declared: only this arm's ports and the other's pose."""
    if coupling.HasInputPort("wrench"):
        builder.Connect(samples.port(f"{name}.wrench"), coupling.GetInputPort("wrench"))
    if coupling.HasInputPort("tool_pose"):
        builder.Connect(samples.port(f"{name}.tool_pose"), coupling.GetInputPort("tool_pose"))
    if coupling.HasInputPort("other_tool_pose"):
        (other,) = [arm for arm in scenario.arms if arm != name]
        builder.Connect(samples.port(f"{other}.tool_pose"),
                        coupling.GetInputPort("other_tool_pose"))
    if coupling.HasInputPort("phase"):
        builder.Connect(dmp.GetOutputPort("phase"), coupling.GetInputPort("phase"))
    if coupling.HasInputPort("dmp_position"):
        builder.Connect(dmp.GetOutputPort("position"), coupling.GetInputPort("dmp_position"))
        builder.Connect(dmp.GetOutputPort("velocity"), coupling.GetInputPort("dmp_velocity"))
