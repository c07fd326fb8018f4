"""The scripts in examples/, each run as a user would run it: a fresh interpreter, headless, in a
temporary working directory, checked on the numbers and files it reports.

Every run is deterministic (no sensor noise, fixed seeds); the simulations are short (at most
5.4 s of simulated time per script).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
#: Generous: a script takes a few seconds on a quiet machine, more on a shared one.
TIMEOUT_S = 180


def _run(script: str, *args: str, cwd: Path) -> str:
    """Run ``examples/<script>`` with ``args`` in ``cwd``; its stdout (stderr on failure)."""
    environment = dict(os.environ)
    environment.pop("DISPLAY", None)  # headless
    environment["MPLBACKEND"] = "Agg"
    completed = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args], cwd=cwd, env=environment,
        capture_output=True, text=True, timeout=TIMEOUT_S)
    assert completed.returncode == 0, (
        f"{script} exited with {completed.returncode}\nstdout:\n{completed.stdout}\n"
        f"stderr:\n{completed.stderr}")
    return completed.stdout


# ---------------------------------------------------------------------- core_1dof_contact.py
def test_core_example_learns_the_contact_force_away_without_drake(tmp_path):
    document = json.loads(_run("core_1dof_contact.py", "--epochs", "6", "--json",
                               cwd=tmp_path))
    assert document["pydrake_imported"] is False
    epochs = document["epochs"]
    assert len(epochs) == 6
    peaks = [epoch["peak_force_N"] for epoch in epochs]
    # Epoch 1 is force feedback alone: it presses with the steady force of Eq. (9),
    # k beta_z (surface - goal) / (beta_z + c k) = 1000 * 12 * 0.08 / (12 + 500) = 1.875 N,
    # plus a small overshoot.
    assert peaks[0] == pytest.approx(1.9, abs=0.1)
    assert epochs[0]["final_force_N"] == pytest.approx(1.875, rel=0.01)
    # Learning lowers the peak every epoch, to under 5 % of epoch 1 by epoch 6, and the tool
    # ends at the surface instead of 1.9 mm inside it.
    assert np.all(np.diff(peaks) < 0.0), peaks
    assert peaks[-1] < 0.05 * peaks[0], peaks
    assert epochs[-1]["final_y_m"] == pytest.approx(document["surface_m"], abs=2e-4)
    assert epochs[0]["final_y_m"] < document["surface_m"] - 1e-3

    # The table printed without --json shows the same peaks, and the same import check.
    table = _run("core_1dof_contact.py", "--epochs", "2", cwd=tmp_path)
    printed = [float(value) for value in re.findall(r"epoch \d+: peak force ([0-9.]+) N", table)]
    np.testing.assert_allclose(printed, peaks[:2], atol=5e-4)
    assert table.strip().splitlines()[-1] == "pydrake imported: False"


# ---------------------------------------------------------------------- own_scenario_file.py
def test_own_scenario_file_example_runs_epochs_and_reads_them_back(tmp_path):
    out = _run("own_scenario_file.py", "results/mine", cwd=tmp_path)
    out_dir = tmp_path / "results" / "mine"
    assert {path.name for path in out_dir.iterdir()} == {
        "epoch_001.npz", "epoch_002.npz", "epoch_003.npz", "ilc_memory.npz", "summary.json"}

    rows = re.findall(r"epoch (\d+): peak force ([0-9.]+) N, RMS force error ([0-9.]+) N", out)
    assert [int(epoch) for epoch, _, _ in rows] == [1, 2, 3], out
    peaks = [float(peak) for _, peak, _ in rows]
    errors = [float(error) for _, _, error in rows]
    # The pad really hits the box, and learning lowers the peak force and the RMS error every
    # epoch (by about 57 % and 77 % over the three).
    assert peaks[0] > 20.0, peaks
    assert peaks[0] > peaks[1] > peaks[2], peaks
    assert peaks[2] < 0.7 * peaks[0], peaks
    assert errors[0] > errors[1] > errors[2], errors

    # What it printed is what the harness saved.
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["scenario_name"] == "my-contact"
    np.testing.assert_allclose(peaks, [record["peak_force_N"] for record in summary["epochs"]],
                               atol=0.006)
    # The saved scenario is the user's file, not contact-short: the changed box and gain ...
    scenario = summary["scenario"]
    assert scenario["boxes"]["box"]["size_xyz_m"] == [0.25, 0.25, 0.22]
    assert scenario["boxes"]["box"]["hydroelastic_modulus_pa"] == 2.0e5
    assert scenario["task"]["arms"]["left"]["coupling"]["c"] == 0.02
    # ... and that box was simulated: the pad stops on its top at 1.10 m (contact-short's box top
    # is at 1.08 m, 2 cm lower).
    with np.load(out_dir / "epoch_003.npz") as epoch:
        assert epoch["time_s"].size == 361  # 1.8 s at 200 Hz, both ends
        assert epoch["left.measured_position_m"][:, 2].min() > 1.09
        assert np.abs(epoch["left.learned_coupling_m"][:, 2]).max() > 0.01  # F_c was learned


# ---------------------------------------------------------------------- own_diagram.py
def test_own_diagram_example_logs_the_wrist_force_of_the_station(tmp_path):
    rate_hz = 250.0  # not the default, so the logger's rate is the one asked for
    report = json.loads(_run("own_diagram.py", "--out", "log.npz", "--log-rate", str(rate_hz),
                             "--json", cwd=tmp_path))
    with np.load(tmp_path / "log.npz") as saved:
        log = {key: saved[key] for key in saved.files}
    times, wrist, contact = log["times_s"], log["wrist_force_n"], log["contact_force_n"]

    # One sample every 4 ms from t = 0 to the end of the 1.8 s epoch, both ends included.
    assert report["samples"] == times.size == round(1.8 * rate_hz) + 1
    np.testing.assert_allclose(times, np.arange(times.size) / rate_hz, rtol=0, atol=1e-9)
    assert wrist.shape == contact.shape == (times.size, 3)

    # The last sample is what the station's left.wrench port gives in the final context.
    np.testing.assert_allclose(wrist[-1], log["final_port_force_n"], rtol=0, atol=1e-12)
    assert report["final_port_force_z_n"] == pytest.approx(float(wrist[-1, 2]), abs=1e-12)

    # Free air until the pad meets the box (the uncoupled path reaches its top at ~1.25 s): no
    # contact, and the wrist reads only the tool's own inertia (well under 0.5 N).
    in_air = times < 1.2
    assert not np.any(contact[in_air])
    assert np.abs(wrist[in_air]).max() < 0.5
    # Then it presses the box: a force pushing the pad up (+z), held by the coupling to a few
    # newtons (4.7 N at the end), which the wrist and the contact results agree on.
    touching = contact[:, 2] > 2.0
    assert touching.sum() > 0.2 * rate_hz  # over 0.2 s of contact
    assert report["first_contact_s"] == pytest.approx(1.24, abs=0.05)
    assert 2.0 < wrist[-1, 2] < 8.0
    np.testing.assert_allclose(wrist[touching, 2], contact[touching, 2], rtol=0.05, atol=1.0)
    settled = times > 1.6
    np.testing.assert_allclose(wrist[settled], contact[settled], rtol=0.02, atol=0.05)


# ---------------------------------------------------------------------- teach_and_run.py
def test_teach_and_run_draws_the_packaged_stroke_to_a_moved_goal(tmp_path):
    document = json.loads(_run("teach_and_run.py", str(tmp_path / "taught"), "--goal-offset",
                               "0.0", "0.03", "0.0", "--plot", str(tmp_path / "paths.png"),
                               "--json", cwd=tmp_path))
    fit = document["demonstration"]
    assert fit["files"][0].endswith("lasa_cshape_1.csv") and fit["orientation"] is False
    # The goal moved 3 cm: the stroke is turned and scaled onto it, not stretched per axis.
    assert fit["scale"] != pytest.approx(1.0, abs=0.01)
    (epoch,) = document["epochs"]
    assert epoch["path_max_m"] < 0.002, epoch
    np.testing.assert_allclose(epoch["final_position_m"], document["goal_m"], atol=0.001)
    assert (tmp_path / "paths.png").stat().st_size > 10_000
    assert (tmp_path / "taught" / "summary.json").exists()
