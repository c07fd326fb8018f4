"""Loading scenarios: the named scenarios file, overrides, and the key and type check of raw YAML
against the schema (so that an error names the full dotted key) before Drake's ``yaml_load_typed``
reads it. Every loaded scenario passes
:func:`~coupled_dmp.station.scenario.checks.validate_scenario`.
"""

import collections.abc
import copy
import dataclasses
import types
import typing
import warnings
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_data, yaml_load_file, yaml_load_typed

from coupled_dmp.controllers.validation import (
    is_number,
    require_int_at_least,
    require_positive,
)
from coupled_dmp.station.scenario.checks import validate_scenario
from coupled_dmp.station.scenario.recorded import resolve_demonstration_paths, resolve_durations
from coupled_dmp.station.scenario.schema import SCENARIOS_FILE, Scenario

# ------------------------------------------------------------------------------------------------
# Loading.


class MalformedYAMLError(ValueError):
    """A scenario file or an overrides text that is not valid YAML.

    Attributes:
        source: the file's path, or ``"overrides text"``.
    """

    def __init__(self, source: str, error: yaml.YAMLError):
        self.source = source
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        super().__init__(f"malformed YAML in {source}{', ' + where if where else ''}: {problem}")


#: Parsed YAML documents, and the named scenarios typed from them, by file (``_file_key``): a
#: file is parsed once per process while it stays the same (the named scenarios' file takes about
#: 0.1 s to parse, twice per ``load_scenario`` without these). Callers get deep copies.
_DOCUMENTS: dict[tuple[str, int, int], object] = {}
_TYPED: dict[tuple[tuple[str, int, int], str], Scenario] = {}


def _file_key(path: Path) -> tuple[str, int, int]:
    """What identifies the file's content here: its resolved path, modification time (ns) and
    size (bytes)."""
    status = path.stat()
    return str(path.resolve()), status.st_mtime_ns, status.st_size


def _read_yaml_file(filename: str | Path) -> object:
    """The YAML document of ``filename`` (a copy of the one parsed before, if the file has not
    changed since); ``FileNotFoundError`` naming a missing file and :class:`MalformedYAMLError`
    naming the line of a malformed one."""
    path = Path(filename)
    if not path.is_file():
        raise FileNotFoundError(f"no scenario file {str(path)!r}")
    key = _file_key(path)
    if key not in _DOCUMENTS:
        try:
            _DOCUMENTS[key] = yaml_load_file(str(path))
        except yaml.YAMLError as error:
            raise MalformedYAMLError(str(path), error) from None
    return copy.deepcopy(_DOCUMENTS[key])


def _load_named(filename: Path, name: str, node: object) -> Scenario:
    """The scenario ``name`` of the file ``filename``, whose parsed YAML is ``node``, typed by
    Drake's ``yaml_load_typed`` (a copy of the one typed before, if the file has not changed
    since).

    It is typed from its own part of the file's parsed document, written back as YAML: Drake's
    ``child_name`` would parse the whole file again for every scenario (0.17 s each with
    PyYAML's pure-Python parser, against 0.01 s for one scenario's text). The parsed document
    holds the anchors resolved and a tag as a ``_tag`` key, which is how Drake's typed loading
    reads a tag, so the text types to the same scenario."""
    key = (_file_key(filename), name)
    if key not in _TYPED:
        text = yaml.safe_dump(node)
        _TYPED[key] = _load_typed(name, dict(data=text, schema=Scenario))
    return copy.deepcopy(_TYPED[key])


def scenario_names(filename: str | Path | None = None) -> list[str]:
    """Names of the scenarios in ``filename`` (default: the package's ``scenarios.yaml``); keys
    starting with "_" are YAML anchors for reuse, not scenarios, and are left out."""
    document = _read_yaml_file(filename or SCENARIOS_FILE)
    if not isinstance(document, collections.abc.Mapping):
        return []
    return [name for name in document if not str(name).startswith("_")]


