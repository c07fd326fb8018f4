"""The package's argument and value checks: one vocabulary for the numpy core, the station's
scenario checks (``coupled_dmp.station.scenario.checks``) and the SDFormat builders.

Every check raises ``ValueError`` whose message names the argument, or the dotted scenario key
(``task.arms.left.coupling.c must be > 0, got -1``), and shows the offending value or shape, so
that bad input is reported before anything runs. The checks that convert return the value in the
form the caller computes with (a float, an int, a float array).
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np

__all__ = [
    "as_dof_vector",
    "as_finite_array",
    "as_sample_times",
    "format_value",
    "is_number",
    "require",
    "require_all_positive",
    "require_finite",
    "require_in_half_open_unit",
    "require_in_unit_interval",
    "require_increasing",
    "require_int_at_least",
    "require_non_negative",
    "require_one_of",
    "require_positive",
    "require_same_duration",
]

#: Longest shown value (characters); longer ones are cut and end in "...".
_MAX_SHOWN = 200


def format_value(value: object) -> str:
    """``repr(value)`` as error messages show it, cut to at most 200 characters."""
    text = repr(value)
    return text if len(text) <= _MAX_SHOWN else text[:_MAX_SHOWN - 3] + "..."


def require(condition: bool, name: str, value: object, requirement: str) -> None:
    """Raise ``ValueError("<name> must be <requirement>, got <value>")`` unless ``condition``."""
    if not condition:
        raise ValueError(f"{name} must be {requirement}, got {format_value(value)}")


def is_number(value: object, numeric_strings: bool = False) -> bool:
    """Whether ``value`` is a real number (not a bool). With ``numeric_strings``, a string that
    ``float`` parses counts too: PyYAML reads ``1e-3`` as a string, Drake's loader as a number."""
    if isinstance(value, bool):
        return False
    if isinstance(value, numbers.Real):
        return True
    if numeric_strings and isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return False
        return True
    return False


def require_finite(name: str, value: float) -> float:
    """Return ``value`` as float if it is a finite real number, else raise ``ValueError``."""
    if not is_number(value):
        raise ValueError(f"{name} must be a real number, got {format_value(value)}")
    number = float(value)
    if not np.isfinite(number):
        raise ValueError(f"{name} must be finite, got {format_value(value)}")
    return number


def require_positive(name: str, value: float) -> float:
    """Return ``value`` as float if it is a finite number > 0, else raise ``ValueError``."""
    number = require_finite(name, value)
    if number <= 0.0:
        raise ValueError(f"{name} must be > 0, got {format_value(value)}")
    return number


def require_non_negative(name: str, value: float) -> float:
    """Return ``value`` as float if it is a finite number >= 0, else raise ``ValueError``."""
    number = require_finite(name, value)
    if number < 0.0:
        raise ValueError(f"{name} must be >= 0, got {format_value(value)}")
    return number


def require_in_half_open_unit(name: str, value: float) -> float:
    """Return ``value`` as float if it lies in (0, 1], else raise ``ValueError``."""
    number = require_finite(name, value)
    if not 0.0 < number <= 1.0:
        raise ValueError(f"{name} must lie in (0, 1], got {format_value(value)}")
    return number


def require_in_unit_interval(name: str, value: float) -> float:
    """Return ``value`` as float if it lies in [0, 1], else raise ``ValueError``."""
    number = require_finite(name, value)
    if not 0.0 <= number <= 1.0:
        raise ValueError(f"{name} must lie in [0, 1], got {format_value(value)}")
    return number


def require_int_at_least(name: str, value: int, minimum: int) -> int:
    """Return ``value`` if it is an integer >= ``minimum``, else raise ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {format_value(value)}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def require_one_of(name: str, value: object, choices: Sequence[object]) -> object:
    """Return ``value`` if it is one of ``choices``, else raise ``ValueError`` listing them."""
    if value not in tuple(choices):
        listed = ", ".join(repr(choice) for choice in choices)
        raise ValueError(f"{name} must be one of {listed}, got {format_value(value)}")
    return value


def as_finite_array(name: str, value: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """Convert ``value`` to a float array of ``shape`` (``None`` = any length), all finite.

    Raises ``ValueError`` naming ``name`` with the expected and the actual shape, or the index of
    the first non-finite entry.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be numeric, got {format_value(value)}") from error
    expected = "(" + ", ".join("any" if n is None else str(n) for n in shape) + ")"
    if array.ndim != len(shape) or any(
        n is not None and n != actual for n, actual in zip(shape, array.shape)
    ):
        shown = f": {format_value(value)}" if array.size <= 16 else ""
        raise ValueError(f"{name} must have shape {expected}, got shape {array.shape}{shown}")
    if not np.all(np.isfinite(array)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise ValueError(f"{name} must be finite, got {array[index]} at index {index}")
    return array


def require_all_positive(name: str, value: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """``as_finite_array(name, value, shape)`` whose every entry is > 0."""
    array = as_finite_array(name, value, shape)
    if np.any(array <= 0.0):
        raise ValueError(f"{name} must have every entry > 0, got {format_value(value)}")
    return array


def as_dof_vector(name: str, value: object, n_dofs: int) -> np.ndarray:
    """A length-``n_dofs`` finite vector; a scalar is broadcast to every DOF."""
    array = np.asarray(value, dtype=float) if np.ndim(value) == 0 else value
    if np.ndim(array) == 0:
        array = np.full(n_dofs, float(array))
    return as_finite_array(name, array, (n_dofs,))


def require_increasing(name: str, times: np.ndarray) -> None:
    """Raise ``ValueError`` unless ``times`` is strictly increasing."""
    steps = np.diff(times)
    if np.any(steps <= 0.0):
        index = int(np.argmax(steps <= 0.0))
        raise ValueError(
            f"{name} must be strictly increasing, got {name}[{index}]={times[index]!r} "
            f"followed by {name}[{index + 1}]={times[index + 1]!r}"
        )


def as_sample_times(name: str, times: object, minimum: int = 3) -> np.ndarray:
    """``times`` as a float array (n,) of at least ``minimum`` strictly increasing, finite
    sample times (s); ``ValueError`` naming ``name`` otherwise."""
    array = as_finite_array(name, times, (None,))
    if array.size < minimum:
        raise ValueError(f"{name} must hold at least {minimum} samples, got {array.size}")
    require_increasing(name, array)
    return array


def require_same_duration(name: str, times: Sequence[np.ndarray]) -> float:
    """The duration ``t[-1] - t[0]`` (s) shared by every array of sample times in ``times``
    (within 1e-9 of the first's); ``ValueError`` naming ``name[index]`` otherwise."""
    duration = float(times[0][-1] - times[0][0])
    for index, t in enumerate(times):
        if abs(float(t[-1] - t[0]) - duration) > 1e-9 * duration:
            raise ValueError(f"{name}[{index}] lasts {float(t[-1] - t[0])!r} s, {name}[0] "
                             f"{duration!r} s: they need one duration (scale the times first)")
    return duration
