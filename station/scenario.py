"""Typed scenarios for the two-arm station, in the style of Drake's ``hardware_sim``.

A :class:`Scenario` is a dataclass whose fields are Drake's own config structs
(``MultibodyPlantConfig``, ``SimulatorConfig``, ``VisualizationConfig``) and a few small
dataclasses of ours (arms, table, boxes, bars, obstacles, the wrist sensor model). Named scenarios
live in ``station/scenarios.yaml``; :func:`load_scenario` reads one with Drake's
``yaml_load_typed`` and applies overrides with a second ``yaml_load_typed(data=..., defaults=...)``.

Conventions: lengths in m, masses in kg, angles of poses in degrees (roll-pitch-yaw, Drake's
``RollPitchYaw`` convention: extrinsic x-y-z), joint positions in rad, moduli in Pa, forces in N,
torques in N m. Poses are of a named frame in the world frame W unless a field says otherwise.

Errors: unknown keys and values of the wrong type raise ``KeyError``/``ValueError`` naming the
scenario and the dotted key (``press-box.arms.left.tool``); bad values raise ``ValueError``
naming the field and the value; an unknown scenario name raises ``KeyError`` listing the known
names. Loading never mutates a scenario passed in (Drake's loader deep-copies its ``defaults``).

The task (``Scenario.task``: per arm a DMP, its coupling, the ILC and obstacle avoidance, plus the
epoch's settle time and safety limits) is checked here as configuration only; what needs the
arms' kinematics (start poses, reachability) and the gain check run in ``coupled_dmp.station.task``.

To extend the scenario, add a field with a default and a one-line comment to :class:`Scenario`
(or to one of its parts), and a check to :func:`validate_scenario`. This module does
not use ``from __future__ import annotations``: Drake's loader reads the dataclass field types as
real types, not strings.
"""

import collections.abc
import dataclasses
import math
import numbers
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_data, yaml_load_file, yaml_load_typed
from pydrake.lcm import DrakeLcmParams
from pydrake.manipulation import IiwaDriver, ZeroForceDriver
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig
from pydrake.visualization import VisualizationConfig

from coupled_dmp.controllers.coupling import FORCE_COUPLING_LEVELS
from coupled_dmp.controllers.force_sources import (
    SCHEDULE_INTERPOLATIONS,
    SCHEDULE_VARIABLES,
)
from coupled_dmp.controllers.ilc import UPDATES as ILC_UPDATES
from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.drivers import check_driver

ARM_NAMES: tuple[str, ...] = ("left", "right")
TOOL_KINDS: tuple[str, ...] = ("pad", "ball", "grip")
HOLD_ATTACHMENTS: tuple[str, ...] = ("weld_joint", "weld_constraint")
OBSTACLE_SHAPES: tuple[str, ...] = ("sphere", "box")
CONTACT_MODELS: tuple[str, ...] = ("point", "hydroelastic", "hydroelastic_with_fallback")
DISCRETE_CONTACT_APPROXIMATIONS: tuple[str, ...] = ("", "tamsi", "sap", "similar", "lagged")
COUPLING_MODES: tuple[str, ...] = ("none", "environment", "virtual_spring", "measured_force")
DEMONSTRATIONS: tuple[str, ...] = ("minimum_jerk",)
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


# ------------------------------------------------------------------------------------------------
# The task: per arm a DMP, its coupling, the ILC and obstacle avoidance (Gams et al., IROS 2013).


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
    # Duration of the demonstration, the DMP's tau (s).
    duration_s: float = 5.0
    # Demonstration the DMP is fitted to: "minimum_jerk" from start to goal in ``duration_s``.
    demonstration: str = "minimum_jerk"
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
    # Lead d of update "error" (controller samples, >= 1): the error d samples later drives the
    # learned term at a sample (Bristow's time shift); 1: the next sample's.
    lead_samples: int = 1
    # Learn from the wrist reading plus the tool's inertia m a (the force on the tool from what
    # it touches), with a from the epoch's measured tool positions; coupling mode "environment"
    # only. See controllers/systems/ilc_memory_system.py.
    compensate_tool_inertia: bool = False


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
    # Learning of the coupling term.
    ilc: ILCConfig = field(default_factory=ILCConfig)
    # Obstacle avoidance.
    obstacle_avoidance: ObstacleAvoidanceConfig = field(default_factory=ObstacleAvoidanceConfig)
    # The orientation coupled to the measured torque.
    orientation_coupling: OrientationCouplingConfig = field(
        default_factory=OrientationCouplingConfig)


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
    # Blow-up limits.
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    # Experiment analysis adding metrics to each epoch's record and drawing the paper's figures:
    # a name in ``coupled_dmp.experiments.registry.ANALYSES`` ("contact", "lift", "carry"); "" none.
    analysis: str = ""


