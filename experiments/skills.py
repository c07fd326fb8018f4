"""Skills: learned coupling terms generalised over a task's parameters (issue 25).

A sweep (``coupled-dmp sweep``) learns the coupling at every point of a grid of scenario keys.
:func:`build_skill` turns its complete points into a *skill*: a model of every ILC memory's final
weights (per arm and coupling, force, second and torque couplings alike; ``n_dofs x n_kernels``
numbers each, m) as a function of the swept keys' values, the *query*. ``coupled-dmp run
SCENARIO --skill FILE`` reads the query from the run's own scenario, predicts the weights
(:func:`skill_start`) and starts epoch 1 from them; the ILC then learns on as usual.

The query: the numbers in each swept key's value (a scalar, or the entries of a list such as
``boxes.box.pose.xyz_m`` or ``...desired_force.values_n``, in order), those that vary over the
sweep being the model's inputs, each scaled to [0, 1] over its range in the sweep. One that does
not vary must keep its value; one outside its range is extrapolation: both are warned about
(:class:`ExtrapolationWarning`, naming the key, the value and the range) and the run goes on.

The model: scipy's ``RBFInterpolator`` with a thin-plate-spline kernel and a linear polynomial
tail on the scaled inputs, one output per weight, with ``smoothing`` (0: it passes through every
point). A sweep has few points (four to a few tens) and a learned term that changes smoothly
with a box's height, a force or an obstacle's place: an interpolator with a linear trend uses
all of them, needs no hyperparameter fit, and goes on linearly outside the range rather than
back to zero as a Gaussian process with a zero mean would. :func:`build_skill` reports its
leave-one-out error at every point: the RMS over the phase of the difference between the term
learned there and the one predicted from the other points, with that term's own RMS beside it.

A skill file is JSON: the format and version, the sweep's scenario name, file and base text,
the swept keys with their inputs and ranges, the points' inputs and weights (the model is refitted
from them when the file is read), the smoothing, the memories' names, shapes and settings, the
scenario learned on (the first point's resolved scenario, the swept keys left out) and the
leave-one-out errors. A skill is refused with a scenario other than the one it was learned on
(another name, or any key but the swept ones differing: other kernels, another gain, another
motion), the differences named.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

SKILL_FORMAT = "coupled-dmp skill"
SKILL_VERSION = 1
#: Phase samples of the learned term for the leave-one-out error.
ERROR_PHASES = 200
#: Smallest number of complete points a skill is built from.
MIN_POINTS = 2


class ExtrapolationWarning(UserWarning):
    """A query outside the range a skill was learned over (or off a key it kept fixed)."""


class SkillError(ValueError):
    """A skill that cannot be built, read or used here; the message names the file and the
    key."""


@dataclass(frozen=True)
class QueryInput:
    """One number of the query: the ``index``-th number (in order) of swept key ``key``."""

    key: str
    index: int
    low: float
    high: float

    @property
    def label(self) -> str:
        return self.key if self.index < 0 else f"{self.key}[{self.index}]"


# ---------------------------------------------------------------------- the query
def _numbers(value: Any, key: str, where: str) -> list[float]:
    """The numbers of a swept key's value (a number or nested lists of numbers), in order."""
    if isinstance(value, bool):
        raise SkillError(f"{where}: swept key {key!r} holds {value!r}, not a number: a skill's "
                         "query is numbers only")
    if isinstance(value, (int, float)):
        return [float(value)]
    if isinstance(value, list):
        return [number for item in value for number in _numbers(item, key, where)]
    raise SkillError(f"{where}: swept key {key!r} holds {value!r}, not a number or a list of "
                     "numbers: a skill's query is numbers only")


def _value_at(resolved: dict[str, Any], key: str, where: str) -> Any:
    node: Any = resolved
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise SkillError(f"{where}: the scenario has no key {key!r} (a swept key of the "
                             "skill)")
        node = node[part]
    return node


