"""The distance from an obstacle to an arm's nearest geometry (station/loop/obstacle_distances)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from coupled_dmp.station.loop.obstacle_distances import ArmGeometry, ObstacleDistances
from coupled_dmp.station.scenario import load_scenario

CARRY = "bimanual-carry"
BAR_RADIUS_M = 0.02


@pytest.fixture(scope="module")
def left():
    scenario = load_scenario(CARRY)
    geometry = ArmGeometry(scenario, "left")
    q = np.asarray(scenario.arms["left"].initial_positions_rad, dtype=float)
    plant = geometry.plant
    plant.SetPositions(geometry.plant_context, geometry.arm_instance, q)
    tip = plant.GetFrameByName("tool_tip", plant.GetModelInstanceByName("left_tool"))
    X_WT: RigidTransform = plant.CalcRelativeTransform(geometry.plant_context,
                                                       plant.world_frame(), tip)
    return geometry, q, X_WT


def test_the_held_bar_and_the_jaws_are_measured_from_their_surfaces(left):
    geometry, q, X_WT = left
    tip = X_WT.translation()
    # The grip points along world +x, the bar runs along y through the tip; 5 cm above the bar
    # where no jaw is (10 cm inwards from the grip), the nearest geometry is the bar's top.
    above_bar = tip + [0.0, -0.10, 0.05 + BAR_RADIUS_M]
    # The upper jaw (jaw_negative_x, its face 4.5 cm above the tip, 2.5 cm beyond it in x):
    # 3 cm above it, at the tip's x.
    above_jaw = tip + [0.0, 0.0, 0.045 + 0.03]
    distances, points, names = geometry.nearest(q, np.array([above_bar, above_jaw]))
    assert names == ["bar::body/bar", "left_tool::tool_body/jaw_negative_x"]
    np.testing.assert_allclose(distances, [0.05, 0.03], atol=1e-6)
    np.testing.assert_allclose(points[0], tip + [0.0, -0.10, BAR_RADIUS_M], atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(points - [above_bar, above_jaw], axis=1),
                               distances, atol=1e-9)


def test_the_links_count_but_the_fixed_base_does_not(left):
    geometry, q, _ = left
    names = set(geometry.geometries.values())
    assert not any("iiwa_link_0" in name for name in names)
    assert any("iiwa_link_5" in name for name in names)
    # Beside the base (link 0 sits at the arm's base, link 1 above it): link 1 or higher answers.
    base = geometry.plant.GetBodyByName("iiwa_link_0", geometry.arm_instance)
    X_WB = geometry.plant.EvalBodyPoseInWorld(geometry.plant_context, base)
    distances, _, found = geometry.nearest(q, [X_WB.translation() + [0.0, 0.3, 0.05]])
    assert "iiwa_link_0" not in found[0] and distances[0] > 0.0


def test_an_arm_without_a_hold_has_no_bar():
    scenario = load_scenario("bimanual-spring-short")
    geometry = ArmGeometry(scenario, "left")
    assert not any(name.startswith("bar::") for name in geometry.geometries.values())


def test_the_system_outputs_the_distances_at_the_joints_it_reads(left):
    geometry, q, X_WT = left
    centres = np.array([[0.7, 0.45, 1.0], X_WT.translation() + [0.0, 0.0, 0.1]])
    system = ObstacleDistances(geometry, centres)
    context = system.CreateDefaultContext()
    system.GetInputPort("position_measured").FixValue(context, q)
    expected, _, _ = geometry.nearest(q, centres)
    np.testing.assert_array_equal(system.GetOutputPort("distances").Eval(context), expected)
    moved = q.copy()
    moved[0] += 0.2
    system.GetInputPort("position_measured").FixValue(context, moved)
    assert not np.allclose(system.GetOutputPort("distances").Eval(context), expected)
