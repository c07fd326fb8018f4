"""Skills (issue 25): ``coupled-dmp generalise`` and ``run --skill``.

A small real sweep (``contact-short`` at three box heights, 3 epochs each, about 15 s) feeds the
skill; the regression's exactness is checked on a synthetic copy of it whose weights are linear in
the height; the run with the skill at a height between the sweep's is one epoch of
``contact-short``.
"""

from __future__ import annotations

import json
import shutil
import warnings

import numpy as np
import pytest

from coupled_dmp.experiments import skills
from coupled_dmp.experiments.cli import main
from coupled_dmp.experiments.sweep import SWEEP_JSON, parse_axis, run_sweep
from coupled_dmp.station.runs.epochs import resolved_scenario
from coupled_dmp.station.runs.harness import run_epochs
from coupled_dmp.station.runs.results import MEMORY_FILE, read_summary
from coupled_dmp.station.scenario import load_scenario

NAME = "contact-short"
HEIGHTS = (0.98, 0.99, 1.0)  # box centres (m); the top is 0.1 m above
KEY = "boxes.box.pose.xyz_m"
EPOCHS = 3


def _box_at(z: float, more: str = "") -> str:
    return f"{{boxes: {{box: {{pose: {{xyz_m: [0.6, 0.4, {z}]}}}}}}{more}}}"


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    axis = parse_axis(f"{KEY}=" + ",".join(f"[0.6, 0.4, {z}]" for z in HEIGHTS))
    rows = run_sweep(NAME, [axis], EPOCHS, out, workers=1)
    assert [row["status"] for row in rows] == ["complete"] * len(HEIGHTS)
    return out


@pytest.fixture(scope="module")
def skill(sweep_dir):
    return skills.build_skill(sweep_dir)


def test_the_skill_holds_the_swept_height_its_range_and_every_point(sweep_dir, skill):
    assert skill["scenario_name"] == NAME and skill["keys"] == [KEY]
    (item,) = skill["inputs"]  # only the height varies; x and y are kept fixed
    assert (item["key"], item["index"]) == (KEY, 2)
    assert (item["low"], item["high"]) == (min(HEIGHTS), max(HEIGHTS))
    assert skill["fixed"] == {f"{KEY}[0]": 0.6, f"{KEY}[1]": 0.4}
    assert skill["points"] == [[z] for z in HEIGHTS]
    assert list(skill["memories"]) == ["left"]
    assert skill["memories"]["left"]["shape"] == [3, 30]
    # Each point's weights are its memory's after the last epoch.
    with np.load(sweep_dir / "point_002" / MEMORY_FILE) as saved:
        np.testing.assert_array_equal(np.asarray(skill["weights"][1]).reshape(3, 30),
                                      saved["left.history"][EPOCHS])
    # Leave-one-out: the end points are extrapolated from two, the middle one interpolated.
    # Measured (2026-12-24): 4.58 / 2.29 / 4.58 mm against terms of 18.2 / 39.5 / 62.9 mm RMS.
    errors = [row["memories"]["left"] for row in skill["leave_one_out"]]
    assert all(0.0 < entry["error_m"] < 0.5 * entry["term_m"] for entry in errors)
    assert errors[1]["error_m"] < errors[0]["error_m"]
    path = skills.save_skill(skill, sweep_dir.parent / "skill.json")
    assert skills.load_skill(path) == json.loads(json.dumps(skill))


