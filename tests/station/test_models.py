"""Tests of the model files in models/ and of the SDFormat builders in station/world/objects.py.

The forward-kinematics reference is derived independently of Drake and of the SDF's frame
conventions: a product of exponentials over the joint axes of the all-zero configuration, taken
from the arm's published link offsets (axes z, y, z, -y, z, y, z in the base frame).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mesh_coverage import distance_outside, distance_outside_union
from pydrake.geometry import Box, Capsule, Cylinder, SceneGraph, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    AddMultibodyPlantSceneGraph,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from coupled_dmp import models
from coupled_dmp.station.world import objects

IIWA_URL = f"package://{models.PACKAGE_NAME}/iiwa14.sdf"
ARM_LINKS = [f"iiwa_link_{i}" for i in range(8)]
ARM_JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]

# Offsets along the arm, base to flange (m): base-J1, J1-J2, J2-J3, J3-J4, J4-J5, J5-J6, J6-J7,
# J7-flange. KUKA LBR iiwa 14 R820.
LINK_OFFSETS_M = [0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081, 0.045]
# Joint axes in the base frame with all joints at zero; each passes through the z axis at the
# height of its joint.
ZERO_CONFIGURATION_AXES = [
    (0, 0, 1),
    (0, 1, 0),
    (0, 0, 1),
    (0, -1, 0),
    (0, 0, 1),
    (0, 1, 0),
    (0, 0, 1),
]

POSITION_LIMITS_DEG = [170, 120, 170, 120, 170, 120, 175]
VELOCITY_LIMITS_DEG_PER_S = [85, 85, 100, 75, 130, 135, 135]
EFFORT_LIMITS_NM = [320, 320, 176, 176, 110, 40, 40]


# ------------------------------------------------------------------------------------------------
# Helpers.


def model_parser(plant: MultibodyPlant) -> Parser:
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models.package_xml_path()))
    return parser


def _welded_arm(time_step: float = 0.0):
    """A finalized plant (with a SceneGraph) holding one arm welded to the world at its base."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step)
    (arm,) = model_parser(plant).AddModels(url=IIWA_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", arm))
    plant.Finalize()
    return plant, scene_graph, arm


def _rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula for a unit axis."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def _hand_derived_flange_pose(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flange position and orientation in the base frame by a product of exponentials.

    Each joint i rotates everything beyond it about its zero-configuration axis through the
    point (0, 0, h_i), h_i the cumulative offset; at q = 0 the flange sits at (0, 0, 1.306) with
    the base's orientation. Applying the joints from the flange inwards keeps every axis in its
    zero-configuration place.
    """
    heights = np.cumsum(LINK_OFFSETS_M)
    position = np.array([0.0, 0.0, heights[-1]])
    rotation = np.eye(3)
    for i in reversed(range(7)):
        axis = np.array(ZERO_CONFIGURATION_AXES[i], dtype=float)
        pivot = np.array([0.0, 0.0, heights[i]])
        turn = _rotation_about(axis, q[i])
        position = pivot + turn @ (position - pivot)
        rotation = turn @ rotation
    return position, rotation


def _flange_pose(plant: MultibodyPlant, arm, q: np.ndarray) -> RigidTransform:
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, arm, q)
    return plant.GetFrameByName("iiwa_flange", arm).CalcPoseInWorld(context)


def _assert_hydroelastic(plant: MultibodyPlant, scene_graph: SceneGraph, body, compliant: bool,
                         rigid_geometries: tuple[str, ...] = ()):
    """Every collision geometry of ``body`` is hydroelastic with friction; compliant (with a
    modulus) when ``compliant``, except the geometries named in ``rigid_geometries``."""
    inspector = scene_graph.model_inspector()
    geometry_ids = plant.GetCollisionGeometriesForBody(body)
    assert geometry_ids, f"{body.name()} has no collision geometry"
    for geometry_id in geometry_ids:
        properties = inspector.GetProximityProperties(geometry_id)
        name = inspector.GetName(geometry_id)
        assert properties.HasProperty("hydroelastic", "compliance_type"), name
        assert properties.HasProperty("material", "coulomb_friction"), name
        is_compliant = compliant and name.split("::")[-1] not in rigid_geometries
        has_modulus = properties.HasProperty("hydroelastic", "hydroelastic_modulus")
        assert has_modulus == is_compliant, name
        if is_compliant:
            assert properties.GetProperty("hydroelastic", "hydroelastic_modulus") > 0.0, name


# ------------------------------------------------------------------------------------------------
# The arm.


def test_hand_derived_chain_reproduces_the_published_sums():
    # Independent of Drake: the reference used below must itself give the known values.
    position, rotation = _hand_derived_flange_pose(np.zeros(7))
    np.testing.assert_allclose(position, [0.0, 0.0, 1.306], atol=1e-12)
    np.testing.assert_allclose(rotation, np.eye(3), atol=1e-12)
    q = np.zeros(7)
    q[1] = np.pi / 2  # shoulder pitched forward: everything above 0.36 m lies along +x
    np.testing.assert_allclose(_hand_derived_flange_pose(q)[0], [0.946, 0.0, 0.36], atol=1e-12)


def test_flange_is_1306_mm_above_the_base_at_zero():
    plant, _, arm = _welded_arm()
    pose = _flange_pose(plant, arm, np.zeros(7))
    np.testing.assert_allclose(pose.translation(), [0.0, 0.0, 1.306], atol=1e-3)
    np.testing.assert_allclose(pose.rotation().matrix(), np.eye(3), atol=1e-9)


@pytest.mark.parametrize(
    "q_deg, expected_position",
    [
        # Shoulder (joint 2, about +y) at 90 deg: 1.306 - 0.36 = 0.946 m along +x at 0.36 m.
        ([0, 90, 0, 0, 0, 0, 0], [0.946, 0.0, 0.36]),
        # Elbow (joint 4, about -y) at 90 deg: 1.306 - 0.78 = 0.526 m along -x at 0.78 m.
        ([0, 0, 0, 90, 0, 0, 0], [-0.526, 0.0, 0.78]),
        # Base yawed 90 deg, then the shoulder: the reach turns onto +y.
        ([90, 90, 0, 0, 0, 0, 0], [0.0, 0.946, 0.36]),
        # Wrist (joint 6, about +y) at -90 deg: 0.126 m along -x at 1.18 m.
        ([0, 0, 0, 0, 0, -90, 0], [-0.126, 0.0, 1.18]),
    ],
)
def test_flange_position_matches_hand_derived_values(q_deg, expected_position):
    plant, _, arm = _welded_arm()
    q = np.radians(q_deg)
    np.testing.assert_allclose(_hand_derived_flange_pose(q)[0], expected_position, atol=1e-12)
    pose = _flange_pose(plant, arm, q)
    np.testing.assert_allclose(pose.translation(), expected_position, atol=1e-3)


def test_flange_pose_matches_hand_derived_chain_at_random_configurations():
    plant, _, arm = _welded_arm()
    rng = np.random.default_rng(7)
    limits = np.radians(POSITION_LIMITS_DEG)
    for _ in range(5):
        q = rng.uniform(-limits, limits)
        expected_position, expected_rotation = _hand_derived_flange_pose(q)
        pose = _flange_pose(plant, arm, q)
        np.testing.assert_allclose(pose.translation(), expected_position, atol=1e-6)
        np.testing.assert_allclose(pose.rotation().matrix(), expected_rotation, atol=1e-6)


def test_joint_limits_are_the_public_values():
    plant, _, arm = _welded_arm()
    for i, name in enumerate(ARM_JOINTS):
        joint = plant.GetJointByName(name, arm)
        position_limit = np.radians(POSITION_LIMITS_DEG[i])
        velocity_limit = np.radians(VELOCITY_LIMITS_DEG_PER_S[i])
        np.testing.assert_allclose(joint.position_lower_limits(), [-position_limit], rtol=1e-9)
        np.testing.assert_allclose(joint.position_upper_limits(), [position_limit], rtol=1e-9)
        np.testing.assert_allclose(joint.velocity_lower_limits(), [-velocity_limit], rtol=1e-9)
        np.testing.assert_allclose(joint.velocity_upper_limits(), [velocity_limit], rtol=1e-9)
        actuator = plant.GetJointActuatorByName(name, arm)
        assert actuator.effort_limit() == pytest.approx(EFFORT_LIMITS_NM[i])


def test_arm_mass_and_reflected_inertia_are_drakes():
    plant, _, arm = _welded_arm()
    total_mass = sum(plant.get_body(index).default_mass() for index in plant.GetBodyIndices(arm))
    assert 28.0 < total_mass < 33.0  # iiwa 14: about 30 kg with its base
    # Drake's iiwa 14: rotor inertia 1.321e-4 kg m^2 (joints 1-5), 4.54e-5 (joints 6-7), gear
    # ratio 160 (joint 5: 100).
    rotor = [1.321e-4] * 5 + [4.54e-5] * 2
    gear = [160.0, 160.0, 160.0, 160.0, 100.0, 160.0, 160.0]
    for name, inertia, ratio in zip(ARM_JOINTS, rotor, gear, strict=True):
        actuator = plant.GetJointActuatorByName(name, arm)
        assert actuator.default_gear_ratio() == pytest.approx(ratio)
        assert actuator.default_rotor_inertia() == pytest.approx(inertia)


# Drake's iiwa 14 (RobotLocomotion models, iiwa_description): M(q) at five postures and a sample
# of each link's collision-mesh vertices, written by tools/drake_iiwa_reference.py.
DRAKE_REFERENCE = Path(__file__).resolve().parents[1] / "data" / "drake_iiwa14_reference.npz"


@pytest.fixture(scope="module")
def drake_reference():
    with np.load(DRAKE_REFERENCE) as stored:
        return {key: stored[key] for key in stored.files}


def test_the_mass_matrix_is_drakes_at_every_reference_posture(drake_reference):
    plant, _, _ = _welded_arm()
    context = plant.CreateDefaultContext()
    postures = drake_reference["postures_rad"]
    assert postures.shape == (5, 7)
    for q, expected in zip(postures, drake_reference["mass_matrices"], strict=True):
        plant.SetPositions(context, q)
        mass_matrix = plant.CalcMassMatrix(context)
        # Our model carries Drake's inertial parameters, so the two mass matrices are the same
        # numbers computed by two plants: equal to round-off (relative to the matrix's size, as
        # another CPU may round the sums differently), not merely close.
        scale = np.linalg.norm(expected)
        np.testing.assert_allclose(mass_matrix, expected, rtol=0.0, atol=1e-12 * scale,
                                   err_msg=f"posture {q}")
        # The reflected rotor inertia is most of the diagonal (3.38 kg m^2 on joints 1-4).
        assert np.diag(expected)[0] > 3.38


def test_the_collision_primitives_cover_drakes_collision_meshes(drake_reference):
    plant, scene_graph, arm = _welded_arm()
    inspector = scene_graph.model_inspector()
    for link in range(8):
        body = plant.GetBodyByName(f"iiwa_link_{link}", arm)
        primitives = [(inspector.GetPoseInFrame(geometry), inspector.GetShape(geometry))
                      for geometry in plant.GetCollisionGeometriesForBody(body)]
        vertices = drake_reference[f"link_{link}_vertices"]
        assert len(vertices) > 1000
        outside = distance_outside_union(vertices, primitives)
        # At least 95 % of the vertices within 5 mm of the primitives (measured 99.75 % on
        # link 0, 99.95 % on link 3, all of them on the others; the farthest 6.4 mm out).
        assert np.mean(outside <= 0.005) >= 0.95, link
        assert outside.max() < 0.01, link


def test_distance_outside_of_each_primitive_kind():
    points = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.0, 0.5], [0.3, 0.0, 0.5]])
    X = RigidTransform([0.0, 0.0, 0.0])
    np.testing.assert_allclose(distance_outside(points, X, Sphere(0.1)),
                               [-0.1, 0.2, 0.4, np.hypot(0.3, 0.5) - 0.1])
    # Capsule of radius 0.1 along z with a segment from z = -0.2 to 0.2.
    np.testing.assert_allclose(distance_outside(points, X, Capsule(0.1, 0.4)),
                               [-0.1, 0.2, 0.2, np.hypot(0.3, 0.3) - 0.1])
    # Cylinder of radius 0.1, z from -0.2 to 0.2: the rim is the nearest point of the last one.
    np.testing.assert_allclose(distance_outside(points, X, Cylinder(0.1, 0.4)),
                               [-0.1, 0.2, 0.3, np.hypot(0.2, 0.3)])
    np.testing.assert_allclose(distance_outside(points, X, Box(0.2, 0.2, 0.4)),
                               [-0.1, 0.2, 0.3, np.hypot(0.2, 0.3)])
    # A posed primitive: the sphere moved to the second point.
    assert distance_outside(points[1:2], RigidTransform([0.3, 0.0, 0.0]), Sphere(0.1))[0] == (
        pytest.approx(-0.1))
    with pytest.raises(ValueError, match="at least one primitive"):
        distance_outside_union(points, [])


def test_every_link_has_compliant_hydroelastic_collision_geometry():
    plant, scene_graph, arm = _welded_arm()
    for name in ARM_LINKS:
        _assert_hydroelastic(plant, scene_graph, plant.GetBodyByName(name, arm), compliant=True)


def test_links_of_one_arm_never_collide_but_two_arms_do():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = model_parser(plant)
    parser.SetAutoRenaming(True)
    (left,) = parser.AddModels(url=IIWA_URL)
    (right,) = parser.AddModels(url=IIWA_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", left))
    plant.WeldFrames(
        plant.world_frame(),
        plant.GetFrameByName("iiwa_link_0", right),
        RigidTransform([0.0, -0.8, 0.0]),
    )
    plant.Finalize()
    inspector = scene_graph.model_inspector()

    def geometries(name, instance):
        return plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name, instance))

    for a in ARM_LINKS:
        for b in ARM_LINKS:
            for id_a in geometries(a, left):
                for id_b in geometries(b, left):
                    if id_a != id_b:
                        assert inspector.CollisionFiltered(id_a, id_b), (a, b)
    for a in ("iiwa_link_5", "iiwa_link_7"):
        for id_a in geometries(a, left):
            for id_b in geometries(a, right):
                assert not inspector.CollisionFiltered(id_a, id_b), a


# ------------------------------------------------------------------------------------------------
# Tools.

TOOLS = [
    # file, model name, {frame: expected offset from tool_body along z (m)}, rigid geometries
    ("pad.sdf", "pad_tool", {"tool_tip": 0.08}, ("pad",)),
    ("ball.sdf", "ball_tool", {"tool_tip": 0.13, "ball_center": 0.10}, ()),
    ("grip.sdf", "grip_tool", {"tool_tip": 0.065, "grip_frame": 0.065}, ()),
]


@pytest.mark.parametrize("file_name, model_name, frames, rigid_geometries", TOOLS)
def test_tool_parses_with_frames_mass_and_hydroelastic_geometry(
    file_name, model_name, frames, rigid_geometries
):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    (tool,) = model_parser(plant).AddModels(url=f"package://{models.PACKAGE_NAME}/tools/{file_name}")
    assert plant.GetModelInstanceName(tool) == model_name
    body = plant.GetBodyByName("tool_body", tool)
    plant.Finalize()
    assert 0.2 <= body.default_mass() <= 0.6
    assert np.all(np.linalg.eigvalsh(body.default_rotational_inertia().CopyToFullMatrix3()) > 0)
    _assert_hydroelastic(plant, scene_graph, body, compliant=True,
                         rigid_geometries=rigid_geometries)
    context = plant.CreateDefaultContext()
    for frame_name, offset in frames.items():
        pose = plant.GetFrameByName(frame_name, tool).CalcPose(context, body.body_frame())
        np.testing.assert_allclose(pose.translation(), [0.0, 0.0, offset], atol=1e-12)
        np.testing.assert_allclose(pose.rotation().matrix(), np.eye(3), atol=1e-12)


def test_tool_on_the_flange_is_filtered_against_link_7_only():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = model_parser(plant)
    (arm,) = parser.AddModels(url=IIWA_URL)
    (tool,) = parser.AddModels(url=f"package://{models.PACKAGE_NAME}/tools/pad.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", arm))
    plant.WeldFrames(
        plant.GetFrameByName("iiwa_flange", arm), plant.GetFrameByName("tool_body", tool)
    )
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    tool_ids = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("tool_body", tool))
    for link, filtered in (("iiwa_link_7", True), ("iiwa_link_5", False)):
        for link_id in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(link, arm)):
            for tool_id in tool_ids:
                assert inspector.CollisionFiltered(link_id, tool_id) == filtered, link


# ------------------------------------------------------------------------------------------------
# Objects from station/world/objects.py.

OBJECTS = [
    # builder, arguments, compliant, {frame: expected position in the body frame (m)}
    (objects.table_sdf, ("table", [0.8, 1.2, 0.05]), False, {"top_center": [0, 0, 0.025]}),
    (objects.box_sdf, ("box", [0.3, 0.3, 0.2], 1.0), True, {}),
    (
        objects.bar_sdf,
        ("bar", 0.8, 0.02, 1.5),
        True,
        {"left_grip": [0, 0.37, 0], "right_grip": [0, -0.37, 0]},
    ),
    (objects.sphere_obstacle_sdf, ("sphere_obstacle", 0.1), False, {}),
    (objects.box_obstacle_sdf, ("box_obstacle", np.array([0.1, 0.2, 0.3])), False, {}),
]


@pytest.mark.parametrize("builder_function, arguments, compliant, frames", OBJECTS)
def test_object_sdf_parses(builder_function, arguments, compliant, frames):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    (instance,) = Parser(plant).AddModelsFromString(builder_function(*arguments), "sdf")
    assert plant.GetModelInstanceName(instance) == arguments[0]
    plant.Finalize()
    body = plant.GetBodyByName("body", instance)
    assert body.default_mass() > 0.0
    _assert_hydroelastic(plant, scene_graph, body, compliant=compliant)
    context = plant.CreateDefaultContext()
    for frame_name, position in frames.items():
        pose = plant.GetFrameByName(frame_name, instance).CalcPose(context, body.body_frame())
        np.testing.assert_allclose(pose.translation(), position, atol=1e-12)


def test_bar_inertia_is_that_of_a_cylinder_along_y():
    plant = MultibodyPlant(0.0)
    (bar,) = Parser(plant).AddModelsFromString(objects.bar_sdf("bar", 1.0, 0.02, 2.0), "sdf")
    plant.Finalize()
    inertia = plant.GetBodyByName("body", bar).default_rotational_inertia()
    moments = inertia.get_moments()
    transverse = 2.0 * (3 * 0.02**2 + 1.0**2) / 12
    np.testing.assert_allclose(moments, [transverse, 2.0 * 0.02**2 / 2, transverse], rtol=1e-9)


def test_box_modulus_and_friction_reach_the_geometry():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    sdf = objects.box_sdf("box", (0.2, 0.2, 0.2), 0.5, hydroelastic_modulus_pa=3e6, friction=0.7)
    (box,) = Parser(plant).AddModelsFromString(sdf, "sdf")
    plant.Finalize()
    (geometry_id,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("body", box))
    properties = scene_graph.model_inspector().GetProximityProperties(geometry_id)
    assert properties.GetProperty("hydroelastic", "hydroelastic_modulus") == 3e6
    friction = properties.GetProperty("material", "coulomb_friction")
    assert friction.dynamic_friction() == friction.static_friction() == 0.7


@pytest.mark.parametrize(
    "builder_function, kwargs, argument",
    [
        (objects.table_sdf, dict(name="t", size_xyz_m=[0.8, 0.0, 0.05]), "size_xyz_m"),
        (objects.table_sdf, dict(name="t", size_xyz_m=[0.8, 0.05]), "size_xyz_m"),
        (objects.table_sdf, dict(name="t", size_xyz_m=[1, 1, 1], friction=-0.1), "friction"),
        (objects.box_sdf, dict(name="b", size_xyz_m=[0.3, -0.3, 0.2], mass_kg=1.0), "size_xyz_m"),
        (objects.box_sdf, dict(name="b", size_xyz_m=[0.3, 0.3, 0.2], mass_kg=0.0), "mass_kg"),
        (
            objects.box_sdf,
            dict(name="b", size_xyz_m=[0.3] * 3, mass_kg=1.0, hydroelastic_modulus_pa=-1e6),
            "hydroelastic_modulus_pa",
        ),
        (objects.box_sdf, dict(name="b", size_xyz_m=[0.3] * 3, mass_kg=float("nan")), "mass_kg"),
        (objects.box_sdf, dict(name="two words", size_xyz_m=[0.3] * 3, mass_kg=1.0), "name"),
        (objects.bar_sdf, dict(name="r", length_m=0.0, radius_m=0.02, mass_kg=1.0), "length_m"),
        (objects.bar_sdf, dict(name="r", length_m=0.8, radius_m=-0.02, mass_kg=1.0), "radius_m"),
        (objects.bar_sdf, dict(name="r", length_m=0.8, radius_m=0.02, mass_kg=-1.0), "mass_kg"),
        (
            objects.bar_sdf,
            dict(name="r", length_m=0.8, radius_m=0.02, mass_kg=1.0, grip_inset_m=0.4),
            "grip_inset_m",
        ),
        (objects.sphere_obstacle_sdf, dict(name="s", radius_m=0.0), "radius_m"),
        (objects.box_obstacle_sdf, dict(name="o", size_xyz_m=[0.1, 0.1, 0.0]), "size_xyz_m"),
    ],
)
def test_bad_arguments_raise_value_error_naming_the_argument(builder_function, kwargs, argument):
    with pytest.raises(ValueError, match=argument):
        builder_function(**kwargs)


# ------------------------------------------------------------------------------------------------
# Everything together: arm, pad tool, table and box in a 1 ms SAP hydroelastic plant.


def test_arm_with_pad_and_box_on_table_simulates():
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=0.001,
        contact_model="hydroelastic_with_fallback",
        discrete_contact_approximation="sap",
    )
    plant, _ = AddMultibodyPlant(config, builder)
    parser = model_parser(plant)
    (arm,) = parser.AddModels(url=IIWA_URL)
    (pad,) = parser.AddModels(url=f"package://{models.PACKAGE_NAME}/tools/pad.sdf")
    (table,) = parser.AddModelsFromString(objects.table_sdf("table", [0.5, 0.6, 0.2]), "sdf")
    (box,) = parser.AddModelsFromString(objects.box_sdf("box", [0.3, 0.3, 0.2], 1.0), "sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", arm))
    plant.WeldFrames(
        plant.GetFrameByName("iiwa_flange", arm), plant.GetFrameByName("tool_body", pad)
    )
    plant.WeldFrames(
        plant.world_frame(), plant.GetFrameByName("body", table), RigidTransform([0.6, 0, 0.1])
    )
    plant.Finalize()
    diagram = builder.Build()

    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    # A planar pose with the pad 0.1 m above the box, facing down: shoulder 28.5 deg, elbow
    # -64.7 deg, wrist 86.8 deg (two-link inverse kinematics by hand).
    q = np.array([0.0, 0.497, 0.0, -1.129, 0.0, 1.515, 0.0])
    plant.SetPositions(plant_context, arm, q)
    for name in ARM_JOINTS:
        plant.GetJointByName(name, arm).Lock(plant_context)
    plant.get_actuation_input_port(arm).FixValue(plant_context, np.zeros(7))
    tip = plant.GetFrameByName("tool_tip", pad).CalcPoseInWorld(plant_context)
    np.testing.assert_allclose(tip.translation(), [0.6, 0.0, 0.5], atol=2e-3)
    np.testing.assert_allclose(tip.rotation().col(2), [0.0, 0.0, -1.0], atol=2e-3)
    box_body = plant.GetBodyByName("body", box)
    plant.SetFreeBodyPose(plant_context, box_body, RigidTransform([0.6, 0.0, 0.3]))

    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.05)

    box_position = box_body.EvalPoseInWorld(plant_context).translation()
    # Resting on the table: sunk by weight / (E / H * area) = 9.81 / (1e7 * 0.09) ~ 11 um.
    np.testing.assert_allclose(box_position, [0.6, 0.0, 0.3], atol=1e-4)
    contact_results = plant.get_contact_results_output_port().Eval(plant_context)
    assert contact_results.num_point_pair_contacts() == 0
    assert contact_results.num_hydroelastic_contacts() == 1
    force = contact_results.hydroelastic_contact_info(0).F_Ac_W().translational()
    assert abs(force[2]) == pytest.approx(9.81, rel=0.05)


def test_a_controller_plant_is_a_clone_of_its_own_with_the_parsed_dynamics():
    from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives

    from coupled_dmp.station.scenario import load_scenario
    from coupled_dmp.station.world.station import (
        arm_directives,
        make_controller_plant,
        model_parser,
    )

    arm = load_scenario("bimanual-carry").arms["right"]
    parsed = MultibodyPlant(time_step=0.0)
    ProcessModelDirectives(ModelDirectives(directives=arm_directives("right", arm)), parsed,
                           model_parser(parsed))
    parsed.Finalize()
    first, second = make_controller_plant("right", arm), make_controller_plant("right", arm)
    assert first is not second and first.is_finalized()
    q = np.random.default_rng(3).uniform(-1.0, 1.0, 7)
    v = np.random.default_rng(4).uniform(-1.0, 1.0, 7)
    results = []
    for plant in (parsed, first, second):
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        tip = plant.GetFrameByName("tool_tip")
        results.append((plant.CalcMassMatrix(context), plant.CalcGravityGeneralizedForces(context),
                        plant.CalcBiasTerm(context),
                        plant.CalcRelativeTransform(context, plant.world_frame(), tip)
                        .GetAsMatrix34()))
    # The same model to the bit: the mass matrix, gravity, the bias term and the tool's pose.
    for clone in results[1:]:
        for expected, got in zip(results[0], clone, strict=True):
            np.testing.assert_array_equal(got, expected)
    # Another base pose is another plant, not the cached one.
    moved = load_scenario("bimanual-carry", overrides_text="{arms: {right: {base: {xyz_m: "
                          "[0.0, -0.5, 0.9]}}}}").arms["right"]
    other = make_controller_plant("right", moved)
    context = other.CreateDefaultContext()
    other.SetPositions(context, q)
    pose = other.CalcRelativeTransform(context, other.world_frame(),
                                       other.GetFrameByName("tool_tip")).GetAsMatrix34()
    assert not np.allclose(pose, results[0][3])