def load_scenario(
    name: str,
    filename: str | Path | None = None,
    overrides_text: str | None = None,
    overrides_file: str | Path | None = None,
) -> Scenario:
    """Loads the named scenario, applies overrides (file first, then text), and validates it.

    Args:
        name: key of the scenario in ``filename``.
        filename: YAML file of named scenarios; default the package's ``scenarios.yaml``.
        overrides_text: YAML mapping merged over the scenario (maps merge, lists replace).
        overrides_file: YAML file holding such a mapping.

    Raises:
        KeyError: unknown scenario name (the message lists the known ones) or unknown key.
        ValueError: a value of the wrong type or a bad value; the message names the key.
            :class:`MalformedYAMLError` (a ``ValueError``) for YAML that does not parse.
        FileNotFoundError: ``filename`` or ``overrides_file`` does not exist.
    """
    filename = Path(filename or SCENARIOS_FILE)
    document = _read_yaml_file(filename)
    if not isinstance(document, collections.abc.Mapping):
        raise ValueError(f"{filename} must hold a mapping of named scenarios")
    if name not in document:
        known = ", ".join(sorted(document.keys()))
        raise KeyError(f"unknown scenario {name!r} in {filename.name}; known scenarios: {known}")
    check_yaml_against_schema(document[name], Scenario, name)
    scenario = _load_named(filename, name, document[name])
    _read_deprecated_keys(scenario, name)
    if overrides_file is not None:
        overrides = _read_yaml_file(overrides_file)
        check_yaml_against_schema(overrides, Scenario, f"{name} (overrides {overrides_file})")
        defaults = _replaced_by_deprecated_keys(scenario, overrides)
        scenario = _load_typed(name, dict(filename=str(overrides_file), defaults=defaults))
        _read_deprecated_keys(scenario, name)
    if overrides_text is not None and overrides_text.strip():
        scenario = _merge_overrides(scenario, overrides_text, name)
    folders = [filename.resolve().parent]
    if overrides_file is not None:
        folders.append(Path(overrides_file).resolve().parent)
    _resolve_motions(scenario, name, folders + [Path.cwd()])
    validate_scenario(scenario, name)
    return scenario


def apply_overrides(scenario: Scenario, overrides_text: str, label: str = "scenario") -> Scenario:
    """Returns a validated copy of ``scenario`` with the YAML mapping ``overrides_text`` merged
    over it; ``scenario`` itself is left unchanged. Errors name ``label`` and the offending key.
    """
    merged = _merge_overrides(scenario, overrides_text, label)
    _resolve_motions(merged, label, [Path.cwd()])
    validate_scenario(merged, label)
    return merged


def _resolve_motions(scenario: Scenario, label: str, folders: list[Path]) -> None:
    """Demonstration paths made absolute (looked up in ``folders`` in turn) and the motions'
    left-out durations given their defaults (``station.scenario.recorded``), in place."""
    resolve_demonstration_paths(scenario, folders)
    try:
        resolve_durations(scenario)
    except ValueError as error:
        raise ValueError(f"scenario {label!r}: {error}") from None


def _merge_overrides(scenario: Scenario, overrides_text: str, label: str) -> Scenario:
    try:
        overrides = yaml_load_data(overrides_text)
    except yaml.YAMLError as error:
        raise MalformedYAMLError("overrides text", error) from None
    check_yaml_against_schema(overrides, Scenario, f"{label} (overrides)")
    defaults = _replaced_by_deprecated_keys(scenario, overrides)
    merged = _load_typed(label, dict(data=overrides_text, defaults=defaults))
    _read_deprecated_keys(merged, label)
    return merged


def _load_typed(label: str, kwargs: dict) -> Scenario:
    try:
        return yaml_load_typed(**kwargs)
    except (RuntimeError, ValueError, TypeError) as error:
        raise ValueError(f"scenario {label!r}: {error}") from error


# ------------------------------------------------------------------------------------------------
# Deprecated keys: read in their new form, with a warning.


class ScenarioKeyDeprecationWarning(FutureWarning):
    """A scenario key that still loads but is deprecated; the message names the key, how it is
    read and what to write instead. A ``FutureWarning``, which Python shows by default, rather
    than a ``DeprecationWarning``, which it hides outside the script run: scenario files are the
    users' own, and the command line should tell them."""