def _default_plant_config() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(
        time_step=1e-3,
        discrete_contact_approximation="sap",
        contact_model="hydroelastic_with_fallback",
    )


def _default_simulator_config() -> SimulatorConfig:
    # The InverseDynamicsController's integral state is continuous; explicit Euler at the plant
    # step evaluates the command once per step (RK3 would evaluate it three times; NOTES).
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
    # as in Drake's hardware_sim), run as ``SimIiwaDriver``; see ``coupled_dmp.station.drivers``.
    model_drivers: dict[str, typing.Union[IiwaDriver, ZeroForceDriver]] = field(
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
    # One line saying what the scenario is for (``coupled-dmp list`` prints it).
    description: str = ""
    # The DMP/coupling/ILC task run by ``coupled_dmp.station.harness.run_epochs``.
    task: TaskConfig = field(default_factory=TaskConfig)


# ------------------------------------------------------------------------------------------------
# Loading.


class MalformedYAMLError(ValueError):
    """A scenario file or an overrides text that is not valid YAML.

    Attributes:
        source: the file's path, or ``"overrides text"``.
    """

    def __init__(self, source: str, error: yaml.YAMLError):
        self.source = source
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        super().__init__(f"malformed YAML in {source}{', ' + where if where else ''}: {problem}")


def _read_yaml_file(filename: str | Path) -> object:
    """The YAML document of ``filename``; ``FileNotFoundError`` naming a missing file and
    :class:`MalformedYAMLError` naming the line of a malformed one."""
    path = Path(filename)
    if not path.is_file():
        raise FileNotFoundError(f"no scenario file {str(path)!r}")
    try:
        return yaml_load_file(str(path))
    except yaml.YAMLError as error:
        raise MalformedYAMLError(str(path), error) from None


def scenario_names(filename: str | Path | None = None) -> list[str]:
    """Names of the scenarios in ``filename`` (default: the package's ``scenarios.yaml``); keys
    starting with "_" are YAML anchors for reuse, not scenarios, and are left out."""
    document = _read_yaml_file(filename or SCENARIOS_FILE)
    if not isinstance(document, collections.abc.Mapping):
        return []
    return [name for name in document if not str(name).startswith("_")]


def load_scenario(
    name: str,
    filename: str | Path | None = None,
    overrides_text: str | None = None,
    overrides_file: str | Path | None = None,
) -> Scenario:
    """Loads the named scenario, applies overrides (file first, then text), and validates it.

    Args:
        name: key of the scenario in ``filename``.
        filename: YAML file of named scenarios; default the package's ``scenarios.yaml``.
        overrides_text: YAML mapping merged over the scenario (maps merge, lists replace).
        overrides_file: YAML file holding such a mapping.

    Raises:
        KeyError: unknown scenario name (the message lists the known ones) or unknown key.
        ValueError: a value of the wrong type or a bad value; the message names the key.
            :class:`MalformedYAMLError` (a ``ValueError``) for YAML that does not parse.
        FileNotFoundError: ``filename`` or ``overrides_file`` does not exist.
    """
    filename = Path(filename or SCENARIOS_FILE)
    document = _read_yaml_file(filename)
    if not isinstance(document, collections.abc.Mapping):
        raise ValueError(f"{filename} must hold a mapping of named scenarios")
    if name not in document:
        known = ", ".join(sorted(document.keys()))
        raise KeyError(f"unknown scenario {name!r} in {filename.name}; known scenarios: {known}")
    check_yaml_against_schema(document[name], Scenario, name)
    scenario = _load_typed(name, dict(filename=str(filename), child_name=name, schema=Scenario))
    if overrides_file is not None:
        overrides = _read_yaml_file(overrides_file)
        check_yaml_against_schema(overrides, Scenario, f"{name} (overrides {overrides_file})")
        scenario = _load_typed(name, dict(filename=str(overrides_file), defaults=scenario))
    if overrides_text is not None and overrides_text.strip():
        scenario = _merge_overrides(scenario, overrides_text, name)
    validate_scenario(scenario, name)
    return scenario


def apply_overrides(scenario: Scenario, overrides_text: str, label: str = "scenario") -> Scenario:
    """Returns a validated copy of ``scenario`` with the YAML mapping ``overrides_text`` merged
    over it; ``scenario`` itself is left unchanged. Errors name ``label`` and the offending key.
    """
    merged = _merge_overrides(scenario, overrides_text, label)
    validate_scenario(merged, label)
    return merged


def _merge_overrides(scenario: Scenario, overrides_text: str, label: str) -> Scenario:
    try:
        overrides = yaml_load_data(overrides_text)
    except yaml.YAMLError as error:
        raise MalformedYAMLError("overrides text", error) from None
    check_yaml_against_schema(overrides, Scenario, f"{label} (overrides)")
    return _load_typed(label, dict(data=overrides_text, defaults=scenario))


def _load_typed(label: str, kwargs: dict) -> Scenario:
    try:
        return yaml_load_typed(**kwargs)
    except (RuntimeError, ValueError, TypeError) as error:
        raise ValueError(f"scenario {label!r}: {error}") from error


# ------------------------------------------------------------------------------------------------
# Key and type checks of raw YAML against a schema, so that errors name the full dotted key.


#: Keys that left a schema, with where their meaning went (the error for an old file says so).
_MOVED_KEYS: dict[tuple[str, str], str] = {
    ("ArmConfig", gain): "the joint servo's gains are the arm's driver's now: "
    "model_drivers.<arm>.desired_kp_gains (kp, 1/s^2), with ki = 1 and kd = 2 sqrt(kp) as in "
    "Drake's SimIiwaDriver" for gain in ("kp", "ki", "kd")}


def _schema_fields(schema: type) -> dict[str, object] | None:
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dataclasses.fields(schema)}
    fields = getattr(schema, "__fields__", None)
    if fields is not None:
        return {f.name: f.type for f in fields}
    return None


