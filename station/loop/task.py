"""The scenario's task resolved against the arms' kinematics, and checked before anything runs.

:func:`plan_task` turns ``Scenario.task`` (configuration, already checked by
``coupled_dmp.station.scenario.validate_scenario``) into one :class:`ArmPlan` per arm with a task:

- the arm's initial joint positions ``q0`` and a controller plant of the arm alone (the station's
  ``make_controller_plant``: same base weld, same tool), whose forward kinematics give the tool's
  start pose X_WT(q0);
- the DMP's start (default: that tool position), goal (given, or start + displacement) and
  optional via point (``motion.via_m``), and the fixed tool orientation (default: the tool's at
  q0); a given start or orientation must agree with the arm's initial pose (the arm starts
  there), within ``START_TOLERANCE_M`` and ``ORIENTATION_TOLERANCE_DEG``;
- the 3-DOF ``DMP`` fitted to the minimum-jerk demonstration from start to goal, or to recorded
  demonstrations moved onto that start, goal and duration (``station.loop.taught``; with their
  orientations, a ``PoseDMP``);
- the gain check of the Appendix (``coupled_dmp.controllers.stability.check_gains``) for every
  coupled arm, at the controller period, and for an arm coupled to its environment the check
  with the arm in the loop (``coupled_dmp.station.loop.force_loop.check_arm_gains``, per coupled
  axis at the posture of the DMP's goal), which also warns (``ContactRippleWarning``) when
  friction on the pad's dent in a compliant box is predicted to make the force ring;
- the reachability of the uncoupled DMP path with the fixed orientation
  (``coupled_dmp.station.world.kinematics.require_reachable`` on ``REACHABILITY_POINTS`` points and
  the goal).

Every failure raises ``ValueError`` naming the scenario, the dotted field and the value.
Frames: positions are of the tool's ``tool_tip`` frame T in world W (m).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import Context

from coupled_dmp.controllers.coupling import level_c2
from coupled_dmp.controllers.demonstration import prepare_demonstration
from coupled_dmp.controllers.dmp import DMP, minimum_jerk, minimum_jerk_via
from coupled_dmp.controllers.orientation import PoseDMP
from coupled_dmp.controllers.periodic import PeriodicDMP
from coupled_dmp.controllers.stability import GainCheck, check_gains, check_rotational_gains
from coupled_dmp.station.loop.force_loop import (
    CONTACT_HUNT_CROSSLEY_DISSIPATION_S_PER_M,
    CONTACT_RELAXATION_TIME_S,
    RIPPLE_WARNING_N,
    ArmGainCheck,
    ContactRippleWarning,
    ForceLoop,
    arm_axis,
    check_arm_gains,
    dent_wall_friction,
    predicted_ripple,
)
from coupled_dmp.station.loop.taught import (
    TaughtMotion,
    demonstrated_goal,
    mean_demonstration,
    moved_recordings,
    taught_motion,
)
from coupled_dmp.station.scenario import ArmTaskConfig, MotionConfig, Scenario
from coupled_dmp.station.scenario.drivers import driver_gains
from coupled_dmp.station.scenario.recorded import (
    is_recorded,
    motion_demonstrations,
    periodic_frequency_hz,
)
from coupled_dmp.station.scenario.schema import BoxConfig, CouplingConfig, arm_couplings
from coupled_dmp.station.world.kinematics import require_reachable, solve_tool_ik
from coupled_dmp.station.world.station import make_controller_plant, tool_model_name

#: Sample rate of the minimum-jerk demonstrations the DMPs are fitted to (Hz).
DEMONSTRATION_RATE_HZ = 1000.0
#: Points of the uncoupled DMP path whose reachability is checked (plus the goal).
REACHABILITY_POINTS = 12
#: Largest distance between a given ``motion.start_m`` and the tool position at q0 (m).
START_TOLERANCE_M = 0.01
#: Largest angle between a given ``motion.orientation_rpy_deg`` and the tool's at q0 (deg).
ORIENTATION_TOLERANCE_DEG = 2.0
#: Coupling modes whose force joins the two arms (the loop sees 2 c k when both adapt).
PAIR_MODES = ("virtual_spring", "measured_force")


@dataclass
class ArmPlan:
    """One arm's task, resolved. Positions in m (world), orientation R_WT, joints in rad.

    Attributes:
        name: the arm ("left"/"right").
        task: its ``ArmTaskConfig``.
        q0: initial joint positions (7,).
        controller_plant: the arm and its tool alone, for IK and forward kinematics.
        tool_frame: the tool's ``tool_tip`` frame in ``controller_plant``.
        start_m, goal_m: the DMP's start and goal (3,).
        orientation: the fixed tool orientation R_WT.
        dmp: the fitted 3-DOF DMP (``DMPSystem`` steps this object); for a periodic motion
            (``motion.periodic``) the fitted ``PeriodicDMP`` (``PeriodicDMPSystem`` steps it),
            and ``goal_m`` is its anchor, the centre of oscillation.
        gain_check: the passed ``check_gains`` result; None for an uncoupled arm or a leader.
        arm_gain_checks: the passed ``check_arm_gains`` results, one per coupled axis, for an
            arm coupled to its environment (else empty).
        pose_dmp: the pose DMP (its position DMP is ``dmp``) of a motion that turns the tool
            as recorded, or that couples its orientation; else None.
        taught: for recorded demonstrations, them moved onto the task and their fit.
    """

    name: str
    task: ArmTaskConfig
    q0: np.ndarray
    controller_plant: MultibodyPlant
    tool_frame: Frame
    start_m: np.ndarray
    goal_m: np.ndarray
    orientation: RotationMatrix
    dmp: DMP | PeriodicDMP
    gain_check: GainCheck | None
    _plant_context: Context
    # With ``orientation_coupling.enabled``: the pose DMP (its position DMP is ``dmp``; its
    # orientation DMP holds ``orientation`` unless coupled) and the rotational gain check.
    pose_dmp: PoseDMP | None = None
    rotational_gain_check: GainCheck | None = None
    # The passed ``check_gains`` result of ``task.second_coupling``, if it couples this arm.
    second_gain_check: GainCheck | None = None
    arm_gain_checks: list[ArmGainCheck] = field(default_factory=list)
    # A motion taught by recorded demonstrations: them, moved onto this task, and their fit.
    taught: TaughtMotion | None = None

    @property
    def periodic(self) -> bool:
        """Whether the motion is rhythmic (``dmp`` is a ``PeriodicDMP``)."""
        return isinstance(self.dmp, PeriodicDMP)

    @property
    def tau(self) -> float:
        """The DMP's tau (s): ``motion.duration_s``, or 1 / Omega (s/rad) when periodic."""
        return self.dmp.tau if self.periodic else float(self.task.motion.duration_s)

    @property
    def tool_frame_name(self) -> str:
        """Scoped name of the tool frame (``"<arm>_tool::tool_tip"``)."""
        return f"{tool_model_name(self.name)}::tool_tip"

    def tool_positions(self, joint_positions: np.ndarray) -> np.ndarray:
        """Tool positions p_WT (m), shape (n, 3), at joint positions of shape (n, 7) (rad)."""
        rows = np.atleast_2d(joint_positions)
        positions = np.empty((rows.shape[0], 3))
        plant, context = self.controller_plant, self._plant_context
        for index, q in enumerate(rows):
            plant.SetPositions(context, q)
            positions[index] = self.tool_frame.CalcPoseInWorld(context).translation()
        return positions


