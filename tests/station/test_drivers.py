"""The arms' joint servos are Drake's SimIiwaDriver, set by the scenario's model_drivers."""

import numpy as np
import pytest
from pydrake.manipulation import IiwaDriver, SimIiwaDriver

from coupled_dmp.station.scenario import load_scenario
from coupled_dmp.station.scenario.drivers import (
    DRAKE_DEFAULT_LCM_URL,
    DRIVER_DEFAULT_KP,
    IIWA14_TORQUE_LIMITS_NM,
    driver_gains,
    position_driver,
    scenario_lcm_url,
)
from coupled_dmp.station.world.station import (
    DRIVER_OUTPUTS,
    make_controller_plant,
    make_station,
    set_initial_state,
)


def _measured_gains(driver: IiwaDriver, scenario_name: str = "contact-short"):
    """(kp, ki, kd) the driver applies, from finite differences of its actuation about the
    scenario's initial joints at rest: actuation = M(q) (kp (q_d - q) + ki integral(q_d - q)
    - kd v) + bias(q, v), with q held so that only the servo's terms change."""
    scenario = load_scenario(scenario_name)
    controller_plant = make_controller_plant("left", scenario.arms["left"])
    system = SimIiwaDriver(driver, controller_plant)
    context = system.CreateDefaultContext()
    q0 = np.asarray(scenario.arms["left"].initial_positions_rad)
    plant_context = controller_plant.CreateDefaultContext()
    controller_plant.SetPositions(plant_context, q0)
    mass_matrix = controller_plant.CalcMassMatrix(plant_context)
    interpolator = system.GetSubsystemByName("velocity_interpolator")
    controller = system.GetSubsystemByName("inverse_dynamics_controller")
    system.GetInputPort("generalized_contact_forces").FixValue(context, np.zeros(7))

    def acceleration(dq_d=np.zeros(7), v=np.zeros(7), integral=np.zeros(7)):
        # The desired position q0 + dq_d at rest (the interpolator started there).
        system.GetInputPort("position").FixValue(context, q0 + dq_d)
        interpolator.set_initial_position(interpolator.GetMyMutableContextFromRoot(context),
                                          q0 + dq_d)
        system.GetInputPort("state").FixValue(context, np.concatenate([q0, v]))
        controller.GetMyMutableContextFromRoot(
            context).get_mutable_continuous_state_vector().SetFromVector(integral)
        return np.linalg.solve(mass_matrix, system.GetOutputPort("actuation").Eval(context))

    step = 1e-6
    base = acceleration()
    gains = np.zeros((3, 7))
    for joint in range(7):
        e = np.zeros(7)
        e[joint] = step
        gains[0, joint] = (acceleration(dq_d=e) - base)[joint] / step
        gains[1, joint] = (acceleration(integral=e) - base)[joint] / step
        gains[2, joint] = -(acceleration(v=e) - base)[joint] / step
    return gains


@pytest.mark.parametrize("kp", [np.full(7, 400.0), np.array([900, 700, 500, 400, 300, 200, 100.0]),
                                None])
def test_driver_gains_are_what_sim_iiwa_driver_applies(kp):
    driver = IiwaDriver(control_mode="position_only", desired_kp_gains=kp,
                        lcm_status_period=1e-3)
    measured = _measured_gains(driver)
    expected = np.vstack(driver_gains(driver))
    # Linear in q_d and the integral; the velocity terms are quadratic in v about 0.
    np.testing.assert_allclose(measured, expected, rtol=1e-6, atol=1e-6)
    if kp is None:
        np.testing.assert_allclose(expected[0], DRIVER_DEFAULT_KP)


def test_each_arm_is_a_sim_iiwa_driver_with_its_ports_under_the_arm_name():
    scenario = load_scenario("hold-bar")
    station = make_station(scenario)
    for arm_name in ("left", "right"):
        assert isinstance(station.GetSubsystemByName(f"{arm_name}.driver"), SimIiwaDriver)
        assert station.GetInputPort(f"{arm_name}.position").size() == 7
        for port_name in DRIVER_OUTPUTS:
            size = 14 if port_name == "state_estimated" else 7
            assert station.GetOutputPort(f"{arm_name}.{port_name}").size() == size