def _type_name(schema: object) -> str:
    if typing.get_origin(schema) is not None:
        return str(schema)
    return getattr(schema, "__name__", None) or str(schema)


def _is_number(value: object) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, numbers.Real):
        return True
    if isinstance(value, str):  # PyYAML reads "1e-3" as a string; Drake parses it as a number.
        try:
            float(value)
        except ValueError:
            return False
        return True
    return False


def check_yaml_against_schema(node: object, schema: object, path: str) -> None:
    """Raises if raw YAML ``node`` has a key unknown to ``schema`` or a value of the wrong type.

    Covers dataclasses, Drake's bound config structs, ``dict[str, T]``, ``list[T]``,
    ``Optional``/``Union`` and scalars; anything else is left to Drake's loader.

    Raises:
        KeyError: an unknown key; the message holds the dotted path (``press-box.arms.left.tol``).
        ValueError: a value of the wrong type; the message holds the dotted path and the value.
    """
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin in (typing.Union, types.UnionType):
        if node is None and type(None) in args:
            return
        errors = []
        for option in args:
            if option is type(None):
                continue
            try:
                check_yaml_against_schema(node, option, path)
                return
            except (KeyError, ValueError) as error:
                errors.append(error)
        if isinstance(node, collections.abc.Mapping):
            raise errors[0]
        options = " or ".join(_type_name(option) for option in args)
        raise ValueError(f"{path}: expected {options}, got {node!r}")
    if schema is float or schema is int:
        if not _is_number(node):
            raise ValueError(f"{path}: expected a number, got {node!r}")
        if schema is int and not float(node).is_integer():
            raise ValueError(f"{path}: expected an integer, got {node!r}")
        return
    if schema is bool:
        if not isinstance(node, bool) and node not in ("true", "false"):
            raise ValueError(f"{path}: expected true or false, got {node!r}")
        return
    if schema is str:
        if not isinstance(node, str):
            raise ValueError(f"{path}: expected a string, got {node!r}")
        return
    if schema is np.ndarray:
        values = node if isinstance(node, list) else [node]
        if not all(_is_number(value) for value in values):
            raise ValueError(f"{path}: expected a list of numbers, got {node!r}")
        return
    if origin in (list, typing.List):
        if not isinstance(node, list):
            raise ValueError(f"{path}: expected a list, got {node!r}")
        for index, item in enumerate(node):
            check_yaml_against_schema(item, args[0], f"{path}[{index}]")
        return
    if origin in (dict, collections.abc.Mapping):
        if not isinstance(node, collections.abc.Mapping):
            raise ValueError(f"{path}: expected a mapping, got {node!r}")
        for key, item in node.items():
            check_yaml_against_schema(item, args[1], f"{path}.{key}")
        return
    fields = _schema_fields(schema) if isinstance(schema, type) else None
    if fields is None:
        return  # Not a schema we know how to walk; Drake's loader checks it.
    if not isinstance(node, collections.abc.Mapping):
        raise ValueError(f"{path}: expected a mapping for {_type_name(schema)}, got {node!r}")
    for key, item in node.items():
        if key == "_tag":
            continue
        if key not in fields:
            known = ", ".join(fields)
            moved = _MOVED_KEYS.get((_type_name(schema), key))
            hint = f"; {moved}" if moved else ""
            raise KeyError(f"{path}.{key}: unknown key for {_type_name(schema)} (known: {known})"
                           f"{hint}")
        check_yaml_against_schema(item, fields[key], f"{path}.{key}")


