"""Runs that survive faults and each other: a SIGKILL mid-epoch, corrupted files on --resume and
where the epochs are read, and two runs started into the same folder."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coupled_dmp.experiments.cli import main
from coupled_dmp.station.runs import results
from coupled_dmp.station.runs.harness import run_epochs
from coupled_dmp.station.scenario import load_scenario

SPRING = "bimanual-spring-short"
CONTACT = "contact-short"

#: A ``coupled-dmp`` process whose harness stops in epoch ``PAUSE_EPOCH`` once it has simulated
#: ``PAUSE_AT_S``, says so by writing ``FLAG`` and waits there until ``RELEASE`` exists (never,
#: when the test kills it). argv: PAUSE_EPOCH PAUSE_AT_S FLAG RELEASE, then the command line.
PAUSED_RUN = """
import pathlib, sys, time
from coupled_dmp.station.runs import harness
from coupled_dmp.experiments.cli import main

pause_epoch, pause_at = int(sys.argv[1]), float(sys.argv[2])
flag, release = pathlib.Path(sys.argv[3]), pathlib.Path(sys.argv[4])
simulate = harness._simulate_epoch

def paused(simulator, parts, epoch):
    if epoch == pause_epoch:
        if pause_at > 0.0:
            simulator.AdvanceTo(pause_at)
        flag.write_text("paused")
        while not release.exists():
            time.sleep(0.02)
        if pause_at > 0.0:
            raise SystemExit("released after simulating part of an epoch: not supported")
    simulate(simulator, parts, epoch)

