"""The Drake systems of controllers/: DMPSystem, CouplingSystem, ILCMemorySystem, diff IK.

Each system is checked against the numpy core it wraps on the same inputs: the Drake wrappers
must add timing and ports, never a different formula.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Sine, VectorLogSink

from coupled_dmp import models
from coupled_dmp.controllers.cooperative import CooperativeDMPs
from coupled_dmp.controllers.coupling import (
    ForceCoupling,
    ObstacleAvoidance,
    virtual_environment_force,
)
from coupled_dmp.controllers.dmp import DMP, minimum_jerk
from coupled_dmp.controllers.force_sources import (
    ForceSchedule,
    MeasuredForce,
    VirtualSpring,
    VirtualSurface,
)
from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.systems.coupling_system import CouplingSystem
from coupled_dmp.controllers.systems.dmp_system import DMPSystem
from coupled_dmp.controllers.systems.ilc_memory_system import (
    ILCMemorySystem,
    second_difference,
)
from coupled_dmp.station.world.kinematics import (
    add_differential_ik,
    check_reachable,
    require_reachable,
    solve_tool_ik,
)

TOLERANCE = 1e-9


def _fitted_dmp(start, goal, duration: float = 2.0, n_kernels: int = 30) -> DMP:
    t = np.linspace(0.0, duration, 201)
    y, yd, ydd = minimum_jerk(start, goal, duration, t)
    return DMP(3, n_kernels=n_kernels).fit(t, y, yd, ydd)


def _connect_zero_couplings(builder: DiagramBuilder, dmp_system: DMPSystem) -> None:
    zeros = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    builder.Connect(zeros.get_output_port(), dmp_system.GetInputPort("velocity_coupling"))
    builder.Connect(zeros.get_output_port(), dmp_system.GetInputPort("acceleration_coupling"))


def _wrench(force_world) -> np.ndarray:
    wrench = np.zeros(12)
    wrench[3:6] = force_world
    return wrench


def _advance_one_period(system, context) -> None:
    """Apply the system's periodic discrete update once, as the simulator would at t_k."""
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))


# ------------------------------------------------------------------------------------------------
# DMPSystem.


