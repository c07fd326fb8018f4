"""The schema of the scenario: typed dataclasses for the two-arm station, in the style of
Drake's ``hardware_sim``, and the named values their fields accept.

A :class:`Scenario` is a dataclass whose fields are Drake's own config structs
(``MultibodyPlantConfig``, ``SimulatorConfig``, ``VisualizationConfig``, the drivers'
``IiwaDriver``) and a few small dataclasses of ours (arms, table, boxes, bars, obstacles, the wrist
sensor model, the task). This is the schema part of the ``coupled_dmp.station.scenario`` package:
the named scenarios live in ``scenarios.yaml`` beside it; ``loading`` reads them with Drake's
``yaml_load_typed`` (after a key and type check of the raw YAML that names the dotted key) and
applies overrides; ``checks.validate_scenario`` checks every value once, at load time.

Conventions: lengths in m, masses in kg, angles of poses in degrees (roll-pitch-yaw, Drake's
``RollPitchYaw`` convention: extrinsic x-y-z), joint positions in rad, moduli in Pa, forces in N,
torques in N m, times in s, rates in Hz. Poses are of a named frame in the world frame W unless a
field says otherwise.

The task (``Scenario.task``: per arm a DMP, its coupling, the ILC and obstacle avoidance, plus the
epoch's settle time and safety limits) is checked at load time as configuration only; what needs
the arms' kinematics (start poses, reachability) and the gain check run in
``coupled_dmp.station.loop.task``.

To extend the scenario, add a field with a default and a one-line comment to :class:`Scenario`
(or to one of its parts), and its check to ``checks.validate_scenario``. This module does not use
``from __future__ import annotations``: Drake's loader reads the dataclass field types as real
types, not strings.
"""

import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.lcm import DrakeLcmParams
from pydrake.manipulation import IiwaDriver, ZeroForceDriver
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig
from pydrake.visualization import VisualizationConfig

from coupled_dmp.models import NUM_ARM_JOINTS

ARM_NAMES: tuple[str, ...] = ("left", "right")
TOOL_KINDS: tuple[str, ...] = ("pad", "ball", "grip")
HOLD_ATTACHMENTS: tuple[str, ...] = ("weld_joint", "weld_constraint")
OBSTACLE_SHAPES: tuple[str, ...] = ("sphere", "box")
CONTACT_MODELS: tuple[str, ...] = ("point", "hydroelastic", "hydroelastic_with_fallback")
DISCRETE_CONTACT_APPROXIMATIONS: tuple[str, ...] = ("", "tamsi", "sap", "similar", "lagged")
#: The forms of an arm's controller (``Scenario.controller_form``).
CONTROLLER_FORMS: tuple[str, ...] = ("auto", "fused", "diagram")
COUPLING_MODES: tuple[str, ...] = ("none", "environment", "virtual_spring", "measured_force")
DEMONSTRATIONS: tuple[str, ...] = ("minimum_jerk",)
#: Frames of the positions in a demonstration file (DemonstrationConfig.frame).
DEMONSTRATION_FRAMES: tuple[str, ...] = ("relative", "world")
#: A minimum-jerk motion's duration when ``motion.duration_s`` is left out (s).
DEFAULT_DURATION_S = 5.0
#: LCM URL schemes the station's LCM commands accept: UDP multicast (between processes) and memq
#: (within one).
LCM_SCHEMES: tuple[str, ...] = ("udpm://", "memq://")

#: The file of named scenarios shipped with the package.
SCENARIOS_FILE: Path = Path(__file__).resolve().parent / "scenarios.yaml"



@dataclass
class Pose:
    """Pose of a frame in its parent frame (world unless the field using it says otherwise)."""

    # Translation [x, y, z] (m).
    xyz_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Orientation as roll-pitch-yaw [r, p, y] (deg), Drake's RollPitchYaw (extrinsic x-y-z).
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class HoldConfig:
    """An object held rigidly by an arm's grip tool from the first time step on."""

    # Name of the held object, a key of ``Scenario.bars``.
    object_name: str = "bar"
    # Frame on the object that coincides with the tool's ``grip_frame`` ("left_grip"/"right_grip").
    object_frame: str = "left_grip"
    # "weld_joint" (the object becomes a child of the tool) or "weld_constraint" (a SAP constraint
    # between tool and object); an object takes at most one weld joint.
    attachment: str = "weld_joint"


