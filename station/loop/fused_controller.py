"""Each arm's controller with its whole sample in one system, for a loop that costs less.

:class:`FusedArmController` is :class:`~coupled_dmp.station.loop.arm_controller.ArmController`
(the same ports and methods, the same numbers to round-off) with the forward kinematics, the
wrist tare, the world-frame wrench, the couplings, the ILC's look-up, the DMP's step and the
differential IK done by one Python system per arm, :class:`ArmStep`, in one cache entry and one
periodic update at the controller rate, on plain floats, instead of a dozen systems and their
ports. The IK is Drake's differential-IK step solved in closed form where no joint limit binds
and by Drake's QP where one would (``coupled_dmp.station.world.kinematics.ClosedFormDiffIK``).
Around :class:`ArmStep` only Drake's C++ systems run: the ``ZeroOrderHold`` s that sample the
measured signals just before each tick, a ``Demultiplexer`` for the log's signals and, with
learning, the ``VectorLogSink`` inside each ``ILCMemorySystem`` recording the epoch's samples.

Outputs besides :class:`ArmController` 's: ``position_rate`` (7; rad/s), the command's change
over the period that starts at the last update divided by the period, which the in-process loop
can integrate (``build_diagram(..., ramp_commands=True)``:
``coupled_dmp.station.loop.control_loop.CommandRamp``, a C++ ``Integrator``) into the command
ramped from one sample to the next, instead of the moving average updated at every plant step.

It runs a task with a position DMP (``task.motion``, fitted or taught, with a goal schedule or
not), its coupling (measured force, virtual spring or a virtual surface, any level, with the
leader-follower factor, the learned term, the tool-inertia compensation and the obstacle
avoidance) and a second coupling on other axes. Tasks with the torque coupling, a taught
orientation or a periodic motion run the Diagram form (:func:`fused_form_refusal`);
``controller_form: fused`` in the scenario asks for this form and is refused for them, naming
the field. Why a second form: ``bench/loop.py`` measures both in the same run
(docs/performance.md, issue 23).

Timing, the same as the Diagram's: the update at ``t_k`` reads the held signals (sampled just
before ``t_k``) and the state ``(y_k, z_k, x_k)``; the log and the ILC's recorder read, at
``t_k``, the same sample the update uses; the pose the IK tracks at ``t_k`` is ``y_k`` with the
task's fixed orientation. Units: m, rad, s, N; frames: world unless named.
"""

from __future__ import annotations

from operator import mul

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsStatus
from pydrake.systems.framework import (
    Context,
    Diagram,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
    ValueProducer,
)
from pydrake.systems.primitives import Demultiplexer, ZeroOrderHold

from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.systems.coupling_system import CouplingSystem
from coupled_dmp.controllers.systems.dmp_system import GoalSchedule
from coupled_dmp.controllers.systems.ilc_memory_system import ILCMemorySystem
from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.loop.arm_controller import (
    CONTROLLER_SIGNALS,
    HeldInputs,
    ToolPose,
    WristOffset,
    _add_ilc_memory,
    _coupling_system,
    ilc_memory,
    start_held_joints,
    tool_inertia,
)
from coupled_dmp.station.loop.obstacle_distances import ArmGeometry, ObstacleDistances
from coupled_dmp.station.loop.task import ArmPlan
from coupled_dmp.station.scenario import Scenario
from coupled_dmp.station.scenario.schema import second_ilc_config
from coupled_dmp.station.world.kinematics import ClosedFormDiffIK

#: The vector :class:`ArmStep` outputs each sample, (name, size) in order: the log's signals
#: (``CONTROLLER_SIGNALS``), then what the ILCs record: each coupling's own error (N, world) and
#: the tool position (m, world; for the tool-inertia compensation).
SAMPLE_LAYOUT: tuple[tuple[str, int], ...] = CONTROLLER_SIGNALS + (
    ("first_error", 3),
    ("second_error", 3),
    ("tool_position", 3),
)
#: The size of the DMP's state in :class:`ArmStep`.
_DMP_STATE = 10  # y (3), z (3), x (1), the DMP's velocity (3)