@pytest.mark.parametrize("rate_hz", [1000.0, 30.0])
def test_dmp_system_follows_the_core_step_for_the_same_couplings(rate_hz):
    start, goal = [0.5, 0.3, 1.3], [0.6, 0.2, 1.0]
    dmp = _fitted_dmp(start, goal)
    builder = DiagramBuilder()
    system = builder.AddSystem(DMPSystem(dmp, rate_hz))
    # Time-varying couplings from C++ sources, sampled by the DMP's update at t_k = k / rate.
    amplitude_v, frequency_v = np.array([0.02, -0.01, 0.03]), np.array([1.0, 2.0, 3.0])
    amplitude_a, frequency_a = np.array([0.5, 0.2, -0.4]), np.array([2.5, 1.5, 0.5])
    velocity = builder.AddSystem(Sine(amplitude_v, frequency_v, np.zeros(3)))
    acceleration = builder.AddSystem(Sine(amplitude_a, frequency_a, np.zeros(3)))
    builder.Connect(velocity.get_output_port(0), system.GetInputPort("velocity_coupling"))
    builder.Connect(acceleration.get_output_port(0), system.GetInputPort("acceleration_coupling"))
    logs = {}
    for name, size in (("position", 3), ("velocity", 3), ("phase", 1)):
        logs[name] = builder.AddSystem(VectorLogSink(size, 1.0 / rate_hz))
        builder.Connect(system.GetOutputPort(name), logs[name].get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    n_steps = int(round(1.5 * rate_hz))
    simulator.AdvanceTo(n_steps / rate_hz)
    context = simulator.get_context()

    reference = _fitted_dmp(start, goal)
    reference.reset()
    dt = 1.0 / rate_hz
    expected = {"position": [reference.y.copy()], "velocity": [np.zeros(3)], "phase": [[1.0]]}
    for k in range(n_steps):
        t = k * dt
        y, yd, _ = reference.step(
            dt,
            amplitude_v * np.sin(frequency_v * t),
            amplitude_a * np.sin(frequency_a * t),
        )
        expected["position"].append(y)
        expected["velocity"].append(yd)
        expected["phase"].append([reference.x])
    for name, sink in logs.items():
        log = sink.FindLog(context)
        np.testing.assert_allclose(log.sample_times(), dt * np.arange(n_steps + 1), atol=1e-12)
        np.testing.assert_allclose(log.data().T, np.array(expected[name]), rtol=0, atol=TOLERANCE)


def test_dmp_system_reset_repeats_the_epoch_and_pose_keeps_the_orientation():
    dmp = _fitted_dmp([0.5, 0.3, 1.3], [0.6, 0.2, 1.0])
    orientation = RotationMatrix.MakeXRotation(np.pi)
    builder = DiagramBuilder()
    system = builder.AddSystem(DMPSystem(dmp, 100.0, orientation=orientation))
    _connect_zero_couplings(builder, system)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    system_context = system.GetMyMutableContextFromRoot(context)
    finals = []
    for _ in range(2):
        context.SetTime(0.0)
        system.start_epoch(system_context)
        simulator.Initialize()
        simulator.AdvanceTo(0.5)
        finals.append(system.get_state(system_context))
    # Exact: the same system runs the same epoch twice; the pose copies the constant orientation
    # and the state's position.
    np.testing.assert_array_equal(finals[0][0], finals[1][0])
    assert finals[0][2] == finals[1][2] == pytest.approx(np.exp(-2.0 * 0.5 / dmp.tau))
    pose = system.GetOutputPort("pose").Eval(system_context)
    np.testing.assert_array_equal(pose.rotation().matrix(), orientation.matrix())
    np.testing.assert_array_equal(pose.translation(), finals[1][0])


def test_dmp_system_rejects_a_dmp_that_is_not_cartesian():
    with pytest.raises(ValueError, match="3 DOFs"):
        DMPSystem(DMP(2), 100.0)
    # The rate is checked where the scenario is loaded (controller_rate_hz), not here.


# ------------------------------------------------------------------------------------------------
# CouplingSystem on fixed inputs.


def _measured(c=0.01, c2=0.0, level="velocity", **kwargs) -> CouplingSystem:
    return CouplingSystem(
        ForceCoupling(c, c2, level=level, n_dofs=3), 100.0, MeasuredForce(), **kwargs
    )


def _terms(system, context):
    return tuple(
        system.GetOutputPort(name).Eval(context).copy()
        for name in ("velocity_coupling", "acceleration_coupling", "error")
    )


def test_environment_force_pushes_away_from_the_contact_on_coupled_axes_only():
    system = _measured(c=0.01, coupled_axes=(False, False, True))
    context = system.CreateDefaultContext()
    # A surface below the tool pushes it up (+z); the sideways components are not coupled.
    system.GetInputPort("wrench").FixValue(context, _wrench([3.0, -2.0, 5.0]))
    velocity, acceleration, error = _terms(system, context)
    np.testing.assert_allclose(velocity, [0.0, 0.0, 0.05], atol=1e-15)
    np.testing.assert_array_equal(acceleration, np.zeros(3))  # exact: the velocity level's zeros
    np.testing.assert_allclose(error, [0.0, 0.0, 5.0], atol=1e-15)


def test_force_derivative_enters_at_the_acceleration_level_and_reset_forgets_it():
    c, c2, dt = 0.01, 30.0, 0.01
    system = _measured(c=c, c2=c2, level="velocity_acceleration")
    context = system.CreateDefaultContext()
    port = system.GetInputPort("wrench")
    port.FixValue(context, _wrench([0.0, 0.0, 2.0]))
    assert np.all(_terms(system, context)[1] == 0.0)  # exact: first sample of the epoch
    _advance_one_period(system, context)
    port.FixValue(context, _wrench([0.0, 0.0, 5.0]))
    velocity, acceleration, _ = _terms(system, context)
    np.testing.assert_allclose(velocity, [0.0, 0.0, c * 5.0], atol=1e-15)
    np.testing.assert_allclose(acceleration, [0.0, 0.0, c2 * c * (5.0 - 2.0) / dt], rtol=1e-12)
    system.start_epoch(context)
    assert np.all(_terms(system, context)[1] == 0.0)  # exact: again after start_epoch


def test_acceleration_level_only_puts_c_f_into_c_a():
    system = _measured(c=0.01, level="acceleration")
    context = system.CreateDefaultContext()
    system.GetInputPort("wrench").FixValue(context, _wrench([0.0, 1.0, 0.0]))
    velocity, acceleration, _ = _terms(system, context)
    np.testing.assert_array_equal(velocity, np.zeros(3))  # exact: this level's zeros
    np.testing.assert_allclose(acceleration, [0.0, 0.01, 0.0], atol=1e-15)


def test_desired_force_schedule_over_time_and_over_phase():
    schedule = ForceSchedule([0.0, 1.0], [[0, 0, 0], [0, 0, 4.0]], interpolation="previous")
    system = _measured(desired_force=schedule)
    context = system.CreateDefaultContext()
    system.GetInputPort("wrench").FixValue(context, _wrench([0.0, 0.0, 3.0]))
    context.SetTime(0.5)
    np.testing.assert_allclose(_terms(system, context)[2], [0, 0, 3.0])
    context.SetTime(1.5)
    np.testing.assert_allclose(_terms(system, context)[2], [0, 0, -1.0])

    over_phase = ForceSchedule([1.0, 0.5], [[0, 0, 0], [0, 0, 4.0]], variable="phase")
    system = _measured(desired_force=over_phase)
    context = system.CreateDefaultContext()
    system.GetInputPort("wrench").FixValue(context, _wrench([0.0, 0.0, 3.0]))
    for phase, desired in ((1.0, 0.0), (0.75, 2.0), (0.2, 4.0)):
        system.GetInputPort("phase").FixValue(context, [phase])
        np.testing.assert_allclose(_terms(system, context)[2], [0, 0, 3.0 - desired])


def _spring_system(desired_distance, leader_follower=1.0, c=0.01, stiffness=100.0):
    return CouplingSystem(
        ForceCoupling(c, 0.0, level="velocity", n_dofs=3),
        100.0,
        VirtualSpring(stiffness, desired_distance),
        leader_follower=leader_follower,
    )


def test_virtual_spring_restores_the_distance_with_opposite_couplings():
    left_position, right_position = [0.6, 0.3, 1.0], [0.6, -0.3, 1.1]
    desired = np.array([0.0, 0.8, 0.0])  # left - right
    couplings = []
    for own, other, distance in (
        (left_position, right_position, desired),
        (right_position, left_position, -desired),
    ):
        system = _spring_system(distance)
        context = system.CreateDefaultContext()
        system.GetInputPort("tool_pose").FixValue(context, RigidTransform(own))
        system.GetInputPort("other_tool_pose").FixValue(context, RigidTransform(other))
        couplings.append(_terms(system, context))
    (left_velocity, _, left_error), (right_velocity, _, right_error) = couplings
    # Too close in y by 0.2 m: F = 100 * 0.2 = 20 N pushes the left arm to +y, the right to -y;
    # The left is 0.1 m lower than the right (desired: level): the left goes up, the right down.
    np.testing.assert_allclose(left_error, [0.0, 20.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(left_velocity, [0.0, 0.2, 0.1], atol=1e-14)
    np.testing.assert_allclose(right_velocity, -left_velocity, atol=1e-14)
    np.testing.assert_allclose(right_error, -left_error, atol=1e-12)


def test_leader_has_zero_coupling_and_still_reports_its_error():
    # lf = (0, 1) with the measured force along a carried object: the left arm leads.
    force_on_left = np.array([0.0, 6.0, 0.0])
    results = []
    for leader_follower, force in ((0.0, force_on_left), (1.0, -force_on_left)):
        system = _measured(c=0.01, c2=1.0, level="velocity_acceleration",
                           leader_follower=leader_follower)
        context = system.CreateDefaultContext()
        system.GetInputPort("wrench").FixValue(context, _wrench(force))
        _advance_one_period(system, context)
        system.GetInputPort("wrench").FixValue(context, _wrench(2.0 * force))
        results.append(_terms(system, context))
    (leader_v, leader_a, leader_e), (follower_v, follower_a, follower_e) = results
    # Exact: lf = 0 scales the leader's coupling to exactly 0.0.
    np.testing.assert_array_equal(leader_v, np.zeros(3))
    np.testing.assert_array_equal(leader_a, np.zeros(3))
    np.testing.assert_allclose(leader_e, 2.0 * force_on_left)
    np.testing.assert_allclose(follower_v, [0.0, -0.12, 0.0], atol=1e-15)
    np.testing.assert_allclose(follower_a, [0.0, -0.06 / 0.01, 0.0], rtol=1e-12)
    np.testing.assert_allclose(follower_e, -2.0 * force_on_left)


def test_learned_coupling_is_added_as_in_eq_22():
    memory = ILCMemory(3, n_kernels=10, c=0.5)
    memory.weights_ = np.random.default_rng(3).normal(size=(3, 10))
    system = CouplingSystem(
        ForceCoupling(0.5, 0.0, level="velocity", n_dofs=3),
        30.0,
        MeasuredForce(),
        desired_force=[0.0, 0.0, 4.0],
        learned_coupling=True,
    )
    context = system.CreateDefaultContext()
    phase = 0.37
    system.GetInputPort("wrench").FixValue(context, _wrench([0.5, -1.0, 2.0]))
    system.GetInputPort("learned_coupling").FixValue(context, memory.learned(phase))
    velocity, _, error = _terms(system, context)
    np.testing.assert_allclose(error, [0.5, -1.0, -2.0])
    np.testing.assert_allclose(velocity, memory.coupling(error, phase), rtol=0, atol=1e-12)


def test_virtual_surface_and_obstacle_avoidance_reuse_the_core():
    obstacles = ObstacleAvoidance([[0.7, 0.45, 1.0]])
    surface = VirtualSurface(surface=[0.0, 0.0, 1.08], stiffness=1000.0)
    system = CouplingSystem(
        ForceCoupling(0.01, 0.0, level="velocity", n_dofs=3),
        100.0,
        surface,
        coupled_axes=(False, False, True),
        obstacle_avoidance=obstacles,
    )
    context = system.CreateDefaultContext()
    position, velocity = np.array([0.65, 0.4, 1.05]), np.array([0.0, 0.1, -0.05])
    system.GetInputPort("tool_pose").FixValue(context, RigidTransform(position))
    system.GetInputPort("dmp_position").FixValue(context, position)
    system.GetInputPort("dmp_velocity").FixValue(context, velocity)
    coupling_v, coupling_a, error = _terms(system, context)
    force = virtual_environment_force(position, surface.surface, surface.stiffness)
    np.testing.assert_allclose(error, [0.0, 0.0, force[2]])
    assert force[2] == pytest.approx(30.0)
    np.testing.assert_allclose(coupling_v, [0.0, 0.0, 0.01 * force[2]], atol=1e-15)
    np.testing.assert_allclose(coupling_a, obstacles(position, velocity), atol=1e-15)
    assert np.linalg.norm(coupling_a) > 0.0


def test_obstacle_distances_reach_the_avoidance_through_their_port():
    obstacles = ObstacleAvoidance([[0.7, 0.45, 1.0], [0.75, -0.4, 0.9]], distance_decay=10.0)
    system = CouplingSystem(ForceCoupling(0.0, 0.0, level="velocity", n_dofs=3), 100.0,
                            MeasuredForce(), coupled_axes=(False, False, False),
                            obstacle_avoidance=obstacles, obstacle_distances=True)
    context = system.CreateDefaultContext()
    position, velocity = np.array([0.7, 0.4, 0.9]), np.array([0.0, 0.0, 0.025])
    system.GetInputPort("wrench").FixValue(context, np.zeros(12))
    system.GetInputPort("dmp_position").FixValue(context, position)
    system.GetInputPort("dmp_velocity").FixValue(context, velocity)
    system.GetInputPort("obstacle_distances").FixValue(context, [0.03, 0.2])
    _, coupling_a, _ = _terms(system, context)
    np.testing.assert_allclose(coupling_a, obstacles(position, velocity, np.array([0.03, 0.2])),
                               atol=1e-15)
    assert np.linalg.norm(coupling_a - obstacles(position, velocity)) > 1e-3
    with pytest.raises(ValueError, match="obstacle_distances needs an obstacle_avoidance"):
        CouplingSystem(ForceCoupling(0.0, 0.0, level="velocity", n_dofs=3), 100.0,
                       MeasuredForce(), obstacle_distances=True)


@pytest.mark.parametrize("level", ["velocity", "velocity_acceleration", "acceleration"])
@pytest.mark.parametrize("source", ["measured", "spring", "surface"])
def test_coupling_terms_on_floats_are_the_core_terms(level, source):
    # _calc_terms runs the formulas on Python floats (cheap between plant steps); it must give
    # what the same calculation through ForceCoupling and numpy gives, to round-off (two
    # implementations, not one arithmetic by construction).
    rng = np.random.default_rng(7)
    force_source = {"measured": MeasuredForce(),
                    "spring": VirtualSpring([150.0, 0.0, 80.0], [0.0, 0.8, 0.05]),
                    "surface": VirtualSurface([0.0, 0.0, 1.08], 900.0)}[source]
    schedules = [
        1.5,
        ForceSchedule([0.0, 0.7], [[0, 0, 0], [1.0, 0, 4.0]]),
        ForceSchedule([1.0, 0.4], [[0, 0, 0], [0, -2.0, 4.0]], variable="phase",
                      interpolation="previous"),
    ]
    for desired_force in schedules:
        system = CouplingSystem(
            ForceCoupling(0.02, 3.0, level=level, n_dofs=3), 100.0, force_source,
            desired_force=desired_force, coupled_axes=(True, False, True), leader_follower=0.7,
            learned_coupling=True, obstacle_avoidance=ObstacleAvoidance([[0.7, 0.45, 1.0]]))
        context = system.CreateDefaultContext()
        for sample in range(4):
            context.SetTime(0.01 * sample + 0.3)
            if system.HasInputPort("wrench"):
                system.GetInputPort("wrench").FixValue(context, rng.normal(size=12) * 5)
            else:
                system.GetInputPort("tool_pose").FixValue(
                    context, RigidTransform(rng.uniform(0.9, 1.1, 3)))
            if system.HasInputPort("other_tool_pose"):
                system.GetInputPort("other_tool_pose").FixValue(
                    context, RigidTransform(rng.uniform(-0.5, 0.5, 3)))
            if system.HasInputPort("phase"):
                system.GetInputPort("phase").FixValue(context, [rng.uniform(0.1, 1.0)])
            for name in ("learned_coupling", "dmp_position", "dmp_velocity"):
                system.GetInputPort(name).FixValue(context, rng.normal(size=3) * 0.1 + 0.6)
            floats = AbstractValue.Make([[0.0] * 3] * 4)
            core = AbstractValue.Make([[0.0] * 3] * 4)
            system._calc_terms(context, floats)
            system._calc_terms_with_core(context, core)
            np.testing.assert_allclose(np.array(floats.get_value()),
                                       np.array(core.get_value()), rtol=1e-12, atol=1e-15)
            if level == "velocity_acceleration":
                _advance_one_period(system, context)


def test_coupling_system_rejects_bad_configurations():
    # The gains, lf and the axes are checked where they are made (the scenario, the core): a
    # learned coupling needs c > 0, which the ILC's memory refuses otherwise.
    with pytest.raises(ValueError, match=r"^c must be > 0, got 0\.0"):
        ILCMemory(3, c=0.0)
    with pytest.raises(ValueError, match="n_dofs=3"):
        CouplingSystem(ForceCoupling(0.1, n_dofs=1), 100.0, MeasuredForce())
    with pytest.raises(ValueError, match="breaks"):
        ForceSchedule([0.0, 0.5], [[0, 0, 0], [0, 0, 1]], variable="phase")


# ------------------------------------------------------------------------------------------------
# CouplingSystem in closed loop: two independent arms equal the core's cooperative pair.


@pytest.mark.parametrize("leader_follower", [(1.0, 1.0), (0.0, 1.0)])
def test_two_independent_arms_reproduce_the_cooperative_core(leader_follower):
    rate_hz, stiffness, c, c2 = 100.0, 200.0, 0.01, 0.5
    starts = ([0.5, 0.4, 1.0], [0.5, -0.4, 1.0])
    goals = ([0.7, 0.4, 1.3], [0.7, -0.4, 1.0])
    desired_distance = np.array([0.0, 0.8, 0.0])
    builder = DiagramBuilder()
    dmps, couplings = [], []
    for arm in range(2):
        dmps.append(builder.AddSystem(
            DMPSystem(_fitted_dmp(starts[arm], goals[arm]), rate_hz, RotationMatrix())
        ))
        couplings.append(builder.AddSystem(CouplingSystem(
            ForceCoupling(c, c2, level="velocity_acceleration", n_dofs=3),
            rate_hz,
            VirtualSpring(stiffness, desired_distance if arm == 0 else -desired_distance),
            leader_follower=leader_follower[arm],
        )))
    for arm in range(2):
        own, other, coupling = dmps[arm], dmps[1 - arm], couplings[arm]
        builder.Connect(own.GetOutputPort("pose"), coupling.GetInputPort("tool_pose"))
        builder.Connect(other.GetOutputPort("pose"), coupling.GetInputPort("other_tool_pose"))
        for name in ("velocity_coupling", "acceleration_coupling"):
            builder.Connect(coupling.GetOutputPort(name), own.GetInputPort(name))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    n_steps = 200
    simulator.AdvanceTo(n_steps / rate_hz)

    pair = CooperativeDMPs(
        _fitted_dmp(starts[0], goals[0]),
        _fitted_dmp(starts[1], goals[1]),
        stiffness,
        desired_distance,
        c=c,
        c2=c2,
        leader_follower=leader_follower,
    )
    for _ in range(n_steps):
        y_left, _, y_right, _ = pair.step(1.0 / rate_hz)
    context = simulator.get_context()
    for system, expected in zip(dmps, (y_left, y_right)):
        position = system.GetOutputPort("position").Eval(system.GetMyContextFromRoot(context))
        np.testing.assert_allclose(position, expected, rtol=0, atol=TOLERANCE)
    if leader_follower[0] == 0.0:
        leader = dmps[0].GetOutputPort("position").Eval(dmps[0].GetMyContextFromRoot(context))
        uncoupled = _fitted_dmp(starts[0], goals[0]).rollout(1.0 / rate_hz, n_steps / rate_hz)
        np.testing.assert_allclose(leader, uncoupled.y[-1], atol=TOLERANCE)


# ------------------------------------------------------------------------------------------------
# ILCMemorySystem.


def _memory(update="error", q_filter_hz=0.0) -> ILCMemory:
    memory = ILCMemory(3, n_kernels=12, c=0.5, update=update, q_filter_hz=q_filter_hz)
    memory.weights_ = 0.01 * np.random.default_rng(7).normal(size=(3, 12))
    return memory


@pytest.mark.parametrize("update, q_filter_hz", [("error", 0.0), ("derivative", 0.0),
                                                 ("error", 5.0)])
def test_ilc_memory_system_outputs_f_c_and_learns_as_the_core(update, q_filter_hz):
    rate_hz = 50.0
    memory = _memory(update, q_filter_hz)
    dmp = _fitted_dmp([0.5, 0.0, 1.2], [0.5, 0.0, 1.0])
    builder = DiagramBuilder()
    dmp_system = builder.AddSystem(DMPSystem(dmp, rate_hz))
    _connect_zero_couplings(builder, dmp_system)
    ilc = builder.AddSystem(ILCMemorySystem(memory, rate_hz))
    error = builder.AddSystem(Sine(np.array([1.0, 2.0, 3.0]), np.array([3.0, 2.0, 1.0]),
                                   np.zeros(3)))
    builder.Connect(dmp_system.GetOutputPort("phase"), ilc.GetInputPort("phase"))
    builder.Connect(error.get_output_port(0), ilc.GetInputPort("error"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    context = simulator.get_mutable_context()
    ilc_context = ilc.GetMyMutableContextFromRoot(context)

    phase = dmp_system.GetOutputPort("phase").Eval(dmp_system.GetMyContextFromRoot(context))[0]
    np.testing.assert_allclose(
        ilc.GetOutputPort("learned_coupling").Eval(ilc_context), memory.learned(phase),
        rtol=0, atol=1e-15,
    )
    times, phases, errors = ilc.samples(ilc_context)
    np.testing.assert_allclose(times, np.arange(51) / rate_hz, atol=1e-12)
    np.testing.assert_allclose(phases, np.exp(-dmp.alpha_x * times / dmp.tau), rtol=1e-12)
    np.testing.assert_allclose(errors, np.sin(np.outer(times, [3.0, 2.0, 1.0])) * [1, 2, 3],
                               atol=1e-12)

    reference = _memory(update, q_filter_hz)
    uses_times = update == "derivative" or q_filter_hz > 0.0
    expected = reference.update(phases, errors, times if uses_times else None)
    weights = ilc.end_epoch(ilc_context)
    np.testing.assert_allclose(weights, expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(memory.weights_, weights)  # exact: the memory's own weights
    assert memory.n_epochs == 1
    assert ilc.samples(ilc_context)[0].size == 0
    # The cached output follows the new weights although the phase has not changed.
    np.testing.assert_allclose(
        ilc.GetOutputPort("learned_coupling").Eval(ilc_context), memory.learned(phase),
        rtol=0, atol=1e-15,
    )
    with pytest.raises(ValueError, match="at least 2 recorded samples"):
        ilc.end_epoch(ilc_context)


def test_second_difference_is_exact_for_a_parabola_on_uneven_samples():
    times = np.array([0.0, 0.1, 0.25, 0.3, 0.5, 0.51])
    positions = np.outer(0.5 * times ** 2, [2.0, -1.0, 0.0]) + [0.1, 0.2, 0.3]
    acceleration = second_difference(positions, times)
    np.testing.assert_allclose(acceleration[1:-1], np.tile([2.0, -1.0, 0.0], (4, 1)), atol=1e-9)
    np.testing.assert_array_equal(acceleration[[0, -1]], 0.0)  # exact: set to zero at the ends
    np.testing.assert_array_equal(second_difference(positions[:2], times[:2]), 0.0)
    with pytest.raises(ValueError, match="times must be strictly increasing, got a step of 0.0"):
        second_difference(positions[:3], np.array([0.0, 0.1, 0.1]))


def test_ilc_memory_system_adds_the_tool_inertia_back_on_the_coupled_axes():
    """A tool accelerating at a known rate: the learned-from error is e + m a on z only."""
    rate_hz, mass = 100.0, 0.35
    memory = ILCMemory(3, n_kernels=12, c=0.5)
    builder = DiagramBuilder()
    ilc = builder.AddSystem(ILCMemorySystem(memory, rate_hz, mass, np.array([False, True, True])))
    phase = builder.AddSystem(ConstantVectorSource([0.5]))
    error = builder.AddSystem(ConstantVectorSource([0.2, -0.1, 1.0]))
    # The tool's position 1e-4 cos(t) m on every axis: its acceleration is -1e-4 cos(t) m/s^2.
    clock = builder.AddSystem(Sine(np.full(3, 1e-4), np.full(3, 1.0), np.full(3, np.pi / 2)))
    builder.Connect(phase.get_output_port(), ilc.GetInputPort("phase"))
    builder.Connect(error.get_output_port(), ilc.GetInputPort("error"))
    builder.Connect(clock.get_output_port(0), ilc.GetInputPort("tool_position"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    context = ilc.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    times, _, errors = ilc.samples(context)
    expected_a = -1e-4 * np.cos(times)
    np.testing.assert_allclose(errors[1:-1, 0], 0.2, atol=1e-12)
    for axis, value in ((1, -0.1), (2, 1.0)):
        np.testing.assert_allclose(errors[1:-1, axis], value + mass * expected_a[1:-1],
                                   rtol=0, atol=1e-8)
    np.testing.assert_allclose(errors[[0, -1]], [[0.2, -0.1, 1.0]] * 2, atol=1e-12)
    assert ilc.tool_mass_kg == mass  # exact: the value given
    assert not ILCMemorySystem(ILCMemory(3), rate_hz).HasInputPort("tool_position")


def test_ilc_memory_system_tool_inertia_needs_the_world_axes():
    with pytest.raises(ValueError, match="needs a memory of the 3 world axes, got one of 1"):
        ILCMemorySystem(ILCMemory(1), 100.0, 0.35)
    with pytest.raises(ValueError, match="tool_mass_kg must be >= 0"):
        ILCMemorySystem(ILCMemory(3), 100.0, -1.0)


def test_epochs_of_dmp_coupling_and_ilc_equal_the_core_loop():
    """Two epochs against a virtual surface (ideal tracking) in Drake and in plain numpy."""
    rate_hz, duration, n_epochs = 50.0, 3.0, 2
    start, goal = [0.5, 0.0, 1.35], [0.5, 0.0, 1.0]
    surface = VirtualSurface(surface=[0.0, 0.0, 1.08], stiffness=1000.0)
    axes = np.array([False, False, True])
    c, c2 = 0.5 / 1000.0 * 10, 0.0

    def make_memory():
        return ILCMemory(3, n_kernels=20, c=c)

    builder = DiagramBuilder()
    dmp_system = builder.AddSystem(
        DMPSystem(_fitted_dmp(start, goal, duration), rate_hz, RotationMatrix())
    )
    coupling = builder.AddSystem(CouplingSystem(
        ForceCoupling(c, c2, level="velocity", n_dofs=3), rate_hz, surface,
        coupled_axes=axes, learned_coupling=True,
    ))
    memory = make_memory()
    ilc = builder.AddSystem(ILCMemorySystem(memory, rate_hz))
    builder.Connect(dmp_system.GetOutputPort("pose"), coupling.GetInputPort("tool_pose"))
    builder.Connect(ilc.GetOutputPort("learned_coupling"),
                    coupling.GetInputPort("learned_coupling"))
    for name in ("velocity_coupling", "acceleration_coupling"):
        builder.Connect(coupling.GetOutputPort(name), dmp_system.GetInputPort(name))
    builder.Connect(dmp_system.GetOutputPort("phase"), ilc.GetInputPort("phase"))
    builder.Connect(coupling.GetOutputPort("error"), ilc.GetInputPort("error"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    n_steps = int(round(duration * rate_hz))
    for _ in range(n_epochs):
        context.SetTime(0.0)
        dmp_system.start_epoch(dmp_system.GetMyMutableContextFromRoot(context))
        coupling.start_epoch(coupling.GetMyMutableContextFromRoot(context))
        simulator.Initialize()
        simulator.AdvanceTo(n_steps / rate_hz)
        ilc.end_epoch(ilc.GetMyMutableContextFromRoot(context))

    dmp, force_coupling, reference = _fitted_dmp(start, goal, duration), ForceCoupling(
        c, c2, level="velocity", n_dofs=3), make_memory()
    dt = 1.0 / rate_hz
    for _ in range(n_epochs):
        dmp.reset()
        force_coupling.reset()
        phases, errors = [], []
        for k in range(n_steps + 1):
            force = virtual_environment_force(dmp.y, surface.surface, surface.stiffness)
            error = np.where(axes, force, 0.0)
            phases.append(dmp.x)
            errors.append(error)
            if k == n_steps:
                break
            learned = np.where(axes, reference.learned(dmp.x), 0.0)
            velocity, acceleration = force_coupling(error + learned / c, dt)
            dmp.step(dt, velocity, acceleration)
        reference.update(np.array(phases), np.array(errors))
    assert np.max(np.abs(reference.weights_)) > 1e-3  # contact happened and was learned
    np.testing.assert_allclose(memory.weights_, reference.weights_, rtol=0, atol=TOLERANCE)


# ------------------------------------------------------------------------------------------------
# Differential IK on one iiwa with the pad tool.


def _iiwa_with_pad() -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models.package_xml_path()))
    (arm,) = parser.AddModels(url=f"package://{models.PACKAGE_NAME}/iiwa14.sdf")
    (pad,) = parser.AddModels(url=f"package://{models.PACKAGE_NAME}/tools/pad.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", arm),
                     RigidTransform([0.0, 0.0, 0.4]))
    plant.WeldFrames(plant.GetFrameByName("iiwa_flange", arm),
                     plant.GetFrameByName("tool_body", pad))
    plant.Finalize()
    return plant


Q_START = np.array([0.0, 0.5, 0.0, -1.4, 0.0, 1.2, 0.0])


def test_differential_ik_tracks_a_dmp_path_within_a_few_mm():
    plant = _iiwa_with_pad()
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, Q_START)
    tool = plant.GetFrameByName("tool_tip")
    start_pose = tool.CalcPoseInWorld(plant_context)
    start = start_pose.translation()
    goal = start + np.array([0.10, -0.08, -0.06])
    rate_hz = 1000.0

    builder = DiagramBuilder()
    dmp_system = builder.AddSystem(
        DMPSystem(_fitted_dmp(start, goal, 1.0), rate_hz, start_pose.rotation())
    )
    _connect_zero_couplings(builder, dmp_system)
    diff_ik = add_differential_ik(builder, plant, "pad_tool::tool_tip", 1.0 / rate_hz, Q_START)
    builder.Connect(dmp_system.GetOutputPort("pose"), diff_ik.GetInputPort("X_AE_desired"))
    joint_log = builder.AddSystem(VectorLogSink(7, 0.01))
    position_log = builder.AddSystem(VectorLogSink(3, 0.01))
    builder.Connect(diff_ik.GetOutputPort("joint_positions"), joint_log.get_input_port())
    builder.Connect(dmp_system.GetOutputPort("position"), position_log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    diff_ik.SetPositions(diff_ik.GetMyMutableContextFromRoot(context), Q_START)
    simulator.AdvanceTo(1.2)

    joints = joint_log.FindLog(context).data().T
    desired = position_log.FindLog(context).data().T
    errors, angles = [], []
    for q, p in zip(joints, desired):
        plant.SetPositions(plant_context, q)
        pose = tool.CalcPoseInWorld(plant_context)
        errors.append(np.linalg.norm(pose.translation() - p))
        angles.append(pose.rotation().InvertAndCompose(start_pose.rotation()).ToAngleAxis()
                      .angle())
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    assert np.all((joints >= lower - 1e-9) & (joints <= upper + 1e-9))
    assert max(errors) < 3e-3
    assert errors[-1] < 1e-3
    assert max(angles) < 1e-2


def test_unreachable_goal_is_reported_with_the_arm_and_the_point():
    plant = _iiwa_with_pad()
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, Q_START)
    start_pose = plant.GetFrameByName("tool_tip").CalcPoseInWorld(plant_context)
    start = start_pose.translation()
    path = np.array([start, start + [0.05, 0.0, -0.05], [2.0, 0.0, 1.0]])
    unreachable = check_reachable(plant, "tool_tip", path, start_pose.rotation(), Q_START)
    assert [point.index for point in unreachable] == [2]
    np.testing.assert_array_equal(unreachable[0].position, path[2])  # exact: a copy of the point
    with pytest.raises(ValueError, match=r"left arm: 1 of 3 .*#2 \(2\.000, 0\.000, 1\.000\) m"):
        require_reachable("left", plant, "tool_tip", path, start_pose.rotation(), Q_START)
    require_reachable("left", plant, "tool_tip", path[:2], start_pose.rotation(), Q_START)


def test_solve_tool_ik_keeps_the_joint_margin_and_reaches_the_pose():
    plant = _iiwa_with_pad()
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, Q_START)
    tool = plant.GetFrameByName("tool_tip")
    start_pose = tool.CalcPoseInWorld(plant_context)
    target = start_pose.translation() + [0.05, -0.03, -0.08]
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    for margin in (0.0, 0.3):
        q = solve_tool_ik(plant, "tool_tip", target, start_pose.rotation(), Q_START,
                          position_tolerance=1e-6, orientation_tolerance=1e-5,
                          joint_margin=margin)
        assert q is not None
        assert np.all(q >= lower + margin - 1e-9) and np.all(q <= upper - margin + 1e-9)
        plant.SetPositions(plant_context, q)
        pose = tool.CalcPoseInWorld(plant_context)
        assert np.max(np.abs(pose.translation() - target)) < 2e-6
        assert pose.rotation().InvertAndCompose(start_pose.rotation()).ToAngleAxis().angle() < 2e-5
    with pytest.raises(ValueError, match="joint_margin"):
        solve_tool_ik(plant, "tool_tip", target, start_pose.rotation(), Q_START, joint_margin=-0.1)
    with pytest.raises(ValueError, match="joint_margin 3.0 rad leaves no room"):
        solve_tool_ik(plant, "tool_tip", target, start_pose.rotation(), Q_START, joint_margin=3.0)


def test_add_differential_ik_checks_its_arguments():
    plant = _iiwa_with_pad()
    builder = DiagramBuilder()
    with pytest.raises(ValueError, match="q_nominal"):
        add_differential_ik(builder, plant, "tool_tip", 0.001, np.zeros(6))
    with pytest.raises(ValueError, match="velocity_limit_scale"):
        add_differential_ik(builder, plant, "tool_tip", 0.001, Q_START, velocity_limit_scale=2)
    unfinalized = MultibodyPlant(0.0)
    with pytest.raises(ValueError, match="finalized"):
        add_differential_ik(builder, unfinalized, "tool_tip", 0.001, Q_START)
