"""Sweeps: one scenario run at every point of a product of overrides, on a local process pool or
a Dask cluster, with one table of where learning holds.

A sweep axis is a dotted scenario key and its values, ``KEY=V1,V2,...`` as ``--set`` takes it
(``task.arms.left.coupling.c=0.2,0.5``; each value is YAML, so ``[0.7, 0.45, 1.0]`` is a list).
Every point of the product of the axes runs ``run_epochs`` with the scenario's own analysis into
``OUT/point_NNN`` (a result folder of its own) and gives one row of ``OUT/sweep.json`` and
``OUT/sweep.csv``: its overrides, its status (``complete``, ``refused`` when the task's gains or
path are refused, ``blown_up``), the experiment's headline figures of the first and the last
epoch, whether the paper's target is met (judged by the analysis' ``evaluate``, which needs the
paper's epoch count) and the wall time. ``OUT/sweep.png`` plots them. A sweep resumed with the
same axes skips the points already complete and continues the others.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import multiprocessing
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import yaml

SWEEP_JSON = "sweep.json"
SWEEP_CSV = "sweep.csv"
SWEEP_PLOT = "sweep.png"
#: The headline figures a row carries for a scenario without an analysis.
GENERIC_FIGURES = ("peak_force_N", "rms_force_error_N", "max_distance_error_m")


@dataclass(frozen=True)
class SweepAxis:
    """One swept scenario key and its values (YAML texts, in order)."""

    key: str
    values: tuple[str, ...]


def _split_values(text: str) -> list[str]:
    """Split ``text`` at the commas outside brackets and quotes."""
    parts, depth, quote, current = [], 0, "", []
    for character in text:
        if quote:
            quote = "" if character == quote else quote
        elif character in "'\"":
            quote = character
        elif character in "[{":
            depth += 1
        elif character in "]}":
            depth -= 1
        elif character == "," and depth == 0:
            parts.append("".join(current).strip())
            current = []
            continue
        current.append(character)
    parts.append("".join(current).strip())
    return parts


def parse_axis(text: str) -> SweepAxis:
    """The axis of one ``--set KEY=V1,V2,...``; ``ValueError`` naming what is wrong."""
    key, separator, values_text = text.partition("=")
    key = key.strip()
    if not separator or not key or any(not part for part in key.split(".")):
        raise ValueError(f"--set must be KEY=V1,V2,... with a dotted scenario key, got {text!r}")
    values = _split_values(values_text)
    if not values or any(not value for value in values):
        raise ValueError(f"--set {key}: every value must be non-empty, got {values_text!r}")
    for value in values:
        try:
            yaml.safe_load(value)
        except yaml.YAMLError as error:
            raise ValueError(f"--set {key}: the value {value!r} is not YAML ({error})") from None
    if len(set(values)) != len(values):
        raise ValueError(f"--set {key}: a value is given twice in {values_text!r}")
    return SweepAxis(key, tuple(values))


def sweep_points(axes: Iterable[SweepAxis]) -> list[dict[str, str]]:
    """Every point of the product of ``axes`` (the first axis varying slowest): key -> value."""
    axes = list(axes)
    keys = [axis.key for axis in axes]
    if len(set(keys)) != len(keys):
        raise ValueError(f"--set names a key twice: {keys}")
    return [dict(zip(keys, values))
            for values in itertools.product(*(axis.values for axis in axes))]


def overrides_text(point: dict[str, str]) -> str:
    """The YAML mapping of a point's dotted keys, e.g. ``{a: {b: 1}}`` for ``a.b=1``."""
    tree: dict[str, Any] = {}
    for key, value in point.items():
        node = tree
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"--set {key}: {part} is set as a value by another --set")
        node[leaf] = yaml.safe_load(value)
    return yaml.safe_dump(tree, default_flow_style=True, width=10_000).strip()


def point_folder(index: int) -> str:
    """The name of point ``index``'s result folder (1-based)."""
    return f"point_{index:03d}"