def fused_form_refusal(plan: ArmPlan) -> tuple[str, str] | None:
    """Why ``plan``'s task needs the Diagram form: (the scenario field, the reason), or None
    when :class:`FusedArmController` runs it."""
    task = plan.task
    field = f"task.arms.{plan.name}"
    if plan.periodic:
        return (f"{field}.motion.periodic", "a periodic motion")
    if task.orientation_coupling.enabled:
        return (f"{field}.orientation_coupling", "the torque coupling")
    if plan.pose_dmp is not None:
        return (f"{field}.motion", "an orientation DMP (a taught orientation)")
    return None


class ArmStep(WristOffset, LeafSystem):
    """One arm's whole controller sample (see the module docstring), one Python system.

    Input ports: ``position_measured`` (7; rad, held), ``wrench_tool`` (6; ``[torque_T,
    force_T]``, N m, N, the raw reading, held), and when the couplings need them
    ``other_position_measured`` (7; rad, held) and ``obstacle_distances`` (n; m).

    Outputs: ``sample`` (``SAMPLE_LAYOUT``), the values of the current sample; ``position`` (7;
    rad), the IK's joint command; ``position_rate`` (7; rad/s), its change at the last update
    over the period. State: the DMP's ``(y, z, x, velocity)``, each coupling's previous C
    (velocity-acceleration level), the IK's joint positions, their rate and its last status;
    numeric parameter: the wrist sensor's offset (6, tool frame; :class:`WristOffset`).

    The couplings are :class:`~coupled_dmp.controllers.systems.coupling_system.CouplingSystem`
    objects used for their arithmetic only (``terms``), so that both forms compute the same
    numbers with the same code; they are not part of any Diagram.
    """

    def __init__(self, scenario: Scenario, plan: ArmPlan, couplings: list[CouplingSystem],
                 memories: list[ILCMemory | None], other_plan: ArmPlan | None,
                 n_distances: int, rate_hz: float) -> None:
        LeafSystem.__init__(self)
        self._plan = plan
        self._dmp = plan.dmp
        self._time_step = 1.0 / float(rate_hz)
        self._orientation = RotationMatrix(plan.orientation)
        schedule = plan.task.motion.goal_schedule
        self._goals = None if schedule is None else GoalSchedule(
            schedule.times_s, schedule.goals_m, plan.dmp.goal)
        self._couplings = couplings
        self._memories = memories
        self._kinematics = ToolPose(plan.controller_plant, plan.tool_frame)
        self.ik = ClosedFormDiffIK(plan.controller_plant, plan.tool_frame, self._time_step,
                                   plan.q0)
        self._other_kinematics = (None if other_plan is None
                                  else ToolPose(other_plan.controller_plant, other_plan.tool_frame))
        self._declare_wrist_offset(plan.controller_plant, plan.tool_frame,
                                   scenario.sensor.reads_tool_weight)
        # The same as floats for ``_weight_values``: the weight (N, world) and the centre of mass.
        self._weight_W = (self._mass * self._gravity_W).tolist()
        self._p_TC_T_values = np.asarray(self._p_TC_T, dtype=float).tolist()

        self._q = self.DeclareVectorInputPort("position_measured", NUM_ARM_JOINTS)
        self._reading = self.DeclareVectorInputPort("wrench_tool", 6)
        tickets = {self._q.ticket(), self._reading.ticket(), self.all_state_ticket(),
                   self.all_parameters_ticket()}
        self._other_q = None
        if other_plan is not None:
            self._other_q = self.DeclareVectorInputPort("other_position_measured",
                                                        NUM_ARM_JOINTS)
            tickets.add(self._other_q.ticket())
        self._distances = None
        if n_distances:
            self._distances = self.DeclareVectorInputPort("obstacle_distances", n_distances)
            tickets.add(self._distances.ticket())
        if any(coupling.desired_force_varies_in_time for coupling in couplings):
            tickets.add(self.time_ticket())
        start = np.zeros(_DMP_STATE)
        start[:3] = plan.dmp.y0
        start[6] = 1.0
        self._dmp_state = self.DeclareDiscreteState(start)
        # Per coupling: its previous C (3) and whether there is one (1).
        self._previous_size = 4 * max(1, len(couplings))
        self._previous = self.DeclareDiscreteState(self._previous_size)
        self._stores_previous = any(coupling.uses_previous for coupling in couplings)
        # The IK's own joint positions (rad) and the status of its last step.
        self._ik_positions = self.DeclareDiscreteState(np.asarray(plan.q0, dtype=float))
        self._ik_status = self.DeclareDiscreteState(
            [float(int(DifferentialInverseKinematicsStatus.kSolutionFound))])
        self.DeclarePeriodicDiscreteUpdateEvent(self._time_step, 0.0, self._update)

        self._size = sum(size for _, size in SAMPLE_LAYOUT)
        # The sample's values: (the ``sample`` vector as floats, C_v and C_a summed, each
        # coupling's C, the DMP's state).
        self._values = self.DeclareCacheEntry(
            "sample", ValueProducer(allocate=lambda: AbstractValue.Make(([], [], [], [], [])),
                                    calc=self._calc_sample),
            prerequisites_of_calc=tickets)
        self.DeclareVectorOutputPort(
            "sample", self._size,
            lambda context, output: output.SetFromVector(self._values.Eval(context)[0]),
            prerequisites_of_calc={self._values.ticket()})
        self.DeclareStateOutputPort("position", self._ik_positions)
        # The command's rate over the period that starts at the last update (rad/s): for the
        # in-process ramp (``control_loop.CommandRamp``, a C++ ``Integrator``) when asked for.
        self._ik_slope = self.DeclareDiscreteState(NUM_ARM_JOINTS)
        self.DeclareStateOutputPort("position_rate", self._ik_slope)

    # ------------------------------------------------------------------ kinematics
    def pose_at(self, q: np.ndarray) -> RigidTransform:
        """X_WT at joint positions ``q`` (rad)."""
        return self._kinematics.pose(q)

    # ------------------------------------------------------------------ epochs
    def start_epoch(self, context: Context, q_measured: np.ndarray) -> None:
        """The DMP at its start (``plan.start_m``), no previous coupling and the IK at the
        measured joints ``q_measured`` (rad), in ``context`` (this system's)."""
        dmp = self._dmp
        dmp.reset(self._plan.start_m)
        state = np.zeros(_DMP_STATE)
        state[:3] = dmp.y
        state[3:6] = dmp.z
        state[6] = dmp.x
        context.get_mutable_discrete_state(self._dmp_state).SetFromVector(state)
        context.get_mutable_discrete_state(self._previous).SetZero()
        context.get_mutable_discrete_state(self._ik_positions).SetFromVector(
            np.asarray(q_measured, dtype=float))
        context.get_mutable_discrete_state(self._ik_slope).SetZero()
        context.get_mutable_discrete_state(self._ik_status).SetFromVector(
            [float(int(DifferentialInverseKinematicsStatus.kSolutionFound))])

    def ik_positions(self, context: Context) -> np.ndarray:
        """The IK's joint positions (rad), the command, in ``context`` (this system's)."""
        return context.get_discrete_state(self._ik_positions).CopyToVector()

    def ik_status(self, context: Context) -> DifferentialInverseKinematicsStatus:
        """The status of the IK's last step, in ``context`` (this system's)."""
        return DifferentialInverseKinematicsStatus(
            int(context.get_discrete_state(self._ik_status).GetAtIndex(0)))

    # ------------------------------------------------------------------ the sample
    def _calc_sample(self, context: Context, value: AbstractValue) -> None:
        # What the Diagram form's systems compute at a sample, in their order: the tool pose
        # from the held joints (ToolPose), the tared reading (WristTare) turned to world
        # (WorldWrench), each coupling's terms (CouplingSystem) with the ILC's F_c at the
        # DMP's phase, their sums (Adder); on plain floats (numpy's per-call cost on 3-vectors
        # would be most of the work), the same products to round-off.
        X_WT = self._kinematics.pose(self._q.Eval(context))
        rotation = X_WT.rotation().matrix().tolist()
        tared = [r - o for r, o in zip(self._reading.Eval(context).tolist(),
                                       context.get_numeric_parameter(
                                           self._offset).get_value().tolist())]
        if self._with_weight:
            tared = [t - w for t, w in zip(tared, self._weight_values(rotation))]
        torque, force = tared[:3], tared[3:]
        wrench = ([sum(map(mul, row, torque)) for row in rotation]
                  + [sum(map(mul, row, force)) for row in rotation] + tared)
        position = X_WT.translation().tolist()
        other_position = None
        if self._other_q is not None:
            other_position = self._other_kinematics.pose(
                self._other_q.Eval(context)).translation().tolist()
        dmp_state = context.get_discrete_state(self._dmp_state).value().tolist()
        phase = dmp_state[6]
        previous_state = context.get_discrete_state(self._previous).value().tolist()
        velocity_sum = acceleration_sum = error_sum = learned_sum = None
        errors, couplings = [], []
        time_s = context.get_time()
        for index, (coupling, memory) in enumerate(zip(self._couplings, self._memories)):
            learned = None if memory is None else memory.learned(phase).tolist()
            previous = None
            if coupling.uses_previous and previous_state[4 * index + 3] > 0.0:
                previous = previous_state[4 * index:4 * index + 3]
            avoidance = None
            if coupling.avoids_obstacles:
                distances = None if self._distances is None else self._distances.Eval(context)
                avoidance = coupling.avoidance_at(np.array(dmp_state[:3]),
                                                  np.array(dmp_state[7:10]), distances).tolist()
            force = coupling.force_from(wrench, position, other_position)
            terms = coupling.terms(force, coupling.desired_force_at(time_s, phase), learned,
                                   previous, avoidance)
            if terms is None:  # not finite: the core names the culprit
                terms = coupling.terms_with_core(np.asarray(force), time_s, phase,
                                                 None if learned is None else np.asarray(learned),
                                                 previous, avoidance)
            velocity, acceleration, error, total = terms
            if velocity_sum is None:
                velocity_sum, acceleration_sum, error_sum = velocity, acceleration, error
            else:
                velocity_sum = [a + b for a, b in zip(velocity_sum, velocity)]
                acceleration_sum = [a + b for a, b in zip(acceleration_sum, acceleration)]
                error_sum = [a + b for a, b in zip(error_sum, error)]
            if learned is not None:
                learned_sum = (learned if learned_sum is None
                               else [a + b for a, b in zip(learned_sum, learned)])
            errors.append(error)
            couplings.append(total)
        zeros = [0.0] * 3
        if velocity_sum is None:
            velocity_sum = acceleration_sum = error_sum = zeros
        errors += [zeros] * (2 - len(errors))
        sample = ([phase] + dmp_state[:3] + wrench + velocity_sum + acceleration_sum
                  + error_sum + (learned_sum or zeros) + errors[0] + errors[1] + position)
        value.set_value((sample, velocity_sum, acceleration_sum, couplings, dmp_state))

    def _weight_values(self, rotation: list[list[float]]) -> list[float]:
        """``weight`` on floats, at the rows of R_WT: ``[torque_T, force_T]`` of the tool's
        weight (``tool_weight_wrench``'s products)."""
        force = [sum(map(mul, column, self._weight_W)) for column in zip(*rotation)]
        p = self._p_TC_T_values
        return [p[1] * force[2] - p[2] * force[1], p[2] * force[0] - p[0] * force[2],
                p[0] * force[1] - p[1] * force[0]] + force

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        _, velocity, acceleration, couplings, state = self._values.Eval(context)
        goal = None if self._goals is None else self._goals(context.get_time()).tolist()
        y, z, x, yd = self._dmp.advance(self._time_step, state[:3], state[3:6], state[6],
                                        velocity, acceleration, goal)
        discrete_state.set_value(self._dmp_state, y + z + [x] + yd)
        # The IK towards the DMP's position at t_k (the state before this update) with the
        # task's orientation, as the Diagram form's integrator reads the DMP's pose output.
        q_now = context.get_discrete_state(self._ik_positions).value()
        q_ik, status = self.ik.step(q_now, RigidTransform(self._orientation, state[:3]))
        discrete_state.set_value(self._ik_positions, q_ik)
        discrete_state.set_value(self._ik_slope, (q_ik - q_now) / self._time_step)
        discrete_state.set_value(self._ik_status, [float(int(status))])
        if self._stores_previous:
            previous = []
            for total in couplings:
                previous += total + [1.0]
            previous += [0.0] * (self._previous_size - len(previous))
            discrete_state.set_value(self._previous, previous)


