"""Differential inverse kinematics for one arm, and a reachability check for DMP paths.

``add_differential_ik`` adds Drake's C++ ``DifferentialInverseKinematicsIntegrator``: it turns the
desired tool pose X_WT (an abstract ``RigidTransform``, e.g. ``DMPSystem``'s ``pose`` output) into
joint position commands (rad) for the station's ``<arm>.position``, with the joint position
and velocity limits of the controller plant and a nominal posture (joint centering in the null
space of the tool's Jacobian).

Drake 1.51.1 also has the newer ``DifferentialInverseKinematicsSystem`` (and ``...Controller``);
it needs a ``CollisionChecker`` built on a ``RobotDiagram`` and takes its goals as a ``BusValue``.
The integrator works on the controller plant the station already builds, so it is used here.

``check_reachable`` runs Drake's ``InverseKinematics`` on points of a path (e.g. a DMP rollout and
its goal) with the fixed tool orientation, so that a goal out of reach is reported before a run;
``require_reachable`` raises with the arm and the points named.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
    InverseKinematics,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable
from pydrake.solvers import Solve
from pydrake.systems.framework import DiagramBuilder

from coupled_dmp.controllers.validation import (
    as_finite_array,
    require_non_negative,
    require_positive,
)
from coupled_dmp.station.scenario import ArmConfig, Scenario
from coupled_dmp.station.world.station import make_controller_plant, tool_model_name


def find_frame(plant: MultibodyPlant, frame: Frame | str) -> Frame:
    """The frame ``frame`` of ``plant``: a ``Frame``, a unique name (``"tool_tip"``) or a scoped
    name (``"pad_tool::tool_tip"``)."""
    if isinstance(frame, Frame):
        return frame
    if "::" in frame:
        instance_name, _, frame_name = frame.rpartition("::")
        return plant.GetFrameByName(frame_name, plant.GetModelInstanceByName(instance_name))
    return plant.GetFrameByName(frame)


def add_differential_ik(
    builder: DiagramBuilder,
    controller_plant: MultibodyPlant,
    tool_frame_name: str,
    time_step: float,
    q_nominal: np.ndarray,
    centering_gain: float = 1.0,
    velocity_limit_scale: float = 1.0,
    max_tool_speed: float | None = None,
    name: str | None = None,
) -> DifferentialInverseKinematicsIntegrator:
    """Add a ``DifferentialInverseKinematicsIntegrator`` for one arm to ``builder``.

    Ports of the returned system (Drake's names): input ``X_AE_desired`` (abstract
    ``RigidTransform``, the desired X_WT of the tool frame in world, m), output
    ``joint_positions`` (n_q, rad), a discrete state updated every ``time_step`` (no direct
    feedthrough). Before each epoch set the integrator's state to the arm's starting joint
    positions: ``system.SetPositions(system.GetMyMutableContextFromRoot(root), q0)``.

    Args:
        builder: where the system is added.
        controller_plant: finalized plant holding this arm only (its base welded to world, the tool
            welded to the flange); its frames are in the same world frame as the station's.
        tool_frame_name: the tracked frame T (e.g. ``"tool_tip"`` or ``"pad_tool::tool_tip"``).
        time_step: period of the integration and of the commands (s), e.g. the plant's step.
        q_nominal: nominal posture (rad), shape (n_q,), for joint centering.
        centering_gain: joint-centering gain K (1/s), >= 0: the null-space motion tries to achieve
            v = K (q_nominal - q).
        velocity_limit_scale: fraction (0, 1] of the plant's joint velocity limits to allow.
        max_tool_speed: limit on each component of the tool's translational velocity (m/s), or
            None for no limit.
        name: system name; ``"<model instance of the tool frame>_diff_ik"`` by default.

    Joint position limits are the plant's; infinite limits stay unbounded.
    """
    require_positive("time_step", time_step)
    require_non_negative("centering_gain", centering_gain)
    scale = require_positive("velocity_limit_scale", velocity_limit_scale)
    if scale > 1.0:
        raise ValueError(f"velocity_limit_scale must lie in (0, 1], got {velocity_limit_scale!r}")
    if not controller_plant.is_finalized():
        raise ValueError("controller_plant must be finalized, got a plant still being built")
    tool_frame = find_frame(controller_plant, tool_frame_name)
    q_nominal = as_finite_array("q_nominal", q_nominal, (controller_plant.num_positions(),))
    parameters = differential_ik_parameters(controller_plant, q_nominal, centering_gain, scale,
                                            max_tool_speed)
    integrator = DifferentialInverseKinematicsIntegrator(
        controller_plant, tool_frame, time_step, parameters
    )
    if name is None:
        instance = controller_plant.GetModelInstanceName(tool_frame.model_instance())
        name = f"{instance}_diff_ik"
    integrator.set_name(name)
    return builder.AddSystem(integrator)


def differential_ik_parameters(controller_plant: MultibodyPlant, q_nominal: np.ndarray,
                               centering_gain: float = 1.0, velocity_limit_scale: float = 1.0,
                               max_tool_speed: float | None = None
                               ) -> DifferentialInverseKinematicsParameters:
    """The parameters of :func:`add_differential_ik` (its arguments' meaning) for Drake's
    differential IK on ``controller_plant``: the nominal posture and its centering gain, the
    plant's joint position limits and its velocity limits scaled, an optional tool speed limit
    (m/s per component). The time step is the caller's to set."""
    n_q = controller_plant.num_positions()
    n_v = controller_plant.num_velocities()
    scale = float(velocity_limit_scale)
    parameters = DifferentialInverseKinematicsParameters(n_q, n_v)
    parameters.set_nominal_joint_position(q_nominal)
    parameters.set_joint_centering_gain(centering_gain * np.eye(n_q))
    parameters.set_joint_position_limits(
        (controller_plant.GetPositionLowerLimits(), controller_plant.GetPositionUpperLimits())
    )
    parameters.set_joint_velocity_limits(
        (
            scale * controller_plant.GetVelocityLowerLimits(),
            scale * controller_plant.GetVelocityUpperLimits(),
        )
    )
    if max_tool_speed is not None:
        speed = require_positive("max_tool_speed", max_tool_speed)
        parameters.set_end_effector_translational_velocity_limits(
            np.full(3, -speed), np.full(3, speed)
        )
    return parameters


class ClosedFormDiffIK:
    """One step of Drake's ``DifferentialInverseKinematicsIntegrator`` (as
    :func:`add_differential_ik` configures it), solved in closed form wherever no limit binds.

    Drake's step solves a QP (OSQP) each sample: the largest alpha in [0, 1] with J v = alpha V
    (V the pose error over the step, J the tool's spatial-velocity Jacobian, both in world),
    joint position and velocity limits on v, and, in J's null space, v nearest K (q_nominal -
    q). Where the limits do not bind, alpha = 1 and that QP's solution is the closed form
    ``v = J+ V + (I - J+ J) K (q_nominal - q)``, J+ = J^T (J J^T)^-1: one 6 x 6 solve instead of
    a solver's iterations (the same v to round-off: OSQP polishes this QP's solution). Where a
    limit would bind (the closed form's v outside a velocity limit, or q + v dt outside a
    position limit; near a singularity v grows past the velocity limits) or J J^T is singular,
    the step is Drake's QP (``DoDifferentialInverseKinematics``) itself. The state is the IK's
    own joint positions q (rad), integrated q + v dt, as the integrator's.

    Args:
        controller_plant: the arm's controller plant (finalized; revolute joints, v = qdot).
        tool_frame: the tracked frame T, or its name (``find_frame``).
        time_step: the step dt (s), > 0.
        q_nominal: nominal posture (rad), (n_q,).
        centering_gain: joint-centering gain K (1/s), >= 0.
        velocity_limit_scale: fraction (0, 1] of the plant's velocity limits.
    """

    def __init__(self, controller_plant: MultibodyPlant, tool_frame: Frame | str,
                 time_step: float, q_nominal: np.ndarray, centering_gain: float = 1.0,
                 velocity_limit_scale: float = 1.0) -> None:
        self._dt = require_positive("time_step", time_step)
        require_non_negative("centering_gain", centering_gain)
        scale = require_positive("velocity_limit_scale", velocity_limit_scale)
        if scale > 1.0:
            raise ValueError(f"velocity_limit_scale must lie in (0, 1], got "
                             f"{velocity_limit_scale!r}")
        if not controller_plant.is_finalized():
            raise ValueError("controller_plant must be finalized, got a plant still being built")
        if not controller_plant.IsVelocityEqualToQDot():
            raise ValueError("ClosedFormDiffIK needs a plant whose velocities are the position "
                             "derivatives (revolute or prismatic joints)")
        self._plant = controller_plant
        self._frame = find_frame(controller_plant, tool_frame)
        self._world = controller_plant.world_frame()
        self._context = controller_plant.CreateDefaultContext()
        n_q = controller_plant.num_positions()
        self._q_nominal = as_finite_array("q_nominal", q_nominal, (n_q,)).copy()
        self._gain = float(centering_gain)
        # (lower, upper) per joint, as floats for ``_within``.
        self._q_bounds = list(zip(controller_plant.GetPositionLowerLimits().tolist(),
                                  controller_plant.GetPositionUpperLimits().tolist()))
        self._v_bounds = list(zip((scale * controller_plant.GetVelocityLowerLimits()).tolist(),
                                  (scale * controller_plant.GetVelocityUpperLimits()).tolist()))
        self._parameters = differential_ik_parameters(controller_plant, self._q_nominal,
                                                      self._gain, scale)
        self._parameters.set_time_step(self._dt)
        #: Steps solved by Drake's QP since construction (the closed form did not hold).
        self.qp_steps = 0

    @property
    def time_step(self) -> float:
        """The step dt (s)."""
        return self._dt

    def step(self, q: np.ndarray, X_WT_desired: RigidTransform
             ) -> tuple[np.ndarray, DifferentialInverseKinematicsStatus]:
        """The IK's joint positions (rad) one step on from ``q``, towards the tool pose
        ``X_WT_desired`` (world), and the step's status (the QP's, where it solved it; "no
        solution" leaves q where it was, as the integrator does)."""
        plant, context, dt = self._plant, self._context, self._dt
        plant.SetPositions(context, q)
        X_WT = plant.CalcRelativeTransform(context, self._world, self._frame)
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, self._frame,
                                              _ORIGIN, self._world, self._world)
        # The pose error over the step, [angular; linear] as Drake's ComputePoseDiffInCommonFrame.
        rotation_error = X_WT_desired.rotation().multiply(X_WT.rotation().inverse())
        angle_axis = rotation_error.ToAngleAxis()
        V = np.concatenate([angle_axis.axis() * angle_axis.angle(),
                            X_WT_desired.translation() - X_WT.translation()]) / dt
        # v = c + J^T (J J^T)^-1 (V - J c), c = K (q_nominal - q): the closed form above.
        centering = self._gain * (self._q_nominal - q)
        try:
            weights = np.linalg.solve(J @ J.T, V - J @ centering)
        except np.linalg.LinAlgError:
            weights = None
        if weights is not None:
            v = centering + J.T @ weights
            q_next = q + dt * v
            # Near a singularity v grows past the velocity limits, and the QP takes the step.
            if (_within(v.tolist(), self._v_bounds)
                    and _within(q_next.tolist(), self._q_bounds)):
                return q_next, DifferentialInverseKinematicsStatus.kSolutionFound
        self.qp_steps += 1
        result = DoDifferentialInverseKinematics(plant, context, X_WT_desired, self._frame,
                                                 self._parameters)
        if result.status == DifferentialInverseKinematicsStatus.kNoSolutionFound:
            return np.array(q, dtype=float), result.status
        return q + dt * result.joint_velocities, result.status