def _without(resolved: dict[str, Any], keys: list[str]) -> dict[str, Any]:
    """A copy of ``resolved`` with each dotted key in ``keys`` removed."""
    copied = json.loads(json.dumps(resolved))
    for key in keys:
        parts = key.split(".")
        node = copied
        for part in parts[:-1]:
            node = node.get(part, {}) if isinstance(node, dict) else {}
        if isinstance(node, dict):
            node.pop(parts[-1], None)
    return copied


def query_numbers(resolved: dict[str, Any], keys: list[str], where: str) -> dict[str, list[float]]:
    """Each swept key's numbers in a resolved scenario (``summary.json``'s ``scenario``)."""
    return {key: _numbers(_value_at(resolved, key, where), key, where) for key in keys}


# ---------------------------------------------------------------------- the model
class SkillModel:
    """The regression of a skill: inputs scaled to [0, 1] -> every memory's weights."""

    def __init__(self, inputs: list[QueryInput], points: np.ndarray, targets: np.ndarray,
                 smoothing: float):
        from scipy.interpolate import RBFInterpolator

        self.inputs = inputs
        self.points = np.asarray(points, dtype=float)
        self.targets = np.asarray(targets, dtype=float)
        self.smoothing = float(smoothing)
        self._interpolator = RBFInterpolator(self._scaled(self.points), self.targets,
                                             kernel="thin_plate_spline", degree=1,
                                             smoothing=self.smoothing)

    def _scaled(self, points: np.ndarray) -> np.ndarray:
        low = np.array([item.low for item in self.inputs])
        span = np.array([item.high - item.low for item in self.inputs])
        return (np.atleast_2d(points) - low) / span

    def predict(self, point: np.ndarray) -> np.ndarray:
        """The flattened weights at the unscaled inputs ``point`` (one per input)."""
        return self._interpolator(self._scaled(np.asarray(point, dtype=float)))[0]


def _fit_needs(dims: int) -> int:
    """Points a thin-plate spline with a linear tail needs in ``dims`` inputs."""
    return dims + 1


def _memory_terms(weights: np.ndarray, shapes: dict[str, list[int]],
                  settings: dict[str, dict[str, Any]]) -> dict[str, np.ndarray]:
    """Each memory's learned term over the phase, (ERROR_PHASES, n_dofs), from the flattened
    ``weights`` (m)."""
    from coupled_dmp.controllers.basis import PhaseBasis
    from coupled_dmp.controllers.periodic import VonMisesBasis

    terms, start = {}, 0
    for name, shape in shapes.items():
        size = int(np.prod(shape))
        block = weights[start:start + size].reshape(shape)
        start += size
        setting = settings[name]
        if setting["kind"] == "periodic":
            basis = VonMisesBasis(int(shape[1]), float(setting["kernel_width"]))
            phases = np.linspace(0.0, 2.0 * np.pi, ERROR_PHASES, endpoint=False)
        else:
            basis = PhaseBasis(int(shape[1]), float(setting["alpha_x"]), multiply_by_phase=False)
            phases = np.linspace(1.0, math.exp(-float(setting["alpha_x"])), ERROR_PHASES)
        terms[name] = basis.evaluate(block, phases)
    return terms


def _memory_settings(arrays: dict[str, np.ndarray], name: str) -> dict[str, Any]:
    """The settings of memory ``name`` in an opened ``ilc_memory.npz`` (its kind included)."""
    prefix = f"{name}."
    keys = [key[len(prefix):] for key in arrays if key.startswith(prefix)]
    settings: dict[str, Any] = {}
    for key in keys:
        if key in ("weights", "history", "epoch_ends"):
            continue
        value = np.asarray(arrays[prefix + key])
        settings[key] = value.item() if value.ndim == 0 else value.tolist()
    # Told by its fields (files saved before the kinds were written have none).
    settings["kind"] = "periodic" if "kernel_width" in settings else "ilc"
    return settings