def with_demonstrations(summary: dict[str, dict], plans: dict[str, ArmPlan]
                        ) -> dict[str, dict]:
    """``summary`` (the ``task`` block of ``summary.json``, per arm) with a ``demonstration``
    entry (``TaughtMotion.summary``) for each arm whose motion was taught by recordings."""
    for arm, plan in plans.items():
        if plan.taught is not None and arm in summary:
            summary[arm]["demonstration"] = plan.taught.summary()
    return summary


def motion_goal(motion: MotionConfig, start_m: np.ndarray) -> np.ndarray:
    """The DMP's goal (m, world): ``motion.goal_m``, or the start plus ``motion.displacement_m``,
    or, for recorded demonstrations given neither, theirs (``taught.demonstrated_goal``)."""
    if motion.goal_m is not None:
        return np.asarray(motion.goal_m, dtype=float)
    if motion.displacement_m is not None:
        return np.asarray(start_m, dtype=float) + np.asarray(motion.displacement_m, dtype=float)
    return demonstrated_goal(motion, start_m)


def demonstration(motion: MotionConfig, start_m: np.ndarray, goal_m: np.ndarray,
                  times_s: np.ndarray, rate_hz: float = DEMONSTRATION_RATE_HZ
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(y, yd, ydd)`` (m, m/s, m/s^2; world), shape (n, 3), of ``motion``'s demonstration at
    ``times_s``: minimum jerk from ``start_m`` to ``goal_m`` in ``motion.duration_s``, through
    ``motion.via_m`` (at rest there) at ``motion.via_time_s`` when given; or the mean of the
    recorded demonstrations moved onto that start, goal and duration (resampled at ``rate_hz``
    and interpolated linearly, held at the ends)."""
    duration = float(motion.duration_s)
    if is_recorded(motion):
        mean = mean_demonstration(moved_recordings(
            motion, start_m, goal_m, np.array([1.0, 0.0, 0.0, 0.0]), rate_hz)[0])
        times = np.asarray(times_s, dtype=float)
        return tuple(np.stack([np.interp(times, mean.t, values[:, axis]) for axis in range(3)],
                              axis=1)
                     for values in (mean.position, mean.velocity, mean.acceleration))
    if motion.via_m is None:
        return minimum_jerk(start_m, goal_m, duration, times_s)
    return minimum_jerk_via(start_m, motion.via_m, float(motion.via_time_s), goal_m, duration,
                            times_s)


def fit_motion_dmp(motion: MotionConfig, start_m: np.ndarray, goal_m: np.ndarray,
                   rate_hz: float = DEMONSTRATION_RATE_HZ) -> DMP:
    """The 3-DOF DMP of ``motion`` fitted to its :func:`demonstration` from ``start_m`` to
    ``goal_m``: a minimum-jerk one sampled at ``DEMONSTRATION_RATE_HZ``, recorded ones resampled
    at ``rate_hz`` (the planner passes the controller rate); the fit sets tau to the
    duration."""
    if is_recorded(motion):
        return taught_motion(motion, start_m, goal_m, np.array([1.0, 0.0, 0.0, 0.0]),
                             rate_hz).dmp
    duration = float(motion.duration_s)
    n_samples = max(round(duration * DEMONSTRATION_RATE_HZ), 2) + 1
    t = np.linspace(0.0, duration, n_samples)
    y, yd, ydd = demonstration(motion, start_m, goal_m, t)
    dmp = DMP(3, n_kernels=motion.n_kernels, alpha_z=motion.alpha_z, beta_z=motion.beta_z,
              alpha_x=motion.alpha_x)
    return dmp.fit(t, y, yd, ydd)


def fit_periodic_dmp(motion: MotionConfig, start_m: np.ndarray, rate_hz: float,
                     path: str = "motion") -> PeriodicDMP:
    """The 3-DOF ``PeriodicDMP`` of the periodic ``motion`` (``motion.periodic``): its one
    recorded demonstration resampled at ``rate_hz`` (Hz) and smoothed
    (``prepare_demonstration``, ``demonstration.smoothing_s``), moved so that its first sample
    lies at ``start_m`` (m, world; frame "relative") or kept (frame "world"), and fitted at
    ``periodic_frequency_hz`` (given or estimated). Its anchor is then the demonstration's
    whole-period mean, moved likewise; it starts at ``start_m`` at rest."""
    config = motion.demonstration
    (recording,) = motion_demonstrations(motion)
    prepared = prepare_demonstration(recording, 1.0 / rate_hz, float(config.smoothing_s))
    position = prepared.position
    if config.frame == "relative":
        position = position - position[0] + np.asarray(start_m, dtype=float)
    frequency_hz = periodic_frequency_hz(path, motion)
    dmp = PeriodicDMP(3, n_kernels=motion.n_kernels, alpha_z=motion.alpha_z,
                      beta_z=motion.beta_z)
    try:
        dmp.fit(prepared.t, position, prepared.velocity, prepared.acceleration,
                frequency_hz=frequency_hz)
    except ValueError as error:
        raise ValueError(f"{path}.demonstration: {recording.source}: {error}") from None
    dmp.reset(np.asarray(start_m, dtype=float), np.zeros(3))
    return dmp


def plan_task(scenario: Scenario, label: str = "scenario",
              check_reachability: bool = True,
              check_with_arm: bool = True) -> dict[str, ArmPlan]:
    """Resolve and check the task of ``scenario``; one plan per arm in ``scenario.task.arms``.

    Args:
        scenario: a valid scenario (as ``load_scenario`` returns it; not modified).
        label: the scenario's name, for error messages.
        check_reachability: also run the reachability check of the DMP paths (~0.1-0.3 s per arm).
        check_with_arm: also run the gain check with the arm in the loop (and its ripple
            warning); False only for probes that measure what it refuses.

    Raises:
        ValueError: a bad field (naming it and its value), gains that make the coupled loop
            unstable at the controller period, or a path point out of reach.
    """
    if not scenario.task.arms:
        raise ValueError(f"scenario {label!r}: task.arms is empty: the scenario has no task "
                         "to run (add task.arms.<arm>.motion ...)")
    plans = {}
    for arm_name, arm_task in scenario.task.arms.items():
        try:
            plans[arm_name] = _plan_arm(scenario, arm_name, arm_task)
        except ValueError as error:
            raise ValueError(f"scenario {label!r}: {error}") from error
    for arm_name, plan in plans.items():
        for key, coupling in arm_couplings(plan.task):
            # With the arm in the loop first: where both refuse, its message names the real
            # limit.
            if (check_with_arm and coupling.mode == "environment"
                    and float(coupling.leader_follower) > 0.0):
                try:
                    plan.arm_gain_checks += _check_arm_gains(scenario, arm_name, plan, label,
                                                             coupling)
                except ValueError as error:
                    raise ValueError(
                        f"scenario {label!r}: task.arms.{arm_name}.{key}: {error} (check with "
                        f"the arm in the loop at the DMP goal's posture, k = "
                        f"{key}.stiffness_n_per_m)") from error
            try:
                check = _check_gains(scenario, arm_name, plan, coupling)
            except ValueError as error:
                raise ValueError(
                    f"scenario {label!r}: task.arms.{arm_name}.{key}: {error} (Appendix gain "
                    f"check at the controller period 1/{scenario.controller_rate_hz:g} s, tau = "
                    f"{'1/Omega of motion.periodic' if plan.periodic else 'motion.duration_s'}, "
                    f"k = {key}.stiffness_n_per_m)") from error
            if key == "coupling":
                plan.gain_check = check
            else:
                plan.second_gain_check = check
        rotation = plan.task.orientation_coupling
        if rotation.enabled:
            motion = plan.task.motion
            try:
                plan.rotational_gain_check = check_rotational_gains(
                    motion.alpha_z, motion.beta_z, motion.duration_s, float(rotation.c),
                    float(rotation.stiffness_nm_per_rad), level_c2(rotation.level, rotation.c2),
                    dt=1.0 / scenario.controller_rate_hz, scheme=rotation.level)
            except ValueError as error:
                raise ValueError(
                    f"scenario {label!r}: task.arms.{arm_name}.orientation_coupling: {error} "
                    f"(k_rot = orientation_coupling.stiffness_nm_per_rad)") from error
        if check_reachability:
            _require_reachable_path(plan, label)
    return plans


def _plan_arm(scenario: Scenario, arm_name: str, arm_task: ArmTaskConfig) -> ArmPlan:
    arm = scenario.arms[arm_name]
    path = f"task.arms.{arm_name}.motion"
    plant = make_controller_plant(arm_name, arm)
    tool_frame = plant.GetFrameByName("tool_tip", plant.GetModelInstanceByName(
        tool_model_name(arm_name)))
    context = plant.CreateDefaultContext()
    q0 = np.asarray(arm.initial_positions_rad, dtype=float)
    plant.SetPositions(context, q0)
    X_WT0 = tool_frame.CalcPoseInWorld(context)
    motion = arm_task.motion

    start = X_WT0.translation().copy()
    if motion.start_m is not None:
        given = np.asarray(motion.start_m, dtype=float)
        gap = float(np.linalg.norm(given - start))
        if gap > START_TOLERANCE_M:
            raise ValueError(
                f"{path}.start_m must lie within {START_TOLERANCE_M} m of the tool position at "
                f"arms.{arm_name}.initial_positions_rad, {np.round(start, 4).tolist()} m (the arm "
                f"starts there), got {motion.start_m!r}, {gap:.3f} m away: leave start_m out or "
                "set initial_positions_rad to reach it (python tools/solve_postures.py)")
        start = given
    orientation = X_WT0.rotation()
    if motion.orientation_rpy_deg is not None:
        given_rotation = RotationMatrix(RollPitchYaw(np.deg2rad(motion.orientation_rpy_deg)))
        angle = np.rad2deg(orientation.InvertAndCompose(given_rotation).ToAngleAxis().angle())
        if angle > ORIENTATION_TOLERANCE_DEG:
            initial = np.rad2deg(RollPitchYaw(orientation).vector())
            raise ValueError(
                f"{path}.orientation_rpy_deg must lie within {ORIENTATION_TOLERANCE_DEG} deg of "
                f"the tool orientation at arms.{arm_name}.initial_positions_rad, rpy "
                f"{np.round(initial, 2).tolist()} deg, got {motion.orientation_rpy_deg!r}, "
                f"{angle:.1f} deg away")
        orientation = given_rotation
    if motion.periodic is not None:
        dmp = fit_periodic_dmp(motion, start, float(scenario.controller_rate_hz), path)
        return ArmPlan(arm_name, arm_task, q0, plant, tool_frame, start, dmp.anchor.copy(),
                       orientation, dmp, None, context)
    goal = motion_goal(motion, start)
    taught = None
    if is_recorded(motion):
        taught = taught_motion(motion, start, goal, orientation.ToQuaternion().wxyz(),
                               float(scenario.controller_rate_hz), f"{path}.demonstration")
        dmp = taught.dmp
    else:
        dmp = fit_motion_dmp(motion, start, goal)
    plan = ArmPlan(arm_name, arm_task, q0, plant, tool_frame, start, goal, orientation, dmp,
                   None, context, taught=taught)
    if taught is not None and taught.pose_dmp is not None:
        plan.pose_dmp = taught.pose_dmp
    elif arm_task.orientation_coupling.enabled:
        plan.pose_dmp = _held_orientation_pose_dmp(motion, dmp, orientation)
    return plan


def _held_orientation_pose_dmp(motion: MotionConfig, dmp: DMP,
                               orientation: RotationMatrix) -> PoseDMP:
    """A pose DMP whose position DMP is ``dmp`` and whose orientation DMP holds
    ``orientation`` (fitted to a demonstration that keeps it), on the same phase."""
    pose = PoseDMP(n_kernels=motion.n_kernels, alpha_z=motion.alpha_z, beta_z=motion.beta_z,
                   alpha_x=motion.alpha_x)
    pose.position = dmp
    duration = float(motion.duration_s)
    times = np.linspace(0.0, duration, max(round(duration * DEMONSTRATION_RATE_HZ), 2) + 1)
    held = np.tile(orientation.ToQuaternion().wxyz(), (times.size, 1))
    pose.orientation.fit(times, held, np.zeros((times.size, 3)), np.zeros((times.size, 3)))
    return pose


def _check_gains(scenario: Scenario, arm_name: str, plan: ArmPlan,
                 coupling: CouplingConfig) -> GainCheck | None:
    """``check_gains`` of a coupled arm's loop through ``coupling`` (one of the arm's); None
    when this arm's DMP is never coupled by it."""
    leader_follower = float(coupling.leader_follower)
    if coupling.mode == "none" or leader_follower == 0.0:
        return None
    coupled_pair = False
    if coupling.mode in PAIR_MODES:
        for other_name, other_task in scenario.task.arms.items():
            if other_name == arm_name:
                continue
            for _, other in arm_couplings(other_task):
                if other.mode == coupling.mode and float(other.leader_follower) > 0.0:
                    coupled_pair = True
    motion = plan.task.motion
    c2 = level_c2(coupling.level, coupling.c2)
    return check_gains(
        motion.alpha_z, motion.beta_z, plan.tau, leader_follower * float(coupling.c),
        float(coupling.stiffness_n_per_m), c2, dt=1.0 / scenario.controller_rate_hz,
        scheme=coupling.level, coupled_pair=coupled_pair)