def test_the_model_passes_through_its_points_and_is_exact_on_a_linear_term(sweep_dir, skill):
    model = skills.skill_model(skill)
    for point, weights in zip(skill["points"], skill["weights"]):
        np.testing.assert_allclose(model.predict(np.array(point)), weights, rtol=0.0,
                                   atol=1e-9 * np.abs(weights).max())
    # A copy of the sweep whose weights are a + b z: the thin-plate spline's linear tail
    # reproduces it, so leaving any point out costs nothing (round-off).
    linear = sweep_dir.parent / "linear"
    shutil.copytree(sweep_dir, linear)
    base = np.linspace(-0.01, 0.02, 90).reshape(3, 30)
    for index, z in enumerate(HEIGHTS, start=1):
        path = linear / f"point_{index:03d}" / MEMORY_FILE
        with np.load(path) as saved:
            arrays = {key: saved[key] for key in saved.files}
        arrays["left.history"] = np.stack([base * (1.0 + 10.0 * z)] * (EPOCHS + 1))
        np.savez(path, **arrays)
    rebuilt = skills.build_skill(linear)
    for row in rebuilt["leave_one_out"]:
        entry = row["memories"]["left"]
        assert entry["error_m"] < 1e-9 * entry["term_m"]


def test_a_run_with_the_skill_starts_from_the_predicted_term(sweep_dir, skill, tmp_path):
    z = 0.985  # between the sweep's points
    scenario = load_scenario(NAME, overrides_text=_box_at(z))
    weights, record = skills.skill_start(skill, resolved_scenario(scenario), NAME)
    assert record["query"] == {f"{KEY}[2]": z} and record["extrapolation"] == []
    low, high = (np.asarray(skill["weights"][i]).reshape(3, 30) for i in (0, 1))
    inside = (np.minimum(low, high) - 1e-4 <= weights["left"]) & (
        weights["left"] <= np.maximum(low, high) + 1e-4)
    assert inside.mean() > 0.9  # between its neighbours' (near enough: a spline)
    (without,) = run_epochs(scenario, 1, tmp_path / "without", quiet=True, scenario_name=NAME)
    (started,) = run_epochs(scenario, 1, tmp_path / "with", quiet=True, scenario_name=NAME,
                            start_weights=weights, start_record=record)
    # Measured (2026-12-24): true peak force 108.8 N without the skill, 29.1 N with it.
    assert started["true_peak_force_N"] < 0.5 * without["true_peak_force_N"]
    summary = read_summary(tmp_path / "with")
    assert summary["skill"]["query"] == {f"{KEY}[2]": z}
    with np.load(tmp_path / "with" / MEMORY_FILE) as saved:
        np.testing.assert_allclose(saved["left.history"][0], weights["left"], rtol=1e-12)
    # A skill starts epoch 1 only: not a run that already has epochs.
    with pytest.raises(ValueError, match="already has 1 epochs and a skill starts epoch 1"):
        run_epochs(scenario, 2, tmp_path / "with", resume=True, quiet=True, scenario_name=NAME,
                   start_weights=weights, start_record=record)


