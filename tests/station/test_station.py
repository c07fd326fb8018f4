"""Tests of the Drake station: scenarios, ports, holding, pressing, the held bar, the sensors.

Headless and short: every simulation covers at most 2 s of simulated time.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from box_press import fit_stiffness, press_box
from pydrake.common.yaml import yaml_dump_typed
from pydrake.math import RigidTransform
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.scenario import (
    SCENARIOS_FILE,
    Scenario,
    ScenarioKeyDeprecationWarning,
    apply_overrides,
    load_scenario,
    scenario_names,
)
from coupled_dmp.station.scenario.schema import ilc_lead_samples
from coupled_dmp.station.world.kinematics import solve_tool_ik
from coupled_dmp.station.world.station import (
    make_station,
    make_station_parts,
    set_initial_state,
)


def _simulator(scenario: Scenario, positions: dict[str, np.ndarray] | None = None):
    """Station, simulator and parts with each arm's command fixed at its initial positions."""
    parts = make_station_parts(scenario)
    station = parts.diagram
    simulator = Simulator(station)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    for arm_name, arm in scenario.arms.items():
        command = arm.initial_positions_rad if positions is None else positions[arm_name]
        station.GetInputPort(f"{arm_name}.position").FixValue(context, command)
    set_initial_state(station, context, scenario)
    simulator.Initialize()
    return station, simulator, parts


def _tool_position(station, context, arm_name: str) -> np.ndarray:
    return station.GetOutputPort(f"{arm_name}.tool_pose").Eval(context).translation().copy()


# ------------------------------------------------------------------------------------------------
# Scenarios.


def test_named_scenarios_are_listed():
    assert {"free-air", "press-box", "hold-bar", "squeeze-box"} <= set(scenario_names())


def test_scenario_defaults_follow_the_notes():
    scenario = load_scenario("free-air")
    assert scenario.plant_config.time_step == 1e-3
    assert scenario.plant_config.discrete_contact_approximation == "sap"
    assert scenario.plant_config.contact_model == "hydroelastic_with_fallback"
    assert scenario.simulator_config.integration_scheme == "explicit_euler"
    assert set(scenario.arms) == {"left", "right"}


def test_overrides_merge_maps_and_leave_the_base_unchanged():
    base = load_scenario("free-air")
    before = yaml_dump_typed(base)
    changed = apply_overrides(base, "model_drivers: {left: {desired_kp_gains: "
                                    "[300, 300, 300, 300, 300, 300, 300]}}\n"
                                    "arms: {left: {tool: ball}}")
    assert list(changed.model_drivers["left"].desired_kp_gains) == [300.0] * 7
    # The rest of the entry is kept; the other arm's driver is left alone.
    assert changed.model_drivers["left"].control_mode == "position_only"
    assert changed.model_drivers["left"].lcm_status_period == 1e-3
    assert list(changed.model_drivers["right"].desired_kp_gains) == [400.0] * 7
    assert changed.arms["left"].tool == "ball"
    assert changed.arms["left"].pedestal_width_m == base.arms["left"].pedestal_width_m
    assert yaml_dump_typed(base) == before


def test_load_scenario_applies_override_text_and_file(tmp_path):
    overrides = tmp_path / "overrides.yaml"
    overrides.write_text("sensor: {seed: 7, sample_rate_hz: 100}\n")
    scenario = load_scenario("free-air", overrides_file=overrides,
                             overrides_text="sensor: {seed: 9}")
    assert scenario.sensor.seed == 9
    assert scenario.sensor.sample_rate_hz == 100.0


def test_make_station_does_not_mutate_the_scenario():
    scenario = load_scenario("hold-bar")
    before = yaml_dump_typed(scenario)
    make_station(scenario)
    assert yaml_dump_typed(scenario) == before


def test_unknown_scenario_name_lists_the_known_ones():
    with pytest.raises(KeyError, match=r"unknown scenario 'no-such'.*free-air.*hold-bar"):
        load_scenario("no-such")


