"""Wiping with both arms (issue 26's bimanual task): ``wipe-bimanual``, its second coupling and
its analysis.

The full run (one epoch of 30 periods, 60 s simulated: ``coupled-dmp run wipe-bimanual --epochs
1 --out DIR``) is not run here. Here one epoch of 6 periods (12 s simulated) shows both arms
learning their force and the follower learning its place relative to the leader, period by
period; the refusals of the second coupling's keys are checked on the loaded scenario, the
targets on synthetic summaries.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from coupled_dmp.experiments import wiping, wiping_bimanual
from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.station.loop.force_loop import ContactRippleWarning
from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.runs.results import MEMORY_FILE
from coupled_dmp.station.scenario import load_scenario

NAME = "wipe-bimanual"
SHORT_PERIODS = 6
_PERIODS = f"{{motion: {{periodic: {{periods: {SHORT_PERIODS}}}}}}}"
SHORT = f"task: {{arms: {{left: {_PERIODS}, right: {_PERIODS}}}}}"
D_D = [0.0, -0.8, 0.0]


def _right(overrides: str) -> str:
    return f"task: {{arms: {{right: {{{overrides}}}}}}}"


def test_scenario_presses_with_both_arms_and_springs_the_right_to_the_left():
    scenario = load_scenario(NAME)
    assert scenario.task.analysis == "wiping-bimanual"
    left, right = scenario.task.arms["left"], scenario.task.arms["right"]
    for task in (left, right):
        assert task.coupling.mode == "environment"
        assert task.coupling.coupled_axes == [False, False, True]
        assert task.coupling.desired_force.values_n[-1] == [0.0, 0.0, 5.0]
        assert task.motion.periodic.frequency_hz == 0.5
    assert left.second_coupling is None
    spring = right.second_coupling
    assert spring.mode == "virtual_spring" and spring.coupled_axes == [True, True, False]
    assert spring.desired_distance_m == D_D and spring.leader_follower == 1.0
    assert right.second_ilc.l == 1.0 and right.second_ilc.q_filter_hz == 2.0
    assert left.motion.demonstration.file != right.motion.demonstration.file
    assert wiping_bimanual.bimanual_arms(scenario) == ("left", "right")
    with pytest.warns(ContactRippleWarning):
        plans = plan_task(scenario, NAME)
    # Both pads start on their circles 1 cm above the board (top 0.90 m), d_d apart.
    np.testing.assert_allclose(plans["right"].start_m - plans["left"].start_m, D_D, atol=1e-6)
    assert plans["left"].start_m[2] == pytest.approx(0.91, abs=1e-5)
    assert plans["left"].second_gain_check is None
    assert plans["right"].gain_check is not None and plans["right"].second_gain_check is not None
    # The spring's loop: c k = 0.05 * 200 at tau = 1/Omega.
    assert plans["right"].second_gain_check.loop_gain == pytest.approx(
        0.05 * 200 * (1.0 / 200.0) / plans["right"].tau, rel=1e-9)
    assert [check.c for check in plans["right"].arm_gain_checks] == [0.0107]


@pytest.mark.parametrize(("overrides", "key", "words"), [
    ("second_coupling: {coupled_axes: [true, true, true]}", "second_coupling.coupled_axes",
     "both couple z"),
    ("second_coupling: {mode: none}", "second_coupling.mode", "other than 'none'"),
    ("second_coupling: {c: -0.05}", "second_coupling.c", "> 0"),
    ("coupling: {mode: none}", "coupling.mode", "while task.arms.right.second_coupling"),
    ("second_ilc: {update: derivative}", "second_ilc.update", "periodic"),
    ("second_ilc: {l: 0.0}", "second_ilc.l", "> 0"),
])
def test_bad_second_coupling_keys_are_refused_naming_the_key(overrides, key, words):
    with pytest.raises(ValueError, match=f"task.arms.right.{key}".replace(".", r"\.")) as raised:
        load_scenario(NAME, overrides_text=_right(overrides))
    assert words in str(raised.value)


def test_a_second_ilc_without_a_second_coupling_and_a_spring_on_one_arm_are_refused():
    with pytest.raises(ValueError, match=r"task\.arms\.left\.second_ilc.*second_coupling"):
        load_scenario(NAME, overrides_text=(
            "task: {arms: {left: {second_ilc: {enabled: true}}}}"))
    with pytest.raises(ValueError, match=r"task\.arms\.left\.second_coupling\.mode.*two arms"):
        load_scenario("wipe-table", overrides_text=(
            "task: {arms: {left: {second_coupling: {mode: virtual_spring, "
            "coupled_axes: [true, true, false]}}}}"))


# ---------------------------------------------------------------------- the short run
def test_short_run_learns_both_forces_and_the_place_relative_to_the_leader(tmp_path):
    scenario = load_scenario(NAME, overrides_text=SHORT)
    with pytest.warns(ContactRippleWarning):
        (record,) = run_experiment(scenario, 1, tmp_path, quiet=True, scenario_name=NAME)
    assert record["wiping_periods"] == SHORT_PERIODS
    assert (record["wiping_leader"], record["wiping_follower"]) == ("left", "right")
    # Measured (2026-12-24): RMS per period left 5.0, 1.14, 0.60, 0.27, 0.16, 0.14 N and right
    # 5.0, 1.38, 0.60, 0.31, 0.16, 0.12 N; lowest force from period 3 2.84 / 3.05 N; the right
    # pad's largest distance from its place 10.9, 5.9, 3.4, 1.9, 1.2, 0.8 mm.
    for arm in ("left", "right"):
        figures = record["wiping_arms"][arm]
        rms = figures["wiping_period_true_rms_force_error_N"]
        assert rms[0] == pytest.approx(5.0, abs=0.05)  # period 1 in the air
        assert rms[4] < 0.25 * rms[1] and max(rms[4:]) < wiping.RMS_TARGET_N
        assert figures["wiping_min_force_from_N"] > 2.0
    relative = record["wiping_period_relative_max_error_m"]
    # Taught circles of 0.13 and 0.11 m: the spring alone leaves the right pad 10.9 mm off in
    # period 1; its ILC takes that down period by period.
    assert relative[0] > 0.008
    assert all(later < earlier for earlier, later in zip(relative, relative[1:]))
    assert relative[-1] < 0.15 * relative[0]
    assert record["wiping_relative_max_error_from_m"] < wiping_bimanual.RELATIVE_TARGET_M
    assert record["wiping_path_phase_max_error_from_m"] < wiping.PATH_TARGET_M
    # The second coupling's own memory is saved, learned on x and y only.
    with np.load(tmp_path / MEMORY_FILE) as saved:
        assert "right_second" in set(saved["arms"].tolist())
    arrays = dict(np.load(tmp_path / "epoch_001.npz"))
    learned = arrays["right.learned_coupling_m"]
    assert np.abs(learned[:, :2]).max() > 0.05 and np.abs(arrays["left.learned_coupling_m"][
        :, :2]).max() == 0.0
    written = wiping_bimanual.draw_figures(
        tmp_path, json.loads((tmp_path / "summary.json").read_text()), [arrays])
    assert [path.name for path in written] == [f"{NAME}.png", f"{NAME}_periods.png"]


# ---------------------------------------------------------------------- the targets
def _summary(rms=0.1, lowest=4.0, path=0.003, relative=0.001, drift=1.1, periods=30):
    arm = {"wiping_max_rms_force_error_from_N": rms, "wiping_min_force_from_N": lowest}
    return {"scenario_name": NAME, "epochs": [{
        "wiping_periods": periods, "wiping_leader": "left", "wiping_follower": "right",
        "wiping_arms": {"left": arm, "right": arm},
        "wiping_max_rms_force_error_from_N": rms, "wiping_min_force_from_N": lowest,
        "wiping_path_phase_max_error_from_m": path, "wiping_relative_max_error_from_m": relative,
        "wiping_drift_ratio": drift}]}


def test_evaluate_needs_every_target_of_both_arms():
    ((value, text, met),) = wiping_bimanual.evaluate(_summary()).values()
    assert value == 0.1 and met and "30 periods" in text
    for summary, words in ((_summary(rms=0.5), "0.500 N (not met)"),
                           (_summary(lowest=0.5), "0.500 N (not met)"),
                           (_summary(path=0.0051), "5.10 mm (not met)"),
                           (_summary(relative=0.0051), "5.10 mm (not met)"),
                           (_summary(drift=1.26), "1.260 (not met)"),
                           (_summary(drift=None, periods=8), "too few periods")):
        ((_, text, met),) = wiping_bimanual.evaluate(summary).values()
        assert not met and words in text, text
    assert wiping_bimanual.evaluate({"scenario_name": "wipe-table", "epochs": []}) == {}


def test_the_analysis_needs_a_follower_and_one_frequency():
    with pytest.raises(ValueError, match="exactly one of them following"):
        wiping_bimanual.bimanual_arms(load_scenario("wipe-table"))
    with pytest.raises(ValueError, match="one frequency"):
        wiping_bimanual.bimanual_arms(load_scenario(NAME, overrides_text=_right(
            "motion: {periodic: {frequency_hz: 0.25, periods: 15}}")))
