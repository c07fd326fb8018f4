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
scenario and the dotted key (``press-box.arms.left.kp``); bad values raise ``ValueError`` naming the
field and the value; an unknown scenario name raises ``KeyError`` listing the known names. Loading
never mutates a scenario passed in (Drake's loader deep-copies its ``defaults``).

To extend the scenario (a later issue adds the DMP/ILC task), add a field with a default and a
one-line comment to :class:`Scenario`, and a check to :func:`validate_scenario`. This module does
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
from pydrake.common.yaml import yaml_load_file, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig
from pydrake.visualization import VisualizationConfig

ARM_NAMES: tuple[str, ...] = ("left", "right")
TOOL_KINDS: tuple[str, ...] = ("pad", "ball", "grip")
HOLD_ATTACHMENTS: tuple[str, ...] = ("weld_joint", "weld_constraint")
OBSTACLE_SHAPES: tuple[str, ...] = ("sphere", "box")
NUM_ARM_JOINTS: int = 7
CONTACT_MODELS: tuple[str, ...] = ("point", "hydroelastic", "hydroelastic_with_fallback")
DISCRETE_CONTACT_APPROXIMATIONS: tuple[str, ...] = ("", "tamsi", "sap", "similar", "lagged")

#: The file of named scenarios shipped with the package.
SCENARIOS_FILE: Path = Path(__file__).resolve().parent / "scenarios.yaml"

#: A controller gain: one value for all seven joints, or seven values (joint 1 first).
Gain = list[float] | float | int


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
    """One iiwa14 on a pedestal with a tool on its flange and a joint-space controller."""

    # Pose of the arm's base frame ``iiwa_link_0`` in world; its z is the pedestal's height (m).
    base: Pose = field(default_factory=lambda: Pose(xyz_m=[0.0, 0.0, 0.8]))
    # Side length of the square pedestal under the base (m); 0 builds no pedestal.
    pedestal_width_m: float = 0.3
    # Initial (and reset) joint positions q1..q7 (rad).
    initial_positions_rad: list[float] = field(default_factory=lambda: [0.0] * NUM_ARM_JOINTS)
    # Tool welded to ``iiwa_flange``: "pad", "ball" or "grip".
    tool: str = "pad"
    # Proportional gain of the InverseDynamicsController (1/s^2): one value or seven.
    kp: Gain = 400.0
    # Integral gain (1/s^3): one value or seven; keep it small (NOTES: it raises squeeze forces).
    ki: Gain = 1.0
    # Derivative gain (1/s): one value or seven.
    kd: Gain = 40.0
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
    # Hydroelastic modulus (Pa); sets the contact stiffness (see station/README_layout.md).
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
    # Rate at which a task controller updates ``<arm>.position_command`` (Hz).
    controller_rate_hz: float = 100.0


# ------------------------------------------------------------------------------------------------
# Loading.


def scenario_names(filename: str | Path | None = None) -> list[str]:
    """Names of the scenarios in ``filename`` (default: the package's ``scenarios.yaml``); keys
    starting with "_" are YAML anchors for reuse, not scenarios, and are left out."""
    document = yaml_load_file(str(filename or SCENARIOS_FILE))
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
    """
    filename = Path(filename or SCENARIOS_FILE)
    document = yaml_load_file(str(filename))
    if not isinstance(document, collections.abc.Mapping):
        raise ValueError(f"{filename} must hold a mapping of named scenarios")
    if name not in document:
        known = ", ".join(sorted(document.keys()))
        raise KeyError(f"unknown scenario {name!r} in {filename.name}; known scenarios: {known}")
    check_yaml_against_schema(document[name], Scenario, name)
    scenario = _load_typed(name, dict(filename=str(filename), child_name=name, schema=Scenario))
    if overrides_file is not None:
        overrides = yaml_load_file(str(overrides_file))
        check_yaml_against_schema(overrides, Scenario, f"{name} (overrides {overrides_file})")
        scenario = _load_typed(name, dict(filename=str(overrides_file), defaults=scenario))
    if overrides_text is not None and overrides_text.strip():
        scenario = apply_overrides(scenario, overrides_text, name)
    validate_scenario(scenario, name)
    return scenario


def apply_overrides(scenario: Scenario, overrides_text: str, label: str = "scenario") -> Scenario:
    """Returns a copy of ``scenario`` with the YAML mapping ``overrides_text`` merged over it.

    ``scenario`` itself is left unchanged. Errors name ``label`` and the offending key.
    """
    from pydrake.common.yaml import yaml_load_data

    overrides = yaml_load_data(overrides_text)
    check_yaml_against_schema(overrides, Scenario, f"{label} (overrides)")
    return _load_typed(label, dict(data=overrides_text, defaults=scenario))


def _load_typed(label: str, kwargs: dict) -> Scenario:
    try:
        return yaml_load_typed(**kwargs)
    except (RuntimeError, ValueError, TypeError) as error:
        raise ValueError(f"scenario {label!r}: {error}") from error


# ------------------------------------------------------------------------------------------------
# Key and type checks of raw YAML against a schema, so that errors name the full dotted key.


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
        KeyError: an unknown key; the message holds the dotted path (``press-box.arms.left.kp``).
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
            raise KeyError(f"{path}.{key}: unknown key for {_type_name(schema)} (known: {known})")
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


def gain_vector(gain: Gain, path: str = "gain") -> np.ndarray:
    """The seven per-joint values of a gain given as one value or seven; raises on bad values."""
    if isinstance(gain, (list, tuple)):
        vector = _finite_vector(path, list(gain), NUM_ARM_JOINTS)
    else:
        _require(_is_number(gain) and math.isfinite(float(gain)), path, gain,
                 f"a finite number or a list of {NUM_ARM_JOINTS}")
        vector = np.full(NUM_ARM_JOINTS, float(gain))
    _require(bool(np.all(vector >= 0.0)), path, gain, "values >= 0")
    return vector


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
    weld_joints: dict[str, str] = {}
    for arm_name, arm in scenario.arms.items():
        path = f"arms.{arm_name}"
        _one_of(f"{path} (arm name)", arm_name, ARM_NAMES)
        _check_pose(f"{path}.base", arm.base)
        _non_negative(f"{path}.pedestal_width_m", arm.pedestal_width_m)
        _finite_vector(f"{path}.initial_positions_rad", arm.initial_positions_rad,
                       NUM_ARM_JOINTS)
        _one_of(f"{path}.tool", arm.tool, TOOL_KINDS)
        for gain_name in ("kp", "ki", "kd"):
            gain_vector(getattr(arm, gain_name), f"{path}.{gain_name}")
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