@pytest.mark.parametrize("overrides, error, pattern", [
    ("arms: {left: {kpp: 3}}", KeyError, r"free-air \(overrides\)\.arms\.left\.kpp: unknown key"),
    ("plant_config: {time_stepp: 0.001}", KeyError, r"plant_config\.time_stepp: unknown key"),
    ("sensorr: {}", KeyError, r"free-air \(overrides\)\.sensorr: unknown key"),
    ("arms: {left: {kp: 300}}", KeyError,
     r"arms\.left\.kp: unknown key .*model_drivers\.<arm>\.desired_kp_gains"),
    ("model_drivers: {left: {desired_kp_gains: fast}}", ValueError,
     r"model_drivers\.left\.desired_kp_gains: expected ndarray or NoneType, got 'fast'"),
    ("model_drivers: {left: {desired_kp_gains: [400, 400, -1, 400, 400, 400, 400]}}", ValueError,
     r"model_drivers\.left\.desired_kp_gains must be 7 finite values > 0, got \[400"),
    ("model_drivers: {left: {desired_kp_gains: [400, 400]}}", ValueError,
     r"model_drivers\.left\.desired_kp_gains must be 7"),
    ("model_drivers: {left: {control_mode: position_and_torque}}", ValueError,
     r"model_drivers\.left\.control_mode \(the controllers command positions only\) must be "
     r"one of 'position_only', got 'position_and_torque'"),
    ("model_drivers: {left: {lcm_status_period: 0.005}}", ValueError,
     r"model_drivers\.left\.lcm_status_period must be plant_config\.time_step .*got 0\.005"),
    ("model_drivers: {left: {lcm_bus: arms}}", ValueError,
     r"model_drivers\.left\.lcm_bus \(a bus of lcm_buses, or the default\) must be one of "
     r"'default', got 'arms'"),
    ("model_drivers: {left: {hand_model_name: wsg}}", ValueError,
     r"model_drivers\.left\.hand_model_name .* must be one of '', 'left_tool', got 'wsg'"),
    ("model_drivers: {centre: {}}", ValueError,
     r"model_drivers\.centre \(an arm of arms\) must be one of 'left', 'right'"),
    ("model_drivers: {left: !ZeroForceDriver {}}", ValueError,
     r"model_drivers\.left must be an !IiwaDriver .*got 'ZeroForceDriver'"),
    ("model_drivers: {left: {kpp: 3}}", KeyError, r"model_drivers\.left\.kpp: unknown key"),
    ("lcm_buses: {arms: {lcm_urll: memq://}}", KeyError, r"lcm_buses\.arms\.lcm_urll: unknown"),
    ("arms: {left: {base: {xyz_m: [0, a, 1]}}}", ValueError,
     r"arms\.left\.base\.xyz_m\[1\]: expected a number"),
    ("sensor: {seed: 1.5}", ValueError, r"sensor\.seed: expected an integer"),
    ("arms: {left: {tool: hammer}}", ValueError, r"arms\.left\.tool must be one of .*'hammer'"),
    ("arms: {left: {initial_positions_rad: [0, 0, 0]}}", ValueError,
     r"arms\.left\.initial_positions_rad must have shape \(7\), got shape \(3,\): \[0\.0"),
    ("arms: {middle: {}}", ValueError, r"arms\.middle \(arm name\) must be one of 'left', 'right'"),
    ("table: {size_xyz_m: [1, -1, 0.05]}", ValueError,
     r"table\.size_xyz_m must have every entry > 0, got \[1\.0, -1\.0, 0\.05\]"),
    ("boxes: {crate: {mass_kg: 0}}", ValueError,
     r"boxes\.crate\.mass_kg must be > 0, got 0\.0"),
    ("obstacles: {ball: {shape: cone}}", ValueError, r"obstacles\.ball\.shape must be one of"),
    ("sensor: {force_noise_std_n: -0.1}", ValueError, r"sensor\.force_noise_std_n must be"),
    ("sensor: {sample_rate_hz: 5000}", ValueError, r"sensor\.sample_rate_hz must be <= the plant"),
    ("simulator_config: {integration_scheme: leapfrog}", ValueError,
     r"simulator_config\.integration_scheme must be one of"),
    ("plant_config: {time_step: 0}", ValueError, r"plant_config\.time_step .*must be > 0, got 0"),
    # Checked here once; the Drake systems built from the scenario trust these values.
    ("controller_rate_hz: 0", ValueError, r"controller_rate_hz must be > 0, got 0\.0"),
    ("controller_rate_hz: .nan", ValueError, r"controller_rate_hz must be finite, got nan"),
])
def test_bad_scenarios_raise_errors_naming_the_key(overrides, error, pattern):
    with pytest.raises(error, match=pattern):
        load_scenario("free-air", overrides_text=overrides)


