"""The bimanual carry (Sec. IV-C): its scenarios, experiments/carry.py, ``coupled-dmp demo``.

The scenarios run here with their motion shortened to 3 s (0.1 m up), one epoch each, and with
their full 0.5 m rise in 5 s over four epochs each, to see the ILC learn; the analysis is checked
on synthetic epochs whose answers are known.
"""

from __future__ import annotations

import json
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from coupled_dmp.experiments import carry as analysis_carry
from coupled_dmp.experiments.cli import main
from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.runs import results
from coupled_dmp.station.runs.results import read_summary
from coupled_dmp.station.scenario import load_scenario

CARRY = "bimanual-carry"
TWO_OBSTACLES = "bimanual-carry-two-obstacles"
TORQUE = "bimanual-carry-two-obstacles-torque"
SHORT_MOTION = "{duration_s: 3.0, displacement_m: [0.0, 0.0, 0.1]}"
SHORT = (f"{{task: {{settle_time_s: 0.3, arms: {{left: {{motion: {SHORT_MOTION}}}, "
         f"right: {{motion: {SHORT_MOTION}}}}}}}}}")
# The paper's 0.5 m rise past the obstacles in 5 s instead of 20 s. The avoidance term enters
# tau zdot in proportion to the velocity, so the path's deflection scales with gamma / tau:
# gamma = 2e4 s * 5 / 20 keeps the deflection of the 20 s run. c and the ILC gains are the
# scenarios' own. The peak bar forces of its first four epochs (measured 94.42, 41.94, 19.18,
# 9.23 N; two obstacles 82.97, 32.24, 12.69, 4.92 N) are within 1-6 % of the full runs
# (docs/results.md: 95.23, 43.05, 20.04, 9.78 N; 84.03, 33.21, 13.28, 5.21 N).
FAST_MOTION = "motion: {duration_s: 5.0}, obstacle_avoidance: {gamma: 5000}"
FAST = (f"{{task: {{settle_time_s: 0.3, arms: {{left: {{{FAST_MOTION}}}, "
        f"right: {{{FAST_MOTION}}}}}}}}}")
FAST_EPOCHS = 3
# At the start the bar's axis runs along y through the grips at (0.7, +-0.4, 0.75) m (its
# radius is 0.02 m); nothing but the bar comes near its middle.
BAR_MIDDLE_M = (0.7, 0.0, 0.75)


def _synthetic_epoch(scenario, n: int = 51) -> dict[str, np.ndarray]:
    """Both arms at rest at their initial joints; a bell-shaped compression of the bar (peak
    12 N at t = 1 s) and a torque about z (peak -0.8 N m on each wrist at t = 1.5 s)."""
    plans = plan_task(scenario, "synthetic", check_reachability=False)
    times = np.linspace(0.0, 2.5, n)
    compression = 12.0 * np.exp(-((times - 1.0) / 0.3) ** 2)
    torque = -0.8 * np.exp(-((times - 1.5) / 0.3) ** 2)
    arrays = {"time_s": times}
    for arm, sign in (("left", 1.0), ("right", -1.0)):
        plan = plans[arm]
        force = np.zeros((n, 3))
        force[:, 1] = sign * compression  # the bar pushes each grip outwards
        force[:, 2] = -4.9  # half the bar's weight: not along the bar
        wrench_torque = np.zeros((n, 3))
        wrench_torque[:, 2] = torque
        arrays.update({
            f"{arm}.joint_positions_rad": np.tile(plan.q0, (n, 1)),
            f"{arm}.measured_position_m": np.tile(plan.start_m, (n, 1)),
            f"{arm}.desired_position_m": np.tile(plan.start_m, (n, 1)),
            f"{arm}.wrist_force_n": force,
            f"{arm}.wrist_torque_nm": wrench_torque,
        })
    return arrays