# ---------------------------------------------------------------------- building
def build_skill(sweep_dir: str | os.PathLike[str], smoothing: float = 0.0) -> dict[str, Any]:
    """The skill of the sweep in ``sweep_dir`` (its ``sweep.json`` and complete points' folders),
    as the JSON-able mapping :func:`save_skill` writes. ``SkillError`` naming the folder for a
    sweep that has too few complete points, no ILC memory, or points that disagree."""
    from coupled_dmp.experiments.sweep import SWEEP_JSON
    from coupled_dmp.station.runs.results import MEMORY_FILE, read_json, read_summary

    sweep = Path(sweep_dir)
    if not (sweep / SWEEP_JSON).exists():
        raise SkillError(f"{str(sweep)!r} holds no {SWEEP_JSON}: not a sweep folder (made by "
                         "coupled-dmp sweep)")
    if not (isinstance(smoothing, (int, float)) and not isinstance(smoothing, bool)
            and math.isfinite(smoothing) and smoothing >= 0.0):
        raise SkillError(f"smoothing must be a number >= 0, got {smoothing!r}")
    spec = read_json(sweep / SWEEP_JSON)
    keys = [axis["key"] for axis in spec["axes"]]
    rows = [row for row in spec.get("rows", [])
            if row["status"] == "complete" and row["epochs_completed"] >= spec["epochs"]]
    numbers, weights, scenarios = [], [], []
    counts: dict[str, int] = {}
    shapes: dict[str, list[int]] = {}
    settings: dict[str, dict[str, Any]] = {}
    for row in sorted(rows, key=lambda item: item["point"]):
        folder = sweep / row["folder"]
        summary = read_summary(folder)
        epochs = len(summary["epochs"])
        with np.load(folder / MEMORY_FILE) as saved:
            arrays = {key: saved[key] for key in saved.files}
        names = [str(name) for name in arrays["arms"]]
        point_shapes = {name: list(np.asarray(arrays[f"{name}.weights"]).shape)
                        for name in names}
        if shapes and point_shapes != shapes:
            raise SkillError(f"{folder}: memories {point_shapes} differ from the first point's "
                             f"{shapes}")
        shapes = point_shapes
        flat = []
        for name in names:
            history = np.asarray(arrays[f"{name}.history"], dtype=float)
            ends = arrays.get(f"{name}.epoch_ends")
            # The weights at the end of the summary's last epoch (a periodic memory updated per
            # period marks where each epoch ended).
            index = epochs if ends is None else int(np.asarray(ends)[epochs - 1])
            flat.append(history[min(index, history.shape[0] - 1)].ravel())
            settings[name] = _memory_settings(arrays, name)
        where = f"{folder / 'summary.json'}"
        found = query_numbers(summary["scenario"], keys, where)
        point_counts = {key: len(values) for key, values in found.items()}
        if counts and point_counts != counts:
            raise SkillError(f"{where}: the swept keys hold {point_counts} numbers, the first "
                             f"point's {counts}")
        counts = point_counts
        numbers.append([number for key in keys for number in found[key]])
        weights.append(np.concatenate(flat))
        scenarios.append(_without(summary["scenario"], keys))
    if not shapes:
        raise SkillError(f"{str(sweep)!r}: no complete point with an ILC memory (a skill "
                         "generalises learned coupling terms; enable task.arms.<arm>.ilc)")
    if len(weights) < MIN_POINTS:
        raise SkillError(f"{str(sweep)!r}: {len(weights)} complete point(s), a skill needs at "
                         f"least {MIN_POINTS}")
    for index, scenario in enumerate(scenarios[1:], start=2):
        if scenario != scenarios[0]:
            raise SkillError(f"{str(sweep)!r}: point {index}'s scenario differs from the first "
                             "in keys other than the swept ones")
    table = np.asarray(numbers, dtype=float)
    labels = [(key, index if counts[key] > 1 else -1)
              for key in keys for index in range(counts[key])]
    varying = np.ptp(table, axis=0) > 0.0
    if not np.any(varying):
        raise SkillError(f"{str(sweep)!r}: no swept number varies over its complete points")
    inputs = [QueryInput(key, index, float(table[:, column].min()),
                         float(table[:, column].max()))
              for column, (key, index) in enumerate(labels) if varying[column]]
    fixed = {f"{key}[{index}]" if index >= 0 else key: float(table[0, column])
             for column, (key, index) in enumerate(labels) if not varying[column]}
    points = table[:, varying]
    needed = _fit_needs(points.shape[1])
    if len(points) < needed:
        raise SkillError(f"{str(sweep)!r}: {len(points)} complete points for {points.shape[1]} "
                         f"varying inputs; the model needs at least {needed}")
    targets = np.stack(weights)
    skill = {
        "format": SKILL_FORMAT,
        "version": SKILL_VERSION,
        "scenario_name": spec["scenario"],
        "scenario_file": spec.get("scenario_file"),
        "scenario_text": spec.get("scenario_text"),
        "sweep": str(sweep.resolve()),
        "keys": keys,
        "inputs": [vars(item) for item in inputs],
        "fixed": fixed,
        "points": points.tolist(),
        "weights": targets.tolist(),
        "smoothing": float(smoothing),
        "memories": {name: {"shape": shape, "settings": settings[name]}
                     for name, shape in shapes.items()},
        "scenario": scenarios[0],
    }
    skill["leave_one_out"] = leave_one_out(skill)
    return skill


