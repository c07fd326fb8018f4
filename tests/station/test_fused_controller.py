"""The fused controller (the whole sample in one system) computes what the Diagram form does."""

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from coupled_dmp.station.loop.arm_controller import ArmController
from coupled_dmp.station.loop.control_loop import (
    add_command_filter,
    add_command_ramp,
    build_diagram,
)
from coupled_dmp.station.loop.controllers import build_controller
from coupled_dmp.station.loop.fused_controller import FusedArmController
from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.scenario import apply_overrides, load_scenario

#: contact-short faster (1.5 s), with sensor noise (the tare's noise gain), the coupling at the
#: velocity-acceleration level (the previous C), a desired force over time (F_d steps once in
#: contact) and the tool-inertia compensation.
CONTACT = ("{sensor: {force_noise_std_n: 0.5}, task: {settle_time_s: 0.2, arms: {left: {"
           "motion: {duration_s: 1.5},"
           " coupling: {level: velocity_acceleration, c: 0.004, c2: 0.0005,"
           " desired_force: {variable: time, interpolation: previous, breaks: [0.0, 1.3],"
           " values_n: [[0, 0, 0], [0, 0, 1.0]]}},"
           " ilc: {compensate_tool_inertia: true, noise_gain: true}}}}}")
#: bimanual-spring-short faster (1 s), the spring on x alone, the left arm also avoiding an
#: obstacle by its nearest geometry and coupled along z to a desired force it never meets (free
#: air: the error is -F_d) as a second coupling with its own ILC.
SPRING = ("{obstacles: {ball: {shape: sphere, position_m: [0.68, 0.5, 1.25], radius_m: 0.02}},"
          " task: {settle_time_s: 0.1, arms: {"
          "left: {motion: {duration_s: 1.0}, coupling: {coupled_axes: [true, false, false]},"
          " obstacle_avoidance: {enabled: true},"
          " second_coupling: {mode: environment, coupled_axes: [false, false, true],"
          " c: 0.002, level: velocity, stiffness_n_per_m: 1000,"
          " desired_force: {values_n: [[0.0, 0.0, 0.5]]}},"
          " second_ilc: {enabled: true}},"
          " right: {motion: {duration_s: 1.0}, coupling: {coupled_axes: [true, false, false]}}}}}")


def _epochs(scenario, form: str, epochs: int = 2):
    """Each epoch's logs of ``scenario`` with its controllers in ``form``, learning between;
    the commands through the same moving average in both forms."""
    scenario = apply_overrides(scenario, f"controller_form: {form}", form)
    diagram, parts = build_diagram(scenario, ramp_commands=False)
    kind = FusedArmController if form == "fused" else ArmController
    assert all(isinstance(arm.controller, kind) for arm in parts.arms.values())
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    logs = []
    for epoch in range(epochs):
        parts.start_epoch(context, sensor_seed=epoch)
        simulator.Initialize()
        simulator.AdvanceTo(parts.epoch_duration_s)
        logs.append(parts.read_logs(context))
        for arm in parts.arms.values():
            for ilc in arm.learning_systems():
                ilc.end_epoch(ilc.GetMyMutableContextFromRoot(context))
    memories = {key: memory.weights_.copy() for arm in parts.arms.values()
                for key, memory in arm.memories().items()}
    return logs, memories


@pytest.mark.parametrize("name, overrides", [("contact-short", CONTACT),
                                             ("bimanual-spring-short", SPRING)])
def test_both_forms_run_the_same_epochs(name, overrides):
    scenario = load_scenario(name, overrides_text=overrides)
    fused, fused_memories = _epochs(scenario, "fused")
    diagram, diagram_memories = _epochs(scenario, "diagram")
    assert fused_memories.keys() == diagram_memories.keys()
    if name == "bimanual-spring-short":
        assert "left_second" in fused_memories
    for key, weights in diagram_memories.items():
        assert np.any(weights), key  # the epochs learned something
        # The same operations, on floats in one form and partly in numpy in the other: equal
        # to round-off, at the scale of each signal (a stiff contact turns a round-off in the
        # position into 1e-11 N).
        np.testing.assert_allclose(fused_memories[key], weights, rtol=0,
                                   atol=1e-9 * np.max(np.abs(weights)))
    for (times, signals), (fused_times, fused_signals) in zip(diagram, fused):
        np.testing.assert_array_equal(fused_times, times)
        for arm, arm_signals in signals.items():
            for signal, values in arm_signals.items():
                np.testing.assert_allclose(fused_signals[arm][signal], values, rtol=0,
                                           atol=1e-9 * max(1.0, np.max(np.abs(values))),
                                           err_msg=f"{arm}.{signal}")
    # What the overrides were for happened: the touch, the avoidance's steering.
    _, last = fused[-1]
    if name == "contact-short":
        assert np.max(np.abs(last["left"]["true_force"][:, 2])) > 1.0
    else:
        assert np.max(np.abs(last["left"]["acceleration_coupling"][:, 1])) > 1e-3


def test_auto_picks_the_fused_form_where_it_runs_the_task():
    _, parts = build_diagram(load_scenario("contact-short"))
    assert isinstance(parts.arms["left"].controller, FusedArmController)
    _, parts = build_diagram(load_scenario("wipe-table", overrides_text=(
        "{task: {arms: {left: {motion: {periodic: {periods: 2}}}}}}")))
    assert isinstance(parts.arms["left"].controller, ArmController)


def test_the_fused_form_refuses_what_it_does_not_run_by_the_field():
    scenario = load_scenario("wipe-table", overrides_text="controller_form: fused")
    with pytest.raises(ValueError, match=r"task\.arms\.left\.motion\.periodic: controller_form "
                                         r"'fused' does not run a periodic motion"):
        build_diagram(scenario)
    with pytest.raises(ValueError, match=r"controller_form must be one of .*got 'compiled'"):
        load_scenario("contact-short", overrides_text="controller_form: compiled")


def test_the_ramped_command_is_the_moving_average_at_the_plants_steps():
    # The fused controller alone (its inputs fixed), its command through both smoothings, logged
    # at every plant step (each log sample is the value the plant's update at that step reads).
    scenario = load_scenario("contact-short")
    plan = plan_task(scenario)["left"]
    period = 1.0 / scenario.controller_rate_hz
    plant_step = scenario.plant_config.time_step
    builder = DiagramBuilder()
    controller = builder.AddSystem(build_controller(scenario, plan))
    assert isinstance(controller, FusedArmController)
    moving_average = add_command_filter(builder, controller.GetOutputPort("position"),
                                        round(period / plant_step), plant_step, "filter")
    ramp = add_command_ramp(builder, controller.GetOutputPort("position_rate"), "ramp")
    logs = []
    for port in (moving_average.output, ramp.output):
        logs.append(builder.AddSystem(VectorLogSink(7, plant_step)))
        builder.Connect(port, logs[-1].get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    controller_context = controller.GetMyMutableContextFromRoot(context)
    controller.GetInputPort("position_measured").FixValue(controller_context, plan.q0)
    controller.GetInputPort("wrench").FixValue(controller_context, np.zeros(6))
    controller.start_epoch(context, plan.q0)
    moving_average.set_initial_value(context, plan.q0)
    ramp.set_initial_value(context, plan.q0)
    simulator.Initialize()
    simulator.AdvanceTo(1.0)
    averaged, ramped = (log.GetLog(log.GetMyContextFromRoot(context)).data() for log in logs)
    assert np.max(np.abs(averaged - plan.q0[:, None])) > 1e-3  # the command moved
    np.testing.assert_allclose(ramped, averaged, rtol=0, atol=1e-12)