@dataclass
class ArmConfig:
    """One iiwa14 on a pedestal with a tool on its flange; its joint servo is the arm's entry of
    ``Scenario.model_drivers``."""

    # Pose of the arm's base frame ``iiwa_link_0`` in world; its z is the pedestal's height (m).
    base: Pose = field(default_factory=lambda: Pose(xyz_m=[0.0, 0.0, 0.8]))
    # Side length of the square pedestal under the base (m); 0 builds no pedestal.
    pedestal_width_m: float = 0.3
    # Initial (and reset) joint positions q1..q7 (rad).
    initial_positions_rad: list[float] = field(default_factory=lambda: [0.0] * NUM_ARM_JOINTS)
    # Tool welded to ``iiwa_flange``: "pad", "ball" or "grip".
    tool: str = "pad"
    # Object held by the grip tool, if any.
    hold: HoldConfig | None = None


@dataclass
class TableConfig:
    """A fixed table: a slab whose top face is where boxes rest."""

    # Size of the table top [x, y, z] (m); z is the slab's thickness.
    size_xyz_m: list[float] = field(default_factory=lambda: [0.6, 1.2, 0.05])
    # Pose of the centre of the table's top face in world.
    top_center: Pose = field(default_factory=lambda: Pose(xyz_m=[0.6, 0.0, 0.88]))


@dataclass
class BoxConfig:
    """A free, compliant-hydroelastic box (the paper's soft cardboard box)."""

    # Size [x, y, z] (m).
    size_xyz_m: list[float] = field(default_factory=lambda: [0.3, 0.3, 0.2])
    # Mass (kg).
    mass_kg: float = 1.0
    # Hydroelastic modulus (Pa); sets the contact stiffness (see docs/station_layout.md).
    hydroelastic_modulus_pa: float = 1e6
    # Coulomb friction coefficient (static and dynamic).
    friction: float = 0.9
    # Initial pose of the box's centre in world.
    pose: Pose = field(default_factory=lambda: Pose(xyz_m=[0.6, 0.4, 0.98]))
    # Weld the box to the world at ``pose`` (a box that is only pressed: no box-table contact to
    # compute, about twice as fast; its bottom contact's compliance is then absent).
    fixed: bool = False


@dataclass
class BarConfig:
    """A rigid bar (cylinder along its local y) with grip frames ``left_grip``/``right_grip``."""

    # Length (m).
    length_m: float = 0.9
    # Radius (m).
    radius_m: float = 0.02
    # Mass (kg).
    mass_kg: float = 1.0
    # Initial pose of the bar's centre in world (used only when no arm welds it by a joint).
    pose: Pose = field(default_factory=lambda: Pose(xyz_m=[0.6, 0.0, 1.1]))


@dataclass
class ObstacleConfig:
    """A fixed obstacle the task controller avoids (and the arms may hit)."""

    # "sphere" or "box".
    shape: str = "sphere"
    # Position of the obstacle's centre in world (m).
    position_m: list[float] = field(default_factory=lambda: [0.7, 0.45, 1.0])
    # Radius of a sphere (m); ignored for a box.
    radius_m: float = 0.05
    # Size [x, y, z] of a box (m); ignored for a sphere.
    size_xyz_m: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.1])


@dataclass
class SensorConfig:
    """Model of the wrist force/torque sensors (the same for every arm; seeds differ per arm)."""

    # Standard deviation of the Gaussian noise on each force component (N).
    force_noise_std_n: float = 0.0
    # Standard deviation of the Gaussian noise on each torque component (N m).
    torque_noise_std_nm: float = 0.0
    # Constant bias added to the force, in the tool frame (N).
    force_bias_n: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Constant bias added to the torque, in the tool frame (N m).
    torque_bias_nm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Sample-and-hold rate (Hz); 0 samples at every plant step.
    sample_rate_hz: float = 0.0
    # Seed of the noise; arm i uses seed + i, so the same seed gives the same readings.
    seed: int = 0
    # The reading includes the tool's own weight (and its moment about the tool tip), as a real
    # sensor's raw reading does; the controller takes it out at the measured orientation (its
    # tool's mass and centre of mass from the controller plant), after the tare. False: the
    # reading is of the environment's wrench alone (a sensor whose driver compensates the tool).
    reads_tool_weight: bool = True


