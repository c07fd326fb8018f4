"""A periodic run (wipe-table, issue 26) resumed with ``--resume`` and run over LCM.

Two epochs of 3 periods (6 s simulated each) in-process are the reference of a run resumed with
``--resume`` and of the same run over LCM (``sim-hardware`` and ``run --lcm-url`` in two
processes). Apart from ``tests/experiments/test_experiment_wiping.py`` so that the test workers
share the slow files more evenly.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from coupled_dmp.experiments.cli import main
from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.station.loop.force_loop import ContactRippleWarning
from coupled_dmp.station.scenario import load_scenario

NAME = "wipe-table"
DESIRED_FORCE_N = 5.0


# ---------------------------------------------------------------------- resuming
#: The shortest run that still learns inside the epoch and between epochs: 3 periods an epoch
#: (6 s simulated), so that each epoch makes 2 per-period updates (at the wraps to periods 2
#: and 3; the last, partial period is dropped).
RESUME_TEXT = "{task: {arms: {left: {motion: {periodic: {periods: 3}}}}}}"


def _comparable(record: dict) -> dict:
    return {key: value for key, value in record.items() if key != "wall_time_s"}


def _assert_same_folders(mine, theirs) -> None:
    """The same records (bar wall times), epoch files and memory file, exactly: the resumed
    epoch does the same arithmetic in the same order as the uninterrupted one."""
    assert ([_comparable(record) for record in json.loads((mine / "summary.json").read_text())[
        "epochs"]] == [_comparable(record) for record in json.loads(
            (theirs / "summary.json").read_text())["epochs"]])
    for name in ("ilc_memory.npz", "epoch_001.npz", "epoch_002.npz"):
        with np.load(mine / name) as ours, np.load(theirs / name) as reference:
            assert sorted(ours.files) == sorted(reference.files), name
            for key in reference.files:
                np.testing.assert_array_equal(ours[key], reference[key], err_msg=f"{name} {key}")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """Two epochs of RESUME_TEXT in-process, uninterrupted: the folder and the records."""
    out = tmp_path_factory.mktemp("uninterrupted")
    with pytest.warns(ContactRippleWarning):
        records = run_experiment(load_scenario(NAME, overrides_text=RESUME_TEXT), 2, out,
                                 quiet=True, scenario_name=NAME)
    return out, records


def test_a_periodic_run_resumed_after_epoch_1_equals_an_uninterrupted_one(uninterrupted,
                                                                         tmp_path):
    reference, records = uninterrupted
    scenario = load_scenario(NAME, overrides_text=RESUME_TEXT)
    # Learned: the second epoch starts from what the first learned, in the air and on the board.
    assert records[1]["wiping_period_true_rms_force_error_N"][0] < 0.7 * DESIRED_FORCE_N
    with np.load(reference / "ilc_memory.npz") as stored:
        assert str(stored["left.kind"]) == "PeriodicILCMemory"
        assert stored["left.epoch_ends"].tolist() == [2, 4]
        assert np.abs(stored["left.history"][2]).max() > 1e-3

    # One epoch, then --resume for the second, on the command line.
    resumed = tmp_path / "resumed"
    command = ["run", NAME, "--scenario-text", RESUME_TEXT, "--out", str(resumed), "--quiet"]
    with pytest.warns(ContactRippleWarning):
        assert main([*command, "--epochs", "1"]) == 0
    with pytest.warns(ContactRippleWarning):
        assert main([*command, "--epochs", "2", "--resume"]) == 0
    _assert_same_folders(resumed, reference)

    # Killed after epoch 2 saved its memory but before its summary: the memory (2 updates
    # ahead) is rolled back to the end of epoch 1 and epoch 2 is run again, the same.
    killed = tmp_path / "killed"
    shutil.copytree(reference, killed)
    summary = json.loads((killed / "summary.json").read_text())
    summary["epochs"] = summary["epochs"][:1]
    (killed / "summary.json").write_text(json.dumps(summary))
    (killed / "epoch_002.npz").unlink()
    with pytest.warns(ContactRippleWarning):
        run_experiment(scenario, 2, killed, quiet=True, scenario_name=NAME, resume=True)
    _assert_same_folders(killed, reference)


# ---------------------------------------------------------------------- over LCM
LCM_URL = "udpm://239.255.76.67:7764?ttl=0"
#: ``--max-missed-periods`` of the lock-step run: the sim waits for every answer, so a late one
#: changes nothing, and the controller is not to stop because the other test worker slowed it
#: (it did in a fresh-clone CI run, 2026-12-25: "latest latency 12.7 ms, computation 8.3 ms").
MISSED_PERIODS_OK = "100000"


def _two_process_run(out) -> list[dict]:
    """``coupled-dmp sim-hardware`` in one process and ``coupled-dmp run --lcm-url`` in
    another, RESUME_TEXT's 2 epochs into ``out``; the records of ``summary.json``."""
    cli = [sys.executable, "-m", "coupled_dmp.experiments.cli"]
    # In lock-step (the sim waits for each answer) the run does not depend on the two
    # processes' timing. At the wall clock's pace (the default), as the contact test's: the
    # tare's window and the holds are timed by the wall clock.
    sim = subprocess.Popen([*cli, "sim-hardware", NAME, "--lcm-url", LCM_URL, "--duration",
                            "200", "--lock-step", "--scenario-text", RESUME_TEXT],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        controller = subprocess.run(
            [*cli, "run", NAME, "--lcm-url", LCM_URL, "--scenario-text", RESUME_TEXT,
             "--epochs", "2", "--out", str(out), "--quiet", "--max-missed-periods",
             MISSED_PERIODS_OK],
            capture_output=True, text=True, timeout=180)
    finally:
        if sim.poll() is None:
            sim.terminate()
        sim_out = sim.communicate(timeout=30)
    assert controller.returncode == 0, (controller.stderr, sim_out)
    return json.loads((out / "summary.json").read_text())["epochs"]


def test_a_periodic_run_over_lcm_learns_as_the_in_process_run(uninterrupted, tmp_path):
    """The same controller Diagram (periodic DMP, per-period ILC) over LCM, on the robot's
    clock, as in-process."""
    reference, in_process = uninterrupted
    # Every epoch starts at a status no command has answered (the controller waits for the one
    # after the tare window's last hold), so the lock-step sim waits for its first tick: no
    # tick is skipped.
    out = tmp_path / "lcm"
    over_lcm = _two_process_run(out)
    assert [record["skipped_ticks"] for record in over_lcm] == [0, 0], over_lcm
    assert [record["ticks"] for record in over_lcm] == [1201, 1201]  # 6 s at 200 Hz
    lcm_rms = [record["rms_force_error_N"] for record in over_lcm]
    own_rms = [record["rms_force_error_N"] for record in in_process]
    # The sensor's RMS force error (over LCM the "true" force is the sensor's; in-process both
    # are recorded). Epoch 1 starts from the sim's initial state, the in-process one, and runs
    # the same loop in lock-step: equal at round-off (measured 3.30484670294 N both, 1e-12
    # apart relatively; the force errors sample by sample within 2e-9 N, 2026-12-24), and so
    # is what the per-period ILC learned in it.
    assert lcm_rms[0] == pytest.approx(own_rms[0], rel=1e-9), (lcm_rms, own_rms)
    with np.load(out / "epoch_001.npz") as lcm, np.load(reference / "epoch_001.npz") as own:
        np.testing.assert_allclose(lcm["left.force_error_n"], own["left.force_error_n"],
                                   rtol=0, atol=1e-6)
    with np.load(out / "ilc_memory.npz") as lcm, np.load(reference / "ilc_memory.npz") as own:
        assert lcm["left.epoch_ends"].tolist() == own["left.epoch_ends"].tolist() == [2, 4]
        np.testing.assert_allclose(lcm["left.history"][:3], own["left.history"][:3],
                                   rtol=0, atol=1e-9)
    # Epoch 2 starts after the return move, from a state a little different from the
    # in-process reset (a physical difference, not round-off): measured 0.84220-0.84221 N
    # over LCM in nine runs against 0.84156 N in-process (+0.08 %; the force errors sample
    # by sample within 0.015 N). Held within 2 %, 25 times that: a periodic memory that did not
    # carry over, or learned otherwise over LCM, is off by far more (epoch 1's 3.30 N is 4
    # times epoch 2's).
    assert lcm_rms[1] == pytest.approx(own_rms[1], rel=0.02), (lcm_rms, own_rms)
    assert lcm_rms[1] < 0.5 * lcm_rms[0], lcm_rms
