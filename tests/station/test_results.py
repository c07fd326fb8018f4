"""The result folder: object poses in the epoch files, reading a folder back, and an analysis
handed to the harness adding its metrics to every record."""

import types

import numpy as np
import pytest

from coupled_dmp.station.runs import results
from coupled_dmp.station.runs.harness import run_epochs
from coupled_dmp.station.scenario import load_scenario

# contact-short with a free box (not welded), a 1 s motion that just touches it; c as the
# arm-aware gain check accepts for the 3x faster motion (tau = 1 s).
FREE_BOX_SHORT = (
    "{boxes: {box: {fixed: false}}, task: {settle_time_s: 0.2, arms: {left: {motion: "
    "{duration_s: 1.0, displacement_m: [0, 0, -0.2]}, coupling: {c: 0.002}}}}}"
)


def _final_box_height(scenario, arrays):
    return {"box_final_z_m": float(arrays["box.position_m"][-1, 2])}


#: An analysis of our own: the box's final height in every record.
BOX_HEIGHT = types.SimpleNamespace(
    epoch_metrics=_final_box_height,
    headline=lambda record: {"box z": f"{record['box_final_z_m']:.4f} m"})


@pytest.fixture(scope="module")
def free_box_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("free_box")
    scenario = load_scenario("contact-short", overrides_text=FREE_BOX_SHORT)
    records = run_epochs(scenario, 1, out, quiet=True, scenario_name="contact-short",
                         analysis=BOX_HEIGHT)
    return out, scenario, records


def test_epoch_file_holds_the_free_objects_pose_at_every_controller_sample(free_box_run):
    out, scenario, _ = free_box_run
    with np.load(results.epoch_path(out, 1)) as data:
        times = data["time_s"]
        position = data["box.position_m"]
        quaternion = data["box.quaternion_wxyz"]
    assert position.shape == (times.size, 3)
    assert quaternion.shape == (times.size, 4)
    np.testing.assert_allclose(position[0], scenario.boxes["box"].pose.xyz_m, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(quaternion, axis=1), 1.0, atol=1e-9)
    # The box rests on the table: it barely moves while the pad touches its top.
    assert np.abs(position - position[0]).max() < 2e-3


def test_the_analysis_given_to_the_harness_adds_its_metrics_to_every_record(free_box_run):
    out, _, records = free_box_run
    summary, epochs = results.read_results(out)
    final_z = float(epochs[0]["box.position_m"][-1, 2])
    assert records[0]["box_final_z_m"] == final_z
    assert summary["epochs"][0]["box_final_z_m"] == final_z


def test_read_results_names_a_folder_without_results_and_a_missing_epoch(free_box_run, tmp_path):
    with pytest.raises(FileNotFoundError, match="summary.json"):
        results.read_results(tmp_path)
    out, _, _ = free_box_run
    copy = tmp_path / "copy"
    copy.mkdir()
    (copy / results.SUMMARY_FILE).write_bytes((out / results.SUMMARY_FILE).read_bytes())
    with pytest.raises(FileNotFoundError, match="epoch_001.npz"):
        results.read_results(copy)


def test_saved_files_lists_the_results_of_a_folder(free_box_run, tmp_path):
    out, _, _ = free_box_run
    assert results.saved_files(out) == ["summary.json", "ilc_memory.npz", "epoch_001.npz"]
    assert results.saved_files(tmp_path) == []
