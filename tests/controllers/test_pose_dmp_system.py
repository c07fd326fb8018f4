"""``PoseDMPSystem``: the core's pose DMP in Drake, to round-off, and the station's arm following
the pose it gives (position and orientation) through Drake's differential IK."""

import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from coupled_dmp.controllers.orientation import (
    PoseDMP,
    minimum_jerk_orientation,
    quaternion_exp,
    quaternion_multiply,
    rotation_vector_between,
)
from coupled_dmp.controllers.systems.pose_dmp_system import PoseDMPSystem
from coupled_dmp.station.loop.control_loop import add_command_filter
from coupled_dmp.station.scenario import load_scenario
from coupled_dmp.station.world.kinematics import add_differential_ik
from coupled_dmp.station.world.station import (
    make_controller_plant,
    make_station_parts,
    set_initial_state,
    tool_model_name,
)

RATE_HZ = 200.0
DURATION_S = 2.0


def _pose_dmp(start_p: np.ndarray, start_q: np.ndarray, turn_deg: float) -> PoseDMP:
    """A pose DMP demonstrated holding ``start_p`` while turning ``turn_deg`` about world z."""
    times = np.linspace(0.0, DURATION_S, int(DURATION_S * 1000) + 1)
    goal_q = quaternion_multiply(quaternion_exp(np.array([0.0, 0.0, math.radians(turn_deg) / 2])),
                                 start_q)
    q = minimum_jerk_orientation(start_q, goal_q, DURATION_S, times)[0]
    p = np.tile(start_p, (times.size, 1))
    return PoseDMP(n_kernels=30).fit(times, p, q)


