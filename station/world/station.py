"""The Drake station: two iiwa14 arms on pedestals with tools, objects and wrist sensors.

:func:`make_station` builds, from a :class:`~coupled_dmp.station.scenario.Scenario`, one
Diagram named ``"station"`` in the manipulation course's ``MakeHardwareStation`` style: code that
drives it sees only its exported ports. Inside: one discrete MultibodyPlant (the scenario's
``MultibodyPlantConfig``: 1 ms, SAP, hydroelastic with fallback) with the arms welded to their
pedestals, the tools welded to ``iiwa_flange`` (these welds are the wrist sensors), table, boxes,
bars and obstacles; a SceneGraph; per arm Drake's ``SimIiwaDriver`` built from the arm's entry of
``Scenario.model_drivers`` (:mod:`coupled_dmp.station.scenario.drivers`: an interpolator feeding an
``InverseDynamicsController`` on a controller plant of its own, that arm and its tool only, and
the iiwa's torque limits); and one :class:`~coupled_dmp.station.world.sensors.WristSensors`
system, the only Python system on the per-step path.

Exported ports (sizes; units; frames):

The arm's ports are those of its ``SimIiwaDriver`` under the arm's name, so that code written
against the station reads what a real arm's driver gives:

- ``<arm>.position`` input (7; rad): joint position command q1..q7.
- ``<arm>.position_commanded`` (7; rad): the command as the joint servo follows it (the
  interpolator's output).
- ``<arm>.position_measured`` (7; rad), ``<arm>.velocity_estimated`` (7; rad/s) and
  ``<arm>.state_estimated`` (14): the arm's joint state; ``<arm>.state`` is the same [q, v].
- ``<arm>.torque_external`` (7; N m): the joint torques of the contact forces on the arm and its
  tool (the plant's generalized contact forces; a held object's weld is not a contact), through
  the driver's low-pass filter (``ext_joint_filter_tau``).
- ``<arm>.tool_pose`` (abstract ``RigidTransform``): ``X_WT`` of the tool's ``tool_tip`` frame.
- ``<arm>.wrench`` (12; N m, N): ``[torque_W, force_W, torque_T, force_T]``, the wrench the
  environment applies to the tool about ``tool_tip``, as a tared wrist sensor reads it, in world
  and in the tool frame (see :mod:`coupled_dmp.station.world.sensors`).
- ``<arm>.torque_commanded`` and ``<arm>.torque_measured`` (7; N m): the driver's joint torques
  after its limits (the same in simulation).
- ``<object>.state`` (13) for every free object (boxes, bars not welded to a tool): the plant's
  [quaternion wxyz, p_WB (m), w_WB (rad/s), v_WB (m/s)].
- ``contact_results``, ``body_poses``, ``reaction_forces`` (the plant's) and ``query_object``
  (the SceneGraph's).

Model instance names: arms by their scenario key (``left``, ``right``), tools ``<arm>_tool``,
``table``, and objects by their scenario keys. Pedestals are geometry on the world body named
``<arm>_pedestal``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.common.schema import Transform
from pydrake.geometry import (
    AddRigidHydroelasticProperties,
    Box,
    CollisionFilterDeclaration,
    GeometryId,
    GeometrySet,
    Meshcat,
    ProximityProperties,
    SceneGraph,
    SceneGraphInspector,
)
from pydrake.manipulation import SimIiwaDriver
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.parsing import (
    AddModel,
    AddWeld,
    ModelDirective,
    ModelDirectives,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    ContactResults,
    CoulombFriction,
    MultibodyPlant,
)
from pydrake.multibody.tree import (
    Frame,
    Joint,
    JointIndex,
    ModelInstanceIndex,
    RigidBody,
)
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import StateInterpolatorWithDiscreteDerivative

from coupled_dmp import models
from coupled_dmp.station.scenario import ARM_NAMES, ArmConfig, Scenario
from coupled_dmp.station.world import objects
from coupled_dmp.station.world.poses import pose_to_rigid_transform
from coupled_dmp.station.world.sensors import WristSensors, WristSensorSpec
from coupled_dmp.station.world.visualization import add_visualization, set_scenario_camera

IIWA_URL = f"package://{models.PACKAGE_NAME}/iiwa14.sdf"
TOOL_URLS = {kind: f"package://{models.PACKAGE_NAME}/tools/{kind}.sdf"
             for kind in ("pad", "ball", "grip")}
PEDESTAL_COLOR = np.array([0.35, 0.35, 0.38, 1.0])
#: The driver's outputs each arm exports as ``<arm>.<name>``.
DRIVER_OUTPUTS: tuple[str, ...] = (
    "position_commanded", "position_measured", "velocity_estimated", "state_estimated",
    "torque_commanded", "torque_measured", "torque_external")


def tool_model_name(arm_name: str) -> str:
    """Model instance name of an arm's tool."""
    return f"{arm_name}_tool"