_ORIGIN = np.zeros(3)


def _within(values: list[float], bounds: list[tuple[float, float]]) -> bool:
    """Whether every value lies in its (lower, upper) bound (a NaN does not)."""
    return all(lower <= value <= upper for value, (lower, upper) in zip(values, bounds))


# ---------------------------------------------------------------------- reachability
@dataclass(frozen=True)
class UnreachablePoint:
    """A path point that ``InverseKinematics`` could not reach.

    Attributes:
        index: its row in the ``positions`` given to ``check_reachable``.
        position: the point p_WT (m, world), shape (3,).
    """

    index: int
    position: np.ndarray


def solve_tool_ik(
    controller_plant: MultibodyPlant,
    tool_frame: Frame | str,
    position: np.ndarray,
    orientation: RotationMatrix,
    q_seed: np.ndarray,
    position_tolerance: float = 1e-4,
    orientation_tolerance: float = 1e-3,
    joint_margin: float = 0.0,
) -> np.ndarray | None:
    """Joint positions (rad) placing ``tool_frame`` at ``position`` (m, world) with rotation
    ``orientation`` (R_WT), within the plant's joint limits, closest to ``q_seed``; None if the
    solver finds none.

    Args:
        position_tolerance: half-width of the box around ``position`` (m), per axis.
        orientation_tolerance: bound on the angle between the tool's and the wanted rotation (rad).
        joint_margin: how far (rad, >= 0) inside each joint limit the solution must stay.
    """
    frame = find_frame(controller_plant, tool_frame)
    position = as_finite_array("position", position, (3,))
    n_q = controller_plant.num_positions()
    q_seed = as_finite_array("q_seed", q_seed, (n_q,))
    tolerance = require_positive("position_tolerance", position_tolerance)
    margin = require_non_negative("joint_margin", joint_margin)
    lower = controller_plant.GetPositionLowerLimits() + margin
    upper = controller_plant.GetPositionUpperLimits() - margin
    if np.any(lower > upper):
        raise ValueError(f"joint_margin {joint_margin!r} rad leaves no room between the joint "
                         f"limits of '{frame.name()}'s arm")
    ik = InverseKinematics(controller_plant, with_joint_limits=False)
    program = ik.get_mutable_prog()
    program.AddBoundingBoxConstraint(lower, upper, ik.q())
    world = controller_plant.world_frame()
    ik.AddPositionConstraint(
        frameB=frame,
        p_BQ=np.zeros(3),
        frameA=world,
        p_AQ_lower=position - tolerance,
        p_AQ_upper=position + tolerance,
    )
    ik.AddOrientationConstraint(
        frameAbar=world,
        R_AbarA=RotationMatrix(orientation),
        frameBbar=frame,
        R_BbarB=RotationMatrix(),
        theta_bound=require_positive("orientation_tolerance", orientation_tolerance),
    )
    program.AddQuadraticErrorCost(np.eye(n_q), q_seed, ik.q())
    result = Solve(program, np.clip(q_seed, lower, upper))
    return result.GetSolution(ik.q()) if result.is_success() else None