# ------------------------------------------------------------------------------------------------
# The task: per arm a DMP, its coupling, the ILC and obstacle avoidance (Gams et al., IROS 2013).


@dataclass
class DemonstrationConfig:
    """Recorded demonstrations of the tool pose that a motion's DMP is fitted to (file formats:
    ``coupled_dmp.controllers.demonstration``). Each is resampled to the controller period,
    smoothed, its times scaled to ``motion.duration_s`` and its path moved onto the motion's
    start and goal (turned and scaled uniformly: the similarity map); several are fitted at once
    and their spread reported."""

    # A CSV or NPZ file, or a list of them (one DMP fitted to all). A relative path is looked up
    # from the scenario file's folder, then the overrides file's, then the current folder; it is
    # stored absolute.
    file: list[str] | str = ""
    # "relative": positions (and orientations) relative to the first sample, which is put at the
    # motion's start; "world": positions in world, the first within 1 cm of the motion's start
    # (and orientations within 2 deg of the tool's there).
    frame: str = "relative"
    # Savitzky-Golay window (s) over which velocities and accelerations are fitted (0: central
    # differences of the resampled samples).
    smoothing_s: float = 0.1
    # Files with orientations: true, the tool turns as demonstrated (a pose DMP on the
    # position's phase); false, the orientation is held as for a minimum-jerk motion.
    use_orientation: bool = True
    # A start-goal distance below this (m), of the demonstration or of the motion, means a
    # closed stroke: only translated, not turned or scaled (its goal follows the translation).
    min_scaling_length_m: float = 0.01


@dataclass
class PeriodicConfig:
    """A rhythmic motion (issue 26): a periodic DMP (``controllers.periodic.PeriodicDMP``, phase
    phi' = Omega, tau = 1/Omega) fitted to a recorded demonstration of one or more periods
    (``motion.demonstration``, a file with header t,x,y,z), run for ``periods`` periods. Its
    anchor (the centre of oscillation) is the arm's start plus the demonstration's anchor
    relative to its first sample (frame "relative"), or the demonstration's own (frame
    "world"); the motion starts at the arm's start. ``motion.duration_s`` is set to
    ``periods / frequency_hz``; a given one must agree. Goal, displacement, via point and goal
    schedule do not apply. The ILC, when enabled, learns over the phase within a period
    (``controllers.periodic_ilc.PeriodicILCMemory``: one learned term for every period, updated at
    the end of each period or of each epoch, ``learn_per_period``)."""

    # Frequency (Hz), > 0; None: estimated from the demonstration (which must then hold at least
    # 1.5 periods, ``controllers.frequency.estimate_frequency``).
    frequency_hz: float | None = None
    # Periods to run per epoch (integer >= 1).
    periods: int = 10
    # The ILC (task.arms.<arm>.ilc.enabled) learns at the end of every period, inside the epoch
    # (true), or after each epoch from all its periods (false).
    learn_per_period: bool = True


@dataclass
class GoalScheduleConfig:
    """Goals a DMP switches to during its motion: ``goals_m[i]`` from ``times_s[i]`` on."""

    # Switch times (s from the motion's start), strictly increasing, > 0.
    times_s: list[float] = field(default_factory=list)
    # The goals [x, y, z] (m, world), one per time.
    goals_m: list[list[float]] = field(default_factory=list)


