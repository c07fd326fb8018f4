"""Drawing on the table with a force (issue 24): the draw-demonstration scenario and its analysis.

The full run (9 epochs of 8.5 s, about a minute: ``coupled-dmp run draw-demonstration
--epochs 9 --out DIR``) is not run here. Here the scenario runs three epochs of a shortened
stroke: the same recorded stroke from the same start, scaled by 3/8 in size (its goal 3/8 as
far) and in time (3 s instead of 8), so that the pad slides as fast as in the full run, c scaled
by the same 3/8 (c / tau unchanged: the force loop as stiff as the full one's) and the F_d ramp
shortened alike. The analysis' figures are checked against the saved arrays (the stroke read
from its file here) and on synthetic ones, the learning over the three epochs, and the targets'
verdicts on synthetic summaries.
"""

from __future__ import annotations

import json
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from coupled_dmp.experiments import drawing
from coupled_dmp.experiments.cli import main
from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.station.loop.force_loop import ContactRippleWarning
from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.runs import results
from coupled_dmp.station.scenario import SCENARIOS_FILE, load_scenario

NAME = "draw-demonstration"
#: The board's top face (m, world z) and the height the stroke is taught at, 1 cm above it.
BOARD_TOP_M = 0.90
TAUGHT_Z_M = 0.91
DESIRED_FORCE_N = 3.0
#: The pad's start in the table plane (m, world).
START_XY_M = np.array([0.6, 0.4])
#: The recorded stroke: LASA CShape demonstration 1, relative to its first sample (t, x, y, z).
STROKE_FILE = SCENARIOS_FILE.parent / "demonstrations" / "lasa_cshape_1.csv"
FULL_DURATION_S, FULL_RAMP_S, FULL_C = 8.0, 1.0, 0.27
#: The shortened stroke's scale (time and size alike).
SCALE = 3.0 / 8.0
SHORT_DURATION_S = FULL_DURATION_S * SCALE
SHORT_RAMP_S = FULL_RAMP_S * SCALE


def _recorded_stroke() -> tuple[np.ndarray, np.ndarray]:
    """(t (s), in-plane positions (m) relative to the first sample) of the stroke's file."""
    samples = np.loadtxt(STROKE_FILE, delimiter=",", comments="#", skiprows=2)
    return samples[:, 0], samples[:, 1:3]


def _stroke(times: np.ndarray, duration_s: float, scale: float) -> np.ndarray:
    """The stroke's in-plane demonstration (m, world) at ``times`` (s), read from the file
    here: its times stretched to ``duration_s``, its positions scaled by ``scale`` about the
    start (its goal ``scale`` times as far), linear between samples."""
    t, xy = _recorded_stroke()
    stretched = np.asarray(times, dtype=float) * (t[-1] / duration_s)
    return START_XY_M + scale * np.column_stack(
        [np.interp(stretched, t, xy[:, axis]) for axis in range(2)])


_SHORT_GOAL_XY_M = START_XY_M + SCALE * _recorded_stroke()[1][-1]
SHORT = (
    f"task: {{settle_time_s: 0.3, arms: {{left: {{"
    f"motion: {{duration_s: {SHORT_DURATION_S}, "
    f"goal_m: [{_SHORT_GOAL_XY_M[0]:.9f}, {_SHORT_GOAL_XY_M[1]:.9f}, {TAUGHT_Z_M}]}}, "
    f"coupling: {{c: {FULL_C * SCALE:.6f}, desired_force: {{breaks: [0.0, {SHORT_RAMP_S}]}}}}"
    f"}}}}}}")
SHORT_EPOCHS = 3