_AXIS_NAMES = ("x", "y", "z")


def contact_posture(plan: ArmPlan) -> np.ndarray:
    """The joint positions (rad) at which the arm-aware check linearises the loop: inverse
    kinematics of the DMP's goal with the task's orientation (``q0`` if it finds none)."""
    posture = solve_tool_ik(plan.controller_plant, plan.tool_frame, plan.goal_m,
                            plan.orientation, plan.q0)
    return plan.q0 if posture is None else posture


def force_loop(scenario: Scenario, plan: ArmPlan, axis_index: int,
               posture: np.ndarray | None = None,
               rate_hz: float | None = None, reading_delay: int = 0,
               coupling: CouplingConfig | None = None) -> ForceLoop:
    """The :class:`ForceLoop` of ``plan``'s arm along world axis ``axis_index`` (0, 1, 2) at
    ``posture`` (default :func:`contact_posture`), with the arm's servo gains, the stiffness and
    level of ``coupling`` (default the arm's first, ``task.coupling``) and the DMP, at
    ``rate_hz`` (default the scenario's controller rate), the force reaching the coupling
    ``reading_delay`` samples late. The contact's damping follows the plant's contact
    approximation (:func:`contact_relaxation_time`)."""
    coupling = plan.task.coupling if coupling is None else coupling
    motion = plan.task.motion
    rate = float(scenario.controller_rate_hz if rate_hz is None else rate_hz)
    return ForceLoop(
        arm_axis(plan.controller_plant, plan.tool_frame,
                 contact_posture(plan) if posture is None else posture, np.eye(3)[axis_index],
                 *driver_gains(scenario.model_drivers[plan.name])),
        float(coupling.stiffness_n_per_m), motion.alpha_z, motion.beta_z, plan.tau,
        1.0 / rate, scenario.plant_config.time_step, coupling.level,
        level_c2(coupling.level, coupling.c2), reading_delay=reading_delay,
        relaxation_time=contact_relaxation_time(scenario, coupling, axis_index))