def test_a_weld_constraint_needs_sap():
    with pytest.raises(ValueError, match=r"discrete_contact_approximation must be 'sap'"):
        load_scenario("hold-bar", overrides_text="plant_config: {discrete_contact_approximation: "
                                                 "lagged}")


def test_holding_needs_a_grip_and_a_known_object():
    with pytest.raises(ValueError, match=r"arms\.left\.tool must be 'grip' to hold"):
        load_scenario("hold-bar", overrides_text="arms: {left: {tool: pad}}")
    with pytest.raises(ValueError, match=r"arms\.left\.hold\.object_name must be one of 'bar'"):
        load_scenario("hold-bar", overrides_text="arms: {left: {hold: {object_name: rod}}}")


@pytest.mark.parametrize("overrides, pattern", [
    # The coupling's values, checked here only (not again by CouplingSystem or the ILC system).
    ("task: {arms: {left: {coupling: {c: -1}}}}",
     r"task\.arms\.left\.coupling\.c must be > 0, got -1\.0"),
    ("task: {arms: {left: {coupling: {leader_follower: 1.5}}}}",
     r"task\.arms\.left\.coupling\.leader_follower must lie in \[0, 1\], got 1\.5"),
    ("task: {arms: {left: {coupling: {coupled_axes: [1, 0, 1]}}}}",
     r"task\.arms\.left\.coupling\.coupled_axes\[0\]: expected true or false, got 1"),
    # The ILC's lead in seconds: refused negative or NaN, naming the key.
    ("task: {arms: {left: {ilc: {lead_s: -0.01}}}}",
     r"task\.arms\.left\.ilc\.lead_s must be >= 0, got -0\.01"),
    ("task: {arms: {left: {ilc: {lead_s: .nan}}}}",
     r"task\.arms\.left\.ilc\.lead_s must be finite, got nan"),
    ("task: {arms: {left: {ilc: {lead_s: 0.015, update: derivative}}}}",
     r"task\.arms\.left\.ilc\.lead_s must be at most one sample .*'derivative'.*got 0\.015"),
    # Both the new key and the deprecated one in one mapping.
    ("task: {arms: {left: {ilc: {lead_s: 0.03, lead_samples: 6}}}}",
     r"task\.arms\.left\.ilc\.lead_s and task\.arms\.left\.ilc\.lead_samples are both "
     r"given"),
])
def test_bad_task_values_are_refused_at_load_naming_the_key(overrides, pattern):
    with pytest.raises(ValueError, match=pattern):
        load_scenario("contact-short", overrides_text=overrides)


@pytest.mark.parametrize("rate_hz, lead_s, samples", [
    (200.0, 0.03, 6),  # contact-force
    (1000.0, 0.03, 30),
    (30.0, 0.03, 1),  # 0.9 samples rounds to 1
    (30.0, 0.05, 2),  # 1.5 samples rounds to the even 2
    (200.0, 0.0, 1),  # no lead: the next sample
])
def test_the_lead_in_seconds_is_a_number_of_controller_samples(rate_hz, lead_s, samples):
    ilc = f"{{lead_s: {lead_s}, q_filter_hz: 10}}"  # a Q filter below every rate's Nyquist
    scenario = load_scenario("contact-force", overrides_text=(
        f"{{controller_rate_hz: {rate_hz}, task: {{arms: {{left: {{ilc: {ilc}}}}}}}}}"))
    assert ilc_lead_samples(scenario.task.arms["left"].ilc, scenario.controller_rate_hz) == samples