def check_reachable(
    controller_plant: MultibodyPlant,
    tool_frame: Frame | str,
    positions: np.ndarray,
    orientation: RotationMatrix,
    q_seed: np.ndarray,
    position_tolerance: float = 1e-4,
    orientation_tolerance: float = 1e-3,
) -> list[UnreachablePoint]:
    """The points of a path that the tool cannot reach with the fixed orientation.

    Solves ``solve_tool_ik`` for each row of ``positions`` (m, world), shape (n, 3), in order,
    seeding each with the previous solution (``q_seed`` for the first and after a failure), so a
    continuous path is followed through one posture family. Pass a subsampled path (tens of
    points, each a nonlinear program) rather than every controller sample.

    Returns:
        the unreachable points, in path order; empty when all are reachable.
    """
    positions = as_finite_array("positions", np.atleast_2d(positions), (None, 3))
    n_q = controller_plant.num_positions()
    q_seed = as_finite_array("q_seed", q_seed, (n_q,))
    def solve(position: np.ndarray, seed: np.ndarray) -> np.ndarray | None:
        return solve_tool_ik(controller_plant, tool_frame, position, orientation, seed,
                             position_tolerance, orientation_tolerance)

    unreachable = []
    seed = q_seed
    for index, position in enumerate(positions):
        solution = solve(position, seed)
        if solution is None and seed is not q_seed:
            solution = solve(position, q_seed)
        if solution is None:
            unreachable.append(UnreachablePoint(index, position.copy()))
            seed = q_seed
        else:
            seed = solution
    return unreachable