# ------------------------------------------------------------------------------------------------
# Handles.


@dataclass
class ArmParts:
    """Handles of one arm inside a built station."""

    # Arm name, the prefix of its ports.
    name: str
    # The arm's model instance (iiwa_link_0..7, iiwa_joint_1..7).
    model_instance: ModelInstanceIndex
    # The tool's model instance.
    tool_instance: ModelInstanceIndex
    # The tool's body (frame = mounting face).
    tool_body: RigidBody
    # The tool's ``tool_tip`` frame T.
    tool_tip: Frame
    # The weld joint iiwa_flange -> tool_body: the wrist force/torque sensor.
    sensor_joint: Joint
    # The arm's SimIiwaDriver (a Diagram).
    driver: Diagram
    # The driver's InverseDynamicsController (its integral state is continuous).
    controller: InverseDynamicsController
    # The driver's StateInterpolatorWithDiscreteDerivative from position to desired state.
    interpolator: StateInterpolatorWithDiscreteDerivative


@dataclass
class StationParts:
    """The station Diagram and handles into it, for tests and harnesses that set states."""

    # The station Diagram (named "station").
    diagram: Diagram
    # The one MultibodyPlant.
    plant: MultibodyPlant
    # The SceneGraph.
    scene_graph: SceneGraph
    # The wrist sensor system.
    sensors: WristSensors
    # Per arm, by name.
    arms: dict[str, ArmParts] = field(default_factory=dict)
    # Free (floating) bodies by model instance name: boxes and bars not welded to a tool.
    free_bodies: dict[str, RigidBody] = field(default_factory=dict)


def station_handles(station: Diagram) -> StationParts:
    """Looks up the handles of a Diagram made by :func:`make_station` (by names)."""
    plant = station.GetSubsystemByName("plant")
    scene_graph = station.GetSubsystemByName("scene_graph")
    parts = StationParts(station, plant, scene_graph, station.GetSubsystemByName("wrist_sensors"))
    for arm_name in ARM_NAMES:
        if not plant.HasModelInstanceNamed(arm_name):
            continue
        arm = plant.GetModelInstanceByName(arm_name)
        tool = plant.GetModelInstanceByName(tool_model_name(arm_name))
        tool_body = plant.GetBodyByName("tool_body", tool)
        driver = station.GetSubsystemByName(f"{arm_name}.driver")
        parts.arms[arm_name] = ArmParts(
            name=arm_name,
            model_instance=arm,
            tool_instance=tool,
            tool_body=tool_body,
            tool_tip=plant.GetFrameByName("tool_tip", tool),
            sensor_joint=_joint_with_child(plant, tool_body),
            driver=driver,
            controller=driver.GetSubsystemByName("inverse_dynamics_controller"),
            interpolator=driver.GetSubsystemByName("velocity_interpolator"),
        )
    for body_index in plant.GetFloatingBaseBodies():
        body = plant.get_body(body_index)
        parts.free_bodies[plant.GetModelInstanceName(body.model_instance())] = body
    return parts


def _joint_with_child(plant: MultibodyPlant, body: RigidBody) -> Joint:
    for index in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(index))
        if joint.child_body().index() == body.index():
            return joint
    raise RuntimeError(f"no joint has {body.name()} as its child")


# ------------------------------------------------------------------------------------------------
# Building.


