"""The station behind Drake's iiwa driver interface over LCM (in one process, on memq://)."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from drake import lcmt_force_torque, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from coupled_dmp.station.lcm.robot import (
    RESET_CHANNEL,
    arm_channels,
    build_lcm_station,
    command_bytes,
    run_sim_hardware,
)
from coupled_dmp.station.scenario import load_scenario


def test_channel_names_follow_the_arm():
    channels = arm_channels("left")
    assert (channels.command, channels.status, channels.wrench) == (
        "IIWA_COMMAND_LEFT", "IIWA_STATUS_LEFT", "WRIST_FT_LEFT")


def test_the_station_holds_then_follows_commands_and_reports_status_and_wrench():
    # A bias in the sensor's own frame makes the free-air reading recognisable.
    scenario = load_scenario("contact-short",
                             overrides_text="sensor: {force_bias_n: [1.0, -2.0, 3.0]}")
    lcm = DrakeLcm("memq://")
    robot = build_lcm_station(scenario, lcm)
    channels = arm_channels("left")
    statuses, wrenches = [], []
    lcm.Subscribe(channels.status, lambda data: statuses.append(lcmt_iiwa_status.decode(data)))
    lcm.Subscribe(channels.wrench, lambda data: wrenches.append(lcmt_force_torque.decode(data)))
    simulator = Simulator(robot.diagram)
    context = simulator.get_mutable_context()
    robot.set_initial_state(context)
    simulator.Initialize()
    simulator.AdvanceTo(0.2)
    lcm.HandleSubscriptions(0)
    q0 = np.asarray(scenario.arms["left"].initial_positions_rad)
    # Before any command the arm holds where it started; status every 5 ms.
    assert 38 <= len(statuses) <= 42
    np.testing.assert_allclose(statuses[-1].joint_position_measured, q0, atol=1e-3)
    assert statuses[-1].num_joints == 7 and len(wrenches) == len(statuses)

    target = q0 + np.array([0.1, 0.0, 0.0, -0.05, 0.0, 0.0, 0.0])
    lcm.Publish(channels.command, command_bytes(target, 200_000))
    simulator.AdvanceTo(2.0)
    lcm.HandleSubscriptions(0)
    last = statuses[-1]
    np.testing.assert_allclose(last.joint_position_commanded, target, atol=1e-12)
    np.testing.assert_allclose(last.joint_position_measured, target, atol=2e-3)
    assert np.max(np.abs(last.joint_velocity_estimated)) < 0.05
    # The pad is in free air above the box: the raw reading is the bias plus the pad's weight,
    # in the sensor's frame, and the messages carry the simulated time (us).
    last_wrench = wrenches[-1]
    plant = robot.station.plant
    pad = plant.GetBodyByName("tool_body", plant.GetModelInstanceByName("left_tool"))
    R_WT = robot.station.diagram.GetOutputPort("left.tool_pose").Eval(
        robot.station.diagram.GetMyContextFromRoot(context)).rotation().matrix()
    weight_T = R_WT.T @ (pad.default_mass() * plant.gravity_field().gravity_vector())
    np.testing.assert_allclose([last_wrench.fx, last_wrench.fy, last_wrench.fz],
                               np.array([1.0, -2.0, 3.0]) + weight_T, atol=0.05)
    assert abs(last_wrench.timestamp - last.utime) <= 5000


def test_a_reset_message_puts_a_free_box_back_and_leaves_the_arms():
    scenario = load_scenario("bimanual-lift")
    lcm = DrakeLcm("memq://")
    robot = build_lcm_station(scenario, lcm)
    simulator = Simulator(robot.diagram)
    context = simulator.get_mutable_context()
    robot.set_initial_state(context)
    plant = robot.station.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    (name, body), = robot.station.free_bodies.items()
    start = plant.EvalBodyPoseInWorld(plant_context, body).translation().copy()
    plant.SetFloatingBaseBodyPoseInWorldFrame(plant_context, body,
                                              RigidTransform(start + [0.0, 0.0, 0.3]))
    arm = robot.station.arms["left"].model_instance
    q_before = plant.GetPositions(plant_context, arm).copy()
    robot.reset_objects(context)
    np.testing.assert_allclose(plant.EvalBodyPoseInWorld(plant_context, body).translation(),
                               start, atol=1e-12)
    np.testing.assert_array_equal(plant.GetPositions(plant_context, arm), q_before)


def test_a_station_reset_puts_arms_servos_and_a_held_bar_back_as_an_epoch_start(capsys):
    # The carry's bar is held by both grips: after some motion the station reset gives the state
    # the in-process harness starts every epoch from, bit for bit, the noise seeded per reset.
    scenario = load_scenario("bimanual-carry", overrides_text="sensor: {seed: 5}")
    lcm = DrakeLcm("memq://")
    robot = build_lcm_station(scenario, lcm)
    simulator = Simulator(robot.diagram)
    context = simulator.get_mutable_context()
    robot.set_initial_state(context)
    start = context.Clone()
    simulator.Initialize()
    # Both arms 0.05 rad off their start on joint 1: the bar is strained between the grips.
    for arm_name in scenario.arms:
        q0 = np.asarray(scenario.arms[arm_name].initial_positions_rad)
        lcm.Publish(arm_channels(arm_name).command, command_bytes(q0 + np.eye(7)[0] * 0.05, 0))
    simulator.AdvanceTo(0.5)
    plant = robot.station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    moved = plant.GetPositionsAndVelocities(plant_context).copy()
    assert robot.reset_station(context) is True and robot.resets == 1
    np.testing.assert_array_equal(plant.GetPositionsAndVelocities(plant_context),
                                  plant.GetPositionsAndVelocities(
                                      plant.GetMyContextFromRoot(start)))
    assert not np.array_equal(moved, plant.GetPositionsAndVelocities(plant_context))
    for arm_name in scenario.arms:
        servo = robot.station.arms[arm_name].controller
        integrals = servo.GetMyContextFromRoot(context).get_continuous_state_vector()
        assert not np.any(integrals.CopyToVector())
    # The reset numbered r draws the noise of in-process epoch r: seed + r - 1.
    sensors = robot.station.sensors

    def seed() -> float:
        return sensors.GetMyContextFromRoot(context).get_numeric_parameter(
            sensors._seed_index).GetAtIndex(0)

    assert seed() == 5.0
    robot.reset_station(context)
    assert seed() == 6.0
    # An arm far from its start is not moved: the objects alone, and a line says why.
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context),
                       robot.station.arms["left"].model_instance,
                       np.asarray(scenario.arms["left"].initial_positions_rad)
                       + np.eye(7)[1] * 0.3)
    assert robot.reset_station(context) is False and robot.resets == 3
    assert "the left arm's joint 2 is 0.300 rad from its initial position" in (
        capsys.readouterr().err)
    with pytest.raises(ValueError, match="reset must be one of objects, station, got 'all'"):
        run_sim_hardware(scenario, "memq://", reset="all")


def test_run_sim_hardware_resets_on_a_message_from_another_sender_and_refuses_bad_arguments():
    scenario = load_scenario("contact-short")
    url = "udpm://239.255.76.67:7681?ttl=0"
    sender = DrakeLcm(url)
    statuses = []
    sender.Subscribe(arm_channels("left").status, statuses.append)

    def reset_once_running() -> None:
        # Another thread stands for another process: once the station reports, one reset.
        deadline = time.monotonic() + 30.0
        while not statuses and time.monotonic() < deadline:
            sender.HandleSubscriptions(10)
        first_status.append(time.monotonic())
        sender.Publish(RESET_CHANNEL, b"reset")

    first_status = []
    thread = threading.Thread(target=reset_once_running)
    thread.start()
    robot = run_sim_hardware(scenario, url, duration_s=1.0, realtime_rate=1.0)
    end = time.monotonic()
    thread.join()
    assert statuses and robot.resets == 1
    # Paced at real time (a slow machine may take longer, never less): the 0.995 s simulated
    # after the first status (at 5 ms) took about as long.
    assert end - first_status[0] >= 0.9
    with pytest.raises(ValueError, match="duration_s must be a number > 0 \\(s\\), got 0"):
        run_sim_hardware(scenario, "memq://", duration_s=0)
    with pytest.raises(ValueError, match="realtime_rate must be a finite number >= 0, got -1"):
        run_sim_hardware(scenario, "memq://", realtime_rate=-1)


def test_sim_hardware_in_another_process_is_driven_over_udp_multicast():
    url = "udpm://239.255.76.67:7682?ttl=0"
    lcm = DrakeLcm(url)
    channels = arm_channels("left")
    statuses = []
    lcm.Subscribe(channels.status, lambda data: statuses.append(lcmt_iiwa_status.decode(data)))
    process = subprocess.Popen(
        [sys.executable, "-m", "coupled_dmp.experiments.cli", "sim-hardware", "contact-short",
         "--lcm-url", url, "--duration", "20"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60.0
        while not statuses and time.monotonic() < deadline and process.poll() is None:
            lcm.HandleSubscriptions(50)
        assert statuses, f"no status from the sim process: {process.communicate(timeout=5)}"
        # As a controller on a real robot would: seed from the measured state, then command.
        q0 = np.asarray(statuses[-1].joint_position_measured)
        target = q0 + np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            lcm.Publish(channels.command, command_bytes(target, int(1e6 * time.monotonic())))
            lcm.HandleSubscriptions(5)
        first = statuses[0].utime
        np.testing.assert_allclose(statuses[-1].joint_position_commanded, target, atol=1e-12)
        np.testing.assert_allclose(statuses[-1].joint_position_measured, target, atol=5e-3)
        # The status came every 5 ms of simulated time, paced at about real time.
        assert len({status.utime for status in statuses}) == len(statuses)
        assert statuses[-1].utime - first >= 1.2e6
    finally:
        process.terminate()
        process.communicate(timeout=30)