def test_extrapolation_is_warned_by_name_and_value(skill):
    for text, words in ((_box_at(1.02), r"xyz_m\[2\] = 1.02, outside the skill's range "
                                        r"\[0.98, 1\]"),
                        ("{boxes: {box: {pose: {xyz_m: [0.62, 0.4, 0.99]}}}}",
                         r"xyz_m\[0\] = 0.62, which the skill never varied")):
        resolved = resolved_scenario(load_scenario(NAME, overrides_text=text))
        with pytest.warns(skills.ExtrapolationWarning, match=words):
            weights, record = skills.skill_start(skill, resolved, NAME)
        assert record["extrapolation"] and np.all(np.isfinite(weights["left"]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        skills.skill_start(skill, resolved_scenario(load_scenario(
            NAME, overrides_text=_box_at(0.99))), NAME)


def test_a_skill_is_refused_with_another_scenario_naming_the_difference(skill):
    with pytest.raises(skills.SkillError, match="learned on scenario 'contact-short', this run "
                                                "is 'contact-box'"):
        skills.skill_start(skill, resolved_scenario(load_scenario("contact-box")), "contact-box")
    other = load_scenario(NAME, overrides_text=_box_at(
        0.99, ", task: {arms: {left: {ilc: {n_kernels: 20}}}}"))
    with pytest.raises(skills.SkillError, match=r"task\.arms\.left\.ilc\.n_kernels: 30 -> 20"):
        skills.skill_start(skill, resolved_scenario(other), NAME)


def test_bad_files_and_folders_are_refused_naming_them(tmp_path, sweep_dir):
    with pytest.raises(skills.SkillError, match="no such file"):
        skills.load_skill(tmp_path / "missing.json")
    (tmp_path / "other.json").write_text('{"a": 1}')
    with pytest.raises(skills.SkillError, match="not a skill file"):
        skills.load_skill(tmp_path / "other.json")
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(skills.SkillError, match="broken.json.*not a skill file"):
        skills.load_skill(tmp_path / "broken.json")
    with pytest.raises(skills.SkillError, match="holds no sweep.json"):
        skills.build_skill(tmp_path)
    with pytest.raises(skills.SkillError, match="smoothing must be a number >= 0"):
        skills.build_skill(sweep_dir, smoothing=-1.0)
    one = tmp_path / "one"
    one.mkdir()
    spec = json.loads((sweep_dir / SWEEP_JSON).read_text())
    spec["rows"] = spec["rows"][:1]
    (one / SWEEP_JSON).write_text(json.dumps(spec))
    shutil.copytree(sweep_dir / "point_001", one / "point_001")
    with pytest.raises(skills.SkillError, match="1 complete point"):
        skills.build_skill(one)
    ragged = tmp_path / "ragged"
    shutil.copytree(sweep_dir, ragged)
    summary_path = ragged / "point_002" / "summary.json"
    summary = json.loads(summary_path.read_text())
    summary["scenario"]["boxes"]["box"]["pose"]["xyz_m"].append(0.0)
    summary_path.write_text(json.dumps(summary))
    with pytest.raises(skills.SkillError,
                       match=r"point_002.*hold \{'boxes\.box\.pose\.xyz_m': 4\}"):
        skills.build_skill(ragged)


def test_the_command_line_builds_and_uses_a_skill(sweep_dir, tmp_path, capsys):
    out = tmp_path / "skill.json"
    assert main(["generalise", str(sweep_dir), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "leave-one-out at (0.99): left" in printed and f"skill: {out}" in printed
    assert main(["run", NAME, "--epochs", "1", "--out", str(tmp_path / "run"), "--quiet",
                 "--skill", str(tmp_path / "nothing.json")]) == 2
    assert "nothing.json': no such file" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
    assert main(["run", NAME, "--epochs", "1", "--out", str(tmp_path / "run"), "--quiet",
                 "--scenario-text", "{task: {arms: {left: {coupling: {c: 0.007}}}}}",
                 "--skill", str(out)]) == 2
    assert "coupling.c: 0.008 -> 0.007" in capsys.readouterr().err



def test_over_lcm_the_skill_reaches_the_runner_and_a_refused_one_commands_nothing(
        sweep_dir, tmp_path, monkeypatch, capsys):
    import coupled_dmp.station.lcm.controller as controller

    out = skills.save_skill(skills.build_skill(sweep_dir), tmp_path / "skill.json")
    calls = []
    monkeypatch.setattr(controller, "run_lcm_epochs",
                        lambda *args, **options: calls.append(options) or [])
    url = "memq://"
    assert main(["run", NAME, "--epochs", "1", "--out", str(tmp_path / "lcm"), "--lcm-url", url,
                 "--scenario-text", _box_at(0.985), "--skill", str(out), "--quiet"]) == 0
    (options,) = calls
    assert sorted(options["start_weights"]) == ["left"]
    assert options["start_record"]["query"] == {f"{KEY}[2]": 0.985}
    assert options["start_record"]["file"] == str(out.resolve())
    capsys.readouterr()
    assert main(["run", NAME, "--epochs", "1", "--out", str(tmp_path / "lcm2"), "--lcm-url", url,
                 "--scenario-text", "{task: {arms: {left: {coupling: {c: 0.007}}}}}",
                 "--skill", str(out)]) == 2
    assert "coupling.c: 0.008 -> 0.007" in capsys.readouterr().err
    assert len(calls) == 1  # refused before the robot is reached
