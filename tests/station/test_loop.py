"""The closed loop of station/loop/control_loop.py and the task checks of station/loop/task.py.

Headless and short: the longest simulation covers 1.2 s.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Sine, VectorLogSink, ZeroOrderHold

from coupled_dmp.station.loop.control_loop import add_command_filter, build_diagram
from coupled_dmp.station.loop.obstacle_distances import ArmGeometry
from coupled_dmp.station.loop.task import fit_motion_dmp, plan_task
from coupled_dmp.station.runs import harness
from coupled_dmp.station.scenario import apply_overrides, load_scenario

UNCOUPLED = (
    "{task: {settle_time_s: 0.2, arms: {"
    "left: {motion: {duration_s: 1.0}, coupling: {mode: none}, ilc: {enabled: false}}, "
    "right: {motion: {duration_s: 1.0}, coupling: {mode: none}, ilc: {enabled: false}}}}}"
)


def _start_epoch(scenario):
    """The scenario's loop, its simulator (the scenario's config) and root context, at the start
    of an epoch."""
    diagram, parts = build_diagram(scenario)
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    parts.start_epoch(context)
    simulator.Initialize()
    return parts, simulator, context


def test_diagram_dmp_output_equals_the_core_when_nothing_couples():
    scenario = load_scenario("bimanual-spring-short", overrides_text=UNCOUPLED)
    parts, simulator, context = _start_epoch(scenario)
    simulator.AdvanceTo(parts.epoch_duration_s)
    times, signals = parts.read_logs(context)

    dt = 1.0 / scenario.controller_rate_hz
    n_steps = round(parts.epoch_duration_s / dt)
    np.testing.assert_allclose(times, dt * np.arange(n_steps + 1), atol=1e-9)
    station = parts.station.diagram
    station_context = station.GetMyContextFromRoot(context)
    for arm, loop in parts.arms.items():
        plan = loop.plan
        reference = fit_motion_dmp(plan.task.motion, plan.start_m, plan.goal_m)
        rollout = reference.rollout(dt, n_steps * dt)
        desired = signals[arm]["desired_position"]
        np.testing.assert_array_equal(desired[0], plan.start_m)
        np.testing.assert_allclose(desired[1:], rollout.y, rtol=0, atol=1e-9)
        np.testing.assert_allclose(signals[arm]["phase"][1:], rollout.x, rtol=1e-12)
        for name in ("velocity_coupling", "acceleration_coupling", "force_error",
                     "learned_coupling"):
            assert not np.any(signals[arm][name])
        # The arm follows the DMP (the IK and filter lag it by about two controller periods).
        measured = signals[arm]["measured_position"]
        assert np.max(np.linalg.norm(measured - desired, axis=1)) < 0.01
        assert np.linalg.norm(measured[-1] - plan.goal_m) < 2e-3
        # Forward kinematics of the logged joints is the station's own tool pose.
        pose = station.GetOutputPort(f"{arm}.tool_pose").Eval(station_context)
        np.testing.assert_allclose(
            plan.tool_positions(signals[arm]["state"][-1, :7])[0], pose.translation(), atol=1e-6)


def test_command_filter_is_the_moving_average_of_its_input():
    taps, time_step = 33, 0.001
    builder = DiagramBuilder()
    source = builder.AddSystem(Sine(np.ones(2), np.array([3.0, 7.0]), np.zeros(2)))
    staircase = builder.AddSystem(ZeroOrderHold(1.0 / 30.0, 2))
    builder.Connect(source.get_output_port(0), staircase.get_input_port())
    command_filter = add_command_filter(builder, staircase.get_output_port(), taps, time_step,
                                        "filter")
    inputs = builder.AddSystem(VectorLogSink(2, time_step))
    outputs = builder.AddSystem(VectorLogSink(2, time_step))
    builder.Connect(staircase.get_output_port(), inputs.get_input_port())
    builder.Connect(command_filter.output, outputs.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    command_filter.set_initial_value(simulator.get_mutable_context(), np.zeros(2))
    simulator.AdvanceTo(0.5)
    context = simulator.get_context()
    u = inputs.FindLog(context).data().T
    y = outputs.FindLog(context).data().T
    padded = np.vstack([np.zeros((taps - 1, 2)), u])
    expected = np.array([padded[k:k + taps].mean(axis=0) for k in range(u.shape[0])])
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="taps must be >= 2"):
        add_command_filter(DiagramBuilder(), staircase.get_output_port(), 1, time_step, "x")


def test_plan_resolves_starts_goals_and_orientation_from_the_initial_pose():
    scenario = load_scenario("contact-short")
    (plan,) = plan_task(scenario, "contact-short", check_reachability=False).values()
    np.testing.assert_allclose(plan.start_m, [0.6, 0.4, 1.35], atol=1e-4)
    np.testing.assert_allclose(plan.goal_m, plan.start_m + [0.0, 0.0, -0.28], atol=1e-12)
    # The pad points down: tool z along -z_W.
    np.testing.assert_allclose(plan.orientation.matrix()[:, 2], [0.0, 0.0, -1.0], atol=1e-4)
    assert plan.gain_check is not None and plan.gain_check.spectral_radius < 1.0


@pytest.mark.parametrize("scenario_name, overrides, pattern", [
    ("contact-short", "task: {arms: {left: {motion: {goal_m: [0.6, 0.4, 1.1]}}}}",
     r"task\.arms\.left\.motion\.goal_m/displacement_m must be exactly one of the two"),
    ("contact-short", "task: {arms: {left: {motion: {duration_s: 0}}}}",
     r"task\.arms\.left\.motion\.duration_s must be > 0, got 0"),
    ("contact-short", "task: {arms: {left: {coupling: {mode: magnetic}}}}",
     r"task\.arms\.left\.coupling\.mode must be one of .*'magnetic'"),
    ("contact-short", "task: {arms: {left: {coupling: {c: -0.1}}}}",
     r"task\.arms\.left\.coupling\.c must be > 0, got -0\.1"),
    ("contact-short", "task: {arms: {left: {coupling: {coupled_axes: [false, false, false]}}}}",
     r"coupled_axes must be at least one true axis"),
    ("contact-short", "task: {arms: {left: {coupling: {mode: none}}}}",
     r"task\.arms\.left\.ilc\.enabled must be false while .*mode is 'none'"),
    ("contact-short", "task: {arms: {left: {ilc: {q: 1.5}}}}",
     r"task\.arms\.left\.ilc\.q must lie in \(0, 1\], got 1\.5"),
    ("contact-short", "task: {arms: {left: {ilc: {q_filter_hz: 100}}}}",
     r"task\.arms\.left\.ilc\.q_filter_hz must be a number in \[0, 100\) Hz .*got 100"),
    ("contact-short", "task: {arms: {left: {ilc: {lead_samples: 0}}}}",
     r"task\.arms\.left\.ilc\.lead_samples must be >= 1, got 0"),
    ("contact-short", "task: {arms: {left: {ilc: {lead_samples: 3, update: derivative}}}}",
     r"task\.arms\.left\.ilc\.lead_s must be at most one sample .*'derivative'.*got 0\.015"),
    ("bimanual-spring-short", "task: {arms: {left: {ilc: {compensate_tool_inertia: true}}}}",
     r"task\.arms\.left\.ilc\.compensate_tool_inertia must be false unless "
     r"task\.arms\.left\.coupling\.mode is 'environment'.*'virtual_spring'"),
    ("contact-short", "task: {arms: {left: {coupling: {mode: measured_force}}}}",
     r"coupling\.mode must be used by an arm that holds an object"),
    ("contact-short", "task: {arms: {left: {obstacle_avoidance: {enabled: true}}}}",
     r"obstacle_avoidance\.enabled must be false in a scenario without obstacles"),
    ("bimanual-carry", "task: {arms: {left: {obstacle_avoidance: {distance_from: tip}}}}",
     r"task\.arms\.left\.obstacle_avoidance\.distance_from must be one of .*'tip'"),
    ("contact-short", "task: {arms: {right: {motion: {displacement_m: [0, 0, 0.1]}}}}",
     r"task\.arms\.right \(arm name\) must be one of 'left'"),
    ("contact-short", "{controller_rate_hz: 2000}",
     r"controller_rate_hz must be <= the plant rate 1000 Hz, got 2000"),
    ("contact-short", "task: {safety: {max_force_n: 0}}",
     r"task\.safety\.max_force_n must be > 0"),
    ("contact-short", "task: {arms: {left: {coupling: {desired_force: {breaks: [0, 1]}}}}}",
     r"desired_force\.values_n must be a list of 2 force vectors"),
    ("bimanual-spring-short",
     "task: {arms: {right: {coupling: {desired_distance_m: [0, 0.7, 0]}}}}",
     (r"task\.arms\.right\.coupling\.desired_distance_m must be minus "
      r"task\.arms\.left\.coupling\.desired_distance_m")),
    ("bimanual-spring-short", "task: {arms: {left: {coupling: {leader_follower: 1.5}}}}",
     r"leader_follower must lie in \[0, 1\], got 1\.5"),
    # Needs the arms' kinematics or the gain check: station/loop/task.py.
    ("contact-short", "task: {arms: {left: {motion: {start_m: [0.6, 0.4, 1.25]}}}}",
     r"task\.arms\.left\.motion\.start_m must lie within 0\.01 m of the tool position"),
    ("contact-short", "task: {arms: {left: {motion: {orientation_rpy_deg: [180, 0, 0]}}}}",
     r"orientation_rpy_deg must lie within 2\.0 deg"),
    ("contact-short", "task: {arms: {left: {coupling: {c: 0.5}}}}",
     r"task\.arms\.left\.coupling: c = 0\.5 m/N is too large along z.*at 200 Hz the force loop "
     r"is unstable"),
    ("contact-short", "task: {arms: {left: {motion: {displacement_m: [1.2, 0, -0.28]}}}}",
     (r"task\.arms\.left\.motion: the DMP path .* left arm: \d+ of 13 path points are out "
      r"of reach")),
])
def test_bad_task_configuration_is_refused_before_anything_runs(tmp_path, monkeypatch,
                                                                 scenario_name, overrides,
                                                                 pattern):
    def must_not_build(*args, **kwargs):
        raise AssertionError("the diagram was built despite a bad configuration")

    monkeypatch.setattr(harness, "build_diagram", must_not_build)
    with pytest.raises(ValueError, match=pattern):
        # Bad fields are refused where the scenario is made, gains and paths by the harness.
        scenario = apply_overrides(load_scenario(scenario_name), overrides, scenario_name)
        harness.run_epochs(scenario, 1, tmp_path / "out", quiet=True,
                           scenario_name=scenario_name)
    assert not (tmp_path / "out").exists()


def test_a_scenario_without_a_task_is_refused():
    with pytest.raises(ValueError, match=r"'press-box': task\.arms is empty"):
        plan_task(load_scenario("press-box"), "press-box")


def test_obstacle_avoidance_steers_the_dmp_away_from_the_obstacle(tmp_path):
    overrides = (
        "{task: {settle_time_s: 0.1, arms: {"
        "left: {motion: {displacement_m: [0.12, 0, 0], duration_s: 1.0}, coupling: {mode: none},"
        " ilc: {enabled: false}, obstacle_avoidance: {enabled: true}},"
        " right: {motion: {displacement_m: [0, 0, 0.02], duration_s: 1.0},"
        " coupling: {mode: none}, ilc: {enabled: false}}}},"
        " obstacles: {ball: {shape: sphere, position_m: [0.68, 0.5, 1.2], radius_m: 0.02}}}")
    scenario = load_scenario("bimanual-spring-short", overrides_text=overrides)
    harness.run_epochs(scenario, 1, tmp_path, quiet=True)
    with np.load(tmp_path / "epoch_001.npz") as epoch:
        steering = epoch["left.acceleration_coupling_m"]
        desired = epoch["left.desired_position_m"]
        # The obstacle lies ahead and to the +y side: the term pushes towards -y.
        assert steering[:, 1].min() < -0.1 and steering[:, 1].max() <= 1e-12
        assert desired[:, 1].min() < 0.4 - 1e-4
        assert not np.any(epoch["right.acceleration_coupling_m"])


def test_a_desired_force_over_the_phase_reaches_the_force_error(tmp_path):
    overrides = ("{controller_rate_hz: 30, task: {arms: {left: {coupling: {c: 0.003, "
                 "desired_force: {variable: phase, breaks: [1.0, 0.3], "
                 "values_n: [[0, 0, 0], [0, 0, 4]]}}}}}}")
    harness.run_epochs(load_scenario("contact-short", overrides_text=overrides), 1, tmp_path,
                       quiet=True)
    with np.load(tmp_path / "epoch_001.npz") as epoch:
        desired = np.where(epoch["left.phase"] <= 0.3, 4.0, 0.0)
        assert np.count_nonzero(desired) > 10
        # Exact: the coupling forms e = F - F_d by one subtraction of these same numbers (F_d
        # is exactly 4 or 0), which IEEE arithmetic rounds the same on every CPU.
        np.testing.assert_array_equal(epoch["left.force_error_n"][:, 2],
                                      epoch["left.wrist_force_n"][:, 2] - desired)


def _hold_bar_epoch(out_dir, follower):
    """One epoch of the hold-bar station: the leader (left, lf = 0) rises 3 cm and moves 2 cm
    to +y, away from the follower, in 1 s; the follower (right) rises 3 cm, its coupling and
    ILC given by ``follower`` (YAML). Returns the record and the epoch's arrays."""
    leader_coupling = ("{mode: measured_force, coupled_axes: [false, true, false], c: 0.002,"
                       " stiffness_n_per_m: 4000, leader_follower: 0.0}")
    overrides = (
        "{controller_rate_hz: 100, task: {settle_time_s: 0.1, arms: {"
        "left: {motion: {displacement_m: [0, 0.02, 0.03], duration_s: 1.0},"
        f" coupling: {leader_coupling}}},"
        " right: {motion: {displacement_m: [0, 0, 0.03], duration_s: 1.0},"
        f" {follower}}}}}}}}}")
    (record,) = harness.run_epochs(load_scenario("hold-bar", overrides_text=overrides), 1,
                                   out_dir, quiet=True)
    with np.load(out_dir / "epoch_001.npz") as epoch:
        return record, {key: epoch[key] for key in epoch.files}