harness._simulate_epoch = paused
sys.exit(main(sys.argv[5:]))
"""


def _start_paused(tmp_path: Path, pause_epoch: int, pause_at_s: float,
                  arguments: list[str]) -> tuple[subprocess.Popen, Path, Path]:
    flag, release = tmp_path / "paused.flag", tmp_path / "release.flag"
    process = subprocess.Popen(
        [sys.executable, "-c", PAUSED_RUN, str(pause_epoch), str(pause_at_s), str(flag),
         str(release), *arguments],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240.0
    while not flag.exists():
        if process.poll() is not None:
            raise AssertionError(f"the run ended before pausing: {process.communicate()}")
        if time.monotonic() > deadline:
            process.kill()
            raise AssertionError("the run never reached its pause")
        time.sleep(0.05)
    return process, flag, release


def _snapshot(out_dir: Path) -> dict[str, bytes]:
    """Every result file of a folder (the lock file left out)."""
    return {path.name: path.read_bytes() for path in sorted(out_dir.iterdir())
            if path.name != results.LOCK_FILE}


def _comparable(record: dict) -> dict:
    return {key: value for key, value in record.items() if key != "wall_time_s"}


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("uninterrupted")
    records = run_epochs(load_scenario(SPRING), 3, out, quiet=True, scenario_name=SPRING)
    return out, records


def test_a_run_killed_mid_epoch_resumes_to_the_uninterrupted_memory_and_records(
        uninterrupted, tmp_path):
    reference_dir, reference = uninterrupted
    out = tmp_path / "run"
    process, _, _ = _start_paused(
        tmp_path, 2, 1.0, ["run", SPRING, "--epochs", "3", "--out", str(out), "--quiet"])
    saved = _snapshot(out)
    assert (out / results.LOCK_FILE).exists()  # the killed run held the folder
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=60)
    assert process.returncode == -signal.SIGKILL
    # The kill loses only the epoch under way: what epoch 1 saved is there, unchanged.
    assert _snapshot(out) == saved
    assert [record["epoch"] for record in results.read_summary(out)["epochs"]] == [1]

    records = run_epochs(load_scenario(SPRING), 3, out, resume=True, quiet=True,
                         scenario_name=SPRING)
    assert [_comparable(record) for record in records] == [
        _comparable(record) for record in reference]
    with np.load(out / results.MEMORY_FILE) as mine, \
            np.load(reference_dir / results.MEMORY_FILE) as theirs:
        assert sorted(mine.files) == sorted(theirs.files)
        for key in theirs.files:
            np.testing.assert_array_equal(mine[key], theirs[key], err_msg=key)
    assert not (out / results.LOCK_FILE).exists()


@pytest.mark.parametrize("damaged, damage", [
    (results.MEMORY_FILE, "truncate"),
    (results.MEMORY_FILE, "garbage"),
    (results.SUMMARY_FILE, "truncate"),
    (results.SUMMARY_FILE, "garbage"),
])
def test_a_corrupted_file_is_refused_on_resume_naming_it_and_nothing_is_overwritten(
        uninterrupted, tmp_path, capsys, damaged, damage):
    reference_dir, _ = uninterrupted
    out = tmp_path / "copy"
    shutil.copytree(reference_dir, out)
    path = out / damaged
    content = path.read_bytes()
    path.write_bytes(content[:len(content) // 2] if damage == "truncate"
                     else b"\x00\x17 not what was saved \xff" * 10)
    before = _snapshot(out)
    code = main(["run", SPRING, "--epochs", "4", "--out", str(out), "--resume", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert f"{path} cannot be read" in err and "nothing was changed" in err, err
    assert _snapshot(out) == before


@pytest.mark.parametrize("damage", ["truncate", "garbage", "another npz", "a sample short"])
def test_a_corrupted_epoch_file_is_refused_naming_it_where_epochs_are_read(
        uninterrupted, tmp_path, capsys, damage):
    reference_dir, _ = uninterrupted
    out = tmp_path / "copy"
    shutil.copytree(reference_dir, out)
    path = out / "epoch_002.npz"
    content = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(content[:len(content) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x00\x17 not what was saved \xff" * 10)
    elif damage == "another npz":  # a valid .npz, but not of an epoch
        results.save_npz(path, {"weights": np.zeros(3)})
    else:  # a valid .npz of an epoch, one array a sample short
        arrays = dict(np.load(path))
        arrays["left.force_error_n"] = arrays["left.force_error_n"][:-1]
        results.save_npz(path, arrays)
    before = _snapshot(out)
    with pytest.raises(results.CorruptResultError, match=rf"^{path}[ :].*nothing was changed"):
        results.read_results(out)
    # The plot command reads the epochs the same way: one line naming the file, exit 2.
    assert main(["plot", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and str(path) in err, err
    assert _snapshot(out) == before


def test_a_summary_whose_epochs_are_not_numbered_in_order_is_refused(uninterrupted, tmp_path):
    reference_dir, _ = uninterrupted
    out = tmp_path / "copy"
    shutil.copytree(reference_dir, out)
    path = out / results.SUMMARY_FILE
    path.write_text(path.read_text().replace('"epoch": 2', '"epoch": 5'))
    with pytest.raises(results.CorruptResultError, match=r"summary\.json is not a coupled-dmp "
                       r"summary .*numbered 1, 2"):
        run_epochs(load_scenario(SPRING), 4, out, resume=True, quiet=True, scenario_name=SPRING)


def test_a_second_run_into_a_folder_in_use_is_refused_at_once_and_the_first_is_untouched(
        tmp_path, capsys):
    out = tmp_path / "shared"
    first, _, release = _start_paused(
        tmp_path, 1, 0.0, ["run", CONTACT, "--epochs", "2", "--out", str(out), "--quiet"])
    try:
        holder = (out / results.LOCK_FILE).read_text()
        assert holder.startswith(f"pid {first.pid}, started ")
        # Another scenario into the same folder, as a user might: refused before it runs.
        started = time.monotonic()
        code = main(["run", SPRING, "--epochs", "1", "--out", str(out), "--quiet"])
        refused_after_s = time.monotonic() - started
        err = capsys.readouterr().err
        assert code == 2
        assert f"--out: {out} is in use by another run (pid {first.pid}, started" in err, err
        # And with --resume, which would otherwise take over the folder.
        assert main(["run", CONTACT, "--epochs", "2", "--out", str(out), "--resume",
                     "--quiet"]) == 2
        assert "is in use by another run" in capsys.readouterr().err
        # "At once": it did not wait for the first run (which is paused) to end.
        assert first.poll() is None, refused_after_s
    finally:
        release.write_text("go")
    stdout, stderr = first.communicate(timeout=240)
    assert first.returncode == 0, stderr
    summary = results.read_summary(out)
    assert summary["scenario_name"] == CONTACT
    assert [record["epoch"] for record in summary["epochs"]] == [1, 2]
    assert sorted(path.name for path in out.iterdir()) == [
        "epoch_001.npz", "epoch_002.npz", "ilc_memory.npz", "summary.json"]


def test_the_lock_is_released_on_an_error_and_a_stale_lock_file_does_not_block(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    # A lock file left by a killed run is not a held lock.
    (out / results.LOCK_FILE).write_text("pid 1, started long ago")
    scenario = load_scenario(CONTACT, overrides_text="{task: {arms: {left: {coupling: "
                             "{c: 50.0}}}}}")
    with pytest.raises(ValueError, match=r"coupling: c = 50\.0 m/N is too large"):
        run_epochs(scenario, 1, out, quiet=True, scenario_name=CONTACT)
    assert not (out / results.LOCK_FILE).exists()
    with results.RunLock(out):
        with pytest.raises(results.FolderInUseError, match=f"pid {os.getpid()}"):
            results.RunLock(out).acquire()
    assert not (out / results.LOCK_FILE).exists()