@dataclass
class MotionConfig:
    """One arm's DMP (Eqs. 1-5): the tool_tip position (3 DOF, world), orientation held fixed."""

    # Start [x, y, z] (m); None: the tool position at the arm's initial joint positions (a given
    # start must lie within 1 cm of it: the arm starts there).
    start_m: list[float] | None = None
    # Goal [x, y, z] (m); give this or ``displacement_m``, not both.
    goal_m: list[float] | None = None
    # Goal relative to the start [dx, dy, dz] (m); give this or ``goal_m``, not both.
    displacement_m: list[float] | None = None
    # Fixed tool orientation, roll-pitch-yaw (deg); None: the tool's orientation at the initial
    # joint positions (a given one must lie within 2 deg of it).
    orientation_rpy_deg: list[float] | None = None
    # Duration of the motion, the DMP's tau (s); left out: 5 s for a minimum-jerk motion, the
    # mean duration of the recorded demonstrations for files.
    duration_s: float | None = None
    # Demonstration the DMP is fitted to: "minimum_jerk" from start to goal in ``duration_s``,
    # or recorded demonstrations: a mapping {file: PATH or [PATH, ...], ...} (
    # DemonstrationConfig), moved to this motion's start, goal and duration.
    demonstration: DemonstrationConfig | str = "minimum_jerk"
    # Goals the DMP switches to during the motion (a goal that moves while it runs); None: the
    # goal stays.
    goal_schedule: GoalScheduleConfig | None = None
    # A point [x, y, z] (m) the demonstration stops at on its way, e.g. a grasp before a lift:
    # minimum jerk from start to it in ``via_time_s``, then from it to the goal in the rest of
    # ``duration_s``; None: straight from start to goal.
    via_m: list[float] | None = None
    # When the demonstration reaches ``via_m`` (s), in (0, duration_s); unused without it.
    via_time_s: float = 0.0
    # Kernels N of the forcing term (Eq. 3).
    n_kernels: int = 30
    # Spring-damper gain alpha_z of Eq. (1) (1/s with tau = 1 s).
    alpha_z: float = 48.0
    # Spring gain beta_z of Eq. (1); alpha_z / 4 is critical damping.
    beta_z: float = 12.0
    # Phase decay alpha_x of Eq. (5).
    alpha_x: float = 2.0
    # A rhythmic motion (PeriodicConfig) fitted to the recorded demonstration; None: discrete.
    periodic: PeriodicConfig | None = None


@dataclass
class ForceScheduleConfig:
    """Desired force F_d over time or over the DMP phase (``controllers.force_sources``)."""

    # "time" (s since the epoch's start) or "phase" (1 at the start, falling towards 0).
    variable: str = "time"
    # "previous" (each value holds from its break on) or "linear".
    interpolation: str = "previous"
    # Breaks: strictly increasing times (s) or strictly decreasing phases.
    breaks: list[float] = field(default_factory=lambda: [0.0])
    # F_d [x, y, z] (N, world) from each break on: the force of the environment (or of the held
    # object, or of the virtual spring) on this tool, e.g. +z when pressing on a surface below.
    values_n: list[list[float]] = field(default_factory=lambda: [[0.0, 0.0, 0.0]])


@dataclass
class CouplingConfig:
    """How one arm's DMP is coupled, C = lf (c e + F_c), e = F - F_d (Eqs. 9-22)."""

    # "none"; "environment" (wrist force of a contact, Sec. IV-A); "virtual_spring" (Eq. 14, to
    # the other arm's measured tool position); "measured_force" (wrist force along a held object).
    mode: str = "none"
    # World axes [x, y, z] that are coupled; the others get no coupling.
    coupled_axes: list[bool] = field(default_factory=lambda: [True, True, True])
    # Force gain c (m/N), > 0 unless the mode is "none".
    c: float = 0.01
    # Acceleration-level gain c2 (s), used by level "velocity_acceleration" only.
    c2: float = 0.0
    # Where C enters the DMP: "velocity" (Eq. 9), "velocity_acceleration" (Eqs. 11-13) or
    # "acceleration" (Eq. 6).
    level: str = "velocity"
    # Leader/follower factor lf in [0, 1] (Eqs. 18, 21): 1 adapts, 0 leads (never coupled).
    leader_follower: float = 1.0
    # k (N/m), for the gain checks: the virtual spring's (virtual_spring); for environment the
    # stiffness of what the tool presses, alone (the arm-aware check puts the arm in series);
    # for measured_force the stiffness from commanded grip position to measured force.
    stiffness_n_per_m: float = 1000.0
    # virtual_spring: desired distance d_d = this tool's position - the other's (m, world).
    desired_distance_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Desired force F_d on the coupled axes.
    desired_force: ForceScheduleConfig = field(default_factory=ForceScheduleConfig)