def contact_relaxation_time(scenario: Scenario, coupling: CouplingConfig,
                            axis_index: int) -> float:
    """The relaxation time (s) of the linear contact model along world axis ``axis_index``:
    SAP's summed over pad and object (``CONTACT_RELAXATION_TIME_S``), or, under the Hunt-Crossley
    approximations ("similar", "lagged", "tamsi"), ``d F / k`` with ``F`` the largest desired
    force of ``coupling`` along the axis (N), ``d`` the geometries' dissipation (s/m) and ``k``
    the coupling's stiffness (N/m): Hunt-Crossley damps a press of ``F`` by ``d F``."""
    if scenario.plant_config.discrete_contact_approximation == "sap":
        return CONTACT_RELAXATION_TIME_S
    return (CONTACT_HUNT_CROSSLEY_DISSIPATION_S_PER_M * largest_desired_force(coupling, axis_index)
            / float(coupling.stiffness_n_per_m))


def largest_desired_force(coupling: CouplingConfig, axis_index: int) -> float:
    """The largest magnitude (N) of ``coupling``'s desired-force schedule along world axis
    ``axis_index``; 0 for an empty schedule."""
    return max((abs(float(values[axis_index])) for values in coupling.desired_force.values_n),
               default=0.0)


def _check_arm_gains(scenario: Scenario, arm_name: str, plan: ArmPlan,
                     label: str, coupling: CouplingConfig) -> list[ArmGainCheck]:
    """``check_arm_gains`` on every axis of ``coupling`` (one of the arm's, coupling it to its
    environment), and the ripple warning; empty without a stiffness to check against."""
    if float(coupling.stiffness_n_per_m) <= 0.0:
        return []
    posture = contact_posture(plan)
    c = float(coupling.leader_follower) * float(coupling.c)
    checks = []
    for index, coupled in enumerate(coupling.coupled_axes):
        if not coupled:
            continue
        loop = force_loop(scenario, plan, index, posture, coupling=coupling)
        checks.append(check_arm_gains(loop, c, _AXIS_NAMES[index]))
        _warn_about_ripple(scenario, arm_name, plan, loop, c, index, label, coupling)
    return checks