def test_the_station_arm_holds_its_start_and_limits_its_torques():
    scenario = load_scenario("free-air")
    station = make_station(scenario)
    context = station.CreateDefaultContext()
    set_initial_state(station, context, scenario)
    q0 = np.asarray(scenario.arms["left"].initial_positions_rad)
    station.GetInputPort("right.position").FixValue(context, q0)
    station.GetInputPort("left.position").FixValue(context, q0)
    np.testing.assert_allclose(station.GetOutputPort("left.position_commanded").Eval(context), q0)
    np.testing.assert_allclose(station.GetOutputPort("left.position_measured").Eval(context), q0)
    # A command 1 rad off on every joint asks for more torque than the motors give: the driver
    # limits it to the iiwa 14's ratings.
    station.GetInputPort("left.position").FixValue(context, q0 + 1.0)
    arm = station.GetSubsystemByName("left.driver")
    interpolator = arm.GetSubsystemByName("velocity_interpolator")
    interpolator.set_initial_position(interpolator.GetMyMutableContextFromRoot(context), q0 + 1.0)
    torque = station.GetOutputPort("left.torque_commanded").Eval(context)
    np.testing.assert_allclose(np.abs(torque), IIWA14_TORQUE_LIMITS_NM)
    np.testing.assert_allclose(station.GetOutputPort("left.torque_measured").Eval(context), torque)


def test_a_hardware_sim_style_driver_entry_loads(tmp_path):
    scenarios = tmp_path / "mine.yaml"
    scenarios.write_text(
        "mine:\n"
        "  arms: {left: {initial_positions_rad: [0, 0.6, 0, -1.4, 0, 1.1, 0]}}\n"
        "  lcm_buses: {arms: {lcm_url: 'udpm://239.255.76.67:7690?ttl=0'}}\n"
        "  model_drivers:\n"
        "    left: !IiwaDriver {control_mode: position_only, lcm_bus: arms,\n"
        "                       lcm_status_period: 0.001}\n")
    scenario = load_scenario("mine", filename=scenarios)
    driver = scenario.model_drivers["left"]
    assert driver.lcm_bus == "arms" and driver.desired_kp_gains is None
    assert scenario.lcm_buses["arms"].lcm_url == "udpm://239.255.76.67:7690?ttl=0"
    np.testing.assert_allclose(driver_gains(driver)[0], DRIVER_DEFAULT_KP)
    make_station(scenario)


def test_an_arm_without_a_driver_is_refused_naming_the_entry(tmp_path):
    scenarios = tmp_path / "mine.yaml"
    scenarios.write_text("mine:\n  arms: {left: {}}\n")
    with pytest.raises(ValueError, match=r"scenario 'mine': model_drivers\.left must be the "
                                         r"arm's driver \(e\.g\. !IiwaDriver"):
        load_scenario("mine", filename=scenarios)


def test_position_driver_broadcasts_one_gain():
    driver = position_driver(250.0, 1e-3)
    assert driver.control_mode == "position_only" and driver.lcm_status_period == 1e-3
    np.testing.assert_allclose(driver_gains(driver)[2], np.full(7, 2.0 * np.sqrt(250.0)))


def test_the_lcm_url_is_the_bus_every_driver_names():
    scenario = load_scenario("bimanual-spring-short")
    assert scenario_lcm_url(scenario) == DRAKE_DEFAULT_LCM_URL
    both = load_scenario("bimanual-spring-short", overrides_text=(
        "{lcm_buses: {arms: {lcm_url: 'udpm://239.255.76.67:7691?ttl=0'}}, "
        "model_drivers: {left: {lcm_bus: arms}, right: {lcm_bus: arms}}}"))
    assert scenario_lcm_url(both) == "udpm://239.255.76.67:7691?ttl=0"
    split = load_scenario("bimanual-spring-short", overrides_text=(
        "{lcm_buses: {arms: {lcm_url: 'memq://'}}, model_drivers: {left: {lcm_bus: arms}}}"))
    with pytest.raises(ValueError, match=r"model_drivers\.<arm>\.lcm_bus must name one bus for "
                                         r"every arm .*'left': 'arms', 'right': 'default'"):
        scenario_lcm_url(split)
    with pytest.raises(ValueError, match=r"lcm_buses\.arms\.lcm_url must be an LCM URL starting "
                                         r"with one of .*'tcp://robot'"):
        load_scenario("contact-short", overrides_text="lcm_buses: {arms: {lcm_url: 'tcp://robot'}}")
