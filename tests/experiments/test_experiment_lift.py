"""The bimanual box lift (Sec. IV-B): its metrics on synthetic epochs, a short real epoch, and
five short epochs learning to lift the box level."""

import json
import math
from itertools import pairwise

import numpy as np
import pytest

from coupled_dmp.experiments import lift as analysis_lift
from coupled_dmp.experiments.cli import main
from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.station.runs.results import read_results, read_summary
from coupled_dmp.station.scenario import load_scenario

# bimanual-lift shortened: the same 2 cm grasp in 0.8 s, then a 1.6 s lift to goals 3 / 4 cm
# apart in x / z (left +4 cm x, +8 cm z; right +1 cm x, +4 cm z), and 0.2 s to settle.
SHORT_LIFT = (
    "{task: {settle_time_s: 0.2, arms: {"
    "left: {motion: {via_time_s: 0.8, goal_m: [0.64, 0.14, 1.06], duration_s: 2.4}}, "
    "right: {motion: {via_time_s: 0.8, goal_m: [0.61, -0.14, 1.02], duration_s: 2.4}}}}}"
)
SHORT_HEIGHT_DIFFERENCE_M = 0.04
# bimanual-lift with the paper's via points, goals (0.2 m apart in z, 0.14 m in x) and gains, only
# faster: the grasp in 0.8 s instead of 1 s, the lift in 1.6 s instead of 5 s, 0.2 s to settle. Its
# final differences (31.5, 5.3, 1.2, 0.53, 0.42 mm in z) match those of the full 7 s run
# (docs/results.md: 31.4, 5.3, 1.2, 0.52, 0.40 mm) to 0.1 mm.
FAST_LIFT = (
    "{task: {settle_time_s: 0.2, arms: {"
    "left: {motion: {via_time_s: 0.8, duration_s: 2.4}}, "
    "right: {motion: {via_time_s: 0.8, duration_s: 2.4}}}}}"
)


