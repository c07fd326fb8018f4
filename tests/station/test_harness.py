"""The epoch harness (station/runs/harness.py) and the ``run``/``list`` commands, headless.

Short task scenarios of station/scenario/scenarios.yaml, 3.5 s of simulated time per epoch at most.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from coupled_dmp.experiments.cli import main
from coupled_dmp.station.loop.task import fit_motion_dmp, plan_task
from coupled_dmp.station.runs import harness
from coupled_dmp.station.runs.harness import BlowUpError, run_epochs
from coupled_dmp.station.runs.results import load_memories, read_summary
from coupled_dmp.station.scenario import apply_overrides, load_scenario
from coupled_dmp.station.scenario.loading import upgrade_saved_scenario

SPRING = "bimanual-spring-short"
#: contact-short at 30 Hz, with a c the gain checks accept there (c < 0.0038 m/N).
CONTACT_SHORT_30_HZ = "{controller_rate_hz: 30, task: {arms: {left: {coupling: {c: 0.003}}}}}"
ARRAY_NAMES = ("phase", "desired_position_m", "measured_position_m", "wrist_force_n",
               "wrist_torque_nm", "velocity_coupling_m", "acceleration_coupling_m",
               "force_error_n", "learned_coupling_m", "joint_positions_rad",
               "joint_velocities_rad_s", "joint_command_rad")


def _weights(out_dir: Path) -> dict[str, np.ndarray]:
    with np.load(out_dir / "ilc_memory.npz") as stored:
        return {key: stored[key] for key in stored.files if key.endswith(".weights")}


def _snapshot(out_dir: Path) -> dict[str, bytes]:
    return {path.name: path.read_bytes() for path in sorted(out_dir.iterdir())}


@pytest.fixture(scope="module")
def contact_run(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("contact")
    return out_dir, run_epochs(load_scenario("contact-short"), 3, out_dir, quiet=True,
                               scenario_name="contact-short")


@pytest.fixture(scope="module")
def spring_run(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("spring")
    return out_dir, run_epochs(load_scenario(SPRING), 3, out_dir, quiet=True,
                               scenario_name=SPRING)


def test_contact_peak_force_falls_epoch_over_epoch(contact_run):
    _, records = contact_run
    peaks = [record["peak_force_N"] for record in records]
    errors = [record["rms_force_error_N"] for record in records]
    assert peaks[0] > 10.0  # the pad really hits the box in the first epoch
    assert peaks[0] > peaks[1] > peaks[2], peaks
    assert errors[0] > errors[1] > errors[2], errors


def test_every_epoch_is_saved_with_its_samples_memory_and_summary(contact_run):
    out_dir, records = contact_run
    assert {path.name for path in out_dir.iterdir()} == {
        "epoch_001.npz", "epoch_002.npz", "epoch_003.npz", "ilc_memory.npz", "summary.json"}
    summary = read_summary(out_dir)
    assert summary["scenario_name"] == "contact-short"
    assert summary["scenario"]["task"]["arms"]["left"]["coupling"]["mode"] == "environment"
    assert summary["epochs"] == records
    for record in records:
        for key in ("epoch", "sim_time_s", "wall_time_s", "peak_force_N", "rms_force_error_N"):
            assert key in record
        assert record["sim_time_s"] == pytest.approx(3.5)
    with np.load(out_dir / "epoch_002.npz") as epoch:
        n = epoch["time_s"].size
        assert n == 701  # 3.5 s at 200 Hz, both ends
        for name in ARRAY_NAMES:
            assert epoch[f"left.{name}"].shape[0] == n
        # Epoch 2 applies what epoch 1 learned, on z only.
        learned = epoch["left.learned_coupling_m"]
        assert np.abs(learned[:, 2]).max() > 1e-3
        assert not np.any(learned[:, :2])
        force = epoch["left.wrist_force_n"]
        assert np.linalg.norm(force, axis=1).max() == pytest.approx(records[1]["peak_force_N"])
    weights = _weights(out_dir)["left.weights"]
    assert weights.shape == (3, 30) and np.abs(weights[2]).max() > 0.0


def test_virtual_spring_distance_error_falls_epoch_over_epoch(spring_run):
    _, records = spring_run
    errors = [record["max_distance_error_m"] for record in records]
    assert errors[0] > 0.02  # uncoupled the goals differ by (5, 0, 8) cm
    assert errors[0] > errors[1] > errors[2], errors
    assert errors[2] < 0.5 * errors[0]
    rms = [record["rms_distance_error_m"] for record in records]
    assert rms[0] > rms[1] > rms[2], rms


def test_the_leader_path_does_not_change(tmp_path):
    name = "bimanual-spring-short-leader"
    scenario = load_scenario(name)
    records = run_epochs(scenario, 2, tmp_path, quiet=True, scenario_name=name)
    with (np.load(tmp_path / "epoch_001.npz") as first,
          np.load(tmp_path / "epoch_002.npz") as second):
        np.testing.assert_array_equal(first["left.desired_position_m"],
                                      second["left.desired_position_m"])
        np.testing.assert_array_equal(first["left.measured_position_m"],
                                      second["left.measured_position_m"])
        assert np.abs(second["right.desired_position_m"]
                      - first["right.desired_position_m"]).max() > 5e-3
        # The leader is the uncoupled DMP itself.
        plan = plan_task(scenario, name, check_reachability=False)["left"]
        dt = 1.0 / scenario.controller_rate_hz
        times = first["time_s"]
        rollout = fit_motion_dmp(plan.task.motion, plan.start_m, plan.goal_m).rollout(
            dt, (times.size - 1) * dt)
        np.testing.assert_allclose(first["left.desired_position_m"][1:], rollout.y, atol=1e-9)
    assert records[1]["max_distance_error_m"] < records[0]["max_distance_error_m"]


def test_resuming_an_interrupted_run_gives_the_memory_of_an_uninterrupted_one(
        spring_run, tmp_path, monkeypatch):
    reference_dir, reference = spring_run
    scenario = load_scenario(SPRING)
    run_epochs(scenario, 2, tmp_path, quiet=True, scenario_name=SPRING)
    after_two = _snapshot(tmp_path)

    # The run is killed half-way through epoch 3: nothing it saved changes.
    simulate = harness._simulate_epoch

    def killed(simulator, parts, epoch):
        if epoch == 3:
            simulator.AdvanceTo(1.0)
            raise KeyboardInterrupt
        simulate(simulator, parts, epoch)

    monkeypatch.setattr(harness, "_simulate_epoch", killed)
    with pytest.raises(KeyboardInterrupt):
        run_epochs(scenario, 3, tmp_path, resume=True, quiet=True, scenario_name=SPRING)
    assert _snapshot(tmp_path) == after_two
    monkeypatch.setattr(harness, "_simulate_epoch", simulate)

    records = run_epochs(scenario, 3, tmp_path, resume=True, quiet=True, scenario_name=SPRING)
    assert [record["epoch"] for record in records] == [1, 2, 3]
    for key, value in _weights(reference_dir).items():
        np.testing.assert_allclose(_weights(tmp_path)[key], value, rtol=0, atol=1e-12)
    for mine, theirs in zip(records, reference):
        assert mine["max_distance_error_m"] == pytest.approx(theirs["max_distance_error_m"],
                                                             abs=1e-9)
    # A memory saved just before a kill, ahead of the summary, is rolled back on loading.
    rolled_back = load_memories(reference_dir / "ilc_memory.npz", 2)
    with np.load(tmp_path / "ilc_memory.npz") as stored:
        np.testing.assert_array_equal(rolled_back["left"].weights_, stored["left.history"][2])
    assert rolled_back["left"].n_epochs == 2


def test_resuming_with_another_scenario_or_overwriting_is_refused(spring_run):
    out_dir, _ = spring_run
    before = _snapshot(out_dir)
    changed = apply_overrides(load_scenario(SPRING), "task: {arms: {left: {coupling: {c: 0.04}}}}")
    with pytest.raises(ValueError, match=r"scenario differs .*task\.arms\.left\.coupling\.c: "
                                         r"0\.05 -> 0\.04"):
        run_epochs(changed, 4, out_dir, resume=True, quiet=True, scenario_name=SPRING)
    with pytest.raises(ValueError, match=r"scenario name: 'bimanual-spring-short' -> 'other'"):
        run_epochs(load_scenario(SPRING), 4, out_dir, resume=True, quiet=True,
                   scenario_name="other")
    with pytest.raises(ValueError, match=r"already holds results .*pass resume=True"):
        run_epochs(load_scenario(SPRING), 4, out_dir, quiet=True, scenario_name=SPRING)
    # Nothing to add: the saved records come back, nothing is simulated or written.
    records = run_epochs(load_scenario(SPRING), 3, out_dir, resume=True, quiet=True,
                         scenario_name=SPRING)
    assert len(records) == 3
    assert _snapshot(out_dir) == before


def test_a_run_saved_with_the_lead_in_samples_still_resumes(spring_run, tmp_path):
    # A folder saved before ilc.lead_s existed holds each arm's lead as ilc.lead_samples: 1 (the
    # next sample). It is the scenario of today's lead_s: 0, so it resumes.
    out_dir, _ = spring_run
    old = tmp_path / "old"
    shutil.copytree(out_dir, old)
    summary = json.loads((old / "summary.json").read_text())
    for arm in summary["scenario"]["task"]["arms"].values():
        assert arm["ilc"].pop("lead_s") == 0.0
        arm["ilc"]["lead_samples"] = 1
    (old / "summary.json").write_text(json.dumps(summary))
    records = run_epochs(load_scenario(SPRING), 3, old, resume=True, quiet=True,
                         scenario_name=SPRING)
    assert len(records) == 3
    # A lead of several samples is the time it spanned at the saved rate.
    saved = {"controller_rate_hz": 200.0,
             "task": {"arms": {"left": {"ilc": {"lead_samples": 6, "q": 0.99}}}}}
    upgraded = upgrade_saved_scenario(saved)
    assert upgraded["task"]["arms"]["left"]["ilc"] == {"lead_s": 6 / 200.0, "q": 0.99}
    assert saved["task"]["arms"]["left"]["ilc"]["lead_samples"] == 6  # not changed in place


def test_a_30_hz_controller_runs_and_learns(tmp_path):
    scenario = load_scenario("contact-short", overrides_text=CONTACT_SHORT_30_HZ)
    records = run_epochs(scenario, 2, tmp_path, quiet=True, scenario_name="contact-short")
    assert records[1]["peak_force_N"] < records[0]["peak_force_N"]
    assert records[1]["rms_force_error_N"] < records[0]["rms_force_error_N"]
    with np.load(tmp_path / "epoch_001.npz") as epoch:
        np.testing.assert_allclose(np.diff(epoch["time_s"]), 1.0 / 30.0, atol=1e-9)


def test_a_blow_up_stops_the_epoch_and_keeps_the_saved_files(tmp_path):
    # A learning gain 100 times too large: epoch 1 (nothing learned yet) is fine, epoch 2 is not.
    scenario = load_scenario(
        SPRING, overrides_text="task: {arms: {left: {ilc: {l: 100}}, right: {ilc: {l: 100}}}}")
    run_epochs(scenario, 1, tmp_path, quiet=True, scenario_name=SPRING)
    saved = _snapshot(tmp_path)
    with pytest.raises(BlowUpError, match=r"^epoch 2, (left|right) arm: "):
        run_epochs(scenario, 2, tmp_path, resume=True, quiet=True, scenario_name=SPRING)
    assert _snapshot(tmp_path) == saved


def test_a_force_beyond_the_safety_limit_stops_the_first_epoch(tmp_path):
    scenario = load_scenario("contact-short",
                             overrides_text="{controller_rate_hz: 30, task: {safety: "
                                            "{max_force_n: 5}, arms: {left: {coupling: "
                                            "{c: 0.003}}}}}")
    with pytest.raises(BlowUpError, match=r"epoch 1, left arm: wrist force \d+\.\d N at t = "
                                          r"2\.\d+ s exceeds task\.safety\.max_force_n = 5\.0 N"):
        run_epochs(scenario, 2, tmp_path, quiet=True, scenario_name="contact-short")
    assert list(tmp_path.iterdir()) == []


def test_cli_list_and_run(tmp_path, capsys):
    assert main(["list"]) == 0
    listed = capsys.readouterr().out
    for name in ("contact-short", SPRING, "bimanual-spring-short-leader", "press-box"):
        assert name in listed
    assert "_spring_left" not in listed
    out_dir = tmp_path / "run"
    code = main(["run", "contact-short", "--epochs", "1", "--out", str(out_dir),
                 "--scenario-text", CONTACT_SHORT_30_HZ])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    record = read_summary(out_dir)["epochs"][0]
    assert f"epoch 1: peak |F| {record['peak_force_N']:.2f} N" in captured.out
    assert f"results: {out_dir}" in captured.out
    assert (out_dir / "epoch_001.npz").exists() and (out_dir / "summary.json").exists()
    assert read_summary(out_dir)["scenario"]["controller_rate_hz"] == 30.0


@pytest.mark.parametrize("arguments, message", [
    (["run", "no-such", "--epochs", "1"], r"unknown scenario 'no-such'"),
    (["run", "contact-short", "--epochs", "1", "--scenario-text", "{task: {safty: {}}}"],
     r"task\.safty: unknown key"),
    (["run", "contact-short", "--epochs", "0"], r"--epochs must be at least 1, got 0"),
    (["run", "contact-short", "--epochs", "1", "--scenario-text", "{a: [}"],
     r"--scenario-text: malformed YAML in overrides text, line 1, column 6: expected the node "
     r"content, but found '}'$"),
    (["run", "contact-short", "--epochs", "1", "--scenario-file", "/no/such.yaml"],
     r"--scenario-file: no scenario file '/no/such.yaml'$"),
    (["run", "contact-short", "--epochs", "1", "--port", "7001"], r"--port needs --meshcat"),
])
def test_cli_run_errors_exit_with_status_two(tmp_path, capsys, arguments, message):
    code = main([*arguments, "--out", str(tmp_path / "out"), "--quiet"])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ""
    assert len(captured.err.splitlines()) == 1, captured.err
    assert re.search(message, captured.err.strip()), captured.err
    assert not (tmp_path / "out").exists()


def test_with_meshcat_each_epoch_gets_an_offline_replay(tmp_path):
    from coupled_dmp.station.world.visualization import remote_script_sources, start_meshcat

    meshcat = start_meshcat(port=0)
    scenario = load_scenario("contact-short", overrides_text=CONTACT_SHORT_30_HZ)
    run_epochs(scenario, 1, tmp_path, meshcat=meshcat, quiet=True, scenario_name="contact-short")
    replay = tmp_path / "epoch_001.html"
    html = replay.read_text(encoding="utf-8")
    assert replay.stat().st_size > 100_000
    assert remote_script_sources(html) == []
    assert "animation" in html
