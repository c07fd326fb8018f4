"""Argument checks shared by the numpy core.

Every check raises ``ValueError`` whose message names the argument and shows the offending value
or shape, so that bad input is reported before anything runs.
"""

from __future__ import annotations

import numbers

import numpy as np


def _format(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def require_positive(name: str, value: float) -> float:
    """Return ``value`` as float if it is a finite number > 0, else raise ``ValueError``."""
    number = require_finite(name, value)
    if number <= 0.0:
        raise ValueError(f"{name} must be > 0, got {_format(value)}")
    return number


def require_non_negative(name: str, value: float) -> float:
    """Return ``value`` as float if it is a finite number >= 0, else raise ``ValueError``."""
    number = require_finite(name, value)
    if number < 0.0:
        raise ValueError(f"{name} must be >= 0, got {_format(value)}")
    return number


def require_finite(name: str, value: float) -> float:
    """Return ``value`` as float if it is a finite real number, else raise ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {_format(value)}")
    number = float(value)
    if not np.isfinite(number):
        raise ValueError(f"{name} must be finite, got {_format(value)}")
    return number


def require_in_half_open_unit(name: str, value: float) -> float:
    """Return ``value`` if it lies in (0, 1], else raise ``ValueError``."""
    number = require_finite(name, value)
    if not 0.0 < number <= 1.0:
        raise ValueError(f"{name} must lie in (0, 1], got {_format(value)}")
    return number


def require_int_at_least(name: str, value: int, minimum: int) -> int:
    """Return ``value`` if it is an integer >= ``minimum``, else raise ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {_format(value)}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def as_finite_array(name: str, value: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """Convert ``value`` to a float array of ``shape`` (``None`` = any length), all finite.

    Raises ``ValueError`` naming ``name`` with the expected and the actual shape, or the index of
    the first non-finite entry.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be numeric, got {_format(value)}") from error
    expected = "(" + ", ".join("any" if n is None else str(n) for n in shape) + ")"
    if array.ndim != len(shape) or any(
        n is not None and n != actual for n, actual in zip(shape, array.shape)
    ):
        raise ValueError(f"{name} must have shape {expected}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise ValueError(f"{name} must be finite, got {array[index]} at index {index}")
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