# ------------------------------------------------------------------------------------------------
# Value checks.


def _require(condition: bool, path: str, value: object, requirement: str) -> None:
    if not condition:
        raise ValueError(f"{path} must be {requirement}, got {value!r}")


def _finite_vector(path: str, value: object, size: int) -> np.ndarray:
    ok = isinstance(value, (list, tuple)) and len(value) == size
    ok = ok and all(_is_number(v) and math.isfinite(float(v)) for v in value)
    _require(ok, path, value, f"a list of {size} finite numbers")
    return np.asarray(value, dtype=float)


def _positive_vector(path: str, value: object, size: int) -> np.ndarray:
    vector = _finite_vector(path, value, size)
    _require(bool(np.all(vector > 0.0)), path, value, f"{size} numbers > 0")
    return vector


def _positive(path: str, value: object) -> float:
    _require(_is_number(value) and math.isfinite(float(value)) and float(value) > 0.0,
             path, value, "a finite number > 0")
    return float(value)


def _non_negative(path: str, value: object) -> float:
    _require(_is_number(value) and math.isfinite(float(value)) and float(value) >= 0.0,
             path, value, "a finite number >= 0")
    return float(value)


def _one_of(path: str, value: object, choices: tuple[str, ...]) -> str:
    _require(value in choices, path, value, "one of " + ", ".join(repr(c) for c in choices))
    return str(value)


def _check_pose(path: str, pose: Pose) -> None:
    _finite_vector(f"{path}.xyz_m", pose.xyz_m, 3)
    _finite_vector(f"{path}.rpy_deg", pose.rpy_deg, 3)


def validate_scenario(scenario: Scenario, label: str = "scenario") -> None:
    """Checks the values of ``scenario`` before anything is built.

    Raises:
        ValueError: naming ``label``, the dotted field and the offending value.
    """
    try:
        _validate(scenario)
    except ValueError as error:
        raise ValueError(f"scenario {label!r}: {error}") from error