def model_parser(plant: MultibodyPlant) -> Parser:
    """A Parser adding to ``plant`` that finds our ``models/`` package (``package://``)."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models.package_xml_path()))
    return parser


def arm_directives(arm_name: str, arm: ArmConfig) -> list[ModelDirective]:
    """Model directives of one arm and its tool: models, base weld, flange-tool weld."""
    tool_name = tool_model_name(arm_name)
    return [
        ModelDirective(add_model=AddModel(name=arm_name, file=IIWA_URL)),
        ModelDirective(add_weld=AddWeld(
            parent="world", child=f"{arm_name}::iiwa_link_0",
            X_PC=Transform(pose_to_rigid_transform(arm.base)))),
        ModelDirective(add_model=AddModel(name=tool_name, file=TOOL_URLS[arm.tool])),
        ModelDirective(add_weld=AddWeld(
            parent=f"{arm_name}::iiwa_flange", child=f"{tool_name}::tool_body")),
    ]


#: Parsed controller plants by (arm name, tool, base pose): ``make_controller_plant`` clones
#: these instead of parsing the models again (a parse takes about 75 ms, a clone about 3 ms).
_CONTROLLER_PLANTS: dict[tuple[str, str, bytes], MultibodyPlant] = {}


def make_controller_plant(arm_name: str, arm: ArmConfig) -> MultibodyPlant:
    """A finalized continuous plant with only this arm (base welded as in the scenario, so gravity
    acts the same way) and its tool, for the arm's InverseDynamicsController.

    Each call returns a new plant of its own, a ``Clone`` of the one parsed at the first call for
    the same arm name, tool and base pose (the models in ``models/`` do not change while a
    process runs)."""
    key = (arm_name, arm.tool, pose_to_rigid_transform(arm.base).GetAsMatrix34().tobytes())
    prototype = _CONTROLLER_PLANTS.get(key)
    if prototype is None:
        prototype = MultibodyPlant(time_step=0.0)
        ProcessModelDirectives(ModelDirectives(directives=arm_directives(arm_name, arm)),
                               prototype, model_parser(prototype))
        prototype.Finalize()
        _CONTROLLER_PLANTS[key] = prototype
    return prototype.Clone()


def _add_pedestal(plant: MultibodyPlant, arm_name: str, arm: ArmConfig) -> None:
    X_WB = pose_to_rigid_transform(arm.base)
    height = float(X_WB.translation()[2])
    if arm.pedestal_width_m <= 0.0 or height <= 0.0:
        return
    width = arm.pedestal_width_m
    X_WP = RigidTransform(np.array([*X_WB.translation()[:2], height / 2.0]))
    shape = Box(width, width, height)
    name = f"{arm_name}_pedestal"
    properties = ProximityProperties()
    AddRigidHydroelasticProperties(properties)
    properties.AddProperty("material", "coulomb_friction", CoulombFriction(0.5, 0.5))
    plant.RegisterCollisionGeometry(plant.world_body(), X_WP, shape, name, properties)
    plant.RegisterVisualGeometry(plant.world_body(), X_WP, shape, name, PEDESTAL_COLOR)


def _add_objects(plant: MultibodyPlant, parser: Parser, scenario: Scenario) -> None:
    world = plant.world_frame()
    if scenario.table is not None:
        (table,) = parser.AddModelsFromString(
            objects.table_sdf("table", scenario.table.size_xyz_m), "sdf")
        plant.WeldFrames(world, plant.GetFrameByName("top_center", table),
                         pose_to_rigid_transform(scenario.table.top_center))
    for name, box in scenario.boxes.items():
        (instance,) = parser.AddModelsFromString(
            objects.box_sdf(name, box.size_xyz_m, box.mass_kg, box.hydroelastic_modulus_pa,
                            box.friction), "sdf")
        body = plant.GetBodyByName("body", instance)
        if box.fixed:
            plant.WeldFrames(world, body.body_frame(), pose_to_rigid_transform(box.pose))
        else:
            plant.SetDefaultFloatingBaseBodyPose(body, pose_to_rigid_transform(box.pose))
    for name, bar in scenario.bars.items():
        (instance,) = parser.AddModelsFromString(
            objects.bar_sdf(name, bar.length_m, bar.radius_m, bar.mass_kg), "sdf")
        plant.SetDefaultFloatingBaseBodyPose(plant.GetBodyByName("body", instance),
                                             pose_to_rigid_transform(bar.pose))
    for name, obstacle in scenario.obstacles.items():
        if obstacle.shape == "sphere":
            sdf = objects.sphere_obstacle_sdf(name, obstacle.radius_m)
        else:
            sdf = objects.box_obstacle_sdf(name, obstacle.size_xyz_m)
        (instance,) = parser.AddModelsFromString(sdf, "sdf")
        plant.WeldFrames(world, plant.GetFrameByName("body", instance),
                         RigidTransform(np.asarray(obstacle.position_m, float)))


def _add_holds(plant: MultibodyPlant, scenario: Scenario) -> None:
    """Welds (joint) or constrains (SAP weld constraint) held objects to the grip tools."""
    for arm_name, arm in scenario.arms.items():
        if arm.hold is None:
            continue
        tool = plant.GetModelInstanceByName(tool_model_name(arm_name))
        grip = plant.GetFrameByName("grip_frame", tool)
        held = plant.GetModelInstanceByName(arm.hold.object_name)
        held_frame = plant.GetFrameByName(arm.hold.object_frame, held)
        if arm.hold.attachment == "weld_joint":
            plant.WeldFrames(grip, held_frame, RigidTransform())
        else:
            plant.AddWeldConstraint(
                grip.body(), grip.GetFixedPoseInBodyFrame(),
                held_frame.body(), held_frame.GetFixedPoseInBodyFrame())


def collision_geometry_names(plant: MultibodyPlant, scene_graph: SceneGraph,
                             instances: list[ModelInstanceIndex],
                             skip_bodies: tuple[str, ...] = ()) -> dict[GeometryId, str]:
    """The proximity (collision) geometries of the bodies of ``instances`` (but those named in
    ``skip_bodies``), in that order, each with its name ``<model instance>::<body>/<geometry>``
    (e.g. ``left::iiwa_link_7/shell``)."""
    inspector = scene_graph.model_inspector()
    names = {}
    for instance in instances:
        instance_name = plant.GetModelInstanceName(instance)
        for index in plant.GetBodyIndices(instance):
            body = plant.get_body(index)
            if body.name() in skip_bodies:
                continue
            for geometry in plant.GetCollisionGeometriesForBody(body):
                local = inspector.GetName(geometry).rpartition("::")[2]
                names[geometry] = f"{instance_name}::{body.name()}/{local}"
    return names


def _geometries(plant: MultibodyPlant, instances: list[ModelInstanceIndex]) -> GeometrySet:
    bodies = [plant.get_body(index) for instance in instances
              for index in plant.GetBodyIndices(instance)]
    return plant.CollectRegisteredGeometries(bodies)


def _filter_collisions(plant: MultibodyPlant, scene_graph: SceneGraph,
                       scenario: Scenario) -> None:
    """Each arm with its own tool; a held object with the arms (links and tool) that hold it (it
    sits between the jaws, and near the wrist a test costs time every step); each pedestal with its
    arm's links 0 and 1."""
    manager = scene_graph.collision_filter_manager()
    inspector = scene_graph.model_inspector()
    for arm_name, arm in scenario.arms.items():
        arm_instance = plant.GetModelInstanceByName(arm_name)
        tool = plant.GetModelInstanceByName(tool_model_name(arm_name))
        manager.Apply(CollisionFilterDeclaration().ExcludeWithin(
            _geometries(plant, [arm_instance, tool])))
        if arm.hold is not None:
            held = plant.GetModelInstanceByName(arm.hold.object_name)
            manager.Apply(CollisionFilterDeclaration().ExcludeBetween(
                _geometries(plant, [arm_instance, tool]), _geometries(plant, [held])))
        pedestal_name = f"{arm_name}_pedestal"
        for geometry_id in inspector.GetAllGeometryIds():
            if inspector.GetName(geometry_id).endswith(pedestal_name):
                base = plant.CollectRegisteredGeometries(
                    [plant.GetBodyByName(f"iiwa_link_{i}", arm_instance) for i in (0, 1)])
                manager.Apply(CollisionFilterDeclaration().ExcludeBetween(
                    GeometrySet(geometry_id), base))


