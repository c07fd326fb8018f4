"""Each arm's controller is a Diagram of its own whose inputs are what a real arm gives."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from coupled_dmp.station.loop.arm_controller import CONTROLLER_SIGNALS
from coupled_dmp.station.loop.control_loop import other_arm
from coupled_dmp.station.loop.controllers import build_controller
from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.scenario import load_scenario
from coupled_dmp.station.world.sensors import tool_weight_wrench
from coupled_dmp.station.world.station import make_station, set_initial_state


def _ports(system, kind):
    count = system.num_input_ports() if kind == "input" else system.num_output_ports()
    get = system.get_input_port if kind == "input" else system.get_output_port
    return {get(index).get_name(): get(index).size() for index in range(count)}


@pytest.mark.parametrize("name, arm, inputs", [
    ("contact-short", "left", {"position_measured": 7, "wrench": 6}),
    ("bimanual-spring-short", "right",
     {"position_measured": 7, "wrench": 6, "other_position_measured": 7}),
])
def test_the_controller_reads_only_what_a_real_arm_gives(name, arm, inputs):
    scenario = load_scenario(name)
    plans = plan_task(scenario, name)
    controller = build_controller(scenario, plans[arm], other_arm(plans, arm))
    assert _ports(controller, "input") == inputs
    outputs = _ports(controller, "output")
    assert outputs.pop("position") == 7
    # The fused form also gives the command's rate, for the in-process ramp.
    assert outputs.pop("position_rate", 7) == 7
    assert outputs == dict(CONTROLLER_SIGNALS)


def _standalone(name="contact-short", arm="left"):
    """The controller alone in a Diagram, its inputs fixed: no station at all."""
    scenario = load_scenario(name)
    plan = plan_task(scenario, name)[arm]
    builder = DiagramBuilder()
    controller = builder.AddSystem(build_controller(scenario, plan))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    controller_context = controller.GetMyMutableContextFromRoot(context)
    return scenario, plan, controller, simulator, context, controller_context


def test_the_ik_starts_from_the_measured_joints_not_the_scenarios():
    scenario, plan, controller, simulator, context, controller_context = _standalone()
    q_measured = plan.q0 + np.array([0.0, 0.02, 0.0, -0.02, 0.0, 0.01, 0.0])
    controller.GetInputPort("position_measured").FixValue(controller_context, q_measured)
    controller.GetInputPort("wrench").FixValue(controller_context, np.zeros(6))
    controller.start_epoch(context, q_measured)
    simulator.Initialize()
    # Exact: at the start the IK's integrator state is the measured joints, copied.
    np.testing.assert_array_equal(
        controller.GetOutputPort("position").Eval(controller_context), q_measured)
    # Two ticks on (at 0 and one period), the command has moved from there towards the DMP's
    # start pose, within the joint velocity limits the IK keeps to (joint 4 at its limit): it
    # integrates from the measured joints, not from q0.
    period = 1.0 / scenario.controller_rate_hz
    simulator.AdvanceTo(1.5 * period)
    command = controller.GetOutputPort("position").Eval(controller_context)
    limits = plan.controller_plant.GetVelocityUpperLimits()
    assert np.all(np.abs(command - q_measured) <= limits * 2 * period + 1e-12)
    assert np.abs(command - plan.q0).max() > 0.005
    assert np.linalg.norm(command - plan.q0) < np.linalg.norm(q_measured - plan.q0)


def _station_at_start(scenario):
    """The scenario's station alone in its initial state: it, its context and the left arm's
    measured joints (rad)."""
    station = make_station(scenario)
    station_context = station.CreateDefaultContext()
    set_initial_state(station, station_context, scenario)
    return station, station_context, station.GetOutputPort("left.position_measured").Eval(
        station_context)


def test_the_tool_pose_and_world_wrench_come_from_the_measured_joints():
    scenario, plan, controller, simulator, context, controller_context = _standalone()
    station, station_context, q = _station_at_start(scenario)
    reading = np.array([0.1, -0.2, 0.3, 1.0, 2.0, -3.0])  # [torque_T, force_T]
    controller.GetInputPort("position_measured").FixValue(controller_context, q)
    controller.GetInputPort("wrench").FixValue(controller_context, reading)
    controller.start_epoch(context, q)
    simulator.Initialize()
    period = 1.0 / scenario.controller_rate_hz
    simulator.AdvanceTo(period)  # the holds have sampled the inputs
    X_WT = station.GetOutputPort("left.tool_pose").Eval(station_context)
    pose = controller.held_tool_pose(context)
    np.testing.assert_allclose(pose.GetAsMatrix4(), X_WT.GetAsMatrix4(), atol=1e-12)
    # The reading less the tool's weight (the sensor reads it: sensor.reads_tool_weight), its
    # mass and centre of mass those of the station's tool, at the tool's orientation; no offset
    # before a tare.
    rotation = X_WT.rotation().matrix()
    tared = reading - _station_tool_weight(station, station_context, "left")
    wrench = controller.GetOutputPort("wrench").Eval(controller_context)
    np.testing.assert_allclose(wrench, np.concatenate(
        [rotation @ tared[:3], rotation @ tared[3:], tared]), atol=1e-12)


def _station_tool_weight(station, station_context, arm_name: str) -> np.ndarray:
    """The weight's wrench ``[torque_T, force_T]`` of the station's tool of ``arm_name``."""
    plant = station.GetSubsystemByName("plant")
    plant_context = plant.GetMyContextFromRoot(station_context)
    tool = plant.GetModelInstanceByName(f"{arm_name}_tool")
    body = plant.GetBodyByName("tool_body", tool)
    tip = plant.GetFrameByName("tool_tip", tool)
    p_TC_T = tip.GetFixedPoseInBodyFrame().inverse() @ body.default_com()
    return tool_weight_wrench(body.default_mass(), p_TC_T,
                              tip.CalcPoseInWorld(plant_context).rotation().matrix(),
                              plant.gravity_field().gravity_vector())


def test_a_tare_takes_the_mean_reading_at_rest_less_the_tools_weight_out():
    scenario, plan, controller, simulator, context, controller_context = _standalone()
    station, station_context, q = _station_at_start(scenario)
    weight = _station_tool_weight(station, station_context, "left")
    controller.start_epoch(context, q)
    offset = np.array([0.05, -0.1, 0.02, 1.5, -2.0, 3.0])
    rng = np.random.default_rng(4)
    at_rest = weight + offset + rng.normal(0.0, 0.3, (200, 6))
    found = controller.tare(context, at_rest, q)
    np.testing.assert_allclose(found, at_rest.mean(axis=0) - weight, atol=1e-12)
    np.testing.assert_array_equal(controller.wrist_offset(context), found)
    # A touch of 4 N along the tool's z and 0.1 N m about it: read as that, offset and weight
    # taken out, to the tare's noise (0.3 N / sqrt(200) per component).
    touch = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 4.0])
    controller.GetInputPort("position_measured").FixValue(controller_context, q)
    controller.GetInputPort("wrench").FixValue(controller_context, weight + offset + touch)
    simulator.Initialize()
    simulator.AdvanceTo(1.0 / scenario.controller_rate_hz)
    tared = controller.GetOutputPort("wrench").Eval(controller_context)[6:]
    np.testing.assert_allclose(tared, touch, atol=0.1)
    with pytest.raises(ValueError, match=r"tare readings must have shape \(n >= 1, 6\), got "
                                         r"\(3,\)"):
        controller.tare(context, np.zeros(3), q)


def test_the_virtual_spring_needs_the_other_arms_joints_at_the_start():
    scenario = load_scenario("bimanual-spring-short")
    plans = plan_task(scenario, "bimanual-spring-short")
    controller = build_controller(scenario, plans["left"], plans["right"])
    context = controller.CreateDefaultContext()
    with pytest.raises(ValueError, match=r"left arm: the virtual spring's controller starts from "
                                         r"the other arm's measured joints"):
        controller.start_epoch(context, plans["left"].q0)
    with pytest.raises(ValueError, match=r"task\.arms\.left\.coupling: the virtual spring needs "
                                         r"the other arm's task"):
        build_controller(scenario, plans["left"])


def test_the_ilc_gets_the_tools_mass_and_its_forward_kinematics_position():
    # contact-force learns with compensate_tool_inertia: the ILC adds m a back to the wrist
    # reading, m the tool's mass on the controller plant, a from the tool positions it records.
    scenario, plan, controller, simulator, context, controller_context = _standalone(
        "contact-force")
    assert scenario.task.arms["left"].ilc.compensate_tool_inertia
    plant = plan.controller_plant
    tool = plant.GetModelInstanceByName("left_tool")
    tool_mass = plant.GetBodyByName("tool_body", tool).default_mass()
    assert tool_mass > 0.0
    ilc = controller.GetSubsystemByName("ilc")
    assert ilc is controller.ilc
    assert ilc.tool_mass_kg == tool_mass  # exact: the plant's value handed over
    # The lead in samples of the controller rate (30 ms at 200 Hz), the gain the coupling's.
    assert ilc.memory.lead_samples == 6
    assert ilc.memory.c == controller.coupling.force_coupling.c == scenario.task.arms[
        "left"].coupling.c  # exact: one value handed over

    q = plan.q0 + np.array([0.05, -0.03, 0.02, 0.04, -0.02, 0.03, 0.01])
    controller.GetInputPort("position_measured").FixValue(controller_context, q)
    controller.GetInputPort("wrench").FixValue(controller_context, np.zeros(6))
    controller.start_epoch(context, q)
    simulator.Initialize()
    simulator.AdvanceTo(1.0 / scenario.controller_rate_hz)  # the hold has sampled q
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, q)
    expected = plant.GetFrameByName("tool_tip", tool).CalcPoseInWorld(plant_context).translation()
    assert np.linalg.norm(expected - plant.GetFrameByName("tool_tip", tool).CalcPoseInWorld(
        plant.CreateDefaultContext()).translation()) > 0.01  # q is not the default pose
    read = ilc.GetInputPort("tool_position").Eval(ilc.GetMyContextFromRoot(context))
    np.testing.assert_allclose(read, expected, rtol=0, atol=1e-12)