@dataclass(frozen=True)
class PointTask:
    """What a worker needs to run one point (picklable)."""

    # 1-based index of the point.
    index: int
    # The named scenario and the file it is in (None: the package's).
    scenario_name: str
    scenario_file: str | None
    # YAML mapping merged over the scenario first, for every point (None: nothing).
    base_text: str | None
    # The point's overrides: dotted key -> YAML value text.
    overrides: dict[str, str]
    # Total epochs.
    epochs: int
    # The point's result folder.
    folder: str


def load_point_scenario(task: PointTask) -> Any:
    """The point's scenario: the named one, the base text, then the point's overrides."""
    from coupled_dmp.station.scenario import apply_overrides, load_scenario

    scenario = load_scenario(task.scenario_name, filename=task.scenario_file,
                             overrides_text=task.base_text)
    label = f"{task.scenario_name} ({point_folder(task.index)})"
    return apply_overrides(scenario, overrides_text(task.overrides), label)


def run_point(task: PointTask) -> dict[str, Any]:
    """Run one point (continuing its folder if part of it is there) and return its row."""
    from coupled_dmp.experiments.registry import analysis_for
    from coupled_dmp.station.runs.harness import BlowUpError, run_epochs
    from coupled_dmp.station.runs.results import SUMMARY_FILE, read_summary

    scenario = load_point_scenario(task)
    analysis = analysis_for(scenario)
    folder = Path(task.folder)
    status, error = "complete", None
    done = (folder / SUMMARY_FILE).exists() and len(read_summary(folder)["epochs"]) >= task.epochs
    if not done:
        try:
            run_epochs(scenario, task.epochs, folder, resume=True, quiet=True,
                       scenario_name=task.scenario_name, analysis=analysis)
        except BlowUpError as blow_up:
            status, error = "blown_up", str(blow_up)
        except ValueError as refused:
            if (folder / SUMMARY_FILE).exists():
                raise  # a saved run that cannot be continued: not a result of this point
            status, error = "refused", str(refused)
    summary = read_summary(folder) if (folder / SUMMARY_FILE).exists() else {"epochs": []}
    return _row(task, analysis, summary, status, error)


def _row(task: PointTask, analysis: Any, summary: dict[str, Any], status: str,
         error: str | None) -> dict[str, Any]:
    records = summary["epochs"]
    figures = getattr(analysis, "SWEEP_FIGURES", GENERIC_FIGURES)
    target_met, target_value = None, None
    if analysis is not None and records:
        verdicts = analysis.evaluate(summary)
        if verdicts:
            ((value, _, met),) = verdicts.values()
            target_met = bool(met) and status == "complete"
            target_value = float(value) if isinstance(value, (int, float)) else None
    return {
        "point": task.index,
        "folder": point_folder(task.index),
        "overrides": dict(task.overrides),
        "status": status,
        "epochs_completed": len(records),
        "first": {key: records[0].get(key) for key in figures} if records else {},
        "last": {key: records[-1].get(key) for key in figures} if records else {},
        "target_met": target_met,
        "target_value": target_value,
        "wall_time_s": float(sum(record["wall_time_s"] for record in records)),
        "error": error,
    }


# ---------------------------------------------------------------------- the sweep
def _spec(scenario_name: str, scenario_file: str | None, base_text: str | None,
          axes: list[SweepAxis], epochs: int) -> dict[str, Any]:
    return {"scenario": scenario_name, "scenario_file": scenario_file, "scenario_text": base_text,
            "axes": [asdict(axis) | {"values": list(axis.values)} for axis in axes],
            "epochs": epochs}