def _set_default_held_poses(plant: MultibodyPlant, scenario: Scenario) -> None:
    """A bar held only by weld constraints starts where its first holder's grip puts it."""
    context = plant.CreateDefaultContext()
    for bar_name in scenario.bars:
        holders = [(arm_name, arm) for arm_name, arm in scenario.arms.items()
                   if arm.hold is not None and arm.hold.object_name == bar_name]
        if not holders or any(arm.hold.attachment == "weld_joint" for _, arm in holders):
            continue
        arm_name, arm = holders[0]
        X_WBar = _held_object_pose(plant, context, arm_name, arm)
        body = plant.GetBodyByName("body", plant.GetModelInstanceByName(bar_name))
        plant.SetDefaultFloatingBaseBodyPose(body, X_WBar)


def _held_object_pose(plant: MultibodyPlant, plant_context: Context, arm_name: str,
                      arm: ArmConfig) -> RigidTransform:
    """X_W(object body) that makes the object's hold frame coincide with the arm's grip."""
    grip = plant.GetFrameByName("grip_frame", plant.GetModelInstanceByName(tool_model_name(
        arm_name)))
    held_frame = plant.GetFrameByName(arm.hold.object_frame,
                                      plant.GetModelInstanceByName(arm.hold.object_name))
    X_WGrip = plant.CalcRelativeTransform(plant_context, plant.world_frame(), grip)
    return X_WGrip @ held_frame.GetFixedPoseInBodyFrame().inverse()