def test_the_system_steps_the_core_to_round_off():
    start_q = quaternion_exp(np.array([0.2, 0.1, -0.3]))
    system_dmp = _pose_dmp(np.array([0.6, 0.4, 1.2]), start_q, 40.0)
    core = _pose_dmp(np.array([0.6, 0.4, 1.2]), start_q, 40.0)
    velocity = np.array([0.01, 0.0, -0.02, 0.0, 0.05, 0.0])
    acceleration = np.array([0.0, 0.1, 0.0, 0.2, 0.0, 0.0])
    builder = DiagramBuilder()
    system = builder.AddSystem(PoseDMPSystem(system_dmp, RATE_HZ))
    for port, value in (("velocity_coupling", velocity[:3]),
                        ("angular_velocity_coupling", velocity[3:]),
                        ("acceleration_coupling", acceleration[:3]),
                        ("angular_acceleration_coupling", acceleration[3:])):
        source = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(source.get_output_port(), system.GetInputPort(port))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    system.start_epoch(system.GetMyMutableContextFromRoot(context))
    steps = 150
    simulator.AdvanceTo(steps / RATE_HZ - 1e-9)  # the updates at t_0 .. t_149
    core.reset()
    for _ in range(steps):
        position, orientation = core.step(1.0 / RATE_HZ, velocity, acceleration)
    system_context = system.GetMyContextFromRoot(context)
    # Round-off, not bits: the system steps the core's formulas in its own order, so the last bit
    # may differ between CPUs (2.8e-17 seen on one).
    np.testing.assert_allclose(system.GetOutputPort("position").Eval(system_context), position,
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(system.GetOutputPort("velocity").Eval(system_context),
                               core.velocity, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(system.GetOutputPort("orientation").Eval(system_context),
                               orientation, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(system.GetOutputPort("phase").Eval(system_context)[0], core.x,
                               rtol=1e-12, atol=1e-15)
    pose = system.GetOutputPort("pose").Eval(system_context)
    expected = RotationMatrix(Quaternion(orientation / np.linalg.norm(orientation)))
    np.testing.assert_allclose(pose.rotation().matrix(), expected.matrix(), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(pose.translation(), position, rtol=1e-12, atol=1e-15)


def test_the_arm_follows_the_pose_dmps_orientation_through_the_differential_ik():
    scenario = load_scenario("free-air")
    arm_name, other = "left", "right"
    arm = scenario.arms[arm_name]
    parts = make_station_parts(scenario)
    q0 = np.asarray(arm.initial_positions_rad, dtype=float)
    plant = make_controller_plant(arm_name, arm)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, q0)
    tool = plant.GetFrameByName("tool_tip", plant.GetModelInstanceByName(
        tool_model_name(arm_name)))
    X_WT = tool.CalcPoseInWorld(plant_context)
    start_q = X_WT.rotation().ToQuaternion().wxyz()
    pose_dmp = _pose_dmp(X_WT.translation(), start_q, 30.0)

    builder = DiagramBuilder()
    station = builder.AddSystem(parts.diagram)
    dmp = builder.AddSystem(PoseDMPSystem(pose_dmp, RATE_HZ))
    zeros = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    for port in ("velocity_coupling", "angular_velocity_coupling", "acceleration_coupling",
                 "angular_acceleration_coupling"):
        builder.Connect(zeros.get_output_port(), dmp.GetInputPort(port))
    period = 1.0 / RATE_HZ
    diff_ik = add_differential_ik(builder, plant, f"{tool_model_name(arm_name)}::tool_tip",
                                  period, q0, name="left.diff_ik")
    builder.Connect(dmp.GetOutputPort("pose"), diff_ik.GetInputPort("X_AE_desired"))
    plant_step = scenario.plant_config.time_step
    command = add_command_filter(builder, diff_ik.GetOutputPort("joint_positions"),
                                 round(period / plant_step), plant_step, "left.command_filter")
    builder.Connect(command.output, station.GetInputPort(f"{arm_name}.position"))
    hold = builder.AddSystem(ConstantVectorSource(
        np.asarray(scenario.arms[other].initial_positions_rad, dtype=float)))
    builder.Connect(hold.get_output_port(), station.GetInputPort(f"{other}.position"))
    diagram = builder.Build()

    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    set_initial_state(diagram, context, scenario)
    dmp.start_epoch(dmp.GetMyMutableContextFromRoot(context))
    diff_ik.SetPositions(diff_ik.GetMyMutableContextFromRoot(context), q0)
    command.set_initial_value(context, q0)
    simulator.Initialize()
    station_context = station.GetMyContextFromRoot(context)
    dmp_context = dmp.GetMyContextFromRoot(context)
    lags = []
    for k in range(1, 26):
        simulator.AdvanceTo(0.1 * k)
        measured = station.GetOutputPort(f"{arm_name}.tool_pose").Eval(station_context)
        desired = dmp.GetOutputPort("orientation").Eval(dmp_context)
        lags.append(math.degrees(np.linalg.norm(rotation_vector_between(
            measured.rotation().ToQuaternion().wxyz(), desired))))
        assert np.linalg.norm(measured.translation() - X_WT.translation()) < 5e-3
    turned = math.degrees(np.linalg.norm(rotation_vector_between(
        start_q, measured.rotation().ToQuaternion().wxyz())))
    # The tool turned the demonstrated 30 deg about world z (measured 30.002 deg), lagging the
    # DMP while it turns (the command filter and the joint servo; measured 0.29 deg at most)
    # and settling on its goal (0.0001 deg at 2.5 s).
    assert turned == pytest.approx(30.0, abs=0.05), turned
    assert max(lags) < 1.0 and lags[-1] < 0.01, lags


@pytest.mark.parametrize("level, c2", [("velocity", 0.0), ("velocity_acceleration", 0.3)])
def test_a_measured_torque_couples_the_orientation_on_its_axes(level, c2):
    from coupled_dmp.controllers.coupling import ForceCoupling
    from coupled_dmp.controllers.force_sources import MeasuredTorque
    from coupled_dmp.controllers.systems.coupling_system import CouplingSystem
    from coupled_dmp.controllers.wrench import FORCE_W, TORQUE_W

    c_rot = 0.05  # rad/(N m)
    system = CouplingSystem(ForceCoupling(c_rot, c2, level=level, n_dofs=3), RATE_HZ,
                            MeasuredTorque(), desired_force=[0.0, 0.0, 1.0],
                            coupled_axes=[False, False, True])
    context = system.CreateDefaultContext()
    wrench = np.zeros(12)
    wrench[TORQUE_W] = [0.7, -0.4, 3.0]  # N m, world
    wrench[FORCE_W] = [10.0, 20.0, 30.0]  # N: not read by a torque coupling
    system.GetInputPort("wrench").FixValue(context, wrench)
    error = system.GetOutputPort("error").Eval(context)
    np.testing.assert_allclose(error, [0.0, 0.0, 2.0])  # tau - tau_d on z only
    velocity = system.GetOutputPort("velocity_coupling").Eval(context)
    np.testing.assert_allclose(velocity, [0.0, 0.0, c_rot * 2.0])  # rad
    acceleration = system.GetOutputPort("acceleration_coupling").Eval(context)
    # The first sample of an epoch has no previous coupling: no derivative term yet.
    np.testing.assert_allclose(acceleration, 0.0)