def pressed_box(scenario: Scenario, point: np.ndarray) -> BoxConfig | None:
    """The first of ``scenario``'s boxes whose footprint (its x-y extent about its centre)
    holds ``point`` (m, world), or None."""
    for box in scenario.boxes.values():
        centre = np.asarray(box.pose.xyz_m, dtype=float)
        half = 0.5 * np.asarray(box.size_xyz_m, dtype=float)
        if np.all(np.abs(point[:2] - centre[:2]) <= half[:2]):
            return box
    return None


def _warn_about_ripple(scenario: Scenario, arm_name: str, plan: ArmPlan, loop: ForceLoop,
                       c: float, index: int, label: str, coupling: CouplingConfig) -> None:
    """Warn when friction on the walls of the pad's dent in the pressed box is predicted to make
    the force ring (``docs/contact_oscillation.md``)."""
    if scenario.arms[arm_name].tool != "pad":
        return
    box = pressed_box(scenario, plan.goal_m)
    force = largest_desired_force(coupling, index)
    if box is None or force <= 0.0:
        return
    friction = dent_wall_friction(force, loop.stiffness, float(box.hydroelastic_modulus_pa),
                                  0.5 * min(float(v) for v in box.size_xyz_m),
                                  float(box.friction))
    ripple, frequency = predicted_ripple(loop, c, friction)
    if ripple > RIPPLE_WARNING_N:
        warnings.warn(ContactRippleWarning(
            f"scenario {label!r}: task.arms.{arm_name}: pressed with {force:g} N into a box of "
            f"friction {box.friction:g} the pad sinks {1e3 * force / loop.stiffness:.1f} mm and "
            f"slides along the walls of its dent (the hydroelastic box's surface does not move "
            f"with it): about {friction:.2f} N of Coulomb friction along the press, which makes "
            f"the force ring at about {frequency:.0f} Hz with a standard deviation near "
            f"{ripple:.2f} N (docs/contact_oscillation.md); a box friction of 0 removes it"),
            stacklevel=3)