def test_contact_force_keeps_its_lead_of_30_ms_at_other_rates():
    scenario = load_scenario("contact-force")
    assert scenario.task.arms["left"].ilc.lead_s == pytest.approx(0.03)
    assert ilc_lead_samples(scenario.task.arms["left"].ilc, scenario.controller_rate_hz) == 6
    faster = apply_overrides(scenario, "controller_rate_hz: 1000")
    assert ilc_lead_samples(faster.task.arms["left"].ilc, faster.controller_rate_hz) == 30


def test_an_old_lead_in_samples_loads_with_a_deprecation_warning():
    message = (r"scenario 'contact-short': task\.arms\.left\.ilc\.lead_samples: 6 is deprecated; "
               r"it is read as lead_s: 0\.03 at controller_rate_hz 200; write lead_s instead")
    with pytest.warns(ScenarioKeyDeprecationWarning, match=message):
        scenario = load_scenario("contact-short",
                                 overrides_text="task: {arms: {left: {ilc: {lead_samples: 6}}}}")
    ilc = scenario.task.arms["left"].ilc
    assert ilc.lead_samples is None
    assert ilc.lead_s == pytest.approx(0.03)
    # An old lead given over a scenario that states lead_s replaces it (one key per mapping).
    with pytest.warns(ScenarioKeyDeprecationWarning, match=r"lead_samples: 3 .* lead_s: 0\.003 at "
                                                           r"controller_rate_hz 1000"):
        scenario = load_scenario("contact-force", overrides_text=(
            "{controller_rate_hz: 1000, task: {arms: {left: {ilc: {lead_samples: 3}}}}}"))
    assert ilc_lead_samples(scenario.task.arms["left"].ilc, scenario.controller_rate_hz) == 3
    with pytest.raises(ValueError, match=r"task\.arms\.left\.ilc\.lead_samples must be >= 1, "
                                         r"got 0"):
        load_scenario("contact-short", overrides_text="task: {arms: {left: {ilc: "
                                                      "{lead_samples: 0}}}}")
    # The scenario's own file holds no deprecated key.
    assert "lead_samples" not in SCENARIOS_FILE.read_text()


# ------------------------------------------------------------------------------------------------
# Ports and building.


def test_ports_exist_with_their_sizes():
    station = make_station(load_scenario("hold-bar"))
    assert station.get_name() == "station"
    for arm_name in ("left", "right"):
        assert station.GetInputPort(f"{arm_name}.position").size() == 7
        assert station.GetOutputPort(f"{arm_name}.state").size() == 14
        assert station.GetOutputPort(f"{arm_name}.wrench").size() == 12
        assert station.GetOutputPort(f"{arm_name}.torque_commanded").size() == 7
        context = station.CreateDefaultContext()
        assert isinstance(station.GetOutputPort(f"{arm_name}.tool_pose").Eval(context),
                          RigidTransform)
    for name in ("contact_results", "body_poses", "reaction_forces", "query_object"):
        assert station.HasOutputPort(name)
    assert not station.HasOutputPort("bar.state")  # welded to the left grip by a joint
    squeeze = make_station(load_scenario("squeeze-box"))
    assert squeeze.GetOutputPort("box.state").size() == 13


def test_the_arms_ports_carry_the_iiwa_drivers_names_and_values():
    # Pressing the left pad into the box: measured, commanded and external torques as a driver
    # would report them.
    scenario = load_scenario("press-box")
    plan = plan_task(load_scenario("contact-short"), "contact-short",
                     check_reachability=False)["left"]
    target = plan.start_m.copy()
    target[2] = 1.08 - 0.005  # 5 mm below the box's top face
    q_press = solve_tool_ik(plan.controller_plant, plan.tool_frame, target, plan.orientation,
                            plan.q0)
    station, simulator, _ = _simulator(scenario, {"left": q_press})
    simulator.AdvanceTo(2.0)
    context = simulator.get_context()
    state = station.GetOutputPort("left.state").Eval(context)
    np.testing.assert_array_equal(station.GetOutputPort("left.state_estimated").Eval(context),
                                  state)
    np.testing.assert_array_equal(station.GetOutputPort("left.position_measured").Eval(context),
                                  state[:7])
    np.testing.assert_array_equal(station.GetOutputPort("left.velocity_estimated").Eval(context),
                                  state[7:])
    np.testing.assert_allclose(station.GetOutputPort("left.position_commanded").Eval(context),
                               q_press, atol=1e-12)
    external = station.GetOutputPort("left.torque_external").Eval(context)
    assert external.shape == (7,) and np.abs(external).max() > 1.0  # the box pushes back


