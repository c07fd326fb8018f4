"""Loading scenarios from files: a file is parsed once while it stays the same, and every load
still gives a scenario of its own, the file's current content and its warnings."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from coupled_dmp.station.scenario import load_scenario, scenario_names
from coupled_dmp.station.scenario.loading import ScenarioKeyDeprecationWarning

#: A complete scenario file of a user's (the example's).
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "my_scenarios.yaml"


def _write(path: Path, rate_hz: int, ilc: str = "l: 1.0") -> None:
    """The example's file with its controller rate and the tail of its ILC settings replaced."""
    text = EXAMPLE.read_text()
    assert "controller_rate_hz: 200\n" in text and "q: 0.99, l: 1.0}" in text
    path.write_text(text.replace("controller_rate_hz: 200\n", f"controller_rate_hz: {rate_hz}\n")
                    .replace("q: 0.99, l: 1.0}", f"q: 0.99, {ilc}}}"))


def test_an_edited_file_is_read_again_and_each_load_is_a_scenario_of_its_own(tmp_path):
    path = tmp_path / "mine.yaml"
    _write(path, 200)
    first = load_scenario("my-contact", path)
    assert first.controller_rate_hz == 200.0
    # Changing what one load returned does not reach the next load of the same file.
    first.controller_rate_hz = 50.0
    first.task.arms["left"].ilc.q = 0.5
    second = load_scenario("my-contact", path)
    assert (second.controller_rate_hz, second.task.arms["left"].ilc.q) == (200.0, 0.99)
    # The file edited (the same size; the modification time moved on by a microsecond, less
    # than some file systems tell apart by themselves) is read as it is now.
    _write(path, 100)
    status = path.stat()
    os.utime(path, ns=(status.st_atime_ns, status.st_mtime_ns + 1000))
    assert load_scenario("my-contact", path).controller_rate_hz == 100.0
    assert scenario_names(path) == ["my-contact"]
    path.write_text("other: {}\n")
    assert scenario_names(path) == ["other"]
    with pytest.raises(KeyError, match="unknown scenario 'my-contact'"):
        load_scenario("my-contact", path)


def test_a_deprecated_key_is_warned_about_at_every_load(tmp_path):
    path = tmp_path / "old.yaml"
    _write(path, 200, ilc="l: 1.0, lead_samples: 6")
    for _ in range(2):
        with pytest.warns(ScenarioKeyDeprecationWarning, match="lead_samples: 6 is deprecated"):
            scenario = load_scenario("my-contact", path)
        assert scenario.task.arms["left"].ilc.lead_s == pytest.approx(0.03)
        assert scenario.task.arms["left"].ilc.lead_samples is None


@pytest.mark.parametrize("filename", [None, EXAMPLE], ids=["package", "example"])
def test_each_scenario_types_as_drakes_loader_types_it_from_the_whole_file(filename):
    # A scenario is typed from its part of the parsed file written back as YAML (not by parsing
    # the whole file again per scenario): the same scenario as Drake's own child_name loading,
    # tags (the drivers' !IiwaDriver) and anchors included.
    # (Compared as Drake writes them out: its bound configs have no == of their own.)
    from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

    from coupled_dmp.station.scenario.loading import (
        SCENARIOS_FILE,
        Scenario,
        _load_named,
        _read_yaml_file,
    )

    path = Path(filename or SCENARIOS_FILE)
    names = scenario_names(filename)
    assert names
    for name in names:
        whole = yaml_load_typed(schema=Scenario, filename=str(path), child_name=name)
        loaded = _load_named(path, name, _read_yaml_file(path)[name])
        assert yaml_dump_typed(loaded) == yaml_dump_typed(whole), name