def _require_reachable_path(plan: ArmPlan, label: str) -> None:
    duration = float(plan.task.motion.duration_s)
    if plan.periodic:  # two uncoupled periods from the start at rest
        rollout = plan.dmp.rollout(plan.dmp.period / 100.0, 2.0 * plan.dmp.period)
    else:
        rollout = plan.dmp.rollout(duration / 100.0)
    indices = np.linspace(0, rollout.y.shape[0] - 1, REACHABILITY_POINTS).round().astype(int)
    points = np.vstack([rollout.y[indices], plan.goal_m])
    taught = plan.taught
    try:
        if taught is None or taught.pose_dmp is None:
            require_reachable(plan.name, plan.controller_plant, plan.tool_frame, points,
                              plan.orientation, plan.q0)
        else:
            # The tool turns as taught: each point with the demonstrated orientation then.
            times = np.append(rollout.t[indices], duration)
            mean = taught.mean
            for point, time in zip(points, times):
                nearest = int(np.argmin(np.abs(mean.t - time)))
                require_reachable(plan.name, plan.controller_plant, plan.tool_frame, point,
                                  RotationMatrix(Quaternion(mean.orientation[nearest])),
                                  plan.q0)
    except ValueError as error:
        raise ValueError(
            f"scenario {label!r}: task.arms.{plan.name}.motion: the DMP path from "
            f"{np.round(plan.start_m, 3).tolist()} to {np.round(plan.goal_m, 3).tolist()} m: "
            f"{error}") from error