# ---------------------------------------------------------------------- the named scenario
def test_scenario_draws_on_a_compliant_board_taught_a_centimetre_above_it():
    scenario = load_scenario(NAME)
    task = scenario.task.arms["left"]
    assert scenario.task.analysis == "drawing"
    assert task.coupling.mode == "environment" and task.ilc.enabled
    assert Path(task.motion.demonstration.file) == STROKE_FILE.resolve()
    assert task.motion.demonstration.frame == "relative"
    assert task.motion.duration_s == FULL_DURATION_S
    assert task.coupling.coupled_axes == [False, False, True]
    assert task.coupling.desired_force.values_n[-1] == [0.0, 0.0, DESIRED_FORCE_N]
    (board,) = scenario.boxes.values()
    assert board.fixed
    assert board.pose.xyz_m[2] + board.size_xyz_m[2] / 2 == pytest.approx(BOARD_TOP_M)
    assert scenario.table.top_center.xyz_m[2] == pytest.approx(BOARD_TOP_M - board.size_xyz_m[2])
    # Friction of a real board under the rubber pad: Drake's combination with the pad's 1.0.
    combined = 2.0 * board.friction * 1.0 / (board.friction + 1.0)
    assert 0.3 <= board.friction <= 0.5 and 0.3 <= combined <= 0.5
    with pytest.warns(ContactRippleWarning, match="friction 0.3"):
        plan = plan_task(scenario, NAME)["left"]
    np.testing.assert_allclose(plan.start_m, [*START_XY_M, TAUGHT_Z_M], atol=1e-5)
    (check,) = plan.arm_gain_checks
    assert check.c == FULL_C and check.damping_ratio > 0.2
    assert drawing.stroke_window(scenario) == (FULL_RAMP_S, FULL_DURATION_S)
    times = np.linspace(0.0, FULL_DURATION_S, 801)
    path = drawing.demonstrated_path(scenario, plan.start_m, times)
    np.testing.assert_allclose(path[:, 2], TAUGHT_Z_M, atol=1e-5)  # the whole stroke taught
    # The recorded stroke, moved to the start only (its own goal) and stretched to 8 s:
    # measured 0.005 mm from the file's samples (the resampling and smoothing).
    np.testing.assert_allclose(path[:, :2], _stroke(times, FULL_DURATION_S, 1.0), atol=5e-5)
    assert plan.taught.scale == pytest.approx(1.0, abs=1e-5)
    with pytest.warns(ContactRippleWarning):
        short = plan_task(load_scenario(NAME, overrides_text=SHORT), NAME,
                          check_reachability=False)["left"]
    assert short.taught.scale == pytest.approx(SCALE, abs=5e-4)  # the start 1 um off (0.6, 0.4)


def test_the_stroke_starts_where_the_desired_force_is_full():
    scenario = load_scenario(NAME, overrides_text=(
        "task: {arms: {left: {coupling: {desired_force: {interpolation: previous, "
        "breaks: [0.0, 0.5, 2.0], values_n: [[0, 0, 0], [0, 0, 1.0], [0, 0, 3.0]]}}}}}"))
    assert drawing.stroke_window(scenario) == (2.0, FULL_DURATION_S)
    zero = load_scenario(NAME, overrides_text=(
        "task: {arms: {left: {coupling: {desired_force: {breaks: [0.0], "
        "values_n: [[0, 0, 0]]}}}}}"))
    with pytest.raises(ValueError, match="non-zero desired force"):
        drawing.stroke_window(zero)


# ---------------------------------------------------------------------- metrics, synthetic
def _synthetic_epoch(rate_hz: float = 200.0) -> dict[str, np.ndarray]:
    """A draw-demonstration-like epoch: the measured path 2 mm off the demonstration in y from
    2 s on (0 before) and 6 mm off in x at one sample at 0.5 s (before the stroke); a true
    normal force of 3 N with 3.4 N from 3 to 4 s and 0.2 N at one sample at 6 s; tangential force
    1.2 N in x; the sensor 0.1 N above the true force."""
    times = np.arange(0.0, 8.5 + 0.5 / rate_hz, 1.0 / rate_hz)
    start = np.array([*START_XY_M, TAUGHT_Z_M])
    measured = drawing.demonstrated_path(load_scenario(NAME), start, times)
    measured[:, 2] = 0.897
    measured[times >= 2.0, 1] += 0.002
    measured[np.argmin(np.abs(times - 0.5)), 0] += 0.006
    desired_force = np.minimum(times / FULL_RAMP_S, 1.0) * DESIRED_FORCE_N
    true_force = np.zeros((times.size, 3))
    true_force[:, 2] = DESIRED_FORCE_N
    true_force[(times >= 3.0) & (times < 4.0), 2] = 3.4
    true_force[np.argmin(np.abs(times - 6.0)), 2] = 0.2
    true_force[:, 0] = 1.2
    sensor = true_force + [0.0, 0.0, 0.1]
    error = np.zeros_like(sensor)
    error[:, 2] = sensor[:, 2] - desired_force
    return {"time_s": times, "left.wrist_force_n": sensor, "left.force_error_n": error,
            "left.true_force_n": true_force, "left.measured_position_m": measured,
            "left.desired_position_m": np.tile(start, (times.size, 1))}