@pytest.mark.parametrize("name", scenario_names())
def test_every_named_scenario_builds_and_simulates(name):
    scenario = load_scenario(name)
    station, simulator, _ = _simulator(scenario)
    context = simulator.get_context()
    start = {arm_name: _tool_position(station, context, arm_name) for arm_name in scenario.arms}
    simulator.AdvanceTo(0.1)
    for arm_name in scenario.arms:
        state = station.GetOutputPort(f"{arm_name}.state").Eval(context)
        assert np.all(np.isfinite(state))
        assert np.linalg.norm(_tool_position(station, context, arm_name) - start[arm_name]) < 3e-3
        assert np.all(np.isfinite(station.GetOutputPort(f"{arm_name}.wrench").Eval(context)))


def test_ball_tools_obstacles_and_a_free_bar_build_and_simulate():
    scenario = load_scenario("free-air", overrides_text=(
        "arms: {left: {tool: ball}, right: {tool: ball}}\n"
        "obstacles: {leader_obstacle: {shape: sphere, position_m: [0.7, 0.45, 1.0],"
        " radius_m: 0.05}, follower_obstacle: {shape: box, position_m: [0.75, -0.4, 0.9],"
        " size_xyz_m: [0.1, 0.1, 0.1]}}\n"
        "bars: {rod: {pose: {xyz_m: [1.5, 0.0, 0.5]}}}"))
    station, simulator, parts = _simulator(scenario)
    assert set(parts.free_bodies) == {"rod"}
    simulator.AdvanceTo(0.05)
    assert station.GetOutputPort("rod.state").Eval(simulator.get_context())[6] < 0.5  # falls


def test_initial_state_puts_the_tools_where_the_layout_says():
    scenario = load_scenario("press-box")
    station = make_station(scenario)
    context = station.CreateDefaultContext()
    set_initial_state(station, context, scenario)
    X_WT = station.GetOutputPort("left.tool_pose").Eval(context)
    np.testing.assert_allclose(X_WT.translation(), [0.6, 0.4, 1.35], atol=1e-5)
    np.testing.assert_allclose(X_WT.rotation().matrix()[:, 2], [0.0, 0.0, -1.0], atol=1e-4)


# ------------------------------------------------------------------------------------------------
# Physics.


def test_both_arms_hold_their_configuration_under_gravity():
    scenario = load_scenario("free-air")
    station, simulator, parts = _simulator(scenario)
    context = simulator.get_context()
    start = {arm_name: _tool_position(station, context, arm_name) for arm_name in scenario.arms}
    simulator.AdvanceTo(2.0)
    for arm_name in scenario.arms:
        drift = np.linalg.norm(_tool_position(station, context, arm_name) - start[arm_name])
        assert drift < 1e-3, f"{arm_name} tool drifted {drift * 1e3:.3f} mm"
        # A raw sensor on a tool touching nothing reads the tool's weight: the pad's, whose
        # centre of mass lies on its axis through the tool tip, so no torque about it.
        wrench = station.GetOutputPort(f"{arm_name}.wrench").Eval(context)
        pad = parts.plant.GetBodyByName("tool_body", parts.plant.GetModelInstanceByName(
            f"{arm_name}_tool"))
        np.testing.assert_allclose(wrench[3:6], [0.0, 0.0, -9.81 * pad.default_mass()],
                                   atol=1e-3)
        assert np.max(np.abs(wrench[0:3])) < 1e-3