def test_measured_force_along_a_held_bar_couples_the_follower(tmp_path):
    c = 0.002
    record, coupled = _hold_bar_epoch(
        tmp_path / "coupled", "coupling: {mode: measured_force, coupled_axes: [false, true,"
        f" false], c: {c}, stiffness_n_per_m: 4000}}, ilc: {{enabled: true}}")
    _, uncoupled = _hold_bar_epoch(tmp_path / "uncoupled",
                                   "coupling: {mode: none}, ilc: {enabled: false}")
    assert record["peak_force_N"] > 1.0  # the bar's weight, at least
    force = coupled["right.wrist_force_n"]
    error = coupled["right.force_error_n"]
    # Exact: with F_d = 0 the error on the coupled axis is the reading itself (F - 0), and the
    # uncoupled axes are zero by construction.
    np.testing.assert_array_equal(error[:, 1], force[:, 1])
    assert not np.any(error[:, [0, 2]])
    assert not np.any(coupled["left.velocity_coupling_m"])  # the leader
    # The leader pulls the bar away: the follower measures up to 45.6 N along y (73.3 N
    # uncoupled), and its coupling is c times that force (the ILC's learned term is zero in
    # epoch 1), on y only: measured up to 0.091 m.
    velocity_coupling = coupled["right.velocity_coupling_m"]
    assert not np.any(coupled["right.learned_coupling_m"])
    np.testing.assert_allclose(velocity_coupling[:, 1], c * force[:, 1], rtol=1e-12, atol=1e-15)
    assert not np.any(velocity_coupling[:, [0, 2]])
    assert velocity_coupling[:, 1].max() > 0.05
    # So the follower's DMP moves towards the leader along y (measured 7.5 mm by the end; 0 with
    # no coupling), its grip with it (measured 13.7 mm against 10.0 mm uncoupled, where only the
    # arm's compliance lets the bar drag it), and the bar is pulled less (measured 45.6 N
    # against 73.3 N).
    shift = coupled["right.desired_position_m"][-1] - coupled["right.desired_position_m"][0]
    assert shift[1] > 0.005
    assert not np.any(uncoupled["right.desired_position_m"][:, 1]
                      - uncoupled["right.desired_position_m"][0, 1])
    moved = {name: arrays["right.measured_position_m"][-1, 1]
             - arrays["right.measured_position_m"][0, 1]
             for name, arrays in (("coupled", coupled), ("uncoupled", uncoupled))}
    assert moved["coupled"] > moved["uncoupled"] + 0.003, moved
    assert force[:, 1].max() < 0.75 * uncoupled["right.wrist_force_n"][:, 1].max()
    # The leader's own path is not coupled: its DMP output is the same in both runs.
    np.testing.assert_allclose(coupled["left.desired_position_m"],
                               uncoupled["left.desired_position_m"], atol=1e-12)


