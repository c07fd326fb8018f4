"""A scenario's recorded demonstrations: where their files are, reading them (once per file
version), and the values of a motion that default to theirs (its duration and goal).

The files themselves are read and checked by ``coupled_dmp.controllers.demonstration``; this
module ties them to the scenario's keys (``task.arms.<arm>.motion.demonstration``).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from coupled_dmp.controllers.demonstration import (
    Demonstration,
    DemonstrationError,
    load_demonstration,
)
from coupled_dmp.controllers.frequency import estimate_frequency
from coupled_dmp.controllers.validation import is_number
from coupled_dmp.station.scenario.schema import (
    DEFAULT_DURATION_S,
    DemonstrationConfig,
    MotionConfig,
    Scenario,
)


def is_recorded(motion: MotionConfig) -> bool:
    """Whether ``motion`` is fitted to recorded demonstrations (files), not minimum jerk."""
    return isinstance(motion.demonstration, DemonstrationConfig)


def demonstration_files(config: DemonstrationConfig) -> list[str]:
    """The file paths of ``config`` as a list (one file or several)."""
    return [config.file] if isinstance(config.file, str) else list(config.file)


def resolve_demonstration_paths(scenario: Scenario, folders: list[Path]) -> None:
    """Make every relative demonstration path of ``scenario`` absolute, in place: the first of
    ``folders`` (e.g. the current folder, then the scenario file's) that holds it; a path found
    in none is left as given (the check then names it as missing)."""
    for arm_task in scenario.task.arms.values():
        config = arm_task.motion.demonstration
        if not isinstance(config, DemonstrationConfig):
            continue
        resolved = []
        for name in demonstration_files(config):
            path = Path(name).expanduser()
            if not path.is_absolute():
                path = next((folder / path for folder in folders if (folder / path).exists()),
                            path)
            resolved.append(str(path.resolve()) if path.exists() else name)
        config.file = resolved[0] if isinstance(config.file, str) else resolved


def motion_demonstrations(motion: MotionConfig) -> list[Demonstration]:
    """The demonstrations ``motion`` is fitted to, read and checked (``DemonstrationError``
    naming a file that cannot be used); each file is read once per version (size and time)."""
    demonstrations = []
    for name in demonstration_files(motion.demonstration):
        path = Path(name)
        stat = path.stat() if path.is_file() else None
        key = (str(path), stat.st_mtime_ns, stat.st_size) if stat else (str(path), 0, 0)
        demonstrations.append(_read(*key))
    return demonstrations


@functools.lru_cache(maxsize=64)
def _read(path: str, _mtime_ns: int, _size: int) -> Demonstration:
    return load_demonstration(path)


def resolve_durations(scenario: Scenario) -> None:
    """Give every motion without ``duration_s`` its default, in place: ``DEFAULT_DURATION_S``
    for minimum jerk, the mean duration of its demonstrations for files (which are read, so a
    bad file is reported here)."""
    for arm_name, arm_task in scenario.task.arms.items():
        motion = arm_task.motion
        if motion.periodic is not None:
            duration = periods_duration_s(f"task.arms.{arm_name}.motion", motion)
            if motion.duration_s is None:
                motion.duration_s = duration
            continue
        if motion.duration_s is not None:
            continue
        if is_recorded(motion):
            try:
                durations = [demonstration.duration_s for demonstration in
                             motion_demonstrations(motion)]
            except DemonstrationError as error:
                raise ValueError(f"task.arms.{arm_name}.motion.demonstration.file: "
                                 f"{error}") from None
            motion.duration_s = float(np.mean(durations))
        else:
            motion.duration_s = DEFAULT_DURATION_S


def periodic_frequency_hz(path: str, motion: MotionConfig) -> float:
    """The frequency (Hz) of the periodic ``motion`` (``motion.periodic``): the given
    ``frequency_hz`` or the estimate from its demonstration's positions (one file); ``path`` is
    the motion's dotted key, for errors (``ValueError`` naming the key and the value)."""
    config = motion.periodic
    given = config.frequency_hz
    if given is not None:
        if not is_number(given) or not math.isfinite(float(given)) or float(given) <= 0.0:
            raise ValueError(f"{path}.periodic.frequency_hz must be a number > 0 (Hz) or left "
                             f"out (estimated from the demonstration), got {given!r}")
        return float(given)
    if not is_recorded(motion) or len(demonstration_files(motion.demonstration)) != 1:
        raise ValueError(f"{path}.demonstration must be one recorded file ({{file: PATH}}) for "
                         f"a periodic motion, got {motion.demonstration!r}")
    try:
        (recording,) = motion_demonstrations(motion)
    except DemonstrationError as error:
        raise ValueError(f"{path}.demonstration.file: {error}") from None
    try:
        return estimate_frequency(recording.t, recording.position)
    except ValueError as error:
        raise ValueError(f"{path}.periodic.frequency_hz: left out, so estimated from "
                         f"{recording.source}, which fails: {error}; give frequency_hz or a "
                         f"demonstration of more periods") from None


def periods_duration_s(path: str, motion: MotionConfig) -> float:
    """``periods / frequency_hz`` (s) of the periodic ``motion``, its keys checked (errors name
    ``path.periodic.<key>``)."""
    periods = motion.periodic.periods
    if isinstance(periods, bool) or not isinstance(periods, int) or periods < 1:
        raise ValueError(f"{path}.periodic.periods must be an integer >= 1, got {periods!r}")
    return periods / periodic_frequency_hz(path, motion)