def test_axial_force_is_compression_positive_and_torque_the_mean_of_the_wrists():
    n = 4
    yaw = np.radians(3.0)
    axis = np.array([-np.sin(yaw), np.cos(yaw), 0.0])  # turned 3 deg about z from +y
    arrays = {
        "left.measured_position_m": np.tile(0.4 * axis, (n, 1)),
        "right.measured_position_m": np.tile(-0.4 * axis, (n, 1)),
        "left.wrist_force_n": np.outer([5.0, -2.0, 0.0, 1.0], axis) + [0.0, 0.0, -4.9],
        "right.wrist_force_n": np.outer([-5.0, 2.0, 0.0, -3.0], axis) + [0.0, 0.0, -4.9],
        "left.wrist_torque_nm": np.array([[0.0, 0.0, t] for t in (1.0, 0.0, -2.0, 0.5)]),
        "right.wrist_torque_nm": np.array([[9.0, 0.0, t] for t in (3.0, 0.0, -4.0, 0.5)]),
    }
    axes = analysis_carry.bar_axes(arrays)
    np.testing.assert_allclose(axes, np.tile(axis, (n, 1)), atol=1e-12)
    axial, torque = analysis_carry.bar_force_and_torque(arrays, axes)
    # Pushed apart at the ends: compression (+); pulled together: tension (-); the weight and
    # the torque about x do not count.
    np.testing.assert_allclose(axial, [5.0, -2.0, 0.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(torque, [2.0, 0.0, -3.0, 0.5], atol=1e-12)


def test_epoch_metrics_of_a_synthetic_epoch_with_known_clearances():
    # Balls of radius 0.04 m over the bar's middle, 0.16 m above its axis (clearance 0.1 m), and
    # under it, 0.05 m below the axis (the bar's surface 0.01 m inside the ball).
    x, y, z = BAR_MIDDLE_M
    scenario = load_scenario(TWO_OBSTACLES, overrides_text=(
        f"{{obstacles: {{ball: {{position_m: [{x}, {y}, {z + 0.16}]}}, "
        f"foam: {{position_m: [{x}, {y}, {z - 0.05}]}}}}}}"))
    arrays = _synthetic_epoch(scenario)
    metrics = analysis_carry.epoch_metrics(scenario, arrays)
    assert metrics["peak_bar_force_N"] == pytest.approx(12.0, abs=0.05)
    assert metrics["peak_bar_force_time_s"] == pytest.approx(1.0, abs=0.03)
    assert metrics["peak_torque_Nm"] == pytest.approx(0.8, abs=0.01)
    assert metrics["peak_torque_time_s"] == pytest.approx(1.5, abs=0.03)
    assert metrics["peak_bar_yaw_deg"] < 1e-3
    for arm in ("left", "right"):
        entry = metrics["carry_arms"][arm]
        assert entry["peak_force_along_bar_N"] == pytest.approx(12.0, abs=0.05)
        assert entry["max_deviation_x_m"] == entry["max_deviation_y_m"] == 0.0
    assert metrics["obstacle_clearance_m"]["ball"] == pytest.approx(0.1, abs=1e-5)
    assert metrics["obstacle_clearance_m"]["foam"] == pytest.approx(-0.01, abs=1e-5)
    assert metrics["min_obstacle_clearance_m"] == metrics["obstacle_clearance_m"]["foam"]
    assert metrics["obstacle_clearance_geometry"]["ball"].startswith("bar::")
    assert metrics["obstacle_clearance_geometry"]["foam"].startswith("bar::")
    json.dumps(metrics, allow_nan=False)  # JSON-able, as the summary needs


def test_clearance_follows_the_logged_joints():
    # The ball over the bar's middle; the left arm's joint 2 first lowers the bar towards it,
    # then raises it back: the clearance is smallest at the middle sample, smaller than at rest.
    x, y, z = BAR_MIDDLE_M
    scenario = load_scenario(CARRY, overrides_text=f"{{obstacles: {{ball: {{position_m: "
                             f"[{x}, {y}, {z - 0.16}]}}}}}}")
    arrays = _synthetic_epoch(scenario, n=31)
    arrays["left.joint_positions_rad"][:, 1] += 0.05 * np.sin(np.linspace(0.0, np.pi, 31))
    result = analysis_carry.obstacle_clearances(scenario, arrays)["ball"]
    assert result["time_s"] == pytest.approx(arrays["time_s"][15])
    assert result["clearance_m"] < 0.1 - 0.005


def _summary(peaks: list[float], clearance_m: float = 0.02) -> dict:
    return {"scenario_name": CARRY, "epochs": [
        {"epoch": index + 1, "peak_bar_force_N": peak, "peak_torque_Nm": 0.1,
         "min_obstacle_clearance_m": clearance_m} for index, peak in enumerate(peaks)]}


def test_evaluate_compares_epoch_seven_with_epoch_one():
    ratio, description, met = analysis_carry.evaluate(
        _summary([20.0, 10.0, 6.0, 4.0, 3.0, 2.0, 1.0]))[CARRY]
    assert ratio == pytest.approx(0.05) and met
    assert "(1.00 N / 20.00 N" in description and "20.0 mm" in description
    assert not analysis_carry.evaluate(_summary([20.0, 10.0, 6.0, 6.0, 6.0, 6.0, 6.0]))[CARRY][2]
    # A collision in any epoch misses the target, and so do fewer than seven epochs.
    assert not analysis_carry.evaluate(_summary([20.0] + [1.0] * 6, clearance_m=-0.001))[CARRY][2]
    ratio, _, met = analysis_carry.evaluate(_summary([20.0, 1.0]))[CARRY]
    assert ratio == pytest.approx(0.05) and not met
    assert set(analysis_carry.TARGETS) == {CARRY, TWO_OBSTACLES, TORQUE}


def test_evaluate_judges_the_true_bar_force_when_every_epoch_has_it():
    summary = _summary([20.0, 10.0, 6.0, 4.0, 3.0, 2.0, 1.0])
    for record, true in zip(summary["epochs"], [20.0, 12.0, 9.0, 8.0, 7.0, 6.0, 6.0],
                            strict=True):
        record["true_peak_bar_force_N"] = true
    ratio, description, met = analysis_carry.evaluate(summary)[CARRY]
    # The true force's 30 % misses the target although the sensors' 5 % would meet it.
    assert ratio == pytest.approx(0.3) and not met
    assert "(true force)" in description and "wrist sensors 1.00 N / 20.00 N" in description
    # A folder from before the true force was logged is judged on the sensors, and says so.
    summary["epochs"][3]["true_peak_bar_force_N"] = None
    ratio, description, met = analysis_carry.evaluate(summary)[CARRY]
    assert ratio == pytest.approx(0.05) and met and "(wrist sensors)" in description


def test_evaluate_of_the_torque_carry_also_needs_the_torque_to_fall():
    forces = [20.0, 10.0, 6.0, 4.0, 3.0, 2.0, 1.0]
    summary = {"scenario_name": TORQUE, "epochs": [
        {"epoch": index + 1, "peak_bar_force_N": force, "peak_torque_Nm": torque,
         "min_obstacle_clearance_m": 0.02}
        for index, (force, torque) in enumerate(zip(forces, [4.0] * 6 + [0.8]))]}
    ratio, description, met = analysis_carry.evaluate(summary)[TORQUE]
    assert met and ratio == pytest.approx(0.05)
    assert "peak torque about z of epoch 7 over epoch 1's 0.200" in description
    summary["epochs"][-1]["peak_torque_Nm"] = 1.2  # 30 % of epoch 1's
    assert analysis_carry.evaluate(summary)[TORQUE][2] is False
    # The bar force and clearance target alone does not look at the torque.
    summary["scenario_name"] = TWO_OBSTACLES
    assert analysis_carry.evaluate(summary)[TWO_OBSTACLES][2] is True


@pytest.fixture(scope="module")
def two_obstacles_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("carry_two_obstacles")
    scenario = load_scenario(TWO_OBSTACLES, overrides_text=SHORT)
    records = run_experiment(scenario, 1, out, quiet=True, scenario_name=TWO_OBSTACLES)
    return out, records


def test_a_short_two_obstacle_epoch_records_the_carry_figures(two_obstacles_run):
    out, records = two_obstacles_run
    (record,) = records
    assert set(record["obstacle_clearance_m"]) == {"ball", "foam"}
    assert record["min_obstacle_clearance_m"] == min(record["obstacle_clearance_m"].values())
    # The follower's grip comes closest to its foam (measured 43.6 mm); the leader's ball, 0.15 m
    # above the top of this short path, stays further away (measured 110 mm).
    assert 0.0 < record["obstacle_clearance_m"]["foam"] < record["obstacle_clearance_m"]["ball"]
    saved = read_summary(out)["epochs"][0]
    assert saved["peak_bar_force_N"] == record["peak_bar_force_N"]
    with np.load(out / "epoch_001.npz") as data:
        arrays = {key: data[key] for key in data.files}
    # The headline figures recomputed from the saved wrenches: the axial force is the mean of
    # the two wrists' forces along the line between the grips (compression +), the torque the
    # mean of their torques about z. Measured 52.6 N and 25.4 N m.
    gap = arrays["left.measured_position_m"] - arrays["right.measured_position_m"]
    unit = gap / np.linalg.norm(gap, axis=1)[:, None]
    axial = 0.5 * np.einsum("ij,ij->i",
                            arrays["left.wrist_force_n"] - arrays["right.wrist_force_n"], unit)
    torque = 0.5 * (arrays["left.wrist_torque_nm"][:, 2] + arrays["right.wrist_torque_nm"][:, 2])
    assert record["peak_bar_force_N"] == pytest.approx(np.abs(axial).max(), rel=1e-9)
    assert record["peak_torque_Nm"] == pytest.approx(np.abs(torque).max(), rel=1e-9)
    assert record["peak_bar_force_N"] > 10.0
    # The follower's detour turns the bar about z: measured 25.4 N m.
    assert record["peak_torque_Nm"] > 2.0
    # Newton along the rigid bar: the two wrists' forces along it add up to minus the mass
    # beyond the sensors (the 1 kg bar and the two 0.5 kg grips) times its acceleration along
    # the axis (second differences of the measured grip positions), while each reaches > 10 N.
    axes = analysis_carry.bar_axes(arrays)
    left = np.einsum("ij,ij->i", arrays["left.wrist_force_n"], axes)
    right = np.einsum("ij,ij->i", arrays["right.wrist_force_n"], axes)
    middle = 0.5 * (arrays["left.measured_position_m"] + arrays["right.measured_position_m"])
    period = float(arrays["time_s"][1] - arrays["time_s"][0])
    acceleration = (middle[2:] - 2.0 * middle[1:-1] + middle[:-2]) / period**2
    along = np.einsum("ij,ij->i", acceleration, axes[1:-1])
    assert np.abs(left).max() > 10.0
    np.testing.assert_allclose((left + right)[1:-1], -2.0 * along, atol=0.3)
    # The follower steers to -x around its ball (the leader's ball is level with its path).
    assert np.min(arrays["right.desired_position_m"][:, 0] - arrays["right.desired_position_m"][
        0, 0]) < -1e-3


def test_plot_draws_the_figure_from_the_result_folder(two_obstacles_run, capsys):
    out, _ = two_obstacles_run
    assert main(["plot", str(out)]) == 0
    figure = out / f"{TWO_OBSTACLES}.png"
    assert capsys.readouterr().out.strip() == str(figure)
    assert 20_000 < figure.stat().st_size < 300_000
    summary, epochs = results.read_results(out)
    assert analysis_carry.draw_figures(out, summary, epochs) == [figure]


@pytest.fixture(scope="module", params=[CARRY, TWO_OBSTACLES])
def fast_run(request, tmp_path_factory):
    name = request.param
    out = tmp_path_factory.mktemp(f"{name}_epochs")
    scenario = load_scenario(name, overrides_text=FAST)
    records = run_experiment(scenario, FAST_EPOCHS, out, quiet=True, scenario_name=name)
    return name, out, tuple(records)


def test_the_follower_learns_to_carry_the_bar_without_squeezing_it(fast_run):
    name, out, records = fast_run
    peaks = [record["peak_bar_force_N"] for record in records]
    # The peak force along the bar falls in every epoch (measured 125.72, 52.89, 23.21 N; two
    # obstacles 95.18, 30.46, 8.77 N): the follower's ILC learns the leader's detour. Epoch 3 /
    # epoch 1 measured 0.185 and 0.092; the paper's target is 0.25 in epoch 7, here at most 0.2
    # already in epoch 3.
    assert all(later < earlier for earlier, later in pairwise(peaks)), peaks
    assert peaks[-1] <= 0.2 * peaks[0], peaks
    assert peaks[0] > 20.0  # epoch 1 really squeezes the bar (measured 125.7 / 95.2 N)
    # Every epoch passes its obstacles without touching them (smallest clearance measured
    # 34.4 and 24.4 mm) and close by (at most 43.4 and 25.0 mm): the 0.5 m rise reaches them.
    # (With the decay from the tool tip alone, before the nearest geometry: 19.9-29.8 mm and
    # 14.5-15.3 mm.)
    for record in records:
        assert 0.0 < record["min_obstacle_clearance_m"] < 0.06, record["epoch"]
    summary, _ = results.read_results(out)
    ratio, description, met = analysis_carry.evaluate(summary)[name]
    # Judged on the true force on the grips, which is the sensors' but for their noise and the
    # grips' inertia (measured within 0.1 % here).
    true_peaks = [record["true_peak_bar_force_N"] for record in records]
    assert ratio == pytest.approx(true_peaks[-1] / true_peaks[0])
    np.testing.assert_allclose(true_peaks, peaks, rtol=0.02)
    assert f"epoch {FAST_EPOCHS} over epoch 1's" in description
    # Force ratio and clearance within the target, but 3 of its 7 epochs: not met.
    assert FAST_EPOCHS < analysis_carry.TARGET_EPOCH and met is False


def test_demo_runs_the_carry_with_meshcat_and_leaves_figure_and_replays(tmp_path, capsys):
    out = tmp_path / "demo"
    status = main(["demo", "--epochs", "3", "--out", str(out), "--port", "0",
                   "--scenario-text", SHORT])
    printed = capsys.readouterr().out
    assert status == 0, printed
    assert "Meshcat: http://localhost:" in printed
    # The epoch lines show the carry's own headline, the force along the bar.
    summary = read_summary(out)
    for record in summary["epochs"]:
        assert (f"epoch {record['epoch']}: peak bar force {record['peak_bar_force_N']:.2f} N"
                in printed)
    names = {path.name for path in out.iterdir()}
    # By default only the first and the last epoch get a replay, and the command says where.
    assert {"summary.json", "epoch_003.npz", "epoch_001.html", "epoch_003.html",
            f"{CARRY}.png"} <= names
    assert "epoch_002.html" not in names
    assert f"{out / 'epoch_001.html'}, {out / 'epoch_003.html'}" in printed
    assert summary["scenario_name"] == CARRY
    assert "min_obstacle_clearance_m" in summary["epochs"][0]
    assert Path(out / "epoch_001.html").stat().st_size > 100_000


# The FAST run with the grips' yaw coupling at the same c / tau as the 20 s scenario's
# (0.031 rad/(N m) * 5 s / 20 s).
TORQUE_FAST_ARM = f"{FAST_MOTION}, orientation_coupling: {{c: 0.00775}}"
TORQUE_FAST = (f"{{task: {{settle_time_s: 0.3, arms: {{left: {{{TORQUE_FAST_ARM}}}, "
               f"right: {{{TORQUE_FAST_ARM}}}}}}}}}")


def test_the_grips_yaw_coupling_learns_the_torque_about_z_away(tmp_path):
    scenario = load_scenario(TORQUE, overrides_text=TORQUE_FAST)
    records = run_experiment(scenario, FAST_EPOCHS, tmp_path, quiet=True, scenario_name=TORQUE)
    torques = [record["peak_torque_Nm"] for record in records]
    forces = [record["peak_bar_force_N"] for record in records]
    # Measured 22.27, 16.84, 13.30 N m (without the yaw coupling the two-obstacle carry keeps
    # 24.7-27.3 N m: 27.31, 25.42, 24.69 N m) and bar forces 85.78, 27.77, 11.17 N. Epoch 3 /
    # epoch 1 of the torque: 0.597.
    assert all(later < earlier for earlier, later in pairwise(torques)), torques
    assert torques[-1] <= 0.6 * torques[0], torques
    assert all(later < earlier for earlier, later in pairwise(forces)), forces
    assert forces[-1] <= 0.15 * forces[0], forces
    for record in records:
        assert record["min_obstacle_clearance_m"] > 0.0, record["epoch"]
    # Both memories are saved: the follower's bar force and each grip's torque.
    with np.load(tmp_path / results.MEMORY_FILE) as stored:
        assert sorted(str(name) for name in stored["arms"]) == ["left_torque", "right",
                                                                 "right_torque"]
        assert np.abs(stored["left_torque.weights"][2]).max() > 0.0
        assert np.abs(stored["left_torque.weights"][:2]).max() == 0.0  # only z is coupled
    ratio, description, met = analysis_carry.evaluate(read_summary(tmp_path))[TORQUE]
    assert f"peak torque about z of epoch {FAST_EPOCHS} over epoch 1's" in description
    assert met is False  # 3 of its 7 epochs
    # The grips' orientation: the rigid bar turns both grips alike, by the bar's own yaw (from
    # the grip positions; measured 3.25, 3.22, 3.24 deg), in every epoch; what the learning
    # changes is the turn the joint command asks for, which grows towards it (measured left
    # 1.37, 1.98, 2.34 deg, right 0.28, 0.75, 1.23 deg): the gap the torque comes from closes.
    for record in records:
        for arm in ("left", "right"):
            measured = record["carry_arms"][arm]["peak_grip_turn_z_deg"]
            assert measured == pytest.approx(record["peak_bar_yaw_deg"], abs=0.01)
            assert measured > 2.0
    for arm in ("left", "right"):
        commanded = [record["carry_arms"][arm]["peak_commanded_turn_z_deg"] for record in records]
        assert all(later > earlier for earlier, later in pairwise(commanded)), (arm, commanded)
        assert commanded[-1] < records[-1]["carry_arms"][arm]["peak_grip_turn_z_deg"]
    # `coupled-dmp plot` draws the grips' orientation paths beside the carry's figure.
    assert main(["plot", str(tmp_path)]) == 0
    for name in (f"{TORQUE}.png", f"{TORQUE}_orientation.png"):
        assert 20_000 < (tmp_path / name).stat().st_size < 400_000, name


def test_grip_turns_names_a_wrong_joints_choice():
    scenario = load_scenario(TORQUE)
    with pytest.raises(ValueError, match=r"joints must be one of \['commanded', 'measured'\], "
                                         r"got 'desired'"):
        analysis_carry.grip_turns(scenario, {}, "desired")