def test_epoch_metrics_of_synthetic_arrays():
    arrays = _synthetic_epoch()
    metrics = drawing.epoch_metrics(load_scenario(NAME), arrays)
    times = arrays["time_s"]
    stroke = (times >= 1.0) & (times <= 8.0)
    normal = arrays["left.true_force_n"][:, 2]
    assert (metrics["drawing_normal_axis"], metrics["drawing_plane_axes"]) == ("z", "xy")
    assert (metrics["drawing_stroke_start_s"], metrics["drawing_stroke_end_s"]) == (1.0, 8.0)
    assert metrics["drawing_desired_force_N"] == pytest.approx(DESIRED_FORCE_N)
    assert metrics["drawing_true_rms_force_error_N"] == pytest.approx(
        np.sqrt(np.mean((normal[stroke] - DESIRED_FORCE_N) ** 2)))
    assert metrics["drawing_rms_force_error_N"] == pytest.approx(
        np.sqrt(np.mean((normal[stroke] + 0.1 - DESIRED_FORCE_N) ** 2)))
    assert metrics["drawing_true_min_force_N"] == pytest.approx(0.2)
    assert metrics["drawing_true_max_force_N"] == pytest.approx(3.4)
    assert metrics["drawing_contact_kept"] is False
    assert metrics["drawing_time_without_contact_s"] == pytest.approx(0.005)
    assert metrics["drawing_true_onset_s"] == 0.0
    # 2 mm off in y over most of the stroke; the 6 mm sample at 0.5 s is in the motion only.
    assert metrics["drawing_path_max_error_m"] == pytest.approx(0.002, abs=1e-9)
    assert metrics["drawing_path_rms_error_m"] == pytest.approx(
        0.002 * np.sqrt(np.mean(times[stroke] >= 2.0)), rel=1e-6)
    assert metrics["drawing_motion_path_max_error_m"] == pytest.approx(0.006, abs=1e-9)
    assert metrics["drawing_true_tangential_rms_force_N"] == pytest.approx(1.2)
    assert metrics["drawing_true_tangential_max_force_N"] == pytest.approx(1.2)
    assert metrics["drawing_friction_ratio"] == pytest.approx(1.2 / normal[stroke].mean())
    json.dumps(metrics, allow_nan=False)  # JSON-able, as the summary needs


def _summary(rms, path_max, min_force):
    return {"scenario_name": NAME, "epochs": [
        {"epoch": index + 1, "drawing_true_rms_force_error_N": e,
         "drawing_rms_force_error_N": e + 0.01, "drawing_motion_path_max_error_m": p,
         "drawing_true_min_force_N": f}
        for index, (e, p, f) in enumerate(zip(rms, path_max, min_force, strict=True))]}


def test_evaluate_needs_all_three_targets_at_epoch_nine():
    rms = [2.0, 1.0, 0.6, 0.45, 0.4, 0.35, 0.3, 0.3, 0.3]
    path = [0.001] * 9
    force = [0.0, 0.3, 2.0, 2.5, 2.8, 2.9, 2.9, 2.9, 2.9]  # contact lost in epochs 1-2 only
    ((value, text, met),) = drawing.evaluate(_summary(rms, path, force)).values()
    assert value == 0.3 and met and "epoch 9" in text and "epochs 3-9 2.000 N" in text
    ((_, _, met),) = drawing.evaluate(_summary(rms[:-1] + [0.5], path, force)).values()
    assert not met  # 0.5 N is not below 0.5 N
    ((_, text, met),) = drawing.evaluate(
        _summary(rms, path[:4] + [0.0051] + path[5:], force)).values()
    assert not met and "5.10 mm (not met)" in text
    ((_, text, met),) = drawing.evaluate(
        _summary(rms, path, force[:3] + [0.5] + force[4:])).values()
    assert not met and "0.500 N (not met)" in text
    ((value, text, met),) = drawing.evaluate(_summary(rms[:4], path[:4], force[:4])).values()
    assert value == 0.45 and not met and "epoch 4" in text  # too few epochs
    assert drawing.evaluate({"scenario_name": "contact-force", "epochs": []}) == {}
    assert set(drawing.TARGETS) == {NAME}