@dataclass
class ILCConfig:
    """Learning of the coupling term F_c over epochs (Eqs. 22-24, ``controllers.ilc``)."""

    # Learn F_c (needs a coupling mode other than "none").
    enabled: bool = False
    # Q of Eq. (23), in (0, 1].
    q: float = 0.99
    # Learning gain L of Eq. (23), > 0.
    l: float = 1.0  # noqa: E741 - the paper's symbol L
    # Kernels of the phase basis that encodes F_c.
    n_kernels: int = 30
    # "error" (P-type, converges) or "derivative" (Eq. 23 as printed).
    update: str = "error"
    # Cut-off (Hz) of the zero-phase low-pass Q filter of the update, below half the controller
    # rate; 0: none (the paper's scalar Q only). See controllers/ilc.py.
    q_filter_hz: float = 0.0
    # Lead of update "error" (s, >= 0): the error this long after a sample drives the learned
    # term at that sample (Bristow's time shift), d = max(1, round(lead_s * controller_rate_hz))
    # samples (Python's round: halves go to the even number); 0, or anything under 1.5 periods:
    # d = 1, the next sample's error. See ilc_lead_samples.
    lead_s: float = 0.0
    # Deprecated: the lead in controller samples. load_scenario reads it as lead_s = lead_samples
    # / controller_rate_hz with a ScenarioKeyDeprecationWarning; giving it with lead_s is an
    # error. None: not given.
    lead_samples: int | None = None
    # Learn from the wrist reading plus the tool's inertia m a (the force on the tool from what
    # it touches), with a from the epoch's measured tool positions; coupling mode "environment"
    # only. See controllers/systems/ilc_memory_system.py.
    compensate_tool_inertia: bool = False
    # Learn each epoch's correction only as far as it stands above the wrist sensor's noise (the
    # noise measured at the tare, task.tare_s): a Wiener gain per sample, about 1 where the error
    # repeats above the noise, 0 where it is of the noise's size (controllers/ilc.py). No effect
    # without noise or a tare, nor for the virtual spring (its error is no force). Off by
    # default: it helps a tracked force (contact-force has it), not an impact's peak
    # (docs/learning.md).
    noise_gain: bool = False


def ilc_lead_samples(ilc: ILCConfig, controller_rate_hz: float) -> int:
    """The ILC's lead d in controller samples for ``ilc.lead_s`` (s) at ``controller_rate_hz``
    (Hz): ``max(1, round(lead_s * controller_rate_hz))``, 1 being the next sample."""
    return max(1, round(float(ilc.lead_s) * float(controller_rate_hz)))


#: ``ObstacleAvoidanceConfig.distance_from``: what the avoidance's decay measures to.
AVOIDANCE_DISTANCES = ("nearest_geometry", "tool_tip")


@dataclass
class ObstacleAvoidanceConfig:
    """Steering around the scenario's obstacles at the acceleration level (the paper's [16])."""

    # Avoid the obstacles.
    enabled: bool = False
    # Keys of ``Scenario.obstacles`` to avoid (their centres); empty: all of them.
    obstacles: list[str] = field(default_factory=list)
    # Gain gamma (s).
    gamma: float = 1000.0
    # Angular decay beta (1/rad).
    beta: float = 20.0 / math.pi
    # Spatial decay (1/m); 0 is the original term.
    distance_decay_per_m: float = 0.0
    # What the spatial decay's distance is measured to: "nearest_geometry", the point of the
    # arm's links, tool and held bar nearest the obstacle's centre (station.loop.
    # obstacle_distances), or "tool_tip", the tool tip (the paper's term). The tool tip's heading
    # sets the steering's direction and angle either way.
    distance_from: str = "nearest_geometry"