def require_reachable(
    arm: str,
    controller_plant: MultibodyPlant,
    tool_frame: Frame | str,
    positions: np.ndarray,
    orientation: RotationMatrix,
    q_seed: np.ndarray,
    **tolerances: float,
) -> None:
    """Raise ``ValueError`` naming ``arm`` and the points if ``check_reachable`` finds any."""
    unreachable = check_reachable(
        controller_plant, tool_frame, positions, orientation, q_seed, **tolerances
    )
    if not unreachable:
        return
    frame = find_frame(controller_plant, tool_frame)
    listed = ", ".join(
        f"#{point.index} ({point.position[0]:.3f}, {point.position[1]:.3f}, "
        f"{point.position[2]:.3f}) m"
        for point in unreachable[:5]
    )
    more = f" and {len(unreachable) - 5} more" if len(unreachable) > 5 else ""
    raise ValueError(
        f"{arm} arm: {len(unreachable)} of {len(np.atleast_2d(positions))} path points are out "
        f"of reach of frame '{frame.name()}' with the fixed tool orientation (world frame): "
        f"{listed}{more}"
    )


# ---------------------------------------------------------------------- one arm of a scenario
#: Elbow-up, wrist-down posture used as IK seed and nominal (rad).
NOMINAL_POSITIONS_RAD = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0])