# ---------------------------------------------------------------------- three short epochs
@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """(result folder, records) of SHORT_EPOCHS shortened epochs, run once."""
    out = tmp_path_factory.mktemp(NAME)
    scenario = load_scenario(NAME, overrides_text=SHORT)
    with pytest.warns(ContactRippleWarning):
        records = run_experiment(scenario, SHORT_EPOCHS, out, quiet=True, scenario_name=NAME)
    return out, tuple(records)


def test_short_run_learns_the_normal_force_and_keeps_contact(short_run):
    out, records = short_run
    errors = [record["drawing_true_rms_force_error_N"] for record in records]
    # Measured 1.320, 0.173, 0.052 N: falling every epoch; the feedback alone (epoch 1) leaves
    # the pad pressing 1.68 N on average, the offset c e / beta_z of the DMP being short of the
    # 1 cm gap plus the board's 3 mm dent.
    assert all(later < earlier for earlier, later in pairwise(errors)), errors
    assert errors[0] > 1.0 and errors[-1] < 0.1 * errors[0], errors
    assert records[-1]["drawing_true_mean_force_N"] == pytest.approx(DESIRED_FORCE_N, abs=0.1)
    # Never a loss of contact over the stroke (lowest true force measured 1.57, 2.69, 2.58 N).
    assert all(record["drawing_contact_kept"] for record in records)
    assert records[-1]["drawing_true_min_force_N"] > 2.0
    # Friction: the tangential force over the normal is the board and pad's combined 0.46.
    assert records[-1]["drawing_friction_ratio"] == pytest.approx(2 * 0.3 / 1.3, abs=0.03)
    summary, _ = results.read_results(out)
    ((value, text, met),) = drawing.evaluate(summary).values()
    assert value == errors[-1] and f"epoch {SHORT_EPOCHS}" in text and met is False


def test_short_run_figures_are_those_of_the_saved_arrays(short_run):
    # The force error from the plant's force and the scenario's own ramp, and the path error from
    # the measured path and the minimum-jerk stroke written out here, not from the analysis.
    out, records = short_run
    for number, record in enumerate(records, start=1):
        with np.load(out / f"epoch_{number:03d}.npz") as data:
            times = data["time_s"]
            normal = data["left.true_force_n"][:, 2]
            measured = data["left.measured_position_m"][:, :2]
        stroke = (times >= SHORT_RAMP_S - 1e-9) & (times <= SHORT_DURATION_S + 1e-9)
        assert record["drawing_true_rms_force_error_N"] == pytest.approx(
            np.sqrt(np.mean((normal[stroke] - DESIRED_FORCE_N) ** 2)), rel=1e-9)
        assert record["drawing_true_min_force_N"] == pytest.approx(normal[stroke].min())
        motion = times <= SHORT_DURATION_S + 1e-9
        demonstrated = _stroke(times[motion], SHORT_DURATION_S, SCALE)
        distance = np.linalg.norm(measured[motion] - demonstrated, axis=1)
        # Within the 0.02 mm between the file's samples and the resampled, smoothed stroke.
        assert record["drawing_motion_path_max_error_m"] == pytest.approx(distance.max(),
                                                                          abs=5e-5)
        # Measured 0.91, 1.17, 1.20 mm: the pad follows the stroke well within the 5 mm target.
        assert record["drawing_motion_path_max_error_m"] < 0.002
        assert record["drawing_demonstration_length_m"] == pytest.approx(
            record["drawing_path_length_m"], rel=0.05)


def test_short_run_figures_are_drawn_from_the_result_folder(short_run, capsys,
                                                            assert_real_png):
    out, _ = short_run
    assert main(["plot", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    expected = [out / f"{NAME}.png", out / f"{NAME}_epochs.png"]
    assert [Path(line) for line in printed] == expected
    for path in expected:
        image = assert_real_png(path)
        assert image.shape[0] > 600 and image.shape[1] > 600
        assert path.stat().st_size < 300_000