@dataclass
class OrientationCouplingConfig:
    """The tool's orientation coupled to the torque it measures about its tip (the arm's DMP is
    then a pose DMP, ``controllers.orientation.PoseDMP``, holding the orientation it starts
    with unless coupled); C = c (tau - tau_d) on the coupled axes."""

    # Couple the orientation.
    enabled: bool = False
    # World axes [x, y, z] whose measured torque turns the tool about them.
    coupled_axes: list[bool] = field(default_factory=lambda: [False, False, True])
    # Gain c_rot (rad/(N m)), > 0 when enabled.
    c: float = 0.05
    # Acceleration-level gain c2 (s), used by level "velocity_acceleration" only.
    c2: float = 0.0
    # "velocity" (added to eta = tau omega), "velocity_acceleration" or "acceleration".
    level: str = "velocity"
    # Desired torque tau_d [x, y, z] (N m, world) on the coupled axes.
    desired_torque_nm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Rotational stiffness k_rot the tool turns against (N m/rad), for the gain check only.
    stiffness_nm_per_rad: float = 100.0
    # Learn the coupling by ILC, with the arm's ``ilc`` settings (q, l, n_kernels, update).
    learn: bool = False


@dataclass
class ArmTaskConfig:
    """What one arm does in every epoch."""

    # The DMP.
    motion: MotionConfig = field(default_factory=MotionConfig)
    # Its coupling.
    coupling: CouplingConfig = field(default_factory=CouplingConfig)
    # A second coupling of the same DMP on other world axes (e.g. pressing a surface on z while
    # a virtual spring to the other arm holds x and y): its terms add to the first's; its
    # coupled_axes must not share an axis with coupling.coupled_axes. Learned by its own ILC
    # memory (saved as ``<arm>_second``) with the same ``ilc`` settings.
    second_coupling: CouplingConfig | None = None
    # Learning of the coupling term.
    ilc: ILCConfig = field(default_factory=ILCConfig)
    # Learning of second_coupling's term; left out, with the same settings as ilc. Its own
    # settings suit a loop of another gain (e.g. L = 1 for a stiff virtual spring, whose high
    # loop gain makes L = 2 alternate from period to period).
    second_ilc: ILCConfig | None = None
    # Obstacle avoidance.
    obstacle_avoidance: ObstacleAvoidanceConfig = field(default_factory=ObstacleAvoidanceConfig)
    # The orientation coupled to the measured torque.
    orientation_coupling: OrientationCouplingConfig = field(
        default_factory=OrientationCouplingConfig)


def arm_couplings(task: ArmTaskConfig) -> list[tuple[str, CouplingConfig]]:
    """The couplings of one arm's task, each with its key (``coupling``, ``second_coupling``),
    those with a mode other than ``none``."""
    named = [("coupling", task.coupling), ("second_coupling", task.second_coupling)]
    return [(key, coupling) for key, coupling in named
            if coupling is not None and coupling.mode != "none"]


def second_ilc_config(task: ArmTaskConfig) -> ILCConfig:
    """The learning of ``task.second_coupling``: ``task.second_ilc``, or ``task.ilc`` when
    that is left out."""
    return task.ilc if task.second_ilc is None else task.second_ilc


def spring_coupling(task: ArmTaskConfig) -> CouplingConfig | None:
    """The arm's ``virtual_spring`` coupling (first or second), or None."""
    for _, coupling in arm_couplings(task):
        if coupling.mode == "virtual_spring":
            return coupling
    return None


@dataclass
class SafetyConfig:
    """Limits beyond which an epoch is stopped as blown up (checked on the controller samples)."""

    # Largest magnitude of a wrist force (N).
    max_force_n: float = 200.0
    # Largest |q - q_commanded| of any joint (rad).
    max_joint_tracking_error_rad: float = 0.3
    # Largest distance between the DMP's tool position and that of the IK's joint command (m).
    max_ik_error_m: float = 0.02


@dataclass
class TaskConfig:
    """The epochs' task: per arm a coupled DMP; arms without one hold their initial joints."""

    # Per arm (keys of ``Scenario.arms``); empty: the scenario is a station only, nothing to run.
    arms: dict[str, ArmTaskConfig] = field(default_factory=dict)
    # Simulated time after the longest DMP's duration, to let the motion settle (s).
    settle_time_s: float = 0.5
    # Tare of the wrist sensors before each epoch, with the arms at rest at the start: the
    # readings of this long (s; every reading the sensor makes in-process, every message over
    # LCM) are averaged, the tool's weight at the measured orientation taken out (with
    # ``sensor.reads_tool_weight``), and the rest is the sensor's offset, taken out of every
    # reading of the epoch; their spread is the noise the ILC's noise gain uses. 0: no tare, no
    # offset taken out (a sensor tared by its own driver); the tool's weight is still taken out
    # when read.
    tare_s: float = 0.5
    # Blow-up limits.
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    # Experiment analysis adding metrics to each epoch's record and drawing the paper's figures:
    # a name in ``coupled_dmp.experiments.registry.ANALYSES`` ("contact", "lift", "carry",
    # "drawing"); "" none.
    analysis: str = ""