def test_start_epoch_clears_every_arms_samples():
    scenario = load_scenario("bimanual-spring-short")
    diagram, parts = build_diagram(scenario)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    parts.start_epoch(context)
    simulator.Initialize()
    simulator.AdvanceTo(0.05)
    for loop in parts.arms.values():
        assert loop.ilc.samples(loop.ilc.GetMyContextFromRoot(context))[0].size > 0
    parts.start_epoch(context)
    for loop in parts.arms.values():
        assert loop.ilc.samples(loop.ilc.GetMyContextFromRoot(context))[0].size == 0
        assert loop.log.GetLog(loop.log.GetMyContextFromRoot(context)).num_samples() == 0


@pytest.mark.parametrize("rate_hz", [200, 30, 1000])
def test_every_controller_sample_reads_the_station_after_the_previous_plant_step(rate_hz):
    # The holds sample just before each controller sample t_k: the logged (held)
    # wrench and the coupling's force error at t_k are the station's reading between the plant
    # steps before t_k, for every sample (a hold offset by a whole plant step skipped samples).
    # At 30 Hz with a gain the checks accept there.
    # A sensor that reads the environment's wrench alone and no tare: the controller's reading is
    # the station's as it is (the tare and the tool's weight: test_arm_controller.py).
    gain = ", arms: {left: {coupling: {c: 0.003}}}" if rate_hz == 30 else ""
    scenario = load_scenario("contact-short", overrides_text=(
        f"{{controller_rate_hz: {rate_hz}, sensor: {{reads_tool_weight: false}}, "
        f"task: {{tare_s: 0{gain}}}}}"))
    parts, simulator, context = _start_epoch(scenario)
    station = parts.station.diagram
    station_context = station.GetMyContextFromRoot(context)
    wrench_port = station.GetOutputPort("left.wrench")
    plant_step = scenario.plant_config.time_step
    period = 1.0 / rate_hz
    n_samples = int(parts.epoch_duration_s * rate_hz)
    readings = []
    for k in range(1, n_samples + 1):
        # After the last plant step before t_k (at or before t_k - h), before the one at t_k.
        last_step = np.floor(k * period / plant_step + 1e-6) * plant_step
        if np.isclose(last_step, k * period):
            last_step -= plant_step
        simulator.AdvanceTo(last_step + 0.25 * plant_step)
        readings.append(wrench_port.Eval(station_context).copy())
    simulator.AdvanceTo(n_samples * period + 0.5 * plant_step)
    times, signals = parts.read_logs(context)
    np.testing.assert_allclose(times[1:n_samples + 1], period * np.arange(1, n_samples + 1),
                               atol=1e-9)
    held = signals["left"]["wrench"][1:n_samples + 1]
    readings = np.array(readings)
    in_contact = np.abs(readings[:, 5]) > 1.0
    assert in_contact.sum() > 0.2 * rate_hz  # the pad presses the box for a while
    # The controller holds the sensor's tool-frame reading as it is; its world-frame half is
    # that reading turned by the forward kinematics of the held joints, the station's by the
    # plant's body pose: the same rotation, to round-off.
    np.testing.assert_array_equal(held[:, 6:], readings[:, 6:])
    np.testing.assert_allclose(held[:, :6], readings[:, :6], rtol=1e-12, atol=1e-12)
    # The force error the ILC records is the same sampled force (minus the desired force 0).
    axis = np.flatnonzero(scenario.task.arms["left"].coupling.coupled_axes)[0]
    np.testing.assert_allclose(signals["left"]["force_error"][1:n_samples + 1, axis],
                               readings[:, 3 + axis], rtol=1e-12, atol=1e-12)


