"""The analyses by name: an unknown one is refused before anything is built; ``plot`` draws a
result folder's figures through the analysis its scenario names."""

import json
import sys
import types

import pytest

from coupled_dmp.experiments import registry
from coupled_dmp.experiments.cli import main
from coupled_dmp.station.runs import results
from coupled_dmp.station.scenario import load_scenario


def test_an_unknown_analysis_is_refused_before_anything_is_built(tmp_path, monkeypatch):
    scenario = load_scenario("contact-short", overrides_text="{task: {analysis: no-such}}")

    def no_build(*args, **kwargs):
        raise AssertionError("the task was planned although its analysis is unknown")

    monkeypatch.setattr("coupled_dmp.station.runs.harness.plan_task", no_build)
    with pytest.raises(ValueError, match=r"task\.analysis must be one of 'carry', 'contact', "
                       r"'drawing', 'lift'.*'no-such'"):
        registry.run_experiment(scenario, 1, tmp_path / "out", quiet=True)
    assert not (tmp_path / "out").exists()


def test_every_named_scenario_names_a_registered_analysis_or_none():
    from coupled_dmp.station.scenario import scenario_names

    for name in scenario_names():
        analysis = load_scenario(name).task.analysis
        assert analysis == "" or analysis in registry.ANALYSES, name


def test_plot_needs_a_result_folder(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    assert "summary.json" in capsys.readouterr().err


def test_plot_draws_through_the_analysis_the_saved_scenario_names(tmp_path, monkeypatch, capsys):
    def draw_figures(out_dir, summary, epochs):
        path = out_dir / "fake.txt"
        path.write_text(f"{summary['scenario_name']} {len(epochs)}")
        return [path]

    module = types.ModuleType("fake_analysis")
    module.draw_figures = draw_figures
    monkeypatch.setitem(sys.modules, "fake_analysis", module)
    monkeypatch.setitem(registry.ANALYSES, "fake", "fake_analysis")
    summary = {"scenario_name": "made-up", "scenario": {"task": {"analysis": "fake"}},
               "epochs": []}
    (tmp_path / results.SUMMARY_FILE).write_text(json.dumps(summary))
    assert main(["plot", str(tmp_path)]) == 0
    assert (tmp_path / "fake.txt").read_text() == "made-up 0"
    summary["scenario"]["task"]["analysis"] = ""
    (tmp_path / results.SUMMARY_FILE).write_text(json.dumps(summary))
    assert main(["plot", str(tmp_path)]) == 2
    assert "names no task.analysis" in capsys.readouterr().err