def _default_plant_config() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(
        time_step=1e-3,
        discrete_contact_approximation="sap",
        contact_model="hydroelastic_with_fallback",
    )


def _default_simulator_config() -> SimulatorConfig:
    # The InverseDynamicsController's integral state is continuous; explicit Euler at the plant
    # step evaluates the command once per step (a third-order Runge-Kutta scheme, three times).
    return SimulatorConfig(
        integration_scheme="explicit_euler",
        max_step_size=1e-3,
        use_error_control=False,
        target_realtime_rate=0.0,
        publish_every_time_step=False,
    )


@dataclass
class Scenario:
    """Everything needed to build and run the station; see the module docstring for units."""

    # Drake's plant settings: 1 ms discrete steps, SAP set explicitly, hydroelastic with fallback.
    plant_config: MultibodyPlantConfig = field(default_factory=_default_plant_config)
    # Drake's simulator settings: fixed 1 ms explicit Euler steps.
    simulator_config: SimulatorConfig = field(default_factory=_default_simulator_config)
    # Drake's visualizer settings, used only when make_station is given a Meshcat.
    visualization: VisualizationConfig = field(default_factory=VisualizationConfig)
    # The arms, keyed by name ("left", "right"); the name prefixes the station's port names.
    arms: dict[str, ArmConfig] = field(default_factory=dict)
    # Each arm's joint servo, keyed by arm name: Drake's ``IiwaDriver`` config (``!IiwaDriver``
    # as in Drake's hardware_sim), run as ``SimIiwaDriver``; see
    # ``coupled_dmp.station.scenario.drivers``. A ``typing.Union``, the form Drake's loader reads
    # for a tagged choice of structs.
    model_drivers: dict[str, typing.Union[IiwaDriver, ZeroForceDriver]] = field(  # noqa: UP007
        default_factory=dict)
    # LCM buses by name (Drake's ``DrakeLcmParams``), for the drivers' ``lcm_bus``: the URL of
    # ``coupled-dmp sim-hardware`` / ``run`` without ``--lcm-url``. "default" may be left out
    # (Drake's default URL, udpm://239.255.76.67:7667?ttl=0).
    lcm_buses: dict[str, DrakeLcmParams] = field(default_factory=dict)
    # The table, if any.
    table: TableConfig | None = None
    # Soft boxes, keyed by model instance name.
    boxes: dict[str, BoxConfig] = field(default_factory=dict)
    # Rigid bars, keyed by model instance name; arms hold them through ``ArmConfig.hold``.
    bars: dict[str, BarConfig] = field(default_factory=dict)
    # Fixed obstacles, keyed by model instance name.
    obstacles: dict[str, ObstacleConfig] = field(default_factory=dict)
    # Wrist force/torque sensor model.
    sensor: SensorConfig = field(default_factory=SensorConfig)
    # Rate at which a task controller updates ``<arm>.position`` (Hz): the rate of the
    # DMPs, couplings, ILC and differential IK (any rate up to the plant's, e.g. 30 as the paper's).
    controller_rate_hz: float = 100.0
    # How each arm's controller is built (``coupled_dmp.station.loop.controllers.
    # build_controller``): "fused", the whole controller sample in one Python system per arm
    # (``coupled_dmp.station.loop.fused_controller``; not for a periodic motion, a taught
    # orientation or the torque coupling); "diagram", a Diagram of one system per part; "auto",
    # fused wherever it runs the arm's task. The same numbers either way, to round-off.
    controller_form: str = "auto"
    # One line saying what the scenario is for (``coupled-dmp list`` prints it).
    description: str = ""
    # The DMP/coupling/ILC task run by ``coupled_dmp.station.runs.harness.run_epochs``.
    task: TaskConfig = field(default_factory=TaskConfig)