def test_hold_bar_both_wrists_carry_the_bar_and_read_the_force_along_it():
    # Sensors that read the environment's wrench alone (the grips' own weight not in it).
    scenario = load_scenario("hold-bar", overrides_text="sensor: {reads_tool_weight: false}")
    station, simulator, parts = _simulator(scenario)
    context = simulator.get_context()
    simulator.AdvanceTo(0.3)
    left = station.GetOutputPort("left.wrench").Eval(context)[3:6]
    right = station.GetOutputPort("right.wrench").Eval(context)[3:6]
    weight = scenario.bars["bar"].mass_kg * 9.81
    # Together the wrists carry the bar's weight, each about half of it.
    assert left[2] + right[2] == pytest.approx(-weight, rel=0.01)
    assert left[2] == pytest.approx(-weight / 2.0, rel=0.1)
    # Spreading the grips by 1 cm pulls on the bar: the two wrists read equal and opposite forces
    # along it (y), the left one pulled towards -y, the right one towards +y.
    from coupled_dmp.station.world.kinematics import R_WT_DOWN, solve_arm_ik

    positions = {}
    for arm_name, sign in (("left", 1.0), ("right", -1.0)):
        arm = scenario.arms[arm_name]
        positions[arm_name] = solve_arm_ik(arm_name, arm, RigidTransform(
            R_WT_DOWN, [0.6, sign * 0.405, 1.2]), q_nominal=np.asarray(arm.initial_positions_rad))
    station, simulator, _ = _simulator(scenario, positions)
    context = simulator.get_context()
    simulator.AdvanceTo(0.5)
    left = station.GetOutputPort("left.wrench").Eval(context)[3:6]
    right = station.GetOutputPort("right.wrench").Eval(context)[3:6]
    assert left[1] < -2.0 and right[1] > 2.0
    assert left[1] == pytest.approx(-right[1], rel=0.02)


def _documented_stiffness(repository: Path) -> float:
    """The box stiffness docs/station_layout.md states."""
    document = repository / "docs" / "station_layout.md"
    match = re.search(r"effective stiffness: ([0-9.e+]+) N/m", document.read_text())
    assert match, f"no 'effective stiffness: ... N/m' line in {document}"
    return float(match.group(1))


@pytest.fixture(scope="module")
def press_record():
    return press_box(load_scenario("press-box"))


def test_pressing_the_box_wrist_force_matches_the_contact_results(press_record):
    in_contact = press_record.contact_force_n > 2.0
    assert in_contact.sum() > 100
    assert press_record.wrist_force_n.max() > 35.0
    np.testing.assert_allclose(press_record.wrist_force_n[in_contact],
                               press_record.contact_force_n[in_contact], rtol=0.02)


def test_the_true_force_is_the_plants_contact_force_on_the_tool(press_record):
    # Newton on the tool body (the weld's reaction, the tool's weight and the acceleration of
    # its centre of mass) gives exactly the contact results' force on the tool: measured within
    # 1.2e-5 N over the whole press (up to 82 N), where the wrist sensor, which reads the tool's
    # inertia too, differs by up to 1.0 %.
    np.testing.assert_allclose(press_record.true_force_n, press_record.contact_force_n,
                               atol=1e-3)
    assert np.abs(press_record.true_force_n).max() > 50.0


def test_pressing_the_box_measures_the_documented_stiffness(press_record, repository):
    # The simulation is deterministic, so the fit repeats to round-off on one Drake build; 3 %
    # leaves room for other builds and solver versions (the IK start differs by ~1e-6 rad) while
    # still catching a changed box or pad modulus (a factor of 2 moves it by ~30 % or more).
    stiffness, _ = fit_stiffness(press_record)
    assert stiffness == pytest.approx(_documented_stiffness(repository), rel=0.03)


# ------------------------------------------------------------------------------------------------
# Sensors.


