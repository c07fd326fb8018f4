"""The long-learning criterion: no epoch after the best of the first ten 25 % above it."""

from __future__ import annotations

import pytest

from coupled_dmp.experiments.targets import stays_learned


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