def _ilc_nodes(node: object) -> dict[str, collections.abc.Mapping]:
    """The raw ``task.arms.<arm>.ilc`` mappings of a raw YAML scenario or overrides mapping."""
    found: dict[str, collections.abc.Mapping] = {}
    task = node.get("task") if isinstance(node, collections.abc.Mapping) else None
    arms = task.get("arms") if isinstance(task, collections.abc.Mapping) else None
    if isinstance(arms, collections.abc.Mapping):
        for arm_name, arm in arms.items():
            ilc = arm.get("ilc") if isinstance(arm, collections.abc.Mapping) else None
            if isinstance(ilc, collections.abc.Mapping):
                found[str(arm_name)] = ilc
    return found


def _replaced_by_deprecated_keys(scenario: Scenario, overrides: object) -> Scenario:
    """``scenario`` as the defaults of ``overrides``: where the overrides give an arm's old
    ``ilc.lead_samples`` (and not ``ilc.lead_s``), a copy whose ``lead_s`` is unset, so that the
    override replaces the lead rather than being given alongside it."""
    arms = [arm_name for arm_name, ilc in _ilc_nodes(overrides).items()
            if "lead_samples" in ilc and "lead_s" not in ilc and arm_name in scenario.task.arms]
    if not arms:
        return scenario
    defaults = copy.deepcopy(scenario)
    for arm_name in arms:
        defaults.task.arms[arm_name].ilc.lead_s = 0.0
    return defaults


def _read_deprecated_keys(scenario: Scenario, label: str) -> None:
    """Read each arm's deprecated ``ilc.lead_samples`` (controller samples) as ``ilc.lead_s``
    = lead_samples / controller_rate_hz (s), in place, with a
    :class:`ScenarioKeyDeprecationWarning`; ``ValueError`` naming both keys if ``lead_s`` is
    given too, or naming ``lead_samples`` if it is not an integer >= 1."""
    for arm_name, arm_task in scenario.task.arms.items():
        ilc = arm_task.ilc
        if ilc.lead_samples is None:
            continue
        path = f"task.arms.{arm_name}.ilc"
        try:
            if ilc.lead_s != 0.0:
                raise ValueError(f"{path}.lead_s and {path}.lead_samples are both given "
                                 f"({ilc.lead_s!r} s and {ilc.lead_samples!r} samples); give "
                                 f"lead_s only (lead_samples is deprecated)")
            samples = require_int_at_least(f"{path}.lead_samples", ilc.lead_samples, 1)
            rate = require_positive("controller_rate_hz", scenario.controller_rate_hz)
        except ValueError as error:
            raise ValueError(f"scenario {label!r}: {error}") from None
        ilc.lead_s = samples / rate
        ilc.lead_samples = None
        warnings.warn(f"scenario {label!r}: {path}.lead_samples: {samples} is deprecated; it is "
                      f"read as lead_s: {ilc.lead_s:g} at controller_rate_hz {rate:g}; write "
                      "lead_s instead", ScenarioKeyDeprecationWarning, stacklevel=3)


# ------------------------------------------------------------------------------------------------
# Key and type checks of raw YAML against a schema, so that errors name the full dotted key.


#: Keys that left a schema, with where their meaning went (the error for an old file says so).
_MOVED_KEYS: dict[tuple[str, str], str] = {
    ("ArmConfig", gain): "the joint servo's gains are the arm's driver's now: "
    "model_drivers.<arm>.desired_kp_gains (kp, 1/s^2), with ki = 1 and kd = 2 sqrt(kp) as in "
    "Drake's SimIiwaDriver" for gain in ("kp", "ki", "kd")}


def _schema_fields(schema: type) -> dict[str, object] | None:
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dataclasses.fields(schema)}
    fields = getattr(schema, "__fields__", None)
    if fields is not None:
        return {f.name: f.type for f in fields}
    return None


def _type_name(schema: object) -> str:
    if typing.get_origin(schema) is not None:
        return str(schema)
    return getattr(schema, "__name__", None) or str(schema)