def _record_wrenches(overrides: str, duration_s: float = 0.3) -> np.ndarray:
    """The left wrist's readings at every plant step of the free-air station, its sensor reading
    the environment's wrench alone (zero here) plus what ``overrides`` add."""
    scenario = apply_overrides(load_scenario(
        "free-air", overrides_text="sensor: {reads_tool_weight: false}"), overrides)
    station, simulator, _ = _simulator(scenario)
    context = simulator.get_context()
    samples = []
    for step in range(1, int(round(duration_s / 1e-3)) + 1):
        simulator.AdvanceTo(step * 1e-3)
        samples.append(station.GetOutputPort("left.wrench").Eval(context).copy())
    return np.array(samples)


def test_sensor_noise_is_seeded_sampled_and_biased():
    noisy = ("sensor: {force_noise_std_n: 0.5, torque_noise_std_nm: 0.05, sample_rate_hz: 100,"
             " seed: 3, force_bias_n: [0, 0, 1.0]}")
    first = _record_wrenches(noisy)
    again = _record_wrenches(noisy)
    other = _record_wrenches(noisy.replace("seed: 3", "seed: 4"))
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first, other)
    # Sample and hold at 100 Hz: 30 distinct readings in 0.3 s, each held for 10 plant steps.
    changes = np.flatnonzero(np.any(np.diff(first, axis=0) != 0.0, axis=1))
    assert len(changes) == 29
    assert np.all(np.diff(changes) == 10)
    held = first[changes + 1]
    force_T, torque_T = held[:, 9:12], held[:, 6:9]
    assert force_T[:, 2].mean() == pytest.approx(1.0, abs=0.3)   # bias, tool frame
    assert force_T[:, :2].std() == pytest.approx(0.5, rel=0.3)
    assert torque_T.std() == pytest.approx(0.05, rel=0.3)
    # World and tool frame readings are the same wrench: equal norms.
    np.testing.assert_allclose(np.linalg.norm(held[:, 3:6], axis=1),
                               np.linalg.norm(force_T, axis=1), rtol=1e-9)


def test_a_raw_reading_is_the_environments_wrench_plus_the_tools_weight():
    # With the left pad tilted by 0.6 rad at joint 6 (its centre of mass on its axis but away from
    # the tool tip, so its weight has a moment about the tip), the reading with the tool's weight
    # less the one without it is the weight's wrench about the tool tip at the tool's
    # orientation, as the controllers take it out.
    from coupled_dmp.station.world.sensors import tool_weight_wrench

    q = list(load_scenario("free-air").arms["left"].initial_positions_rad)
    q[5] += 0.6
    readings = {}
    for reads in (True, False):
        scenario = load_scenario("free-air", overrides_text=(
            f"{{arms: {{left: {{initial_positions_rad: {q}}}}}, "
            f"sensor: {{reads_tool_weight: {str(reads).lower()}}}}}"))
        station, simulator, parts = _simulator(scenario)
        context = simulator.get_context()
        simulator.AdvanceTo(0.2)
        readings[reads] = station.GetOutputPort("left.wrench").Eval(context).copy()
    plant = parts.plant
    plant_context = plant.GetMyContextFromRoot(context)
    tool = plant.GetModelInstanceByName("left_tool")
    body = plant.GetBodyByName("tool_body", tool)
    tip = plant.GetFrameByName("tool_tip", tool)
    X_WT = tip.CalcPoseInWorld(plant_context)
    p_TC_T = tip.GetFixedPoseInBodyFrame().inverse() @ body.default_com()
    weight = tool_weight_wrench(body.default_mass(), p_TC_T, X_WT.rotation().matrix(),
                                plant.gravity_field().gravity_vector())
    assert np.linalg.norm(weight[:3]) > 0.01  # a moment about the tip
    np.testing.assert_allclose(readings[True][6:] - readings[False][6:], weight, atol=1e-9)
    R_WT = X_WT.rotation().matrix()
    np.testing.assert_allclose(readings[True][:6] - readings[False][:6],
                               np.concatenate([R_WT @ weight[:3], R_WT @ weight[3:]]), atol=1e-9)