def _write_tables(out: Path, spec: dict[str, Any], rows: list[dict[str, Any]]) -> None:
    from coupled_dmp.station.runs.results import save_json, write_text

    rows = sorted(rows, key=lambda row: row["point"])
    save_json(out / SWEEP_JSON, spec | {"rows": rows})
    keys = [axis["key"] for axis in spec["axes"]]
    figures = sorted({key for row in rows for key in row["first"]})
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["point", "folder", *keys, "status", "epochs_completed",
                     *[f"first.{key}" for key in figures], *[f"last.{key}" for key in figures],
                     "target_met", "target_value", "wall_time_s", "error"])
    for row in rows:
        writer.writerow([row["point"], row["folder"], *[row["overrides"][key] for key in keys],
                         row["status"], row["epochs_completed"],
                         *[row["first"].get(key) for key in figures],
                         *[row["last"].get(key) for key in figures],
                         row["target_met"], row["target_value"], row["wall_time_s"],
                         row["error"] or ""])
    write_text(out / SWEEP_CSV, buffer.getvalue())


def _previous_rows(out: Path, spec: dict[str, Any], resume: bool) -> list[dict[str, Any]]:
    path = out / SWEEP_JSON
    if not path.exists():
        return []
    if not resume:
        raise ValueError(f"--out {str(out)!r} already holds a sweep ({SWEEP_JSON}): pass --resume "
                         "to continue it, or choose another --out; nothing was overwritten")
    from coupled_dmp.station.runs.results import read_json

    saved = read_json(path)
    differing = [key for key in spec if saved.get(key) != spec[key]]
    if differing:
        raise ValueError(f"cannot resume the sweep in {str(out)!r}: its "
                         f"{', '.join(differing)} differ from this one; resume with the same "
                         "--set, --epochs and scenario, or choose another --out")
    return [row for row in saved.get("rows", []) if row["status"] == "complete"
            and row["epochs_completed"] >= spec["epochs"]]