class FusedArmController(HeldInputs, Diagram):
    """One arm's controller with its sample in :class:`ArmStep` (see the module docstring);
    build with :func:`~coupled_dmp.station.loop.controllers.build_controller`. Its ports and
    methods are :class:`~coupled_dmp.station.loop.arm_controller.ArmController` 's."""

    def __init__(self, scenario: Scenario, plan: ArmPlan, other_plan: ArmPlan | None,
                 hold_offset_s: float) -> None:
        super().__init__()
        refusal = fused_form_refusal(plan)
        if refusal is not None:
            raise ValueError(f"{refusal[0]}: controller_form 'fused' does not run {refusal[1]}; "
                             "use controller_form 'auto' or 'diagram'")
        self.plan = plan
        name, task = plan.name, plan.task
        rate_hz = float(scenario.controller_rate_hz)
        period = 1.0 / rate_hz
        builder = DiagramBuilder()

        # The couplings and their ILC settings, the first coupling's then the second's.
        couplings: list[CouplingSystem] = []
        ilcs = []
        first = _coupling_system(scenario, task, task.coupling, rate_hz, with_avoidance=True,
                                 learned=task.ilc.enabled)
        second_ilc = second_ilc_config(task)
        if first is not None:
            couplings.append(first)
            ilcs.append(task.ilc)
            if task.second_coupling is not None:
                couplings.append(_coupling_system(scenario, task, task.second_coupling, rate_hz,
                                                  with_avoidance=False,
                                                  learned=second_ilc.enabled))
                ilcs.append(second_ilc)
        memories: list[ILCMemory | None] = [
            ilc_memory(task, ilc, rate_hz, coupling.force_coupling.c) if ilc.enabled else None
            for coupling, ilc in zip(couplings, ilcs)]
        reads_other = any(coupling.HasInputPort("other_tool_pose") for coupling in couplings)
        if reads_other and other_plan is None:
            raise ValueError(f"task.arms.{name}.coupling: the virtual spring needs the other "
                             "arm's task (its controller plant)")
        avoidance = couplings[0].obstacle_avoidance if couplings else None
        nearest = bool(couplings) and couplings[0].HasInputPort("obstacle_distances")
        n_distances = avoidance.obstacles.shape[0] if nearest else 0
        # The couplings' arithmetic (not systems of this Diagram), as ArmController names them.
        self.coupling: CouplingSystem | None = couplings[0] if couplings else None
        self.second_coupling: CouplingSystem | None = (couplings[1] if len(couplings) > 1
                                                       else None)
        self.step = builder.AddNamedSystem("step", ArmStep(
            scenario, plan, couplings, memories, other_plan if reads_other else None,
            n_distances, rate_hz))

        self.position_hold = builder.AddNamedSystem(
            "position_measured.hold", ZeroOrderHold(period, NUM_ARM_JOINTS, hold_offset_s))
        builder.ExportInput(self.position_hold.get_input_port(), "position_measured")
        builder.Connect(self.position_hold.get_output_port(),
                        self.step.GetInputPort("position_measured"))
        self.wrench_hold = builder.AddNamedSystem("wrench.hold",
                                                  ZeroOrderHold(period, 6, hold_offset_s))
        builder.ExportInput(self.wrench_hold.get_input_port(), "wrench")
        builder.Connect(self.wrench_hold.get_output_port(), self.step.GetInputPort("wrench_tool"))
        self.other_position_hold: ZeroOrderHold | None = None
        if reads_other:
            self.other_position_hold = builder.AddNamedSystem(
                "other_position_measured.hold",
                ZeroOrderHold(period, NUM_ARM_JOINTS, hold_offset_s))
            builder.ExportInput(self.other_position_hold.get_input_port(),
                                "other_position_measured")
            builder.Connect(self.other_position_hold.get_output_port(),
                            self.step.GetInputPort("other_position_measured"))
        if n_distances:
            distances = builder.AddNamedSystem("obstacle_distances", ObstacleDistances(
                ArmGeometry(scenario, name), avoidance.obstacles))
            builder.Connect(self.position_hold.get_output_port(),
                            distances.GetInputPort("position_measured"))
            builder.Connect(distances.GetOutputPort("distances"),
                            self.step.GetInputPort("obstacle_distances"))

        builder.ExportOutput(self.step.GetOutputPort("position"), "position")
        builder.ExportOutput(self.step.GetOutputPort("position_rate"), "position_rate")

        signals = builder.AddNamedSystem("sample", Demultiplexer(
            [size for _, size in SAMPLE_LAYOUT]))
        builder.Connect(self.step.GetOutputPort("sample"), signals.get_input_port())
        ports = {signal_name: signals.get_output_port(index)
                 for index, (signal_name, _) in enumerate(SAMPLE_LAYOUT)}
        for signal_name, _ in CONTROLLER_SIGNALS:
            builder.ExportOutput(ports[signal_name], signal_name)

        # The recorders of the ILCs: each its own coupling's error at the DMP's phase.
        self.ilc: ILCMemorySystem | None = None
        self.second_ilc: ILCMemorySystem | None = None
        self.torque_ilc: ILCMemorySystem | None = None
        for index, memory in enumerate(memories):
            if memory is None:
                continue
            system = _add_ilc_memory(builder, ("ilc", "second_ilc")[index], memory, rate_hz,
                                     ports["phase"],
                                     ports[("first_error", "second_error")[index]],
                                     tool_inertia(plan, ports["tool_position"]) if index == 0
                                     else None)
            if index == 0:
                self.ilc = system
            else:
                self.second_ilc = system
        builder.BuildInto(self)
        self.set_name(f"{name}.controller")

    # ------------------------------------------------------------------ running
    def learning_systems(self) -> list[ILCMemorySystem]:
        """The controller's ILC systems."""
        return [system for system in (self.ilc, self.second_ilc) if system is not None]

    def held_tool_pose(self, root_context: Context) -> RigidTransform:
        """X_WT of the held measured joints (the tool pose the couplings read), in the root
        context ``root_context``."""
        return self.step.pose_at(self.position_hold.get_output_port().Eval(
            self.position_hold.GetMyContextFromRoot(root_context)))

    def ik_positions(self, root_context: Context) -> np.ndarray:
        """The IK's joint positions (rad; the command), in the root context."""
        return self.step.ik_positions(self.step.GetMyContextFromRoot(root_context))

    def ik_status(self, root_context: Context) -> DifferentialInverseKinematicsStatus:
        """The status of the IK's last step, in the root context."""
        return self.step.ik_status(self.step.GetMyContextFromRoot(root_context))

    def _wrist(self) -> ArmStep:
        return self.step

    def _pose_at(self, q: np.ndarray) -> RigidTransform:
        return self.step.pose_at(q)

    def start_epoch(self, root_context: Context, q_measured: np.ndarray,
                    q_other_measured: np.ndarray | None = None) -> None:
        """Put the controller at the start of an epoch from the measured joints (rad), as
        :meth:`ArmController.start_epoch` does."""
        q = np.asarray(q_measured, dtype=float)
        start_held_joints(root_context, self.plan.name, self.position_hold, q,
                          self.other_position_hold, q_other_measured)
        self._hold_reading_at_rest(root_context, self.step.pose_at(q).rotation().matrix())
        self.step.start_epoch(self.step.GetMyMutableContextFromRoot(root_context), q)
        for ilc in self.learning_systems():
            ilc.start_epoch(ilc.GetMyMutableContextFromRoot(root_context))


def uses_fused_form(scenario: Scenario, plan: ArmPlan) -> bool:
    """Whether ``plan``'s arm runs :class:`FusedArmController`: ``controller_form`` "fused", or
    "auto" for a task it runs (``fused_form_refusal``)."""
    form = scenario.controller_form
    if form == "diagram":
        return False
    if form == "fused":
        return True
    return fused_form_refusal(plan) is None