def test_an_epoch_reset_repeats_the_run_exactly():
    scenario = apply_overrides(load_scenario("hold-bar"),
                               "sensor: {force_noise_std_n: 0.3, sample_rate_hz: 200, seed: 5}")
    station, simulator, _ = _simulator(scenario)
    context = simulator.get_mutable_context()
    runs = []
    for _ in range(2):
        readings = []
        for step in range(1, 101):
            simulator.AdvanceTo(step * 1e-3)
            readings.append(np.concatenate([
                station.GetOutputPort("left.wrench").Eval(context),
                station.GetOutputPort("right.state").Eval(context)]))
        runs.append(np.array(readings))
        context.SetTime(0.0)
        set_initial_state(station, context, scenario)
        simulator.Initialize()
    np.testing.assert_array_equal(runs[0], runs[1])


def test_sensor_at_every_step_is_deterministic_and_noise_free_by_default():
    clean = _record_wrenches("sensor: {sample_rate_hz: 0}", duration_s=0.05)
    assert np.max(np.abs(clean)) < 1e-3
    noisy = "sensor: {force_noise_std_n: 0.5, seed: 11}"
    first = _record_wrenches(noisy, duration_s=0.05)
    np.testing.assert_array_equal(first, _record_wrenches(noisy, duration_s=0.05))
    # A new reading at every 1 ms plant step.
    assert np.all(np.any(np.diff(first, axis=0) != 0.0, axis=1))


def test_sensor_reading_is_the_quasi_static_wrench_on_the_tool():
    # WristSensors folds the formula into two constant maps; check it against the formula itself,
    # written out in world (minus the arm's wrench and the weight, about Jc, moved to T).
    from pydrake.common.value import Value
    from pydrake.math import RollPitchYaw
    from pydrake.multibody.math import SpatialForce

    from coupled_dmp.station.world.sensors import WristSensors, WristSensorSpec

    rng = np.random.default_rng(2)

    def pose():
        return RigidTransform(RollPitchYaw(rng.uniform(-3, 3, 3)), rng.uniform(-0.2, 0.2, 3))

    spec = WristSensorSpec("left", 1, 2, pose(), pose(), rng.uniform(-0.05, 0.05, 3), 0.8)
    gravity = np.array([0.0, 0.0, -9.81])
    bias = np.array([0.1, -0.2, 0.3, 1.0, -2.0, 0.5])
    sensors = WristSensors([spec], gravity, 1e-3, force_bias_n=bias[3:], torque_bias_nm=bias[:3])
    context = sensors.CreateDefaultContext()
    for _ in range(20):
        poses = [pose() for _ in range(3)]
        forces = [SpatialForce(rng.normal(size=3), rng.normal(size=3) * 10) for _ in range(2)]
        sensors.GetInputPort("body_poses").FixValue(context, Value[list[RigidTransform]](poses))
        sensors.GetInputPort("reaction_forces").FixValue(
            context, Value[list[SpatialForce]](forces))
        X_WB = poses[spec.body_index]
        R_WB = X_WB.rotation().matrix()
        R_WJc = R_WB @ spec.X_BJc.rotation().matrix()
        R_WT = R_WB @ spec.X_BT.rotation().matrix()
        tau, f = forces[spec.joint_index].rotational(), forces[spec.joint_index].translational()
        weight = spec.mass_kg * gravity
        force_W = -(R_WJc @ f + weight)
        p_JcBcm_W = R_WB @ (spec.p_BoBcm_B - spec.X_BJc.translation())
        p_JcT_W = R_WB @ (spec.X_BT.translation() - spec.X_BJc.translation())
        torque_W = -(R_WJc @ tau + np.cross(p_JcBcm_W, weight)) - np.cross(p_JcT_W, force_W)
        reading_T = np.concatenate([R_WT.T @ torque_W, R_WT.T @ force_W]) + bias
        expected = np.concatenate([R_WT @ reading_T[:3], R_WT @ reading_T[3:], reading_T])
        np.testing.assert_allclose(sensors.GetOutputPort("left.wrench").Eval(context), expected,
                                   rtol=0, atol=1e-12)