def test_the_avoidance_decays_with_the_distance_to_the_nearest_geometry(tmp_path):
    # The ball lies ahead of the left tip and nearer its pad: with a spatial decay k, the term
    # measured from the pad's nearest point is exp(k (|o - y| - d)) times the tip's, about 1.5.
    decay = 10.0
    centre = np.array([0.68, 0.5, 1.2])
    runs = {}
    for distance_from in ("tool_tip", "nearest_geometry"):
        overrides = (
            "{task: {settle_time_s: 0.1, arms: {"
            "left: {motion: {displacement_m: [0.12, 0, 0], duration_s: 1.0},"
            " coupling: {mode: none}, ilc: {enabled: false}, obstacle_avoidance: {enabled: true,"
            f" distance_decay_per_m: {decay}, distance_from: {distance_from}}}}},"
            " right: {motion: {displacement_m: [0, 0, 0.02], duration_s: 1.0},"
            " coupling: {mode: none}, ilc: {enabled: false}}}},"
            " obstacles: {ball: {shape: sphere, position_m: "
            f"{centre.tolist()}, radius_m: 0.02}}}}}}")
        scenario = load_scenario("bimanual-spring-short", overrides_text=overrides)
        harness.run_epochs(scenario, 1, tmp_path / distance_from, quiet=True)
        with np.load(tmp_path / distance_from / "epoch_001.npz") as epoch:
            runs[distance_from] = {key: epoch[f"left.{key}"] for key in (
                "acceleration_coupling_m", "desired_position_m", "joint_positions_rad")}
    geometry = ArmGeometry(scenario, "left")
    near, tip = runs["nearest_geometry"], runs["tool_tip"]
    moving = np.flatnonzero(np.linalg.norm(tip["acceleration_coupling_m"], axis=1) > 1e-9)
    assert moving.size > 10
    # The first samples the term acts on, before the two paths part (the term changes the DMP's
    # velocity at once, and the term scales with it).
    for index in moving[:2]:
        (nearest,), _, names = geometry.nearest(near["joint_positions_rad"][index], [centre])
        from_tip = np.linalg.norm(centre - near["desired_position_m"][index])
        factor = np.exp(decay * (from_tip - nearest))
        assert factor > 1.4, names
        ratio = (np.linalg.norm(near["acceleration_coupling_m"][index])
                 / np.linalg.norm(tip["acceleration_coupling_m"][index]))
        assert ratio == pytest.approx(factor, rel=1e-3)