def _validate(scenario: Scenario) -> None:
    plant = scenario.plant_config
    _positive("plant_config.time_step (the station needs a discrete plant)", plant.time_step)
    _one_of("plant_config.contact_model", plant.contact_model, CONTACT_MODELS)
    _one_of("plant_config.discrete_contact_approximation", plant.discrete_contact_approximation,
            DISCRETE_CONTACT_APPROXIMATIONS)
    simulator = scenario.simulator_config
    _one_of("simulator_config.integration_scheme", simulator.integration_scheme,
            tuple(GetIntegrationSchemes()))
    _positive("simulator_config.max_step_size", simulator.max_step_size)
    _positive("controller_rate_hz", scenario.controller_rate_hz)

    _require(len(scenario.arms) > 0, "arms", dict(scenario.arms), "at least one arm")
    for driver_name in scenario.model_drivers:
        _one_of(f"model_drivers.{driver_name} (an arm of arms)", driver_name,
                tuple(scenario.arms))
    for bus_name, bus in scenario.lcm_buses.items():
        _require(isinstance(bus.lcm_url, str) and bus.lcm_url.startswith(LCM_SCHEMES),
                 f"lcm_buses.{bus_name}.lcm_url", bus.lcm_url,
                 f"an LCM URL starting with one of {list(LCM_SCHEMES)}")
        _require(bus.channel_suffix == "", f"lcm_buses.{bus_name}.channel_suffix",
                 bus.channel_suffix, "'' (the station's channels are fixed)")
    weld_joints: dict[str, str] = {}
    for arm_name, arm in scenario.arms.items():
        path = f"arms.{arm_name}"
        _one_of(f"{path} (arm name)", arm_name, ARM_NAMES)
        _check_pose(f"{path}.base", arm.base)
        _non_negative(f"{path}.pedestal_width_m", arm.pedestal_width_m)
        _finite_vector(f"{path}.initial_positions_rad", arm.initial_positions_rad,
                       NUM_ARM_JOINTS)
        _one_of(f"{path}.tool", arm.tool, TOOL_KINDS)
        _require(arm_name in scenario.model_drivers, f"model_drivers.{arm_name}", None,
                 f"the arm's driver (e.g. !IiwaDriver {{control_mode: position_only, "
                 f"desired_kp_gains: [400, 400, 400, 400, 400, 400, 400], lcm_status_period: "
                 f"{plant.time_step}}})")
        check_driver(f"model_drivers.{arm_name}", scenario.model_drivers[arm_name], arm_name,
                     plant.time_step, scenario.lcm_buses)
        if arm.hold is not None:
            hold = arm.hold
            _one_of(f"{path}.hold.object_name", hold.object_name, tuple(scenario.bars))
            _one_of(f"{path}.hold.object_frame", hold.object_frame, ("left_grip", "right_grip"))
            _one_of(f"{path}.hold.attachment", hold.attachment, HOLD_ATTACHMENTS)
            _require(arm.tool == "grip", f"{path}.tool", arm.tool, "'grip' to hold an object")
            if hold.attachment == "weld_joint":
                _require(hold.object_name not in weld_joints, f"{path}.hold.attachment",
                         hold.attachment,
                         f"'weld_constraint' ({hold.object_name!r} is already welded by a joint "
                         f"to arm {weld_joints.get(hold.object_name)!r})")
                weld_joints[hold.object_name] = arm_name
            else:
                _require(plant.discrete_contact_approximation == "sap",
                         "plant_config.discrete_contact_approximation",
                         plant.discrete_contact_approximation, "'sap' for a weld constraint")

    if scenario.table is not None:
        _positive_vector("table.size_xyz_m", scenario.table.size_xyz_m, 3)
        _check_pose("table.top_center", scenario.table.top_center)
    for box_name, box in scenario.boxes.items():
        path = f"boxes.{box_name}"
        _positive_vector(f"{path}.size_xyz_m", box.size_xyz_m, 3)
        _positive(f"{path}.mass_kg", box.mass_kg)
        _positive(f"{path}.hydroelastic_modulus_pa", box.hydroelastic_modulus_pa)
        _non_negative(f"{path}.friction", box.friction)
        _check_pose(f"{path}.pose", box.pose)
    for bar_name, bar in scenario.bars.items():
        path = f"bars.{bar_name}"
        _positive(f"{path}.length_m", bar.length_m)
        _positive(f"{path}.radius_m", bar.radius_m)
        _positive(f"{path}.mass_kg", bar.mass_kg)
        _check_pose(f"{path}.pose", bar.pose)
    for obstacle_name, obstacle in scenario.obstacles.items():
        path = f"obstacles.{obstacle_name}"
        _one_of(f"{path}.shape", obstacle.shape, OBSTACLE_SHAPES)
        _finite_vector(f"{path}.position_m", obstacle.position_m, 3)
        if obstacle.shape == "sphere":
            _positive(f"{path}.radius_m", obstacle.radius_m)
        else:
            _positive_vector(f"{path}.size_xyz_m", obstacle.size_xyz_m, 3)
    names = [*scenario.arms, *scenario.boxes, *scenario.bars, *scenario.obstacles]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    _require(not duplicates, "model names", duplicates, "unique across arms/boxes/bars/obstacles")

    sensor = scenario.sensor
    _non_negative("sensor.force_noise_std_n", sensor.force_noise_std_n)
    _non_negative("sensor.torque_noise_std_nm", sensor.torque_noise_std_nm)
    _finite_vector("sensor.force_bias_n", sensor.force_bias_n, 3)
    _finite_vector("sensor.torque_bias_nm", sensor.torque_bias_nm, 3)
    rate = _non_negative("sensor.sample_rate_hz", sensor.sample_rate_hz)
    _require(rate <= 1.0 / plant.time_step * (1.0 + 1e-9), "sensor.sample_rate_hz", rate,
             f"<= the plant rate {1.0 / plant.time_step:g} Hz (0 for every step)")
    _require(isinstance(sensor.seed, int) and not isinstance(sensor.seed, bool)
             and sensor.seed >= 0, "sensor.seed", sensor.seed, "an integer >= 0")
    _validate_task(scenario)