def _quaternion(axis: list[float], angle_deg: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    half = math.radians(angle_deg) / 2.0
    return np.concatenate([[math.cos(half)], math.sin(half) * axis])


def _synthetic_epoch(n: int = 50, lift_m: float = 0.1, box_lift_m: float | None = None,
                     slip_z_m: float = 0.0, final_height_difference_m: float = 0.0,
                     tilt_about_x_deg: float = 0.0) -> dict[str, np.ndarray]:
    """Hands rising ``lift_m`` from the sides of a box at (0.6, 0, 0.98) m; the box rises
    ``box_lift_m`` (default with the hands) and slips ``slip_z_m`` down between them."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    left = np.array([0.6, 0.15, 0.98]) + s * [0.0, 0.0, lift_m + final_height_difference_m / 2]
    right = np.array([0.6, -0.15, 0.98]) + s * [0.0, 0.0, lift_m - final_height_difference_m / 2]
    box_lift = lift_m if box_lift_m is None else box_lift_m
    box = np.array([0.6, 0.0, 0.98]) + s * [0.0, 0.0, box_lift - slip_z_m]
    quaternion = np.array([_quaternion([1.0, 0.0, 0.0], tilt_about_x_deg * value)
                           for value in s[:, 0]])
    return {
        "time_s": np.linspace(0.0, 2.0, n),
        "left.measured_position_m": left,
        "right.measured_position_m": right,
        "left.wrist_force_n": np.tile([0.0, 30.0, -4.9], (n, 1)),
        "right.wrist_force_n": np.tile([0.0, -30.0, -4.9], (n, 1)),
        "box.position_m": box,
        "box.quaternion_wxyz": quaternion,
    }


def test_tilt_is_the_angle_from_level_whatever_the_heading():
    rolled = _quaternion([1.0, 0.0, 0.0], 10.0)
    turned = _quaternion([0.0, 0.0, 1.0], 30.0)
    pitched_after_turn = np.array([  # 30 deg about z, then 5 deg about the new y: q_z * q_y
        math.cos(math.radians(15)) * math.cos(math.radians(2.5)),
        -math.sin(math.radians(15)) * math.sin(math.radians(2.5)),
        math.cos(math.radians(15)) * math.sin(math.radians(2.5)),
        math.sin(math.radians(15)) * math.cos(math.radians(2.5)),
    ])
    tilt = analysis_lift.tilt_deg(np.array([rolled, turned, pitched_after_turn, -rolled * 3.0]))
    np.testing.assert_allclose(tilt, [10.0, 0.0, 5.0, 10.0], atol=1e-9)
    np.testing.assert_allclose(analysis_lift.yaw_deg(np.array([turned, pitched_after_turn])),
                               [30.0, 30.0], atol=1e-9)
    matrices = analysis_lift.rotation_matrices(np.array([rolled, pitched_after_turn]))
    for matrix in matrices:
        np.testing.assert_allclose(matrix @ matrix.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(matrix) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="non-zero"):
        analysis_lift.tilt_deg(np.zeros((1, 4)))


def test_a_box_lifted_with_the_hands_is_held_and_its_figures_are_read_off():
    metrics = analysis_lift.lift_metrics(_synthetic_epoch(
        final_height_difference_m=0.012, tilt_about_x_deg=2.3))
    assert metrics["object_dropped"] is False
    assert metrics["final_height_difference_m"] == pytest.approx(0.012)
    assert metrics["max_height_difference_m"] == pytest.approx(0.012)
    assert metrics["final_forward_difference_m"] == pytest.approx(0.0)
    assert metrics["final_object_tilt_deg"] == pytest.approx(2.3)
    assert metrics["object_lift_m"] == pytest.approx(0.1)
    assert metrics["hands_lift_m"] == pytest.approx(0.1)
    assert metrics["max_object_slip_m"] == pytest.approx(0.0, abs=1e-12)
    # Both pads pressed with 30 N along y; the line between the hands is 12 mm off level, and the
    # pads' vertical forces cancel along it.
    assert metrics["final_squeeze_force_N"] == pytest.approx(
        30.0 * math.cos(math.atan2(0.012, 0.3)), rel=1e-9)
    json.dumps(metrics)  # JSON-able for summary.json


def test_a_box_left_on_its_stand_or_slipping_out_counts_as_dropped():
    left_behind = analysis_lift.lift_metrics(_synthetic_epoch(box_lift_m=0.0))
    assert left_behind["object_dropped"] is True
    assert left_behind["max_object_slip_m"] == pytest.approx(0.1)
    slipped = analysis_lift.lift_metrics(_synthetic_epoch(slip_z_m=0.03))
    assert slipped["object_dropped"] is True  # 3 cm > SLIP_LIMIT_M, although still 7 cm up
    assert slipped["object_lift_m"] == pytest.approx(0.07)
    crept = analysis_lift.lift_metrics(_synthetic_epoch(slip_z_m=0.01))
    assert crept["object_dropped"] is False  # 1 cm of slip, below the 2 cm limit
    with pytest.raises(ValueError, match="box.quaternion_wxyz"):
        analysis_lift.lift_metrics({key: value for key, value in _synthetic_epoch().items()
                                    if key != "box.quaternion_wxyz"})


def _record(epoch: int, height: float, forward: float, tilt: float, dropped: bool) -> dict:
    return {"epoch": epoch, "final_height_difference_m": height,
            "final_forward_difference_m": forward, "final_object_tilt_deg": tilt,
            "object_dropped": dropped}


def test_evaluate_needs_every_target_and_five_epochs():
    records = [_record(1, 0.03, 0.02, 6.0, False)] + [
        _record(epoch, 0.004, -0.003, 0.8, False) for epoch in range(2, 6)]
    summary = {"scenario_name": "bimanual-lift", "epochs": records}
    reached, description, met = analysis_lift.evaluate(summary)["bimanual-lift"]
    assert met is True
    assert reached == pytest.approx(0.004)
    assert "4.0 / 3.0 mm" in description and "in no epoch" in description
    assert set(analysis_lift.evaluate(summary)) <= set(analysis_lift.TARGETS)

    dropped_once = {"epochs": [_record(1, 0.03, 0.02, 6.0, True)] + records[1:]}
    reached, description, met = analysis_lift.evaluate(dropped_once)["bimanual-lift"]
    assert met is False and "in epochs [1]" in description
    tilted = {"epochs": records[:-1] + [_record(5, 0.004, 0.003, 2.5, False)]}
    assert analysis_lift.evaluate(tilted)["bimanual-lift"][2] is False
    too_few = {"epochs": records[:3]}
    assert analysis_lift.evaluate(too_few)["bimanual-lift"][2] is False
    assert analysis_lift.evaluate({"epochs": []})["bimanual-lift"][2] is False


# ---------------------------------------------------------------------- one real, short epoch
@pytest.fixture(scope="module")
def short_lift(tmp_path_factory):
    out = tmp_path_factory.mktemp("bimanual_lift")
    scenario = load_scenario("bimanual-lift", overrides_text=SHORT_LIFT)
    records = run_experiment(scenario, 1, out, quiet=True, scenario_name="bimanual-lift")
    return out, records


def test_the_short_lift_keeps_the_box_and_couples_from_the_first_epoch(short_lift):
    out, records = short_lift
    summary = read_summary(out)
    record = summary["epochs"][0]
    assert record == records[0]
    for key in ("final_height_difference_m", "final_forward_difference_m",
                "final_object_tilt_deg", "object_dropped"):
        assert key in record
    assert record["object_dropped"] is False
    assert record["object_lift_m"] > 0.04  # the hands' midpoint rises ~6 cm
    assert record["max_object_slip_m"] < 0.005
    # Without coupling the hands would end 4 cm apart in height; the spring's feedback already
    # pulls them together in epoch 1, to beta_z / (beta_z + 2 c k) = 12 / 76 of it at rest.
    assert 0.0 < record["final_height_difference_m"] < 0.25 * SHORT_HEIGHT_DIFFERENCE_M
    assert record["final_squeeze_force_N"] > 15.0


def test_plot_draws_the_lift_figures_from_the_result_folder(short_lift, capsys):
    out, _ = short_lift
    assert main(["plot", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    names = ("bimanual-lift_distances.png", "bimanual-lift_snapshots.png",
             "bimanual-lift_box.png")
    assert sorted(printed) == sorted(str(out / name) for name in names)
    for name in names:
        data = (out / name).read_bytes()
        assert data.startswith(b"\x89PNG") and 10_000 < len(data) < 300_000
    summary, epochs = read_results(out)
    original = analysis_lift.original_paths(summary, epochs[0]["time_s"])
    # The uncoupled DMPs end at their goals: 4 cm apart in height.
    assert original["left"][-1, 2] - original["right"][-1, 2] == pytest.approx(
        SHORT_HEIGHT_DIFFERENCE_M, abs=1e-3)


# ---------------------------------------------------------------------- five fast real epochs
@pytest.fixture(scope="module")
def fast_lift(tmp_path_factory):
    out = tmp_path_factory.mktemp("bimanual_lift_epochs")
    scenario = load_scenario("bimanual-lift", overrides_text=FAST_LIFT)
    records = run_experiment(scenario, analysis_lift.TARGET_EPOCH, out, quiet=True,
                             scenario_name="bimanual-lift")
    return out, tuple(records)


def test_the_lift_learns_a_common_height_and_meets_its_target_on_epoch_five(fast_lift):
    out, records = fast_lift
    target = analysis_lift.TARGET_EPOCH
    assert len(records) == target
    heights = [abs(record["final_height_difference_m"]) for record in records]
    forwards = [abs(record["final_forward_difference_m"]) for record in records]
    # Measured |z| 31.5, 5.31, 1.22, 0.53, 0.42 mm and |x| 22.0, 3.74, 0.87, 0.38, 0.30 mm: both
    # shrink in every epoch.
    assert all(later < earlier for earlier, later in pairwise(heights)), heights
    assert all(later < earlier for earlier, later in pairwise(forwards)), forwards
    # Epoch 1 (feedback only) misses the 1 cm target: 31.5 mm (0.16 of the 0.2 m, as
    # beta_z / (beta_z + 2 c k) predicts); epoch 5 is under 1 mm in both (0.42 / 0.30 mm).
    assert heights[0] > 2.0 * analysis_lift.HEIGHT_DIFFERENCE_TARGET_M
    assert max(heights[-1], forwards[-1]) < 0.001
    # The box is held in every epoch: never dropped, slip at most 0.11 mm (measured), lifted
    # 0.148 m with the hands in every epoch; its tilt falls from 6.06 to 0.10 deg.
    for record in records:
        assert record["object_dropped"] is False
        assert record["max_object_slip_m"] < 0.001
        assert record["object_lift_m"] > 0.1
    assert records[0]["final_object_tilt_deg"] > analysis_lift.TILT_TARGET_DEG
    assert records[-1]["final_object_tilt_deg"] < 0.5
    # The box pivots on the pads' small patches: its tilt is that of the line between the pad
    # centres, atan(dz / distance across), in every epoch (measured within 0.06 deg;
    # docs/results.md, "Why there is no level-keeping lift", and tools/lift_tilt_probe.py).
    _, epochs = read_results(out)
    for record, arrays in zip(records, epochs, strict=True):
        gap = arrays["left.measured_position_m"][-1] - arrays["right.measured_position_m"][-1]
        line = math.degrees(math.atan2(abs(gap[2]), float(np.linalg.norm(gap[:2]))))
        assert record["final_object_tilt_deg"] == pytest.approx(line, abs=0.1), record["epoch"]
    summary = read_summary(out)
    reached, description, met = analysis_lift.evaluate(summary)["bimanual-lift"]
    assert met is True
    assert reached == pytest.approx(max(heights[-1], forwards[-1]))
    assert f"epoch {target} of {target}" in description and "in no epoch" in description
    # Judged before its target epoch the same run is not met, though epoch 4 is within every
    # target already (measured 0.53 / 0.38 mm, 0.12 deg).
    early = {**summary, "epochs": summary["epochs"][:target - 1]}
    assert analysis_lift.evaluate(early)["bimanual-lift"][2] is False
    first = {**summary, "epochs": summary["epochs"][:1]}
    assert analysis_lift.evaluate(first)["bimanual-lift"][2] is False
