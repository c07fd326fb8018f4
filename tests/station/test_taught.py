"""Motions taught by recorded demonstrations on the station: the scenario keys, their checks
before anything runs, the arm drawing a recorded stroke (and turning the tool as recorded), and
a goal that moves during the run."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from coupled_dmp.controllers.demonstration import load_demonstration, write_demonstration_csv
from coupled_dmp.controllers.dmp import minimum_jerk
from coupled_dmp.controllers.orientation import quaternion_exp, quaternion_multiply
from coupled_dmp.station.loop.control_loop import build_diagram
from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.loop.taught import MovingDemonstrationWarning
from coupled_dmp.station.runs import harness
from coupled_dmp.station.scenario import load_scenario

DATA = Path(__file__).resolve().parents[1] / "data" / "lasa"
SSHAPE = DATA / "lasa_sshape_0.csv"  # ends with the pen still moving
CSHAPE = DATA / "lasa_cshape_1.csv"  # from rest to rest
#: free-air's left arm with a short minimum-jerk motion (for its start pose).
STILL = ("{task: {arms: {left: {motion: {displacement_m: [0.0, -0.05, 0.0]}, coupling: {mode: "
         "none}, ilc: {enabled: false}}}}}")


def _left_motion(motion: str, extra: str = "") -> str:
    return ("{task: {settle_time_s: 0.3, arms: {left: {motion: " + motion + ", coupling: {mode: "
            "none}, ilc: {enabled: false}}}}" + extra + "}")


def _taught(file: Path | str, motion_keys: str = "", **demonstration: str) -> str:
    keys = "".join(f", {key}: {value}" for key, value in demonstration.items())
    return _left_motion("{demonstration: {file: " + str(file) + keys + "}" + motion_keys + "}")


def _run_one_epoch(scenario):
    diagram, parts = build_diagram(scenario)
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    parts.start_epoch(context)
    simulator.Initialize()
    simulator.AdvanceTo(parts.epoch_duration_s)
    return parts, parts.read_logs(context)


def test_the_arm_draws_a_recorded_stroke_as_taught():
    scenario = load_scenario("free-air", overrides_text=_taught(CSHAPE, ", duration_s: 6.0, "
                                                                        "n_kernels: 60"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", MovingDemonstrationWarning)
        plan = plan_task(scenario)["left"]
    taught = plan.taught
    # The stroke's own displacement from the arm's start, its times scaled to 6 s.
    recorded = load_demonstration(CSHAPE)
    np.testing.assert_allclose(plan.goal_m - plan.start_m,
                               recorded.position[-1] - recorded.position[0], atol=1e-12)
    assert taught.mean.t[-1] == pytest.approx(6.0) and taught.scale == pytest.approx(1.0, rel=1e-4)
    assert taught.fit_rms_m < 0.01 * taught.mean.extent_m
    parts, (times, signals) = _run_one_epoch(scenario)
    during = times <= 6.0
    demonstrated = np.stack([np.interp(times, taught.mean.t, taught.mean.position[:, axis])
                             for axis in range(3)], axis=1)
    error = np.linalg.norm(signals["left"]["measured_position"] - demonstrated, axis=1)[during]
    # The tool draws the 12 cm stroke within 2 mm (the fit, the IK's and the servo's lag).
    assert error.max() < 0.002, error.max()
    assert np.ptp(signals["left"]["measured_position"][:, :2], axis=0).max() > 0.11
    # It stops where the stroke does: nothing runs on past the recording's end.
    np.testing.assert_allclose(signals["left"]["measured_position"][-1], plan.goal_m, atol=0.001)


def test_a_recording_that_ends_moving_is_warned_about():
    scenario = load_scenario("free-air", overrides_text=_taught(SSHAPE))
    with pytest.warns(MovingDemonstrationWarning, match=r"lasa_sshape_0\.csv ends at \d+ mm/s "
                                                        r"\(2\d % of its peak speed"):
        plan_task(scenario)


def test_the_tool_turns_as_recorded(tmp_path):
    stroke = load_demonstration(CSHAPE)
    plan = plan_task(load_scenario("free-air", overrides_text=STILL))["left"]
    start = plan.orientation.ToQuaternion().wxyz()
    progress = stroke.t / stroke.duration_s
    # A 30 deg turn about world z, from rest to rest, on the tool's start orientation.
    turn = quaternion_exp(np.outer((1.0 - np.cos(np.pi * progress)) * math.radians(7.5),
                                   [0.0, 0.0, 1.0]))
    file = write_demonstration_csv(tmp_path / "turning.csv", stroke.t, 0.5 * stroke.position,
                                   quaternion_multiply(turn, start))
    scenario = load_scenario("free-air", overrides_text=_taught(file, ", n_kernels: 60"))
    plan = plan_task(scenario)["left"]
    assert plan.pose_dmp is not None and plan.pose_dmp.position is plan.dmp
    parts, (times, signals) = _run_one_epoch(scenario)
    plant, frame = plan.controller_plant, plan.tool_frame
    context = plant.CreateDefaultContext()
    angles = []
    for q in signals["left"]["state"][:, :7]:
        plant.SetPositions(context, q)
        rotation = frame.CalcPoseInWorld(context).rotation()
        angles.append(plan.orientation.InvertAndCompose(rotation).ToAngleAxis())
    final = angles[-1]
    # The tool ends turned 30 deg about world z (its start orientation is the pad down, so the
    # relative turn's axis is z in world and -z in the tool's own frame).
    assert math.degrees(final.angle()) == pytest.approx(30.0, abs=0.5)
    assert abs(final.axis()[2]) > 0.999
    # And it tracks the recorded turn all along.
    recorded = np.interp(times, stroke.t, np.degrees((1.0 - np.cos(np.pi * progress)) * 0.5
                                                     * math.radians(30.0)))
    measured = np.degrees([angle.angle() for angle in angles])
    assert np.max(np.abs(measured - recorded)) < 1.0, np.max(np.abs(measured - recorded))


def test_a_goal_schedule_moves_the_goal_during_the_run():
    schedule = ", goal_schedule: {times_s: [1.0], goals_m: [[0.6, 0.45, 1.15]]}"
    scenario = load_scenario("free-air", overrides_text=_left_motion(
        "{displacement_m: [0.0, -0.1, 0.0], duration_s: 2.0" + schedule + "}"))
    plan = plan_task(scenario)["left"]
    still = load_scenario("free-air", overrides_text=_left_motion(
        "{displacement_m: [0.0, -0.1, 0.0], duration_s: 2.0}"))
    _, (times, moved) = _run_one_epoch(scenario)
    _, (_, fixed) = _run_one_epoch(still)
    desired, reference = moved["left"]["desired_position"], fixed["left"]["desired_position"]
    # The same motion until the switch at 1 s (the update at 1 s is the first to see the new
    # goal, and shows at the next sample), then on to the new goal.
    before = times <= 1.0 + 1e-9
    np.testing.assert_allclose(desired[before], reference[before], rtol=0.0, atol=1e-12)
    assert np.linalg.norm(desired[~before][0] - reference[~before][0]) > 0.0
    np.testing.assert_allclose(desired[-1], [0.6, 0.45, 1.15], atol=0.002)
    np.testing.assert_allclose(reference[-1], plan.goal_m, atol=0.002)


def test_a_left_out_duration_is_the_recordings_and_the_summary_records_the_fit(tmp_path):
    files = [DATA / f"lasa_sshape_{index}.csv" for index in range(3)]
    listed = "[" + ", ".join(str(file) for file in files) + "]"
    scenario = load_scenario("free-air", overrides_text=_taught(listed, ", n_kernels: 60"))
    durations = [load_demonstration(file).duration_s for file in files]
    assert scenario.task.arms["left"].motion.duration_s == pytest.approx(np.mean(durations))
    with pytest.warns(MovingDemonstrationWarning):  # the pen moves at the ends of these
        records = harness.run_epochs(scenario, 1, tmp_path / "run", quiet=True)
    assert len(records) == 1
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    taught = summary["task"]["left"]["demonstration"]
    assert taught["files"] == [str(file) for file in files]
    # Three people's strokes, a few millimetres apart; the fit lies within their spread.
    assert 0.002 < taught["spread_rms_m"] < taught["spread_worst_m"]
    assert taught["fit_rms_m"] < taught["spread_rms_m"]


def test_a_relative_path_is_found_beside_the_scenario_file(tmp_path, monkeypatch):
    folder = tmp_path / "lab"
    folder.mkdir()
    (folder / "stroke.csv").write_text(CSHAPE.read_text())
    scenario_file = folder / "mine.yaml"
    document = load_scenario_yaml_with_stroke("stroke.csv")
    scenario_file.write_text(document)
    # A file of the same name in the current folder does not shadow the one beside the
    # scenario; a path only the current folder holds is found there.
    (tmp_path / "stroke.csv").write_text((DATA / "lasa_angle_0.csv").read_text())
    monkeypatch.chdir(tmp_path)
    scenario = load_scenario("mine", filename=scenario_file)
    assert scenario.task.arms["left"].motion.demonstration.file == str(folder / "stroke.csv")
    (tmp_path / "other.csv").write_text(CSHAPE.read_text())
    scenario_file.write_text(load_scenario_yaml_with_stroke("other.csv"))
    scenario = load_scenario("mine", filename=scenario_file)
    assert scenario.task.arms["left"].motion.demonstration.file == str(tmp_path / "other.csv")


def load_scenario_yaml_with_stroke(file: str) -> str:
    """A scenario file with one scenario, ``mine``: free-air's left arm drawing ``file``."""
    scenario = load_scenario("free-air")
    q0 = scenario.arms["left"].initial_positions_rad
    return (
        "mine:\n"
        "  model_drivers: {left: !IiwaDriver {control_mode: position_only, "
        "lcm_status_period: 0.001}}\n"
        "  arms:\n"
        "    left: {base: {xyz_m: [0.0, 0.4, 0.9]}, pedestal_width_m: 0.3, tool: pad,\n"
        f"           initial_positions_rad: {list(q0)}}}\n"
        "  task:\n"
        "    arms:\n"
        f"      left: {{motion: {{demonstration: {{file: {file}}}}}}}\n")


