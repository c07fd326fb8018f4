"""The experiment-analysis plumbing: object poses in the epoch files, analysis lookup, plot CLI."""

import json

import numpy as np
import pytest

from station import analysis
from station.cli import main
from station.harness import run_epochs
from station.scenario import load_scenario

# contact-short with a free box (not welded), a 1 s motion that just touches it.
FREE_BOX_SHORT = (
    "{boxes: {box: {fixed: false}}, task: {settle_time_s: 0.2, arms: {left: {motion: "
    "{duration_s: 1.0, displacement_m: [0, 0, -0.2]}}}}}"
)


@pytest.fixture(scope="module")
def free_box_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("free_box")
    scenario = load_scenario("contact-short", overrides_text=FREE_BOX_SHORT)
    records = run_epochs(scenario, 1, out, quiet=True, scenario_name="contact-short")
    return out, scenario, records


def test_epoch_file_holds_the_free_objects_pose_at_every_controller_sample(free_box_run):
    out, scenario, _ = free_box_run
    with np.load(out / "epoch_001.npz") as data:
        times = data["time_s"]
        position = data["box.position_m"]
        quaternion = data["box.quaternion_wxyz"]
    assert position.shape == (times.size, 3)
    assert quaternion.shape == (times.size, 4)
    np.testing.assert_allclose(position[0], scenario.boxes["box"].pose.xyz_m, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(quaternion, axis=1), 1.0, atol=1e-9)
    # The box rests on the table: it barely moves while the pad touches its top.
    assert np.abs(position - position[0]).max() < 2e-3


def test_unknown_analysis_is_refused_before_anything_runs():
    with pytest.raises(ValueError, match=r"task\.analysis.*'no-such'"):
        load_scenario("contact-short", overrides_text="{task: {analysis: no-such}}")


def test_load_analysis_names_the_known_ones():
    with pytest.raises(ValueError, match="must be one of"):
        analysis.load_analysis("no-such")


def test_read_results_and_plot_need_a_result_folder(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match="summary.json"):
        analysis.read_results(tmp_path)
    assert main(["plot", str(tmp_path)]) == 2
    assert "summary.json" in capsys.readouterr().err


def test_plot_without_an_analysis_says_so(free_box_run, capsys):
    out, _, _ = free_box_run
    summary, epochs = analysis.read_results(out)
    assert len(epochs) == 1 and "box.position_m" in epochs[0]
    assert summary["scenario"]["task"]["analysis"] == ""
    assert main(["plot", str(out)]) == 2
    assert "names no task.analysis" in capsys.readouterr().err


def test_the_named_analysis_adds_its_metrics_and_draws_its_figures(free_box_run, monkeypatch,
                                                                   tmp_path):
    out, scenario, _ = free_box_run

    class FakeAnalysis:
        @staticmethod
        def epoch_metrics(scenario, arrays):
            return {"box_final_z_m": float(arrays["box.position_m"][-1, 2])}

        @staticmethod
        def draw_figures(out_dir, summary, epochs):
            path = out_dir / "fake.txt"
            path.write_text(str(len(epochs)))
            return [path]

    monkeypatch.setattr(analysis, "load_analysis", lambda name: FakeAnalysis)
    scenario.task.analysis = "fake"
    metrics = analysis.epoch_metrics(scenario, {"box.position_m": np.array([[0.6, 0.4, 0.98]])})
    assert metrics == {"box_final_z_m": 0.98}
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text())
    summary["scenario"]["task"]["analysis"] = "fake"
    copy = tmp_path / "copy"
    copy.mkdir()
    (copy / "summary.json").write_text(json.dumps(summary))
    (copy / "epoch_001.npz").write_bytes((out / "epoch_001.npz").read_bytes())
    assert analysis.draw_figures(copy) == [copy / "fake.txt"]
    assert (copy / "fake.txt").read_text() == "1"
