"""The experiment analyses by name, and running a scenario with the analysis it names.

A scenario names its analysis in ``task.analysis`` (one of :data:`ANALYSES`, or "" for none).
An analysis module defines

- ``epoch_metrics(scenario, arrays) -> dict``: JSON-able figures of one epoch from its saved
  arrays (``coupled_dmp.station.runs.results.epoch_arrays``), merged into the epoch's record;
- ``headline(record) -> dict[str, str]``: the experiment's own headline figures of a record;
- ``draw_figures(out_dir, summary, epochs) -> list[Path]``: the figures, from a result folder;
- ``TARGETS`` (scenario name -> the target in words) and ``evaluate(summary) -> {scenario name:
  (figure reached, what it is, target met)}``.
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from types import ModuleType
from typing import Any

#: Analysis name -> its module.
ANALYSES: dict[str, str] = {
    "carry": "coupled_dmp.experiments.carry",
    "contact": "coupled_dmp.experiments.contact",
    "drawing": "coupled_dmp.experiments.drawing",
    "lift": "coupled_dmp.experiments.lift",
    "wiping": "coupled_dmp.experiments.wiping",
    "wiping-bimanual": "coupled_dmp.experiments.wiping_bimanual",
}


def analysis_names() -> list[str]:
    """The names a scenario's ``task.analysis`` may take (besides "")."""
    return sorted(ANALYSES)


def load_analysis(name: str) -> ModuleType:
    """The module of analysis ``name``; ``ValueError`` naming the known ones if there is none."""
    if name not in ANALYSES:
        known = ", ".join(map(repr, analysis_names()))
        raise ValueError(f"task.analysis must be one of {known} (or empty), got {name!r}")
    return importlib.import_module(ANALYSES[name])


def analysis_for(scenario: Any) -> ModuleType | None:
    """The analysis the scenario names in ``task.analysis``; None when it names none."""
    name = scenario.task.analysis
    return load_analysis(name) if name else None


def run_experiment(scenario: Any, epochs: int, out_dir: str | os.PathLike[str],
                   **options: Any) -> list[dict[str, Any]]:
    """``coupled_dmp.station.runs.harness.run_epochs`` with the scenario's own analysis (its name
    checked before anything is built); ``options`` are ``run_epochs``'s keyword arguments."""
    from coupled_dmp.station.runs.harness import run_epochs

    return run_epochs(scenario, epochs, out_dir, analysis=analysis_for(scenario), **options)


def draw_figures(out_dir: str | os.PathLike[str]) -> list[Path]:
    """Draw the figures of the result folder ``out_dir`` (by its scenario's analysis) into it.

    Raises ``FileNotFoundError`` for a folder without results and ``ValueError`` when the saved
    scenario names no analysis.
    """
    from coupled_dmp.station.runs.results import SUMMARY_FILE, read_results, saved_scenario

    summary, epochs = read_results(out_dir)
    name = saved_scenario(summary).task.analysis if "scenario" in summary else ""
    if not name:
        raise ValueError(f"the scenario saved in {Path(out_dir) / SUMMARY_FILE} names no "
                         "task.analysis, so there are no experiment figures to draw")
    return list(load_analysis(name).draw_figures(Path(out_dir), summary, epochs))