@pytest.mark.parametrize("text, message", [
    ("t,x,y,z\n0,0,0,0\n0.1,0,0,0\n0.05,0,0,0\n0.2,0,0,0\n", "times that do not increase"),
    ("t,x,y,z\n" + "".join(f"{0.1 * k},{0.001 * k},0,0\n" for k in range(40)),
     "too short for the kernels: 40 samples, and motion.n_kernels = 30 needs at least 60"),
])
def test_a_bad_demonstration_stops_the_cli_before_anything_runs(tmp_path, text, message):
    file = tmp_path / "demo.csv"
    if text is not None:
        file.write_text(text)
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, "-m", "coupled_dmp.experiments.cli", "run", "free-air", "--epochs", "1",
         "--out", str(out), "--scenario-text", _taught(file)],
        capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert "task.arms.left.motion.demonstration.file" in lines[0]
    assert str(file) in lines[0] and message in lines[0], lines[0]
    assert not out.exists()


def test_a_world_frame_demonstration_must_start_where_the_arm_does(tmp_path):
    recorded = load_demonstration(CSHAPE)
    start = plan_task(load_scenario("free-air", overrides_text=STILL))["left"].start_m
    away = write_demonstration_csv(tmp_path / "away.csv", recorded.t,
                                   recorded.position + start + [0.05, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"task\.arms\.left\.motion\.demonstration\.frame: "
                                         r"world: demonstration .*away\.csv starts at .* 0\.050 m "
                                         r"from the motion's start"):
        plan_task(load_scenario("free-air", overrides_text=_taught(away, frame="world")))
    here = write_demonstration_csv(tmp_path / "here.csv", recorded.t, recorded.position + start)
    plan = plan_task(load_scenario("free-air", overrides_text=_taught(here, frame="world")))
    np.testing.assert_allclose(plan["left"].goal_m, recorded.position[-1] + start, atol=1e-12)


def test_a_via_point_or_two_goals_with_a_recording_are_refused():
    for keys, message in ((", via_m: [0.6, 0.4, 1.1], via_time_s: 1.0", r"motion\.via_m"),
                          (", goal_m: [0.6, 0.3, 1.2], displacement_m: [0.0, -0.1, 0.0]",
                           r"at most one of the two given")):
        with pytest.raises(ValueError, match=message):
            load_scenario("free-air", overrides_text=_taught(CSHAPE, keys))


def test_coupling_and_learning_act_on_a_taught_motion_as_on_a_minimum_jerk_one(tmp_path):
    # contact-short's own motion, recorded at 200 Hz and given as a file: the force coupling
    # and the ILC see the same DMP (to the resampling and smoothing) and learn the same.
    times = np.linspace(0.0, 3.0, 601)
    line, _, _ = minimum_jerk(np.zeros(3), np.array([0.0, 0.0, -0.28]), 3.0, times)
    file = write_demonstration_csv(tmp_path / "line.csv", times, line)
    taught = load_scenario("contact-short", overrides_text=(
        "{task: {arms: {left: {motion: {demonstration: {file: " + str(file) + "}}}}}}"))
    assert taught.task.arms["left"].motion.displacement_m == [0.0, 0.0, -0.28]
    reference = harness.run_epochs(load_scenario("contact-short"), 2, tmp_path / "line",
                                   quiet=True)
    records = harness.run_epochs(taught, 2, tmp_path / "taught", quiet=True)
    for record, expected in zip(records, reference, strict=True):
        assert record["peak_force_N"] == pytest.approx(expected["peak_force_N"], rel=0.005)
        assert record["true_rms_force_error_N"] == pytest.approx(
            expected["true_rms_force_error_N"], rel=0.005)
    # And it learns: epoch 2 presses less than epoch 1.
    assert records[1]["peak_force_N"] < 0.8 * records[0]["peak_force_N"]