#: Tool z pointing down (-z_W), tool x along -x_W, y along +y_W.
R_WT_DOWN = RotationMatrix(np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]))


def R_WT_facing(direction_W: np.ndarray) -> RotationMatrix:
    """Tool orientation with z along ``direction_W`` (horizontal) and x pointing down."""
    z = np.asarray(direction_W, float) / np.linalg.norm(direction_W)
    x = np.array([0.0, 0.0, -1.0])
    y = np.cross(z, x)
    return RotationMatrix(np.column_stack([x, y, z]))


def solve_arm_ik(
    arm_name: str,
    arm: ArmConfig,
    X_WT: RigidTransform,
    q_nominal: np.ndarray = NOMINAL_POSITIONS_RAD,
    position_tolerance_m: float = 1e-6,
    angle_tolerance_rad: float = 1e-5,
    joint_margin_rad: float = 0.15,
) -> np.ndarray:
    """Joint positions (rad) that put the arm's ``tool_tip`` at ``X_WT`` (m, in world).

    :func:`solve_tool_ik` on the arm's controller plant, with tight tolerances:
    minimises ``|q - q_nominal|^2`` subject to the pose (within the tolerances) and to the joint
    limits shrunk by ``joint_margin_rad``. Raises ``RuntimeError`` if the solver fails.
    """
    plant = make_controller_plant(arm_name, arm)
    q = solve_tool_ik(plant, f"{tool_model_name(arm_name)}::tool_tip",
                              X_WT.translation(), X_WT.rotation(), q_nominal,
                              position_tolerance=position_tolerance_m,
                              orientation_tolerance=angle_tolerance_rad,
                              joint_margin=joint_margin_rad)
    if q is None:
        raise RuntimeError(f"IK failed for arm {arm_name!r} at p_WT = {X_WT.translation()}")
    return q


def manipulability(arm_name: str, arm: ArmConfig, q: np.ndarray) -> float:
    """Yoshikawa's measure sqrt(det(J J^T)) of the tool_tip's translational Jacobian (m)."""
    plant = make_controller_plant(arm_name, arm)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    tool_tip = plant.GetFrameByName("tool_tip", plant.GetModelInstanceByName(
        tool_model_name(arm_name)))
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kQDot, tool_tip, np.zeros(3), plant.world_frame(),
        plant.world_frame())
    return float(np.sqrt(np.linalg.det(J @ J.T)))


def reachability_table(scenario: Scenario, arm_name: str, R_WT: RotationMatrix,
                       xs: list[float], zs: list[float], y_offset: float = 0.0) -> list[str]:
    """Rows 'x z manipulability' over a grid of tool positions (blank where IK fails)."""
    arm = scenario.arms[arm_name]
    y = arm.base.xyz_m[1] + y_offset
    rows = []
    for z in zs:
        cells = []
        for x in xs:
            try:
                q = solve_arm_ik(arm_name, arm, RigidTransform(R_WT, [x, y, z]))
                cells.append(f"{manipulability(arm_name, arm, q):6.3f}")
            except RuntimeError:
                cells.append("   -  ")
        rows.append(f"z={z:4.2f}  " + " ".join(cells))
    return rows
