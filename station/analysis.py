"""Experiment analyses: per-epoch metrics and the paper's figures for a kind of experiment.

A scenario names its analysis in ``task.analysis``; the analysis is the module
``station/analysis_<name>.py``, which defines

- ``epoch_metrics(scenario, arrays) -> dict``: JSON-able figures of one epoch computed from that
  epoch's saved arrays (the content of ``epoch_NNN.npz``, see ``station.harness.epoch_arrays``);
  the harness merges them into the epoch's record in ``summary.json``;
- ``draw_figures(out_dir, summary, epochs) -> list[Path]``: the figures, drawn from a result
  folder alone (``summary`` is ``summary.json``, ``epochs`` the epochs' arrays in order), written
  into ``out_dir``.

and, for ``bench/experiments.py``, ``TARGETS`` (scenario name -> the target in words) and
``evaluate(summary) -> {scenario name: (figure reached, what it is, target met)}``.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

MODULE_PREFIX = "analysis_"
_PACKAGE_DIR = Path(__file__).resolve().parent


def analysis_names() -> list[str]:
    """Names of the analyses shipped in this package (``station/analysis_<name>.py``)."""
    return sorted(path.stem[len(MODULE_PREFIX):] for path in _PACKAGE_DIR.glob(
        f"{MODULE_PREFIX}*.py"))


def load_analysis(name: str) -> ModuleType:
    """The module of analysis ``name``; ``ValueError`` naming the known ones if there is none."""
    known = analysis_names()
    if name not in known:
        raise ValueError(f"task.analysis must be one of {', '.join(map(repr, known))}, "
                         f"got {name!r}")
    return importlib.import_module(f"station.{MODULE_PREFIX}{name}")


def epoch_metrics(scenario: Any, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The scenario's analysis metrics of one epoch; empty when the scenario names none."""
    name = scenario.task.analysis
    return load_analysis(name).epoch_metrics(scenario, arrays) if name else {}


def read_results(out_dir: str | Path) -> tuple[dict[str, Any], list[dict[str, np.ndarray]]]:
    """``summary.json`` and every completed epoch's arrays (in epoch order) of a result folder.

    Raises ``FileNotFoundError`` naming the folder when it holds no ``summary.json``, or an epoch
    file that the summary lists.
    """
    out = Path(out_dir)
    summary_path = out / "summary.json"
    if not summary_path.is_file():
        raise FileNotFoundError(f"{out} holds no summary.json: not a coupled-dmp result folder")
    summary = json.loads(summary_path.read_text())
    epochs = []
    for record in summary.get("epochs", []):
        path = out / f"epoch_{int(record['epoch']):03d}.npz"
        if not path.is_file():
            raise FileNotFoundError(f"{path} is listed in summary.json but missing")
        with np.load(path) as data:
            epochs.append({key: data[key] for key in data.files})
    return summary, epochs


def draw_figures(out_dir: str | Path) -> list[Path]:
    """Draw the figures of the result folder ``out_dir`` (by its scenario's analysis) into it.

    Raises ``ValueError`` when the saved scenario names no analysis.
    """
    summary, epochs = read_results(out_dir)
    name = (summary.get("scenario", {}).get("task", {}) or {}).get("analysis", "")
    if not name:
        raise ValueError(f"the scenario saved in {Path(out_dir) / 'summary.json'} names no "
                         "task.analysis, so there are no experiment figures to draw")
    return list(load_analysis(name).draw_figures(Path(out_dir), summary, epochs))