def run_sweep(
    scenario_name: str,
    axes: list[SweepAxis],
    epochs: int,
    out_dir: str | os.PathLike[str],
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    scenario_file: str | None = None,
    base_text: str | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every point of ``axes``' product and write the sweep's tables and plot into ``out_dir``.

    Args:
        scenario_name: the named scenario every point starts from.
        axes: the swept keys and values (:func:`parse_axis`).
        epochs: epochs of every point (>= 1).
        out_dir: the sweep's folder: ``point_NNN/`` per point, ``sweep.json``, ``sweep.csv``,
            ``sweep.png``.
        workers: local processes running points at once (default: one per core); ignored with
            ``scheduler``.
        scheduler: address of a Dask distributed scheduler (``tcp://host:port``) to run the
            points on instead (needs ``pip install "coupled-dmp[cluster]"`` here and on the
            workers, and ``out_dir`` on a file system the workers share).
        resume: continue the sweep saved in ``out_dir`` (same axes, epochs and scenario).
        scenario_file, base_text: the scenario file and a YAML mapping merged over the scenario
            for every point.
        progress: called with each row as its point finishes.

    Returns:
        The rows of every point, in point order.

    Raises:
        ValueError: bad axes, epochs or workers, a point whose scenario is refused (naming the
            point and the key), or a sweep in ``out_dir`` that is not resumed or differs; all
            before anything runs.
    """
    if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs < 1:
        raise ValueError(f"--epochs must be an integer >= 1, got {epochs!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"--workers must be an integer >= 1, got {workers!r}")
    axes = list(axes)
    if not axes:
        raise ValueError("a sweep needs at least one --set KEY=V1,V2,...")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out must be a folder, got the file {str(out)!r}")
    points = sweep_points(axes)
    # Absolute paths: a Dask worker may run elsewhere (the folder must then be shared with it).
    scenario_file = None if scenario_file is None else str(Path(scenario_file).resolve())
    tasks = [PointTask(index, scenario_name, scenario_file, base_text, point, epochs,
                       str(out.resolve() / point_folder(index)))
             for index, point in enumerate(points, start=1)]
    from coupled_dmp.experiments.registry import analysis_for
    from coupled_dmp.station.runs.results import RunLock

    for task in tasks:  # every point's scenario and analysis, checked before anything runs
        analysis_for(load_point_scenario(task))
    spec = _spec(scenario_name, scenario_file, base_text, axes, epochs)
    out.mkdir(parents=True, exist_ok=True)
    with RunLock(out):
        rows = {row["point"]: row for row in _previous_rows(out, spec, resume)}
        pending = [task for task in tasks if task.index not in rows]
        _write_tables(out, spec, list(rows.values()))
        for row in run_points(pending, workers, scheduler):
            rows[row["point"]] = row
            _write_tables(out, spec, list(rows.values()))
            if progress is not None:
                progress(row)
        ordered = [rows[task.index] for task in tasks]
        plot_sweep(out / SWEEP_PLOT, spec, ordered)
    return ordered


def run_points(tasks: list[PointTask], workers: int | None,
               scheduler: str | None) -> Iterable[dict[str, Any]]:
    """Run ``tasks`` (:func:`run_point` each) on the Dask scheduler at ``scheduler`` or on a
    local pool of ``workers`` processes (default one per core); yields their rows as they
    finish."""
    if not tasks:
        return
    if scheduler is not None:
        try:
            from distributed import Client
            from distributed import as_completed as dask_completed
        except ImportError:
            raise ValueError("--scheduler needs dask and distributed: pip install "
                             "\"coupled-dmp[cluster]\"") from None
        with Client(scheduler) as client:
            futures = client.map(run_point, tasks, pure=False)
            for future in dask_completed(futures):
                yield future.result()
        return
    count = min(workers or os.cpu_count() or 1, len(tasks))
    # Fresh interpreters: a forked copy of a process that already runs Drake is not safe.
    with ProcessPoolExecutor(max_workers=count,
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(run_point, task) for task in tasks]
        for future in as_completed(futures):
            yield future.result()


def plot_sweep(path: Path, spec: dict[str, Any], rows: list[dict[str, Any]]) -> Path:
    """The headline figures of every point at the first and the last epoch, one panel each,
    points whose target is met marked."""
    from matplotlib.figure import Figure

    from coupled_dmp.experiments.plotting import EPOCH_COLOUR, FINAL_COLOUR, save_figure

    figures = sorted({key for row in rows for key in row["first"]
                      if isinstance(row["first"][key], (int, float))
                      and not isinstance(row["first"][key], bool)})
    labels = [", ".join(f"{key.split('.')[-1]}={value}" for key, value in row["overrides"].items())
              for row in rows]
    panels = max(len(figures), 1)
    figure = Figure(figsize=(max(6.0, 0.6 * len(rows) + 3.0), 2.6 * panels + 1.2),
                    layout="constrained")
    for index, key in enumerate(figures or ["(no figures)"]):
        axes = figure.add_subplot(panels, 1, index + 1)
        positions = range(len(rows))
        first = [_number(row["first"].get(key)) for row in rows]
        last = [_number(row["last"].get(key)) for row in rows]
        axes.plot(positions, first, "o", color=EPOCH_COLOUR, label="epoch 1")
        axes.plot(positions, last, "s", color=FINAL_COLOUR,
                  label=f"epoch {spec['epochs']} (last)")
        for position, row in zip(positions, rows):
            if row["target_met"]:
                axes.annotate("met", (position, last[position]), textcoords="offset points",
                              xytext=(0, 6), ha="center", fontsize=7)
            elif row["status"] != "complete":
                axes.annotate(row["status"], (position, 0.0), textcoords="offset points",
                              xytext=(0, 6), ha="center", fontsize=7, rotation=90)
        axes.set_ylabel(key, fontsize=8)
        axes.set_xticks(list(positions))
        axes.set_xticklabels(labels if index == panels - 1 else [], rotation=60, ha="right",
                             fontsize=7)
        axes.grid(alpha=0.3)
        if index == 0:
            axes.legend(fontsize=7)
    figure.suptitle(f"sweep of {spec['scenario']}, {len(rows)} points, {spec['epochs']} epochs")
    return save_figure(figure, path)


def _number(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) and value is not None else math.nan
