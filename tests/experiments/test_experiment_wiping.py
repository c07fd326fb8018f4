"""Wiping the table with a rhythmic DMP (issue 26): the wipe-table scenario and its analysis.

The full runs (one epoch of 30 periods, 60 s simulated, about a minute each: ``coupled-dmp run
wipe-table --epochs 1 --out DIR``, the same with ``wipe-slope``) are not run here. Here each
scenario runs one epoch of 6 periods (12 s simulated, about 15 s), which shows the learning
period by period (the ILC updates at the end of each period inside the epoch); the analysis is
checked on synthetic arrays and its targets on synthetic summaries. A periodic run resumed and
the same run over LCM: ``tests/station/test_periodic_runs.py``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from coupled_dmp.controllers.periodic import PeriodicDMP
from coupled_dmp.experiments import wiping
from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.station.loop.force_loop import ContactRippleWarning
from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.scenario import SCENARIOS_FILE, load_scenario

NAME = "wipe-table"
BOARD_TOP_M = 0.90
TAUGHT_Z_M = 0.91
DESIRED_FORCE_N = 5.0
START_XY_M = np.array([0.6, 0.4])
CIRCLE_FILE = SCENARIOS_FILE.parent / "demonstrations" / "wipe_circle.csv"
RADIUS_M = 0.065
SHORT_PERIODS = 6
SHORT = f"task: {{arms: {{left: {{motion: {{periodic: {{periods: {SHORT_PERIODS}}}}}}}}}}}"


# ---------------------------------------------------------------------- the named scenario
def test_scenario_wipes_a_circle_on_the_board_taught_a_centimetre_above_it():
    scenario = load_scenario(NAME)
    task = scenario.task.arms["left"]
    assert scenario.task.analysis == "wiping"
    assert task.motion.periodic.frequency_hz is None  # estimated from the file
    assert task.motion.duration_s == pytest.approx(60.0, rel=1e-4)  # 30 periods of ~0.5 Hz
    assert task.coupling.coupled_axes == [False, False, True]
    assert task.coupling.desired_force.values_n[-1] == [0.0, 0.0, DESIRED_FORCE_N]
    (board,) = scenario.boxes.values()
    assert board.pose.xyz_m[2] + board.size_xyz_m[2] / 2 == pytest.approx(BOARD_TOP_M)
    combined = 2.0 * board.friction / (board.friction + 1.0)  # with the pad's rubber, 1.0
    assert 0.3 <= board.friction <= 0.5 and 0.3 <= combined <= 0.5
    with pytest.warns(ContactRippleWarning):
        plan = plan_task(scenario, NAME)["left"]
    assert isinstance(plan.dmp, PeriodicDMP) and plan.periodic
    assert plan.dmp.frequency_hz == pytest.approx(0.5, rel=1e-3)
    assert plan.tau == pytest.approx(1.0 / (2.0 * np.pi * 0.5), rel=1e-3)
    np.testing.assert_allclose(plan.start_m, [*START_XY_M, TAUGHT_Z_M], atol=1e-5)
    # The anchor: the circle's centre, about one radius in -x of the start (the hand's radius
    # is 63.1 mm at the first sample), at the taught height.
    np.testing.assert_allclose(plan.goal_m, [START_XY_M[0] - RADIUS_M, START_XY_M[1],
                                             TAUGHT_Z_M], atol=2.5e-3)
    (check,) = plan.arm_gain_checks  # at tau = 1/Omega: c = 0.0107 passes, damping > 0.2
    assert check.c == pytest.approx(0.0107) and check.damping_ratio > 0.2
    # Measured: c accepted up to 0.0153 m/N at tau = 1/Omega (3.0 m/N at tau = duration_s, 60 s).
    assert check.c_limit == pytest.approx(0.0153, abs=5e-4)
    # The uncoupled DMP's second period follows the demonstrated cycle within 1.5 mm.
    rollout = plan.dmp.rollout(0.005, 2.0 * plan.dmp.period)
    second = rollout.t > plan.dmp.period
    cycle = wiping.demonstrated_cycle(scenario, plan.start_m,
                                      2.0 * np.pi * plan.dmp.frequency_hz * rollout.t[second])
    assert np.abs(rollout.y[second] - cycle).max() < 1.5e-3


@pytest.mark.parametrize(("overrides", "key"), [
    ("motion: {periodic: {frequency_hz: -0.5}}", "motion.periodic.frequency_hz"),
    ("motion: {periodic: {periods: 0}}", "motion.periodic.periods"),
    ("motion: {duration_s: 10.0}", "motion.duration_s"),
    ("motion: {goal_m: [0.5, 0.4, 0.91]}", "motion.goal_m"),
    ("coupling: {desired_force: {variable: phase, breaks: [1.0]}}",
     "coupling.desired_force.variable"),
    ("ilc: {update: derivative}", "ilc.update"),
])
def test_bad_periodic_keys_are_refused_naming_the_key(overrides, key):
    with pytest.raises(ValueError, match=f"task.arms.left.{key}".replace(".", r"\.")):
        load_scenario(NAME, overrides_text=f"task: {{arms: {{left: {{{overrides}}}}}}}")


def test_a_demonstration_too_short_for_the_frequency_estimate_is_refused(tmp_path):
    t = np.arange(0.0, 2.5, 0.01)  # 1.25 periods of 0.5 Hz, fewer than the 1.5 needed
    samples = np.column_stack([t, 0.065 * np.cos(np.pi * t), 0.065 * np.sin(np.pi * t),
                               np.zeros_like(t)])
    path = tmp_path / "short.csv"
    np.savetxt(path, samples, delimiter=",", header="t,x,y,z", comments="")
    with pytest.raises(ValueError, match=r"motion\.periodic\.frequency_hz: left out.*1\.5"):
        load_scenario(NAME, overrides_text=(
            f"task: {{arms: {{left: {{motion: {{demonstration: {{file: '{path}'}}}}}}}}}}"))
    # Given, the frequency needs no estimate (and 1.25 periods hold one whole period).
    load_scenario(NAME, overrides_text=(
        f"task: {{arms: {{left: {{motion: {{demonstration: {{file: '{path}'}}, "
        "periodic: {frequency_hz: 0.5}}}}}"))


# ---------------------------------------------------------------------- the short run
def test_short_run_learns_the_force_period_by_period(tmp_path):
    scenario = load_scenario(NAME, overrides_text=SHORT)
    with pytest.warns(ContactRippleWarning):
        (record,) = run_experiment(scenario, 1, tmp_path, quiet=True,
                                   scenario_name=NAME)
    rms = record["wiping_period_true_rms_force_error_N"]
    lowest = record["wiping_period_true_min_force_N"]
    assert record["wiping_periods"] == SHORT_PERIODS
    # Measured (2026-12-24): RMS 5.0, 2.97, 0.50, 0.17, 0.12, 0.09 N; lowest force from period 3
    # 3.29 N; in-plane path within 3.5 mm at the same phase, 2.0 mm of the curve.
    assert rms[0] == pytest.approx(DESIRED_FORCE_N, abs=0.05)  # period 1 in the air
    assert all(later < earlier for earlier, later in zip(rms[1:5], rms[2:5]))
    assert rms[4] < 0.25 * rms[1] and max(rms[4:]) < wiping.RMS_TARGET_N
    assert min(lowest[2:]) > 2.0
    assert record["wiping_path_phase_max_error_from_m"] < wiping.PATH_TARGET_M
    assert record["wiping_path_curve_max_error_from_m"] < 0.003
    assert 0.3 < record["wiping_period_true_tangential_rms_force_N"][-1] / DESIRED_FORCE_N < 0.6
    written = wiping.draw_figures(tmp_path, json.loads((tmp_path / "summary.json").read_text()),
                                  [dict(np.load(tmp_path / "epoch_001.npz"))])
    assert [path.name for path in written] == [f"{NAME}.png", f"{NAME}_periods.png"]


# ---------------------------------------------------------------------- metrics, synthetic
def _synthetic_epoch(periods: int = 12, rate_hz: float = 200.0) -> dict[str, np.ndarray]:
    """Wipe-table-like arrays: the measured path on the demonstrated cycle, 3 mm outside it in
    x in period 4 only; a true normal force of 5 N with 0 N in period 1 and 5.4 N in period 6;
    a tangential force of 2 N in y; the sensor 0.1 N above the true force."""
    scenario = load_scenario(NAME)
    frequency = wiping.wiping_frequency_hz(scenario)
    period = 1.0 / frequency
    times = np.arange(round(periods * period * rate_hz) + 1) / rate_hz
    start = np.array([*START_XY_M, TAUGHT_Z_M])
    measured = wiping.demonstrated_cycle(scenario, start, 2.0 * np.pi * frequency * times)
    index = np.floor(times / period + 1e-9).astype(int) + 1  # the period of each sample
    measured[index == 4, 0] += 0.003
    true_force = np.zeros((times.size, 3))
    true_force[:, 2] = DESIRED_FORCE_N
    true_force[index == 1, 2] = 0.0
    true_force[index == 6, 2] = 5.4
    true_force[:, 1] = 2.0
    sensor = true_force + [0.0, 0.0, 0.1]
    error = sensor - [0.0, 0.0, DESIRED_FORCE_N]
    error[:, :2] = 0.0
    return {"time_s": times, "left.wrist_force_n": sensor, "left.force_error_n": error,
            "left.true_force_n": true_force, "left.measured_position_m": measured,
            "left.desired_position_m": np.tile(start, (times.size, 1))}


def test_epoch_metrics_per_period_of_synthetic_arrays():
    metrics = wiping.epoch_metrics(load_scenario(NAME), _synthetic_epoch())
    assert metrics["wiping_periods"] == 12
    rms = metrics["wiping_period_true_rms_force_error_N"]
    np.testing.assert_allclose(rms, [5.0, 0, 0, 0, 0, 0.4, 0, 0, 0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(metrics["wiping_period_true_min_force_N"],
                               [0.0] + [5.0] * 4 + [5.4] + [5.0] * 6)
    phase = metrics["wiping_period_path_phase_max_error_m"]
    assert phase[3] == pytest.approx(0.003, abs=1e-9) and max(phase[:3] + phase[4:]) < 1e-9
    assert 0.0025 < metrics["wiping_period_path_curve_max_error_m"][3] < 0.0031
    np.testing.assert_allclose(metrics["wiping_period_true_tangential_rms_force_N"], 2.0)
    assert metrics["wiping_max_rms_force_error_from_N"] == pytest.approx(0.4)
    assert metrics["wiping_min_force_from_N"] == pytest.approx(5.0)
    assert metrics["wiping_path_phase_max_error_from_m"] == pytest.approx(0.003, abs=1e-9)
    # Last ten periods (3-12) hold the 0.4 N period; the best ten (1-10 hold 5 N) ... 3-12 too.
    assert metrics["wiping_last_ten_rms_N"] == pytest.approx(0.04)
    assert metrics["wiping_best_ten_rms_N"] == pytest.approx(0.04)
    assert metrics["wiping_drift_ratio"] == pytest.approx(1.0)
    json.dumps(metrics, allow_nan=False)


def _summary(rms, lowest=5.0, path=0.003, curve=0.002, drift=1.1, periods=30):
    return {"scenario_name": NAME, "epochs": [{
        "wiping_periods": periods, "wiping_max_rms_force_error_from_N": rms,
        "wiping_min_force_from_N": lowest, "wiping_path_phase_max_error_from_m": path,
        "wiping_path_curve_max_error_from_m": curve, "wiping_drift_ratio": drift}]}


def test_evaluate_needs_every_target():
    ((value, text, met),) = wiping.evaluate(_summary(0.2)).values()
    assert value == 0.2 and met and "30 periods" in text
    for summary, words in ((_summary(0.5), "0.500 N (not met)"),
                           (_summary(0.2, lowest=0.5), "0.500 N (not met)"),
                           (_summary(0.2, path=0.0051), "5.10 mm at the same phase (not met"),
                           (_summary(0.2, drift=1.26), "1.260 (not met)"),
                           (_summary(0.2, drift=None, periods=8), "too few periods")):
        ((_, text, met),) = wiping.evaluate(summary).values()
        assert not met and words in text, text
    assert wiping.evaluate({"scenario_name": "draw-demonstration", "epochs": []}) == {}


def test_best_window_mean_is_the_smallest_mean_of_consecutive_periods():
    values = [5.0, 1.0, 0.2, 0.1, 0.1, 0.3]
    assert wiping.best_window_mean(values, 3) == pytest.approx(0.4 / 3)
    assert wiping.best_window_mean(values[:2], 3) == pytest.approx(3.0)


# ---------------------------------------------------------------------- the slope
def test_slope_short_run_learns_a_tilt_the_demonstration_does_not_know(tmp_path):
    scenario = load_scenario("wipe-slope", overrides_text=SHORT)
    normal = wiping.surface_normal(scenario)
    assert np.degrees(np.arccos(normal[2])) == pytest.approx(5.0)
    np.testing.assert_allclose(normal, [0.0, -np.sin(np.radians(5.0)), np.cos(np.radians(5.0))])
    assert wiping.surface_normal(load_scenario(NAME)).tolist() == [0.0, 0.0, 1.0]
    # The same demonstration and DMP as wipe-table's: only the board is turned.
    flat = load_scenario(NAME).task.arms["left"].motion
    assert scenario.task.arms["left"].motion.demonstration == flat.demonstration
    with pytest.warns(ContactRippleWarning):
        (record,) = run_experiment(scenario, 1, tmp_path, quiet=True, scenario_name="wipe-slope")
    rms = record["wiping_period_true_rms_force_error_N"]
    # Measured (2026-12-24): RMS 4.75, 3.01, 0.43, 0.24, 0.23, 0.18 N; lowest force from
    # period 3 2.68 N; path within 3.6 mm at the same phase.
    assert rms[4] < 0.1 * rms[1] and max(rms[4:]) < wiping.RMS_TARGET_N
    assert record["wiping_min_force_from_N"] > 2.0
    assert record["wiping_path_phase_max_error_from_m"] < wiping.PATH_TARGET_M
