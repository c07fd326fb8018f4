"""Each arm's controller as a Diagram of its own, on what a real arm gives.

:func:`~coupled_dmp.station.loop.controllers.build_controller` returns an :class:`ArmController`
(or the same controller fused into one system, ``coupled_dmp.station.loop.fused_controller``):
the arm's coupled DMP, its coupling to the measured wrench (or to the other arm through the
virtual spring), the ILC and Drake's differential IK, running at the scenario's controller rate.
It reads only what a real iiwa with a wrist sensor gives:

- input ``position_measured`` (7; rad): the arm's measured joints (the driver's output of that
  name, or ``lcmt_iiwa_status.joint_position_measured``);
- input ``wrench`` (6; N m, N): ``[torque_T, force_T]``, the wrist sensor's raw reading about the
  tool's ``tool_tip``, in the ``tool_tip`` frame T (as ``lcmt_force_torque`` carries it): the
  environment's wrench on the tool plus the sensor's offset and, with
  ``sensor.reads_tool_weight``, the tool's own weight. :class:`WristTare` takes both out: the
  offset found by :meth:`ArmController.tare` (before each epoch, at rest) and the weight at the
  orientation of the measured joints;
- input ``other_position_measured`` (7; rad): the other arm's measured joints, only for the
  virtual spring (its tool position is their forward kinematics on the other arm's controller
  plant).

Inside, each input is sampled by a ``ZeroOrderHold`` ``hold_offset_s`` after each tick (just before
the next); the tool pose X_WT is the forward kinematics of the held joints on the arm's controller
plant, and the world-frame wrench is the tared reading turned by its rotation. The measured
velocities are not needed by this controller and are not an input. An ILC with
``ilc.compensate_tool_inertia`` also records the tool position of that forward kinematics, from
which it takes the tool's acceleration between epochs
(``coupled_dmp.controllers.systems.ilc_memory_system``).

Outputs: ``position`` (7; rad), the IK's joint command, a new value every controller period (the
joint driver's ``position`` input, through the command path's smoothing in simulation:
``coupled_dmp.station.loop.control_loop``); and, for the epoch's log, ``phase`` (1),
``desired_position`` (3; m, world: the DMP's y), ``wrench`` (12;
``[torque_W, force_W, torque_T, force_T]`` as the coupling read it), ``velocity_coupling``,
``acceleration_coupling`` (3; m), ``force_error`` (3; N, world, e = F - F_d) and
``learned_coupling`` (3; m). An arm with a second coupling (``task.second_coupling``, on other
axes: pressing a surface on z while a virtual spring to the other arm holds x and y) has a second
``CouplingSystem`` and ILC; their terms add to the first's before the DMP, and the logged
couplings, errors and learned terms are the sums (each axis has one coupling's).

:meth:`ArmController.start_epoch` puts it at the start of an epoch from the measured joints: the
IK integrator and the held joints at them, the DMP at its start, the couplings' memories cleared,
the ILC showing its current weights. The same Diagram runs in-process with the simulated station
(``coupled_dmp.station.loop.control_loop``) and against a robot over LCM
(``coupled_dmp.station.lcm.controller``). Units: m, rad, s, N; frames: world unless named.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsStatus,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    LeafSystem,
    OutputPort,
)
from pydrake.systems.primitives import Adder, ConstantVectorSource, ZeroOrderHold

from coupled_dmp.controllers.coupling import ForceCoupling, ObstacleAvoidance, level_c2
from coupled_dmp.controllers.force_sources import (
    ForceSchedule,
    MeasuredForce,
    MeasuredTorque,
    VirtualSpring,
)
from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.periodic_ilc import PeriodicILCMemory
from coupled_dmp.controllers.systems.coupling_system import CouplingSystem
from coupled_dmp.controllers.systems.dmp_system import DMPSystem, GoalSchedule
from coupled_dmp.controllers.systems.ilc_memory_system import ILCMemorySystem
from coupled_dmp.controllers.systems.periodic_dmp_system import PeriodicDMPSystem
from coupled_dmp.controllers.systems.pose_dmp_system import PoseDMPSystem
from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.loop.obstacle_distances import ArmGeometry, ObstacleDistances
from coupled_dmp.station.loop.task import ArmPlan
from coupled_dmp.station.scenario import ArmTaskConfig, Scenario
from coupled_dmp.station.scenario.schema import (
    CouplingConfig,
    ILCConfig,
    ilc_lead_samples,
    second_ilc_config,
)
from coupled_dmp.station.world.kinematics import add_differential_ik
from coupled_dmp.station.world.sensors import tool_weight_wrench

#: The log signals an :class:`ArmController` exports, with their sizes, in the log's order.
CONTROLLER_SIGNALS: tuple[tuple[str, int], ...] = (
    ("phase", 1),
    ("desired_position", 3),
    ("wrench", 12),
    ("velocity_coupling", 3),
    ("acceleration_coupling", 3),
    ("force_error", 3),
    ("learned_coupling", 3),
)


class ToolPose(LeafSystem):
    """Forward kinematics: ``position_measured`` (7; rad) -> ``tool_pose`` (abstract
    ``RigidTransform`` X_WT of ``tool_frame``, on ``plant``, an arm's controller plant) and
    ``tool_position`` (3; m, world), its translation."""

    def __init__(self, plant: MultibodyPlant, tool_frame: Frame) -> None:
        super().__init__()
        self._plant, self._frame = plant, tool_frame
        self._plant_context = plant.CreateDefaultContext()
        self._q = self.DeclareVectorInputPort("position_measured", NUM_ARM_JOINTS)
        self._pose_port = self.DeclareAbstractOutputPort(
            "tool_pose", lambda: AbstractValue.Make(RigidTransform()), self._calc)
        self.DeclareVectorOutputPort("tool_position", 3, self._calc_position)

    def pose(self, q: np.ndarray) -> RigidTransform:
        """X_WT at joint positions ``q`` (rad)."""
        self._plant.SetPositions(self._plant_context, q)
        return self._plant.CalcRelativeTransform(self._plant_context, self._plant.world_frame(),
                                                 self._frame)

    def _calc(self, context: Context, output: AbstractValue) -> None:
        output.set_value(self.pose(self._q.Eval(context)))

    def _calc_position(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._pose_port.Eval(context).translation())


class WorldWrench(LeafSystem):
    """The sensor's ``wrench`` ``[torque_T, force_T]`` (6; tool frame T) and ``tool_pose`` ->
    ``wrench`` ``[torque_W, force_W, torque_T, force_T]`` (12; N m, N), the station's layout."""

    def __init__(self) -> None:
        super().__init__()
        self._reading = self.DeclareVectorInputPort("wrench_tool", 6)
        self._pose = self.DeclareAbstractInputPort("tool_pose",
                                                   AbstractValue.Make(RigidTransform()))
        self.DeclareVectorOutputPort("wrench", 12, self._calc)

    def _calc(self, context: Context, output: BasicVector) -> None:
        reading = self._reading.Eval(context)
        rotation = self._pose.Eval(context).rotation().matrix()
        output.SetFromVector(np.concatenate([rotation @ reading[:3], rotation @ reading[3:],
                                             reading]))


#: Coupling modes whose error is a measured force (N), which the sensor's noise is on.
FORCE_MODES = ("environment", "measured_force")
#: A spread at rest below this (N, N m) is no noise: the readings of a noise-free simulated
#: sensor (round-off) or steadier than any real sensor resolves.
NOISE_FLOOR = 1e-3


def noise_std_world(readings: np.ndarray, R_WT: np.ndarray) -> np.ndarray:
    """The standard deviation of ``readings`` (n x 6, ``[torque_T, force_T]``, taken at rest at
    tool orientation ``R_WT``) along each world axis: ``[torque (N m), force (N)]`` (6), the
    tool-frame covariance turned to world; values below ``NOISE_FLOOR`` are 0."""
    readings = np.asarray(readings, dtype=float)
    if readings.shape[0] < 2:
        return np.zeros(6)
    stds = []
    for part in (readings[:, :3], readings[:, 3:]):
        covariance = R_WT @ np.cov(part, rowvar=False) @ R_WT.T
        stds.append(np.sqrt(np.clip(np.diag(covariance), 0.0, None)))
    std = np.concatenate(stds)
    std[std < NOISE_FLOOR] = 0.0
    return std


def tool_weight_constants(plant: MultibodyPlant, tool_frame: Frame
                          ) -> tuple[float, np.ndarray, np.ndarray]:
    """What the tool's weight at the wrist takes, from ``plant`` (an arm's controller plant):
    the mass (kg) of ``tool_frame``'s body, its centre of mass from the frame T, in T (m), and
    gravity (m/s^2, world)."""
    body = tool_frame.body()
    X_TB = tool_frame.GetFixedPoseInBodyFrame().inverse()
    return (float(body.default_mass()), X_TB @ np.asarray(body.default_com(), dtype=float),
            np.asarray(plant.gravity_field().gravity_vector(), dtype=float))


class WristOffset:
    """The wrist tare's part of a LeafSystem that reads the wrist sensor (a mixin): the sensor's
    offset as a numeric parameter (6; ``[torque_T, force_T]``, N m, N; tool frame T), set by
    :meth:`tare`, and the tool's own weight at an orientation, its mass and centre of mass from
    the arm's controller plant (:func:`~coupled_dmp.station.world.sensors.tool_weight_wrench`),
    taken out when the sensor reads it. Call :meth:`_declare_wrist_offset` in ``__init__``."""

    def _declare_wrist_offset(self, plant: MultibodyPlant, tool_frame: Frame,
                              with_weight: bool) -> None:
        self._mass, self._p_TC_T, self._gravity_W = tool_weight_constants(plant, tool_frame)
        self._with_weight = bool(with_weight)
        self._offset = self.DeclareNumericParameter(BasicVector(np.zeros(6)))

    def weight(self, R_WT: np.ndarray) -> np.ndarray:
        """The part of a reading that is the tool's weight at orientation ``R_WT`` (6; zeros for
        a sensor that does not read it)."""
        if not self._with_weight:
            return np.zeros(6)
        return tool_weight_wrench(self._mass, self._p_TC_T, R_WT, self._gravity_W)

    def tare(self, context: Context, readings: np.ndarray, R_WT: np.ndarray) -> np.ndarray:
        """Set the offset from ``readings`` (n x 6, ``[torque_T, force_T]``) taken at rest at
        tool orientation ``R_WT``: their mean less the tool's weight there; returns it. In this
        system's ``context``."""
        readings = np.asarray(readings, dtype=float)
        if readings.ndim != 2 or readings.shape[1] != 6 or readings.shape[0] < 1:
            raise ValueError(f"tare readings must have shape (n >= 1, 6), got {readings.shape}")
        offset = readings.mean(axis=0) - self.weight(R_WT)
        self.set_offset(context, offset)
        return offset

    def set_offset(self, context: Context, offset: np.ndarray) -> None:
        """Take ``offset`` (6; N m, N; tool frame) out of every reading, in this system's
        ``context``."""
        context.get_mutable_numeric_parameter(self._offset).SetFromVector(
            np.asarray(offset, dtype=float))

    def offset(self, context: Context) -> np.ndarray:
        """The offset now taken out (6; N m, N; tool frame), in this system's ``context``."""
        return context.get_numeric_parameter(self._offset).CopyToVector()


class WristTare(WristOffset, LeafSystem):
    """The wrist sensor's reading ``wrench_tool`` ``[torque_T, force_T]`` (6; N m, N; tool frame
    T) less the sensor's offset (set by a tare: :meth:`~WristOffset.tare`) and, when the sensor
    reads it (``with_weight``), the tool's own weight at the orientation of ``tool_pose``:
    ``wrench_tool`` out, the environment's wrench on the tool about T, in T."""

    def __init__(self, plant: MultibodyPlant, tool_frame: Frame, with_weight: bool) -> None:
        LeafSystem.__init__(self)
        self._declare_wrist_offset(plant, tool_frame, with_weight)
        self._reading = self.DeclareVectorInputPort("wrench_tool", 6)
        self._pose = self.DeclareAbstractInputPort("tool_pose",
                                                   AbstractValue.Make(RigidTransform()))
        self.DeclareVectorOutputPort("wrench_tool", 6, self._calc)

    def _calc(self, context: Context, output: BasicVector) -> None:
        reading = self._reading.Eval(context)
        offset = context.get_numeric_parameter(self._offset).get_value()
        tared = reading - offset
        if self._with_weight:
            tared = tared - self.weight(self._pose.Eval(context).rotation().matrix())
        output.SetFromVector(tared)


class HeldInputs:
    """What both controller forms do with their held inputs (a mixin for the Diagram of
    :class:`ArmController` and of ``fused_controller.FusedArmController``): the wrist tare and the
    held reading at rest. Needs ``self.wrench_hold`` (the reading's ``ZeroOrderHold``), and
    ``_wrist()`` (the :class:`WristOffset` system) and ``_pose_at(q)`` (X_WT at joints q, rad) of
    the form."""

    @property
    def reads_other_arm(self) -> bool:
        """Whether the controller has an ``other_position_measured`` input."""
        return self.HasInputPort("other_position_measured")

    def wrist_offset(self, root_context: Context) -> np.ndarray:
        """The wrist sensor's offset now taken out of every reading (6; ``[torque_T,
        force_T]``, N m, N), in the root context ``root_context``."""
        wrist = self._wrist()
        return wrist.offset(wrist.GetMyContextFromRoot(root_context))

    def _hold_reading_at_rest(self, root_context: Context, R_WT: np.ndarray) -> None:
        """The held wrist reading, until the first sample, as one that tares to zero: the
        offset plus the tool's weight at ``R_WT`` (the couplings read no force then)."""
        self.wrench_hold.GetMyMutableContextFromRoot(
            root_context).get_mutable_discrete_state_vector().SetFromVector(
            self.wrist_offset(root_context) + self._wrist().weight(R_WT))

    def set_wrist_offset(self, root_context: Context, offset: np.ndarray,
                         q_measured: np.ndarray) -> None:
        """Take ``offset`` (6; ``[torque_T, force_T]``, N m, N; e.g. an earlier tare's) out of
        every reading, the arm at rest at ``q_measured`` (rad); no readings taken."""
        wrist = self._wrist()
        wrist.set_offset(wrist.GetMyMutableContextFromRoot(root_context), offset)
        self._hold_reading_at_rest(
            root_context,
            self._pose_at(np.asarray(q_measured, dtype=float)).rotation().matrix())

    def tare(self, root_context: Context, readings: np.ndarray, q_measured: np.ndarray
             ) -> np.ndarray:
        """Tare the wrist reading (:class:`WristOffset`) from ``readings`` (n x 6, ``[torque_T,
        force_T]``, N m, N) taken at rest at the measured joints ``q_measured`` (rad), the held
        reading put at rest too; set the ILCs' noise gain from their spread; returns the offset
        (6) now taken out of every reading. Needs the form's ``plan`` and its ILC systems
        ``ilc``, ``second_ilc`` and ``torque_ilc`` (None where absent)."""
        R_WT = self._pose_at(np.asarray(q_measured, dtype=float)).rotation().matrix()
        wrist = self._wrist()
        offset = wrist.tare(wrist.GetMyMutableContextFromRoot(root_context), readings, R_WT)
        self._hold_reading_at_rest(root_context, R_WT)
        # The readings' spread at rest is the sensor's noise: the noise gain of the ILCs that
        # learn a force or a torque (per world axis, as their errors are).
        noise = noise_std_world(readings, R_WT)
        for ilc, coupling in ((self.ilc, self.plan.task.coupling),
                              (self.second_ilc, self.plan.task.second_coupling)):
            if (ilc is not None and coupling.mode in FORCE_MODES
                    and isinstance(ilc.memory, ILCMemory)):
                ilc.memory.set_noise_std(noise[3:])
        if self.torque_ilc is not None:
            self.torque_ilc.memory.set_noise_std(noise[:3])
        return offset


class ArmController(HeldInputs, Diagram):
    """One arm's controller (see the module docstring); build with
    :func:`~coupled_dmp.station.loop.controllers.build_controller`."""

    def __init__(self, scenario: Scenario, plan: ArmPlan, other_plan: ArmPlan | None,
                 hold_offset_s: float) -> None:
        super().__init__()
        self.plan = plan
        name, task = plan.name, plan.task
        rate_hz = float(scenario.controller_rate_hz)
        period = 1.0 / rate_hz
        builder = DiagramBuilder()
        zeros = builder.AddNamedSystem("zeros", ConstantVectorSource(np.zeros(3))).get_output_port()

        # The measured joints, held just before each tick, and the tool pose from them.
        self.position_hold = builder.AddNamedSystem(
            "position_measured.hold", ZeroOrderHold(period, NUM_ARM_JOINTS, hold_offset_s))
        builder.ExportInput(self.position_hold.get_input_port(), "position_measured")
        self.tool_pose = builder.AddNamedSystem("tool_pose",
                                                ToolPose(plan.controller_plant, plan.tool_frame))
        builder.Connect(self.position_hold.get_output_port(), self.tool_pose.get_input_port())
        # The sensor's tool-frame reading, held likewise, and turned to world by that pose.
        self.wrench_hold = builder.AddNamedSystem(
            "wrench.hold", ZeroOrderHold(period, 6, hold_offset_s))
        builder.ExportInput(self.wrench_hold.get_input_port(), "wrench")
        self.wrist_tare = builder.AddNamedSystem("wrist_tare", WristTare(
            plan.controller_plant, plan.tool_frame, scenario.sensor.reads_tool_weight))
        builder.Connect(self.wrench_hold.get_output_port(),
                        self.wrist_tare.GetInputPort("wrench_tool"))
        builder.Connect(self.tool_pose.GetOutputPort("tool_pose"),
                        self.wrist_tare.GetInputPort("tool_pose"))
        world = builder.AddNamedSystem("world_wrench", WorldWrench())
        builder.Connect(self.wrist_tare.GetOutputPort("wrench_tool"),
                        world.GetInputPort("wrench_tool"))
        builder.Connect(self.tool_pose.GetOutputPort("tool_pose"), world.GetInputPort("tool_pose"))
        self.world_wrench: OutputPort = world.GetOutputPort("wrench")

        schedule = task.motion.goal_schedule
        goals = None if schedule is None else GoalSchedule(schedule.times_s, schedule.goals_m,
                                                           plan.dmp.goal)
        if plan.periodic:
            self.dmp = builder.AddNamedSystem(
                "dmp", PeriodicDMPSystem(plan.dmp, rate_hz, orientation=plan.orientation))
        elif plan.pose_dmp is None:
            self.dmp = builder.AddNamedSystem(
                "dmp", DMPSystem(plan.dmp, rate_hz, orientation=plan.orientation,
                                 goal_schedule=goals))
        else:
            self.dmp = builder.AddNamedSystem("dmp", PoseDMPSystem(plan.pose_dmp, rate_hz,
                                                                   goal_schedule=goals))
        self.diff_ik: DifferentialInverseKinematicsIntegrator = add_differential_ik(
            builder, plan.controller_plant, plan.tool_frame_name, period, plan.q0, name="diff_ik")
        builder.Connect(self.dmp.GetOutputPort("pose"), self.diff_ik.GetInputPort("X_AE_desired"))
        builder.ExportOutput(self.diff_ik.GetOutputPort("joint_positions"), "position")

        self.other_position_hold: ZeroOrderHold | None = None
        self.other_tool_pose: ToolPose | None = None

        self.coupling = _coupling_system(scenario, task, task.coupling, rate_hz,
                                         with_avoidance=True, learned=task.ilc.enabled)
        self.ilc: ILCMemorySystem | None = None
        # A second coupling (``task.second_coupling``) on other axes: its terms add to the
        # first's, and so do its error and learned term in the logs (the axes are disjoint).
        self.second_coupling: CouplingSystem | None = None
        self.second_ilc: ILCMemorySystem | None = None
        second_ilc = second_ilc_config(task)
        if task.second_coupling is not None and self.coupling is not None:
            self.second_coupling = _coupling_system(scenario, task, task.second_coupling,
                                                    rate_hz, with_avoidance=False,
                                                    learned=second_ilc.enabled)
        learned: list[OutputPort] = []
        if self.coupling is None:
            for port_name in ("velocity_coupling", "acceleration_coupling"):
                builder.Connect(zeros, self.dmp.GetInputPort(port_name))
            coupling_outputs = [zeros, zeros, zeros]
        else:
            couplings = [("coupling", self.coupling), ("second_coupling", self.second_coupling)]
            couplings = [(key, system) for key, system in couplings if system is not None]
            for key, system in couplings:
                builder.AddNamedSystem(key, system)
                self._connect_coupling_inputs(builder, scenario, system, other_plan, period,
                                              hold_offset_s)
            coupling_outputs = []
            for port_name in ("velocity_coupling", "acceleration_coupling", "error"):
                coupling_outputs.append(_sum_of(builder, f"{port_name}.sum", [
                    system.GetOutputPort(port_name) for _, system in couplings]))
            for port_name, port in zip(("velocity_coupling", "acceleration_coupling"),
                                       coupling_outputs):
                builder.Connect(port, self.dmp.GetInputPort(port_name))
            if task.ilc.enabled:
                self.ilc = _add_ilc(builder, "ilc", task, task.ilc, rate_hz, self.dmp,
                                    self.coupling, self._tool_inertia(task))
                learned.append(self.ilc.GetOutputPort("learned_coupling"))
            if self.second_coupling is not None and second_ilc.enabled:
                self.second_ilc = _add_ilc(builder, "second_ilc", task, second_ilc, rate_hz,
                                           self.dmp, self.second_coupling)
                learned.append(self.second_ilc.GetOutputPort("learned_coupling"))

        self.torque_coupling: CouplingSystem | None = None
        self.torque_ilc: ILCMemorySystem | None = None
        if task.orientation_coupling.enabled:
            self._add_torque_coupling(builder, task, rate_hz)
        elif plan.pose_dmp is not None:
            # A taught orientation, not coupled: nothing adds to its angular terms.
            for port_name in ("velocity_coupling", "acceleration_coupling"):
                builder.Connect(zeros, self.dmp.GetInputPort(f"angular_{port_name}"))

        signals = [
            self.dmp.GetOutputPort("phase"),
            self.dmp.GetOutputPort("position"),
            self.world_wrench,
            *coupling_outputs,
            _sum_of(builder, "learned_coupling.sum", learned) if learned else zeros,
        ]
        for (signal_name, _), port in zip(CONTROLLER_SIGNALS, signals):
            builder.ExportOutput(port, signal_name)
        builder.BuildInto(self)
        self.set_name(f"{name}.controller")

    # ------------------------------------------------------------------ building
    def _connect_coupling_inputs(self, builder: DiagramBuilder, scenario: Scenario,
                                 coupling: CouplingSystem,
                                 other_plan: ArmPlan | None, period: float,
                                 hold_offset_s: float) -> None:
        """Connect the inputs ``coupling`` declared: this arm's wrench and pose, the other's
        (its joints held every ``period`` s at ``hold_offset_s``, as this arm's)."""
        if coupling.HasInputPort("wrench"):
            builder.Connect(self.world_wrench, coupling.GetInputPort("wrench"))
        if coupling.HasInputPort("tool_pose"):
            builder.Connect(self.tool_pose.GetOutputPort("tool_pose"),
                            coupling.GetInputPort("tool_pose"))
        if coupling.HasInputPort("other_tool_pose"):  # one spring an arm (validate_scenario)
            if other_plan is None:
                raise ValueError(f"task.arms.{self.plan.name}.coupling: the virtual spring needs "
                                 "the other arm's task (its controller plant)")
            self.other_position_hold = builder.AddNamedSystem(
                "other_position_measured.hold",
                ZeroOrderHold(period, NUM_ARM_JOINTS, hold_offset_s))
            builder.ExportInput(self.other_position_hold.get_input_port(),
                                "other_position_measured")
            self.other_tool_pose = builder.AddNamedSystem(
                "other_tool_pose", ToolPose(other_plan.controller_plant, other_plan.tool_frame))
            builder.Connect(self.other_position_hold.get_output_port(),
                            self.other_tool_pose.get_input_port())
            builder.Connect(self.other_tool_pose.GetOutputPort("tool_pose"),
                            coupling.GetInputPort("other_tool_pose"))
        if coupling.HasInputPort("obstacle_distances"):
            distances = builder.AddNamedSystem("obstacle_distances", ObstacleDistances(
                ArmGeometry(scenario, self.plan.name), _avoided_centres(scenario, self.plan.task)))
            builder.Connect(self.position_hold.get_output_port(),
                            distances.GetInputPort("position_measured"))
            builder.Connect(distances.GetOutputPort("distances"),
                            coupling.GetInputPort("obstacle_distances"))
        if coupling.HasInputPort("phase"):
            builder.Connect(self.dmp.GetOutputPort("phase"), coupling.GetInputPort("phase"))
        if coupling.HasInputPort("dmp_position"):
            builder.Connect(self.dmp.GetOutputPort("position"),
                            coupling.GetInputPort("dmp_position"))
            builder.Connect(self.dmp.GetOutputPort("velocity"),
                            coupling.GetInputPort("dmp_velocity"))

    def _tool_inertia(self, task: ArmTaskConfig) -> tuple[float, np.ndarray, OutputPort] | None:
        """``tool_inertia`` of this arm, from the tool position of its forward kinematics."""
        return tool_inertia(self.plan, self.tool_pose.GetOutputPort("tool_position"))

    def _add_torque_coupling(self, builder: DiagramBuilder, task: ArmTaskConfig,
                             rate_hz: float) -> None:
        """The orientation's coupling to the measured torque (and its ILC) of a pose DMP."""
        rotation = task.orientation_coupling
        self.torque_coupling = builder.AddNamedSystem("torque_coupling", CouplingSystem(
            ForceCoupling(float(rotation.c), level_c2(rotation.level, rotation.c2),
                          level=rotation.level, n_dofs=3),
            rate_hz, MeasuredTorque(),
            desired_force=np.asarray(rotation.desired_torque_nm, dtype=float),
            coupled_axes=np.asarray(rotation.coupled_axes, dtype=bool),
            learned_coupling=rotation.learn))
        builder.Connect(self.world_wrench, self.torque_coupling.GetInputPort("wrench"))
        for port_name in ("velocity_coupling", "acceleration_coupling"):
            builder.Connect(self.torque_coupling.GetOutputPort(port_name),
                            self.dmp.GetInputPort(f"angular_{port_name}"))
        if rotation.learn:
            self.torque_ilc = _add_ilc(builder, "torque_ilc", task, task.ilc, rate_hz, self.dmp,
                                       self.torque_coupling)

    # ------------------------------------------------------------------ running
    def learning_systems(self) -> list[ILCMemorySystem]:
        """The controller's ILC systems."""
        return [system for system in (self.ilc, self.second_ilc, self.torque_ilc)
                if system is not None]

    def held_tool_pose(self, root_context: Context) -> RigidTransform:
        """X_WT of the held measured joints (the tool pose the couplings read), in the root
        context ``root_context``."""
        return self.tool_pose.GetOutputPort("tool_pose").Eval(
            self.tool_pose.GetMyContextFromRoot(root_context))

    def ik_positions(self, root_context: Context) -> np.ndarray:
        """The IK's joint positions (rad; the command), in the root context."""
        return self.diff_ik.GetMyContextFromRoot(root_context).get_discrete_state(
            0).CopyToVector()

    def ik_status(self, root_context: Context) -> DifferentialInverseKinematicsStatus | None:
        """The status of the IK's last step, in the root context; None when the integrator
        does not keep it (it logs a warning instead)."""
        context = self.diff_ik.GetMyContextFromRoot(root_context)
        if context.num_discrete_state_groups() < 2:
            return None
        return DifferentialInverseKinematicsStatus(
            int(context.get_discrete_state(1).GetAtIndex(0)))

    def _wrist(self) -> WristTare:
        return self.wrist_tare

    def _pose_at(self, q: np.ndarray) -> RigidTransform:
        return self.tool_pose.pose(q)

    def start_epoch(self, root_context: Context, q_measured: np.ndarray,
                    q_other_measured: np.ndarray | None = None) -> None:
        """Put the controller at the start of an epoch from the measured joints (rad):
        ``q_measured`` (this arm's) and ``q_other_measured`` (the other's, for the virtual
        spring); see the module docstring. The root context's other states are left alone."""
        q = np.asarray(q_measured, dtype=float)
        self.diff_ik.SetPositions(self.diff_ik.GetMyMutableContextFromRoot(root_context), q)
        start_held_joints(root_context, self.plan.name, self.position_hold, q,
                          self.other_position_hold, q_other_measured)
        self._hold_reading_at_rest(
            root_context, self.tool_pose.pose(q).rotation().matrix())
        self.dmp.start_epoch(self.dmp.GetMyMutableContextFromRoot(root_context),
                             self.plan.start_m)
        for coupling in (self.coupling, self.second_coupling, self.torque_coupling):
            if coupling is not None:
                coupling.start_epoch(coupling.GetMyMutableContextFromRoot(root_context))
        for ilc in self.learning_systems():
            ilc.start_epoch(ilc.GetMyMutableContextFromRoot(root_context))


def tool_inertia(plan: ArmPlan, tool_position: OutputPort
                 ) -> tuple[float, np.ndarray, OutputPort] | None:
    """(tool mass (kg), coupled axes, ``tool_position``: the port of the tool's position) for an
    ILC that adds the tool's inertia back to the wrist reading's error
    (``ilc.compensate_tool_inertia`` of ``plan``'s task), else None. The mass is that of the
    tool frame's body on the controller plant: what lies beyond the sensor."""
    if not plan.task.ilc.compensate_tool_inertia:
        return None
    return (float(plan.tool_frame.body().default_mass()),
            np.asarray(plan.task.coupling.coupled_axes, dtype=bool), tool_position)


def start_held_joints(root_context: Context, arm_name: str, position_hold: ZeroOrderHold,
                      q_measured: np.ndarray, other_position_hold: ZeroOrderHold | None,
                      q_other_measured: np.ndarray | None) -> None:
    """A controller's held joints at the start of an epoch: this arm's ``q_measured`` and, for
    the virtual spring (``other_position_hold``), the other arm's ``q_other_measured`` (rad),
    which that needs."""
    position_hold.GetMyMutableContextFromRoot(
        root_context).get_mutable_discrete_state_vector().SetFromVector(q_measured)
    if other_position_hold is not None:
        if q_other_measured is None:
            raise ValueError(f"{arm_name} arm: the virtual spring's controller starts from the "
                             "other arm's measured joints too")
        other_position_hold.GetMyMutableContextFromRoot(
            root_context).get_mutable_discrete_state_vector().SetFromVector(
            np.asarray(q_other_measured, dtype=float))


#: How far (in plant steps) the holds sample before each controller sample.
HOLD_LEAD = 1e-3


def hold_offset(period: float, plant_step: float) -> float:
    """Offset (s) of the holds sampling the station for controllers of ``period`` (s):
    ``HOLD_LEAD`` plant steps (``plant_step``, s) before each controller sample, or 0 at the
    plant's own rate."""
    if period <= plant_step * (1.0 + 1e-9):
        return 0.0
    return period - HOLD_LEAD * plant_step


def _add_ilc(builder: DiagramBuilder, system_name: str, task: ArmTaskConfig, ilc: ILCConfig,
             rate_hz: float, dmp: DMPSystem | PoseDMPSystem | PeriodicDMPSystem,
             coupling: CouplingSystem,
             tool_inertia: tuple[float, np.ndarray, OutputPort] | None = None) -> ILCMemorySystem:
    """An ILCMemorySystem (the settings ``ilc``, one of the arm's, its lead ``ilc.lead_s`` in
    samples of ``rate_hz``, the gain c of ``coupling``'s ``ForceCoupling``) learning
    ``coupling``'s error over ``dmp``'s phase and feeding the learned term back to it; with
    ``tool_inertia`` (mass, coupled axes, tool position port) it adds the tool's inertia back to
    that error."""
    if isinstance(dmp, PeriodicDMPSystem):
        # Over the phase within a period, learned per epoch from all its periods.
        memory = PeriodicILCMemory(3, n_kernels=ilc.n_kernels, q=ilc.q, l=ilc.l,
                                   c=coupling.force_coupling.c, q_filter_hz=ilc.q_filter_hz,
                                   lead_samples=ilc_lead_samples(ilc, rate_hz))
    else:
        memory = ilc_memory(task, ilc, rate_hz, coupling.force_coupling.c)
    per_period = (isinstance(memory, PeriodicILCMemory)
                  and bool(task.motion.periodic.learn_per_period))
    ilc = _add_ilc_memory(builder, system_name, memory, rate_hz, dmp.GetOutputPort("phase"),
                          coupling.GetOutputPort("error"), tool_inertia, per_period)
    builder.Connect(ilc.GetOutputPort("learned_coupling"),
                    coupling.GetInputPort("learned_coupling"))
    return ilc


def ilc_memory(task: ArmTaskConfig, ilc: ILCConfig, rate_hz: float, c: float) -> ILCMemory:
    """The ``ILCMemory`` of the settings ``ilc`` (one of the arm's ``task``), its lead
    ``ilc.lead_s`` in samples of ``rate_hz``, learning through the coupling gain ``c`` (m/N)."""
    return ILCMemory(3, n_kernels=ilc.n_kernels, alpha_x=task.motion.alpha_x, q=ilc.q, l=ilc.l,
                     c=c, update=ilc.update, q_filter_hz=ilc.q_filter_hz,
                     lead_samples=ilc_lead_samples(ilc, rate_hz),
                     noise_gain=bool(ilc.noise_gain))


def _add_ilc_memory(builder: DiagramBuilder, system_name: str,
                    memory: ILCMemory | PeriodicILCMemory, rate_hz: float, phase: OutputPort,
                    error: OutputPort,
                    tool_inertia: tuple[float, np.ndarray, OutputPort] | None = None,
                    per_period: bool = False) -> ILCMemorySystem:
    """An ILCMemorySystem named ``system_name`` on ``memory``, recording ``phase`` and
    ``error`` at ``rate_hz`` and, with ``tool_inertia`` (mass, coupled axes, tool position
    port), the tool's position; its ``learned_coupling`` output left to the caller."""
    mass, axes, position = tool_inertia if tool_inertia is not None else (0.0, None, None)
    ilc = builder.AddNamedSystem(system_name, ILCMemorySystem(memory, rate_hz, mass, axes,
                                                              per_period=per_period))
    if position is not None:
        builder.Connect(position, ilc.GetInputPort("tool_position"))
    builder.Connect(phase, ilc.GetInputPort("phase"))
    builder.Connect(error, ilc.GetInputPort("error"))
    return ilc


def _sum_of(builder: DiagramBuilder, system_name: str, ports: list[OutputPort]) -> OutputPort:
    """``ports`` (3 each) summed by an ``Adder`` named ``system_name``; a lone port itself."""
    if len(ports) == 1:
        return ports[0]
    adder = builder.AddNamedSystem(system_name, Adder(len(ports), 3))
    for index, port in enumerate(ports):
        builder.Connect(port, adder.get_input_port(index))
    return adder.get_output_port()


def _avoided_centres(scenario: Scenario, task: ArmTaskConfig) -> np.ndarray:
    """Centres (m, world, shape (n, 3)) of the obstacles the arm's avoidance names (all the
    scenario's when it names none), in that order."""
    names = task.obstacle_avoidance.obstacles or list(scenario.obstacles)
    return np.array([scenario.obstacles[name].position_m for name in names], dtype=float)


def _coupling_system(scenario: Scenario, task: ArmTaskConfig, coupling: CouplingConfig,
                     rate_hz: float, with_avoidance: bool,
                     learned: bool) -> CouplingSystem | None:
    """The CouplingSystem of ``coupling`` (one of the arm's) with, when ``with_avoidance``, the
    arm's obstacle avoidance, adding a learned term when ``learned``; None when it is neither
    coupled nor avoiding obstacles."""
    avoidance = None
    if with_avoidance and task.obstacle_avoidance.enabled:
        config = task.obstacle_avoidance
        avoidance = ObstacleAvoidance(_avoided_centres(scenario, task), gamma=config.gamma,
                                      beta=config.beta,
                                      distance_decay=config.distance_decay_per_m)
    # Without a spatial decay the distances would not change the term: no geometry query.
    nearest = (avoidance is not None and avoidance.distance_decay > 0.0
               and task.obstacle_avoidance.distance_from == "nearest_geometry")
    if coupling.mode == "none":
        if avoidance is None:
            return None
        # Obstacle avoidance alone: a coupling with no coupled axis and c = 0 adds only C_a.
        return CouplingSystem(ForceCoupling(0.0, 0.0, level="velocity", n_dofs=3), rate_hz,
                              MeasuredForce(), coupled_axes=np.zeros(3, dtype=bool),
                              obstacle_avoidance=avoidance, obstacle_distances=nearest)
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
        learned_coupling=bool(learned),
        obstacle_avoidance=avoidance,
        obstacle_distances=nearest,
    )