def skill_model(skill: dict[str, Any]) -> SkillModel:
    """The fitted model of a skill mapping."""
    inputs = [QueryInput(**item) for item in skill["inputs"]]
    return SkillModel(inputs, np.asarray(skill["points"]), np.asarray(skill["weights"]),
                      float(skill["smoothing"]))


def leave_one_out(skill: dict[str, Any]) -> list[dict[str, Any]]:
    """Per point: its inputs, and per memory the RMS (m) over the phase of the learned term
    minus the one predicted from the other points (``error_m``) and of the learned term
    (``term_m``); None where the others are too few to fit."""
    points = np.asarray(skill["points"], dtype=float)
    targets = np.asarray(skill["weights"], dtype=float)
    inputs = [QueryInput(**item) for item in skill["inputs"]]
    shapes = {name: entry["shape"] for name, entry in skill["memories"].items()}
    settings = {name: entry["settings"] for name, entry in skill["memories"].items()}
    rows = []
    for index in range(len(points)):
        keep = np.arange(len(points)) != index
        row: dict[str, Any] = {"point": points[index].tolist(), "memories": None}
        if keep.sum() >= _fit_needs(points.shape[1]):
            others = points[keep]
            spans = np.ptp(others, axis=0) > 0.0
            if np.all(spans):
                model = SkillModel(
                    [QueryInput(item.key, item.index, float(others[:, column].min()),
                                float(others[:, column].max()))
                     for column, item in enumerate(inputs)], others, targets[keep],
                    float(skill["smoothing"]))
                predicted = _memory_terms(model.predict(points[index]), shapes, settings)
                learned = _memory_terms(targets[index], shapes, settings)
                row["memories"] = {
                    name: {"error_m": float(np.sqrt(np.mean((predicted[name] - term) ** 2))),
                           "term_m": float(np.sqrt(np.mean(term ** 2)))}
                    for name, term in learned.items()}
        rows.append(row)
    return rows


