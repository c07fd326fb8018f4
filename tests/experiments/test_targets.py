"""The long-learning criterion (no epoch after the best of the first ten 25 % above it) and the
figure it judges."""

from __future__ import annotations

import pytest

from coupled_dmp.experiments.targets import long_learning_figure, stays_learned


def test_a_later_epoch_within_a_quarter_of_the_best_is_met():
    values = [10.0, 5.0, 3.0, 2.0, 2.2, 2.1, 2.0, 1.9, 2.0, 2.1, 2.3, 2.37]
    verdict = stays_learned(values)
    assert (verdict["best"], verdict["best_epoch"]) == (1.9, 8)
    assert (verdict["worst_after"], verdict["worst_epoch"]) == (2.37, 12)
    assert verdict["ratio"] == pytest.approx(2.37 / 1.9) and verdict["met"]


def test_an_epoch_more_than_a_quarter_above_the_best_is_not_met():
    values = [10.0, 5.0, 3.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.6]
    verdict = stays_learned(values)
    assert verdict["best_epoch"] == 4 and verdict["worst_epoch"] == 11
    assert verdict["ratio"] == pytest.approx(1.3) and not verdict["met"]


def test_the_best_is_taken_from_the_first_ten_only():
    values = [4.0] * 10 + [1.0, 4.5]
    verdict = stays_learned(values)
    assert verdict["best"] == 4.0 and verdict["best_epoch"] == 1
    assert verdict["worst_after"] == 4.5 and verdict["met"]


def _summary(values_n):
    coupling = {"coupling": {"desired_force": {"values_n": values_n}}}
    return {"scenario": {"task": {"analysis": "contact", "arms": {"left": coupling}}}}


def test_long_learning_figure_is_what_each_target_is_judged_on():
    contact = {"contact_true_rms_force_error_N": 0.2, "contact_true_peak_force_N": 1.5,
               "true_peak_force_N": 9.0}
    assert long_learning_figure(_summary([[0, 0, 0], [0, 0, 4.0]]), contact) == 0.2
    assert long_learning_figure(_summary([[0, 0, 0]]), contact) == 1.5
    lift = {"final_height_difference_m": -0.003, "final_forward_difference_m": 0.001}
    assert long_learning_figure(_summary([[0, 0, 0]]), lift) == 0.003
    carry = {"true_peak_bar_force_N": 1.8, "true_peak_force_N": 51.0}
    assert long_learning_figure(_summary([[0, 0, 0]]), carry) == 1.8
    assert long_learning_figure(_summary([[0, 0, 0]]), {"max_distance_error_m": 0.001}) == 0.001
    assert long_learning_figure(_summary([[0, 0, 0]]), {"true_peak_force_N": 20.0}) == 20.0
    with pytest.raises(ValueError, match="hold-bar: no figure to judge"):
        long_learning_figure(_summary([[0, 0, 0]]), {"epoch": 1}, "hold-bar")