def _integer_at_least(path: str, value: object, minimum: int) -> int:
    _require(isinstance(value, int) and not isinstance(value, bool) and value >= minimum,
             path, value, f"an integer >= {minimum}")
    return int(value)


def _validate_force_schedule(path: str, schedule: ForceScheduleConfig) -> None:
    _one_of(f"{path}.variable", schedule.variable, SCHEDULE_VARIABLES)
    _one_of(f"{path}.interpolation", schedule.interpolation, SCHEDULE_INTERPOLATIONS)
    breaks = schedule.breaks
    ok = isinstance(breaks, list) and len(breaks) >= 1
    ok = ok and all(_is_number(v) and math.isfinite(float(v)) for v in breaks)
    _require(ok, f"{path}.breaks", breaks, "a list of at least 1 finite number")
    steps = np.diff(np.asarray(breaks, dtype=float))
    if schedule.variable == "time":
        _require(bool(np.all(steps > 0.0)), f"{path}.breaks", breaks, "strictly increasing (s)")
    else:
        _require(bool(np.all(steps < 0.0)), f"{path}.breaks", breaks,
                 "strictly decreasing (the phase falls from 1 to 0)")
    _require(isinstance(schedule.values_n, list) and len(schedule.values_n) == len(breaks),
             f"{path}.values_n", schedule.values_n, f"a list of {len(breaks)} force vectors "
             "(one per break)")
    for index, value in enumerate(schedule.values_n):
        _finite_vector(f"{path}.values_n[{index}]", value, 3)