def check_yaml_against_schema(node: object, schema: object, path: str) -> None:
    """Raises if raw YAML ``node`` has a key unknown to ``schema`` or a value of the wrong type.

    Covers dataclasses, Drake's bound config structs, ``dict[str, T]``, ``list[T]``,
    ``Optional``/``Union`` and scalars; anything else is left to Drake's loader.

    Raises:
        KeyError: an unknown key; the message holds the dotted path (``press-box.arms.left.tol``).
        ValueError: a value of the wrong type; the message holds the dotted path and the value.
    """
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin in (typing.Union, types.UnionType):
        if node is None and type(None) in args:
            return
        errors = []
        for option in args:
            if option is type(None):
                continue
            try:
                check_yaml_against_schema(node, option, path)
                return
            except (KeyError, ValueError) as error:
                errors.append(error)
        if isinstance(node, collections.abc.Mapping):
            raise errors[0]
        options = " or ".join(_type_name(option) for option in args)
        raise ValueError(f"{path}: expected {options}, got {node!r}")
    if schema is float or schema is int:
        if not is_number(node, numeric_strings=True):
            raise ValueError(f"{path}: expected a number, got {node!r}")
        if schema is int and not float(node).is_integer():
            raise ValueError(f"{path}: expected an integer, got {node!r}")
        return
    if schema is bool:
        if not isinstance(node, bool) and node not in ("true", "false"):
            raise ValueError(f"{path}: expected true or false, got {node!r}")
        return
    if schema is str:
        if not isinstance(node, str):
            raise ValueError(f"{path}: expected a string, got {node!r}")
        return
    if schema is np.ndarray:
        values = node if isinstance(node, list) else [node]
        if not all(is_number(value, numeric_strings=True) for value in values):
            raise ValueError(f"{path}: expected a list of numbers, got {node!r}")
        return
    if origin in (list, list):
        if not isinstance(node, list):
            raise ValueError(f"{path}: expected a list, got {node!r}")
        for index, item in enumerate(node):
            check_yaml_against_schema(item, args[0], f"{path}[{index}]")
        return
    if origin in (dict, collections.abc.Mapping):
        if not isinstance(node, collections.abc.Mapping):
            raise ValueError(f"{path}: expected a mapping, got {node!r}")
        for key, item in node.items():
            check_yaml_against_schema(item, args[1], f"{path}.{key}")
        return
    fields = _schema_fields(schema) if isinstance(schema, type) else None
    if fields is None:
        return  # Not a schema we know how to walk; Drake's loader checks it.
    if not isinstance(node, collections.abc.Mapping):
        raise ValueError(f"{path}: expected a mapping for {_type_name(schema)}, got {node!r}")
    for key, item in node.items():
        if key == "_tag":
            continue
        if key not in fields:
            known = ", ".join(fields)
            moved = _MOVED_KEYS.get((_type_name(schema), key))
            hint = f"; {moved}" if moved else ""
            raise KeyError(f"{path}.{key}: unknown key for {_type_name(schema)} (known: {known})"
                           f"{hint}")
        check_yaml_against_schema(item, fields[key], f"{path}.{key}")


def upgrade_saved_scenario(saved: collections.abc.Mapping) -> dict:
    """A copy of a resolved scenario as a run saved it (``summary.json``'s ``scenario``) with its
    deprecated keys in their present form, so that it compares with a scenario loaded today.

    Each arm's ``ilc.lead_samples`` n becomes ``ilc.lead_s``: 0 (the next sample, the default)
    for n = 1, else n / ``controller_rate_hz`` (s), the rate the run was saved with. A run saved
    before the sensor read the tool's weight and the controller tared it gets
    ``sensor.reads_tool_weight: false`` and ``task.tare_s: 0``, as it ran, so that resuming it
    today names those keys as the difference. Nothing is warned: the file was written by an
    earlier version, not by the user.
    """
    upgraded = copy.deepcopy(dict(saved))
    sensor, task = upgraded.get("sensor"), upgraded.get("task")
    if isinstance(sensor, dict) and "reads_tool_weight" not in sensor:
        upgraded["sensor"] = {**sensor, "reads_tool_weight": False}
    if isinstance(task, dict) and "tare_s" not in task:
        upgraded["task"] = {**task, "tare_s": 0.0}
    rate = float(upgraded.get("controller_rate_hz", Scenario.controller_rate_hz))
    for ilc in _ilc_nodes(upgraded).values():
        if "lead_samples" not in ilc or "lead_s" in ilc or not isinstance(ilc, dict):
            continue
        samples = ilc.pop("lead_samples")
        ilc["lead_s"] = 0.0 if samples == 1 else samples / rate
    return upgraded