def make_station_parts(scenario: Scenario, meshcat: Meshcat | None = None) -> StationParts:
    """Builds the station (see the module docstring) and returns it with its handles.

    ``scenario`` is trusted to be valid (``load_scenario`` validates what it loads; call
    ``validate_scenario`` on one built by hand) and is not modified. With ``meshcat``, adds the
    visualizers of :func:`coupled_dmp.station.world.visualization.add_visualization` using
    ``scenario.visualization`` and points its camera at the arms and objects
    (:func:`coupled_dmp.station.world.visualization.set_scenario_camera`).
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    parser = model_parser(plant)
    directives = [d for arm_name, arm in scenario.arms.items()
                  for d in arm_directives(arm_name, arm)]
    ProcessModelDirectives(ModelDirectives(directives=directives), plant, parser)
    for arm_name, arm in scenario.arms.items():
        _add_pedestal(plant, arm_name, arm)
    _add_objects(plant, parser, scenario)
    _add_holds(plant, scenario)
    plant.Finalize()
    for arm_name, arm in scenario.arms.items():
        plant.SetDefaultPositions(plant.GetModelInstanceByName(arm_name),
                                  np.asarray(arm.initial_positions_rad, float))
    _set_default_held_poses(plant, scenario)
    _filter_collisions(plant, scene_graph, scenario)

    time_step = scenario.plant_config.time_step
    specs = []
    for arm_name, arm in scenario.arms.items():
        arm_instance = plant.GetModelInstanceByName(arm_name)
        controller_plant = make_controller_plant(arm_name, arm)
        # Drake's simulated iiwa driver, wired as SimIiwaDriver.AddToBuilder wires it (the
        # constructor's binding keeps controller_plant alive with the driver).
        driver = builder.AddNamedSystem(f"{arm_name}.driver", SimIiwaDriver(
            scenario.model_drivers[arm_name], controller_plant))
        builder.Connect(plant.get_state_output_port(arm_instance), driver.GetInputPort("state"))
        builder.Connect(plant.get_generalized_contact_forces_output_port(arm_instance),
                        driver.GetInputPort("generalized_contact_forces"))
        builder.Connect(driver.GetOutputPort("actuation"),
                        plant.get_actuation_input_port(arm_instance))
        builder.ExportInput(driver.GetInputPort("position"), f"{arm_name}.position")
        for port_name in DRIVER_OUTPUTS:
            builder.ExportOutput(driver.GetOutputPort(port_name), f"{arm_name}.{port_name}")
        builder.ExportOutput(plant.get_state_output_port(arm_instance), f"{arm_name}.state")

        tool = plant.GetModelInstanceByName(tool_model_name(arm_name))
        tool_body = plant.GetBodyByName("tool_body", tool)
        joint = _joint_with_child(plant, tool_body)
        specs.append(WristSensorSpec(
            arm_name=arm_name,
            joint_index=int(joint.index()),
            body_index=int(tool_body.index()),
            X_BJc=joint.frame_on_child().GetFixedPoseInBodyFrame(),
            X_BT=plant.GetFrameByName("tool_tip", tool).GetFixedPoseInBodyFrame(),
            p_BoBcm_B=np.asarray(tool_body.default_com(), float),
            mass_kg=float(tool_body.default_mass())))

    sensor = scenario.sensor
    sensors = builder.AddNamedSystem("wrist_sensors", WristSensors(
        specs,
        gravity_W=plant.gravity_field().gravity_vector(),
        plant_time_step=time_step,
        force_noise_std_n=sensor.force_noise_std_n,
        torque_noise_std_nm=sensor.torque_noise_std_nm,
        force_bias_n=sensor.force_bias_n,
        torque_bias_nm=sensor.torque_bias_nm,
        sample_rate_hz=sensor.sample_rate_hz,
        seed=sensor.seed,
        reads_tool_weight=sensor.reads_tool_weight))
    builder.Connect(plant.get_reaction_forces_output_port(),
                    sensors.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_poses_output_port(), sensors.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                    sensors.GetInputPort("body_spatial_accelerations"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    sensors.GetInputPort("body_spatial_velocities"))
    for spec in specs:
        builder.ExportOutput(sensors.GetOutputPort(f"{spec.arm_name}.true_force"),
                             f"{spec.arm_name}.true_force")
        builder.ExportOutput(sensors.GetOutputPort(f"{spec.arm_name}.tool_pose"),
                             f"{spec.arm_name}.tool_pose")
        builder.ExportOutput(sensors.GetOutputPort(f"{spec.arm_name}.wrench"),
                             f"{spec.arm_name}.wrench")

    for body_index in plant.GetFloatingBaseBodies():
        instance = plant.get_body(body_index).model_instance()
        builder.ExportOutput(plant.get_state_output_port(instance),
                             f"{plant.GetModelInstanceName(instance)}.state")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(plant.get_reaction_forces_output_port(), "reaction_forces")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")

    if meshcat is not None:
        add_visualization(builder, plant, scene_graph, meshcat, scenario.visualization)
        set_scenario_camera(meshcat, scenario)

    diagram = builder.Build()
    diagram.set_name("station")
    return station_handles(diagram)


def make_station(scenario: Scenario, meshcat: Meshcat | None = None) -> Diagram:
    """Builds the station Diagram named ``"station"``; see the module docstring for its ports."""
    return make_station_parts(scenario, meshcat).diagram


def set_initial_state(station: Diagram, context: Context, scenario: Scenario,
                      sensor_seed: int | None = None) -> None:
    """Puts the station into the scenario's initial state, for a first run or an epoch reset.

    Resets every state and parameter of the station to its default, then sets each arm's joints
    to ``initial_positions_rad`` at rest and its interpolator to hold them,
    zeroes the controllers' integral states and the sampled sensor readings, places free boxes and
    bars at their poses (a bar held only by weld constraints where its first holder's grip is),
    at rest, and sets the sensor noise seed (``sensor_seed``, default ``scenario.sensor.seed``).
    Time is left alone; call ``simulator.Initialize()`` afterwards.

    Args:
        station: a Diagram made by :func:`make_station` (or a Diagram that holds it as a
            subsystem named "station").
        context: the root context of ``station``'s outermost Diagram.
        scenario: the scenario whose initial state to apply (the one the station was built from,
            or one differing only in initial positions and poses).
    """
    if station.get_name() != "station" and station.HasSubsystemNamed("station"):
        station = station.GetSubsystemByName("station")
    set_station_state(station, station.GetMyMutableContextFromRoot(context), scenario,
                      sensor_seed)


def set_station_state(station: Diagram, station_context: Context, scenario: Scenario,
                      sensor_seed: int | None = None) -> None:
    """:func:`set_initial_state` in ``station_context``, the station's own context (its
    subsystem context within a larger Diagram's, or one it made itself)."""
    parts = station_handles(station)

    def context_of(system) -> Context:
        return station.GetMutableSubsystemContext(system, station_context)

    # Every state and parameter of the station back to its default first (this includes the
    # plant's sampled outputs, so the first step after a reset reads as the first step of a run).
    station.SetDefaultContext(station_context)
    plant = parts.plant
    plant_context = context_of(plant)
    for arm_name, arm in scenario.arms.items():
        arm_parts = parts.arms[arm_name]
        q0 = np.asarray(arm.initial_positions_rad, float)
        plant.SetPositions(plant_context, arm_parts.model_instance, q0)
        plant.SetVelocities(plant_context, arm_parts.model_instance, np.zeros(q0.size))
        arm_parts.interpolator.set_initial_position(context_of(arm_parts.interpolator), q0)
        context_of(arm_parts.controller).get_mutable_continuous_state_vector().SetZero()
    place_objects(parts, plant_context, scenario)
    sensors_context = context_of(parts.sensors)
    parts.sensors.set_seed(sensors_context,
                           scenario.sensor.seed if sensor_seed is None else sensor_seed)
    if sensors_context.num_discrete_state_groups() > 0:
        for index in range(sensors_context.num_discrete_state_groups()):
            sensors_context.get_mutable_discrete_state(index).SetZero()


def place_objects(parts: StationParts, plant_context: Context, scenario: Scenario) -> None:
    """Puts the station's free boxes and bars at the scenario's poses, at rest (a bar held only
    by weld constraints where its first holder's grip now is), in the plant's ``plant_context``.
    The arms are left as they are."""
    plant = parts.plant
    for name, body in parts.free_bodies.items():
        if name in scenario.boxes:
            X_WB = pose_to_rigid_transform(scenario.boxes[name].pose)
        elif name in scenario.bars:
            X_WB = pose_to_rigid_transform(scenario.bars[name].pose)
            for arm_name, arm in scenario.arms.items():
                if arm.hold is not None and arm.hold.object_name == name:
                    X_WB = _held_object_pose(plant, plant_context, arm_name, arm)
                    break
        else:
            continue
        plant.SetFloatingBaseBodyPoseInWorldFrame(plant_context, body, X_WB)
        plant.SetFreeBodySpatialVelocity(plant_context, body, SpatialVelocity.Zero())


def contact_force_on_body(plant: MultibodyPlant, inspector: SceneGraphInspector,
                          contact_results: ContactResults, body: RigidBody) -> np.ndarray:
    """Total contact force (N, in world) that everything else applies to ``body``.

    Sums hydroelastic contacts (``F_Ac_W`` acts on the body of the surface's geometry M) and point
    contacts (``contact_force`` acts on body B). ``contact_results`` is the value of the
    station's ``contact_results`` port; ``inspector`` the SceneGraph's model inspector.
    """
    force_W = np.zeros(3)
    for index in range(contact_results.num_hydroelastic_contacts()):
        info = contact_results.hydroelastic_contact_info(index)
        surface = info.contact_surface()
        body_M = plant.GetBodyFromFrameId(inspector.GetFrameId(surface.id_M()))
        body_N = plant.GetBodyFromFrameId(inspector.GetFrameId(surface.id_N()))
        if body_M.index() == body.index():
            force_W += info.F_Ac_W().translational()
        elif body_N.index() == body.index():
            force_W -= info.F_Ac_W().translational()
    for index in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(index)
        if info.bodyB_index() == body.index():
            force_W += info.contact_force()
        elif info.bodyA_index() == body.index():
            force_W -= info.contact_force()
    return force_W