def _validate_task(scenario: Scenario) -> None:
    task = scenario.task
    _non_negative("task.settle_time_s", task.settle_time_s)
    _positive("task.safety.max_force_n", task.safety.max_force_n)
    _positive("task.safety.max_joint_tracking_error_rad", task.safety.max_joint_tracking_error_rad)
    _positive("task.safety.max_ik_error_m", task.safety.max_ik_error_m)
    _require(isinstance(task.analysis, str), "task.analysis", task.analysis,
             "a string (an analysis name; coupled_dmp.experiments checks it before a run)")
    if not task.arms:
        return
    plant_rate = 1.0 / scenario.plant_config.time_step
    _require(scenario.controller_rate_hz <= plant_rate * (1.0 + 1e-9), "controller_rate_hz",
             scenario.controller_rate_hz, f"<= the plant rate {plant_rate:g} Hz")
    for arm_name, arm_task in task.arms.items():
        path = f"task.arms.{arm_name}"
        _one_of(f"{path} (arm name)", arm_name, tuple(scenario.arms))
        motion = arm_task.motion
        for name in ("start_m", "goal_m", "displacement_m", "orientation_rpy_deg"):
            value = getattr(motion, name)
            if value is not None:
                _finite_vector(f"{path}.motion.{name}", value, 3)
        _require((motion.goal_m is None) != (motion.displacement_m is None),
                 f"{path}.motion.goal_m/displacement_m",
                 {"goal_m": motion.goal_m, "displacement_m": motion.displacement_m},
                 "exactly one of the two given")
        _positive(f"{path}.motion.duration_s", motion.duration_s)
        if motion.via_m is not None:
            _finite_vector(f"{path}.motion.via_m", motion.via_m, 3)
            via_time = motion.via_time_s
            _require(_is_number(via_time) and 0.0 < float(via_time) < float(motion.duration_s),
                     f"{path}.motion.via_time_s", via_time,
                     f"a time in (0, motion.duration_s = {motion.duration_s}) s with via_m")
        _one_of(f"{path}.motion.demonstration", motion.demonstration, DEMONSTRATIONS)
        _integer_at_least(f"{path}.motion.n_kernels", motion.n_kernels, 2)
        for name in ("alpha_z", "beta_z", "alpha_x"):
            _positive(f"{path}.motion.{name}", getattr(motion, name))

        coupling = arm_task.coupling
        cpath = f"{path}.coupling"
        mode = _one_of(f"{cpath}.mode", coupling.mode, COUPLING_MODES)
        axes = coupling.coupled_axes
        _require(isinstance(axes, list) and len(axes) == 3
                 and all(isinstance(v, bool) for v in axes),
                 f"{cpath}.coupled_axes", axes, "a list of 3 booleans [x, y, z]")
        _one_of(f"{cpath}.level", coupling.level, FORCE_COUPLING_LEVELS)
        if mode == "none":
            _non_negative(f"{cpath}.c", coupling.c)
        else:
            _positive(f"{cpath}.c", coupling.c)
            _require(any(axes), f"{cpath}.coupled_axes", axes,
                     f"at least one true axis for mode {mode!r}")
        _non_negative(f"{cpath}.c2", coupling.c2)
        lf = coupling.leader_follower
        _require(_is_number(lf) and 0.0 <= float(lf) <= 1.0, f"{cpath}.leader_follower", lf,
                 "a number in [0, 1]")
        _finite_vector(f"{cpath}.desired_distance_m", coupling.desired_distance_m, 3)
        _validate_force_schedule(f"{cpath}.desired_force", coupling.desired_force)
        if mode == "virtual_spring":
            _positive(f"{cpath}.stiffness_n_per_m", coupling.stiffness_n_per_m)
            others = [name for name in scenario.arms if name != arm_name]
            _require(bool(others), f"{cpath}.mode", mode,
                     "used with two arms (the spring joins this tool to the other arm's)")
            other_task = task.arms.get(others[0])
            if other_task is not None and other_task.coupling.mode == "virtual_spring":
                other = other_task.coupling
                opath = f"task.arms.{others[0]}.coupling"
                _require(np.allclose(other.desired_distance_m,
                                     -np.asarray(coupling.desired_distance_m, float)),
                         f"{opath}.desired_distance_m", other.desired_distance_m,
                         f"minus {cpath}.desired_distance_m = "
                         f"{[0.0 - float(v) for v in coupling.desired_distance_m]} (Eq. 15: one "
                         "spring seen from both sides)")
                _require(float(other.stiffness_n_per_m) == float(coupling.stiffness_n_per_m),
                         f"{opath}.stiffness_n_per_m", other.stiffness_n_per_m,
                         f"equal to {cpath}.stiffness_n_per_m = {coupling.stiffness_n_per_m}")
                _require(list(other.coupled_axes) == list(axes), f"{opath}.coupled_axes",
                         other.coupled_axes, f"equal to {cpath}.coupled_axes = {axes}")
        else:
            _non_negative(f"{cpath}.stiffness_n_per_m", coupling.stiffness_n_per_m)
        if mode == "measured_force":
            _require(scenario.arms[arm_name].hold is not None, f"{cpath}.mode", mode,
                     f"used by an arm that holds an object (arms.{arm_name}.hold)")

        ilc = arm_task.ilc
        ipath = f"{path}.ilc"
        if ilc.enabled:
            _require(mode != "none", f"{ipath}.enabled", ilc.enabled,
                     f"false while {cpath}.mode is 'none' (there is no coupling to learn)")
        _require(_is_number(ilc.q) and 0.0 < float(ilc.q) <= 1.0, f"{ipath}.q", ilc.q,
                 "a number in (0, 1]")
        _positive(f"{ipath}.l", ilc.l)
        _integer_at_least(f"{ipath}.n_kernels", ilc.n_kernels, 2)
        _one_of(f"{ipath}.update", ilc.update, ILC_UPDATES)
        _require(_is_number(ilc.q_filter_hz)
                 and 0.0 <= float(ilc.q_filter_hz) < 0.5 * float(scenario.controller_rate_hz),
                 f"{ipath}.q_filter_hz", ilc.q_filter_hz,
                 f"a number in [0, {0.5 * float(scenario.controller_rate_hz):g}) Hz (0: no Q "
                 f"filter; below half the controller rate)")
        _integer_at_least(f"{ipath}.lead_samples", ilc.lead_samples, 1)
        _require(ilc.lead_samples == 1 or ilc.update == "error", f"{ipath}.lead_samples",
                 ilc.lead_samples, f"1 with {ipath}.update {ilc.update!r} (a lead shifts the "
                 "error of update 'error')")
        _require(isinstance(ilc.compensate_tool_inertia, bool),
                 f"{ipath}.compensate_tool_inertia", ilc.compensate_tool_inertia, "true or false")
        _require(not ilc.compensate_tool_inertia or mode == "environment",
                 f"{ipath}.compensate_tool_inertia", ilc.compensate_tool_inertia,
                 f"false unless {cpath}.mode is 'environment' (the wrist reading's force; got "
                 f"{mode!r})")

        rotation = arm_task.orientation_coupling
        rpath = f"{path}.orientation_coupling"
        raxes = rotation.coupled_axes
        _require(isinstance(raxes, list) and len(raxes) == 3
                 and all(isinstance(v, bool) for v in raxes),
                 f"{rpath}.coupled_axes", raxes, "a list of 3 booleans [x, y, z]")
        _one_of(f"{rpath}.level", rotation.level, FORCE_COUPLING_LEVELS)
        _non_negative(f"{rpath}.c2", rotation.c2)
        _finite_vector(f"{rpath}.desired_torque_nm", rotation.desired_torque_nm, 3)
        _non_negative(f"{rpath}.stiffness_nm_per_rad", rotation.stiffness_nm_per_rad)
        if rotation.enabled:
            _positive(f"{rpath}.c", rotation.c)
            _require(any(raxes), f"{rpath}.coupled_axes", raxes,
                     "at least one true axis when enabled")
        else:
            _non_negative(f"{rpath}.c", rotation.c)
        if rotation.learn:
            _require(bool(rotation.enabled), f"{rpath}.learn", rotation.learn,
                     f"false while {rpath}.enabled is false (there is no coupling to learn)")

        avoidance = arm_task.obstacle_avoidance
        opath = f"{path}.obstacle_avoidance"
        for name in ("gamma", "beta", "distance_decay_per_m"):
            _non_negative(f"{opath}.{name}", getattr(avoidance, name))
        _require(isinstance(avoidance.obstacles, list), f"{opath}.obstacles", avoidance.obstacles,
                 "a list of obstacle names")
        for index, name in enumerate(avoidance.obstacles):
            _one_of(f"{opath}.obstacles[{index}]", name, tuple(scenario.obstacles))
        if avoidance.enabled:
            _require(bool(scenario.obstacles), f"{opath}.enabled", avoidance.enabled,
                     "false in a scenario without obstacles")