# ---------------------------------------------------------------------- files
def save_skill(skill: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Write ``skill`` to ``path`` (JSON, atomically); returns the path."""
    from coupled_dmp.station.runs.results import save_json

    target = Path(path)
    save_json(target, skill)
    return target


def load_skill(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a skill file; ``SkillError`` naming it when it is not one."""
    source = Path(path)
    try:
        skill = json.loads(source.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SkillError(f"--skill {str(source)!r}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise SkillError(f"--skill {str(source)!r}: not a skill file ({error})") from None
    if not isinstance(skill, dict) or skill.get("format") != SKILL_FORMAT:
        raise SkillError(f"--skill {str(source)!r}: not a skill file (no format "
                         f"{SKILL_FORMAT!r}; made by coupled-dmp generalise)")
    if skill.get("version") != SKILL_VERSION:
        raise SkillError(f"--skill {str(source)!r}: version {skill.get('version')!r}, this "
                         f"coupled-dmp reads version {SKILL_VERSION}")
    missing = [key for key in ("scenario_name", "keys", "inputs", "fixed", "points", "weights",
                               "smoothing", "memories", "scenario") if key not in skill]
    if missing:
        raise SkillError(f"--skill {str(source)!r}: missing {missing}")
    return skill


# ---------------------------------------------------------------------- using
def skill_start(skill: dict[str, Any], resolved: dict[str, Any], scenario_name: str | None,
                source: str = "--skill") -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The weights (per memory name, ``n_dofs x n_kernels``, m) a run of the resolved scenario
    ``resolved`` (named ``scenario_name``) starts epoch 1 from, and the record of it for the
    run's summary (the query, the extrapolations, the memories; the caller adds the file).

    Raises ``SkillError`` naming the differences when the scenario is not the one the skill was
    learned on; warns with :class:`ExtrapolationWarning` for each query number outside its range
    or off its fixed value.
    """
    from coupled_dmp.station.runs.epochs import scenario_differences

    if scenario_name != skill["scenario_name"]:
        raise SkillError(f"{source}: learned on scenario {skill['scenario_name']!r}, this run is "
                         f"{scenario_name!r}")
    keys = list(skill["keys"])
    differences = scenario_differences(skill["scenario"], _without(resolved, keys))
    if differences:
        listed = "; ".join(differences[:6])
        more = f"; and {len(differences) - 6} more" if len(differences) > 6 else ""
        raise SkillError(f"{source}: this scenario is not the one the skill was learned on "
                         f"(skill -> this run: {listed}{more})")
    found = query_numbers(resolved, keys, f"{source}: the run's scenario")
    values: dict[str, float] = {}
    for key in keys:
        numbers = found[key]
        for index, number in enumerate(numbers):
            values[f"{key}[{index}]" if len(numbers) > 1 else key] = number
    notes = []
    for label, fixed in skill["fixed"].items():
        if label in values and not math.isclose(values[label], fixed, rel_tol=1e-12,
                                                abs_tol=1e-12):
            notes.append(f"{label} = {values[label]:g}, which the skill never varied (learned "
                         f"at {fixed:g} only)")
    model = skill_model(skill)
    point = []
    for item in model.inputs:
        value = values[item.label]
        point.append(value)
        if not item.low - 1e-12 <= value <= item.high + 1e-12:
            notes.append(f"{item.label} = {value:g}, outside the skill's range "
                         f"[{item.low:g}, {item.high:g}]")
    for note in notes:
        warnings.warn(ExtrapolationWarning(f"{source}: extrapolation: {note}; the run goes on "
                                           "with the model's prediction"), stacklevel=2)
    predicted = model.predict(np.asarray(point))
    weights, start = {}, 0
    for name, entry in skill["memories"].items():
        size = int(np.prod(entry["shape"]))
        weights[name] = predicted[start:start + size].reshape(entry["shape"]).copy()
        start += size
    record = {"query": dict(zip([item.label for item in model.inputs], point)),
              "extrapolation": notes, "memories": sorted(weights)}
    return weights, record


def describe(skill: dict[str, Any]) -> list[str]:
    """Lines that summarise a skill: its scenario, inputs, points and leave-one-out errors."""
    lines = [f"skill of {skill['scenario_name']!r} over "
             + ", ".join(f"{item['key']}" + (f"[{item['index']}]" if item["index"] >= 0 else "")
                         + f" in [{item['low']:g}, {item['high']:g}]"
                         for item in skill["inputs"])
             + f": {len(skill['points'])} points, memories {sorted(skill['memories'])}"]
    for row in skill.get("leave_one_out", []):
        point = ", ".join(f"{value:g}" for value in row["point"])
        if row["memories"] is None:
            lines.append(f"  leave-one-out at ({point}): too few other points to fit")
            continue
        parts = [f"{name} {entry['error_m'] * 1e3:.3g} mm of {entry['term_m'] * 1e3:.3g} mm"
                 for name, entry in row["memories"].items()]
        lines.append(f"  leave-one-out at ({point}): " + "; ".join(parts)
                     + " (RMS over the phase)")
    return lines


__all__ = [
    "ExtrapolationWarning",
    "SkillError",
    "build_skill",
    "describe",
    "leave_one_out",
    "load_skill",
    "save_skill",
    "skill_model",
    "skill_start",
]