@pytest.mark.parametrize("noise_std_n", [0.0, 0.5])
def test_the_tare_window_is_simulated_again_only_for_another_noise_seed(noise_std_n, monkeypatch):
    # A noise-free sensor reads the same still window before every epoch (it starts from the
    # scenario's initial state): the window is simulated once, whatever the seed. A noisy one
    # reads each seed's own noise: the window is simulated for each new seed.
    scenario = load_scenario("contact-short", overrides_text=(
        f"{{sensor: {{force_noise_std_n: {noise_std_n}, force_bias_n: [0.4, -0.2, 1.1]}}}}"))
    diagram, parts = build_diagram(scenario)
    context = diagram.CreateDefaultContext()
    simulated = []
    simulate = parts._simulate_tare_window

    def counted(seed):
        simulated.append(seed)
        return simulate(seed)

    monkeypatch.setattr(parts, "_simulate_tare_window", counted)
    first = parts.tare(context, 3)["left"]
    again = parts.tare(context, 4)["left"]
    # What the window would read, simulated afresh for each seed: the premise of keeping it.
    fresh = {seed: simulate(seed)[0]["left"] for seed in (3, 4)}
    if noise_std_n == 0.0:
        assert simulated == [3]
        np.testing.assert_array_equal(fresh[3], fresh[4])
        np.testing.assert_array_equal(again, first)
    else:
        assert simulated == [3, 4]
        assert np.abs(fresh[3] - fresh[4]).max() > 0.1
        assert np.abs(again - first).max() > 1e-3
        # Back to the first seed: its own window again.
        np.testing.assert_array_equal(parts.tare(context, 3)["left"], first)
        assert simulated == [3, 4, 3]
    # Either way the offset found is the sensor's bias (force part, tool frame): to round-off
    # without noise, within 0.1 N (about four standard errors of the window's 500-sample mean)
    # with it.
    np.testing.assert_allclose(first[3:], [0.4, -0.2, 1.1], atol=1e-6 if noise_std_n == 0 else 0.1)
