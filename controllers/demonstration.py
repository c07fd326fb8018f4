"""Recorded demonstrations of a tool pose: reading and writing them, preparing them for a fit,
moving them to a new start, goal and duration, and fitting one DMP to one or several of them.

File formats (times in s, positions in m, orientations as unit quaternions ``w, x, y, z``; the
frame is the writer's, e.g. world):

- CSV: a header row naming the columns ``t, x, y, z`` and optionally ``qw, qx, qy, qz`` (all four
  or none), in any order; one sample a row; lines starting with ``#`` are comments.
- NPZ: arrays ``t`` (n,), ``position`` (n, 3) and optionally ``orientation`` (n, 4).

Recorded samples may be unevenly spaced and noisy. :func:`prepare_demonstration` resamples them
to a uniform period (positions linearly, orientations by slerp between neighbours) and takes the
positions, velocities and accelerations from a Savitzky-Golay filter (a cubic fitted by least
squares over a sliding window, ``smoothing_s`` long) rather than from raw differences, which
would amplify the noise by 1/dt and 1/dt^2.

A demonstration is moved to the task at hand by :func:`similarity_map`: the rotation about the
normal of the two start-to-goal vectors and the uniform scale that carry the demonstration's start
and goal onto the task's (Pastor et al. 2009's concern: a per-axis scale ``(g - y0)_new /
(g - y0)_demo`` blows up where a component of the demonstration's ``g - y0`` is near zero; this
map involves only the vector's length and direction). A demonstration whose start and goal are
closer than ``min_length_m`` (a closed stroke) is only translated. Times are scaled to the task's
duration (``tau``). :func:`fit_demonstrations` fits one DMP to several demonstrations at once,
all moved to the same start, goal and duration first: one least-squares problem over every
sample of every demonstration, and over a rest on the goal for a quarter of the duration after
the end (a recording that stops while still decelerating would otherwise leave the forcing term
non-zero after ``tau``, and the DMP would run on past its goal and back; measured in
docs/results.md).
"""

from __future__ import annotations

import csv
import math
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.signal import savgol_filter

from coupled_dmp.controllers.dmp import DMP
from coupled_dmp.controllers.orientation import (
    PoseDMP,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
)

POSITION_COLUMNS = ("t", "x", "y", "z")
ORIENTATION_COLUMNS = ("qw", "qx", "qy", "qz")
#: Largest |norm - 1| of a quaternion in a file (rounding of written digits stays far below).
QUATERNION_NORM_TOLERANCE = 1e-3
#: Fewest samples a file must hold.
MIN_FILE_SAMPLES = 4
#: Fewest resampled samples per kernel of the DMP the demonstration is fitted to.
SAMPLES_PER_KERNEL = 2
#: Fraction of the duration after a demonstration's end that the fit holds at rest on the goal.
REST_FRACTION = 0.25
#: Digits written per value in a CSV file (0.1 um, 1e-9 of a quaternion's unit).
CSV_DIGITS = 9


class DemonstrationError(ValueError):
    """A demonstration that cannot be used; the message names the file and the problem.

    Attributes:
        source: the file's path (or the name given to in-memory samples).
    """

    def __init__(self, source: str, problem: str):
        self.source = source
        super().__init__(f"demonstration {source}: {problem}")


@dataclass(frozen=True)
class Demonstration:
    """Samples of a tool pose as read: times ``t`` (s, from 0, strictly increasing), positions
    ``position`` (n, 3; m) and ``orientation`` (n, 4; unit quaternions w x y z) or None."""

    t: np.ndarray
    position: np.ndarray
    orientation: np.ndarray | None
    source: str

    @property
    def duration_s(self) -> float:
        """Time from the first sample to the last (s)."""
        return float(self.t[-1] - self.t[0])


@dataclass(frozen=True)
class PreparedDemonstration:
    """A demonstration on a uniform time grid, smoothed, with its derivatives.

    Attributes:
        t: times (s), uniform, from 0.
        position, velocity, acceleration: (n, 3); m, m/s, m/s^2.
        orientation: (n, 4) unit quaternions (w x y z), or None; angular_velocity and
            angular_acceleration (n, 3; rad/s, rad/s^2, in the positions' frame) with it.
        source: the file (or name) it came from.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    orientation: np.ndarray | None
    angular_velocity: np.ndarray | None
    angular_acceleration: np.ndarray | None
    source: str

    @property
    def duration_s(self) -> float:
        """Time from the first sample to the last (s)."""
        return float(self.t[-1])

    @property
    def start(self) -> np.ndarray:
        """The first position (m)."""
        return self.position[0]

    @property
    def goal(self) -> np.ndarray:
        """The last position (m)."""
        return self.position[-1]

    @property
    def extent_m(self) -> float:
        """The largest side of the positions' bounding box (m)."""
        return float(np.max(np.ptp(self.position, axis=0)))


# ------------------------------------------------------------------------------------------------
# Files.


def load_demonstration(path: str | Path) -> Demonstration:
    """Read a demonstration file (CSV or NPZ; see the module docstring).

    Times are shifted to start at 0. Raises :class:`DemonstrationError` naming the file for a
    file that is missing, empty, unreadable, with unknown or missing columns, with a value that
    is not finite, with times that do not strictly increase, with fewer than
    ``MIN_FILE_SAMPLES`` samples, or with quaternions whose norm is off 1 by more than
    ``QUATERNION_NORM_TOLERANCE`` (rows are renormalised otherwise).
    """
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise DemonstrationError(source, "no such file")
    if not path.is_file():
        raise DemonstrationError(source, "not a file")
    if path.suffix.lower() == ".npz":
        t, position, orientation = _read_npz(path, source)
    else:
        t, position, orientation = _read_csv(path, source)
    return checked_demonstration(t, position, orientation, source)


def checked_demonstration(t: object, position: object, orientation: object | None,
                          source: str = "samples") -> Demonstration:
    """A :class:`Demonstration` of in-memory samples, checked as :func:`load_demonstration`
    checks a file's (``source`` names them in errors)."""
    try:
        t = np.asarray(t, dtype=float).reshape(-1)
        position = np.asarray(position, dtype=float)
        orientation = None if orientation is None else np.asarray(orientation, dtype=float)
    except (TypeError, ValueError) as error:
        raise DemonstrationError(source, f"values that are not numbers ({error})") from None
    if t.size == 0:
        raise DemonstrationError(source, "empty: no samples")
    if position.shape != (t.size, 3):
        raise DemonstrationError(source, f"positions of shape {position.shape}, expected "
                                         f"({t.size}, 3)")
    if orientation is not None and orientation.shape != (t.size, 4):
        raise DemonstrationError(source, f"orientations of shape {orientation.shape}, expected "
                                         f"({t.size}, 4)")
    if t.size < MIN_FILE_SAMPLES:
        raise DemonstrationError(source, f"only {t.size} samples; at least {MIN_FILE_SAMPLES} "
                                         "are needed")
    for name, values in (("t", t), ("position", position), ("orientation", orientation)):
        if values is None:
            continue
        bad = ~np.isfinite(values)
        if np.any(bad):
            row = int(np.argwhere(bad)[0][0])
            raise DemonstrationError(source, f"a value that is not finite ({name} "
                                             f"{values[row]!r}) in sample {row}")
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        row = int(np.argmax(steps <= 0.0)) + 1
        raise DemonstrationError(source, f"times that do not increase: sample {row} at "
                                         f"t = {t[row]:g} s follows t = {t[row - 1]:g} s")
    if orientation is not None:
        norms = np.linalg.norm(orientation, axis=1)
        worst = int(np.argmax(np.abs(norms - 1.0)))
        if abs(norms[worst] - 1.0) > QUATERNION_NORM_TOLERANCE:
            raise DemonstrationError(source, f"a quaternion of norm {norms[worst]:.6g} in sample "
                                             f"{worst} (unit quaternions w x y z expected)")
        orientation = orientation / norms[:, None]
    return Demonstration(t - t[0], position, orientation, source)


def _read_csv(path: Path, source: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    try:
        with path.open(newline="") as handle:
            rows = [row for row in csv.reader(line for line in handle
                                              if line.strip() and not line.lstrip()
                                              .startswith("#"))]
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise DemonstrationError(source, f"unreadable ({error})") from None
    if not rows:
        raise DemonstrationError(source, "empty: no header and no samples")
    header = [name.strip().lower() for name in rows[0]]
    known = POSITION_COLUMNS + ORIENTATION_COLUMNS
    unknown = [name for name in header if name not in known]
    if unknown:
        raise DemonstrationError(source, f"unknown columns {unknown} in the header (the columns "
                                         f"are {', '.join(known)}; the first row is the header)")
    missing = [name for name in POSITION_COLUMNS if name not in header]
    if missing:
        raise DemonstrationError(source, f"no column {', '.join(missing)} in the header "
                                         f"{header}")
    given = [name for name in ORIENTATION_COLUMNS if name in header]
    if given and len(given) < 4:
        raise DemonstrationError(source, f"orientation columns {given}: give all of "
                                         f"{', '.join(ORIENTATION_COLUMNS)} or none")
    if len(set(header)) != len(header):
        raise DemonstrationError(source, f"a column named twice in the header {header}")
    if len(rows) == 1:
        raise DemonstrationError(source, "empty: a header and no samples")
    values = np.empty((len(rows) - 1, len(header)))
    for index, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise DemonstrationError(source, f"sample {index} (line {index + 2}) has "
                                             f"{len(row)} values, the header {len(header)}")
        try:
            values[index] = [float(value) for value in row]
        except ValueError:
            raise DemonstrationError(source, f"sample {index} (line {index + 2}) holds a value "
                                             f"that is not a number: {row}") from None
    column = {name: values[:, header.index(name)] for name in header}
    position = np.stack([column[name] for name in POSITION_COLUMNS[1:]], axis=1)
    orientation = (np.stack([column[name] for name in ORIENTATION_COLUMNS], axis=1)
                   if given else None)
    return column["t"], position, orientation


def _read_npz(path: Path, source: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise DemonstrationError(source, f"unreadable as NPZ ({error})") from None
    if not arrays:
        raise DemonstrationError(source, "empty: no arrays")
    missing = [name for name in ("t", "position") if name not in arrays]
    unknown = [name for name in arrays if name not in ("t", "position", "orientation")]
    if missing or unknown:
        raise DemonstrationError(source, f"arrays {sorted(arrays)}; expected t, position and "
                                         "optionally orientation")
    return arrays["t"], arrays["position"], arrays.get("orientation")


def write_demonstration_csv(path: str | Path, t: np.ndarray, position: np.ndarray,
                            orientation: np.ndarray | None = None,
                            comment: str | None = None) -> Path:
    """Write samples as a demonstration CSV (header ``t,x,y,z[,qw,qx,qy,qz]``, ``CSV_DIGITS``
    digits after the point); ``comment`` lines go first, each behind ``#``. Returns the path."""
    demonstration = checked_demonstration(t, position, orientation, str(path))
    path = Path(path)
    columns = POSITION_COLUMNS + (ORIENTATION_COLUMNS if orientation is not None else ())
    parts = [np.asarray(t, dtype=float)[:, None], demonstration.position]
    if demonstration.orientation is not None:
        parts.append(demonstration.orientation)
    table = np.hstack(parts)
    with path.open("w", newline="") as handle:
        for line in (comment.splitlines() if comment else []):
            handle.write(f"# {line}\n")
        handle.write(",".join(columns) + "\n")
        for row in table:
            handle.write(",".join(f"{value:.{CSV_DIGITS}f}" for value in row) + "\n")
    return path


# ------------------------------------------------------------------------------------------------
# Preparation.


def prepare_demonstration(demonstration: Demonstration, period_s: float,
                          smoothing_s: float = 0.1,
                          min_samples: int = MIN_FILE_SAMPLES) -> PreparedDemonstration:
    """``demonstration`` resampled every ``period_s`` s and smoothed (module docstring).

    Args:
        demonstration: the samples as read.
        period_s: the period to resample to (s), e.g. the controller's; the nearest that
            divides the duration is used, so the last sample stays the last.
        smoothing_s: the Savitzky-Golay window (s): a cubic is fitted over this span around each
            sample (at least 5 samples); 0 keeps the resampled values and takes derivatives by
            central differences.
        min_samples: fewest resampled samples needed (e.g. ``SAMPLES_PER_KERNEL`` per kernel).

    Raises:
        DemonstrationError: too short for ``min_samples`` at ``period_s``, or for the window.
    """
    source = demonstration.source
    duration = demonstration.duration_s
    n = max(int(round(duration / period_s)), 1) + 1
    if n < min_samples:
        raise DemonstrationError(source, f"too short: {duration:g} s gives {n} samples every "
                                         f"{period_s:g} s, and {min_samples} are needed (the "
                                         "DMP's kernels); record longer or use fewer kernels")
    t = np.linspace(0.0, duration, n)
    period_s = duration / (n - 1)
    position = np.stack([np.interp(t, demonstration.t, demonstration.position[:, axis])
                         for axis in range(3)], axis=1)
    window = _window(smoothing_s, period_s, n, source)
    position, velocity, acceleration = _smoothed(position, period_s, window)
    orientation = angular_velocity = angular_acceleration = None
    if demonstration.orientation is not None:
        quaternions = _slerp_resample(demonstration.t, _continuous(demonstration.orientation), t)
        smooth, rate, _ = _smoothed(quaternions, period_s, window)
        orientation = smooth / np.linalg.norm(smooth, axis=1, keepdims=True)
        # q' = omega q / 2 with omega (world) as a pure quaternion: omega = 2 q' conj(q).
        angular_velocity = 2.0 * quaternion_multiply(rate, quaternion_conjugate(orientation))[
            :, 1:]
        angular_acceleration = _smoothed(angular_velocity, period_s, window)[1]
    return PreparedDemonstration(t, position, velocity, acceleration, orientation,
                                 angular_velocity, angular_acceleration, source)


def _window(smoothing_s: float, period_s: float, n: int, source: str) -> int:
    """The Savitzky-Golay window in samples (odd, >= 5), or 0 for no smoothing."""
    if smoothing_s < 0.0 or not math.isfinite(smoothing_s):
        raise ValueError(f"smoothing_s must be >= 0, got {smoothing_s!r}")
    if smoothing_s == 0.0:
        return 0
    window = max(5, int(round(smoothing_s / period_s)) | 1)
    if window > n:
        raise DemonstrationError(source, f"too short for the smoothing window: {n} samples "
                                         f"every {period_s:g} s, the window {window} "
                                         f"({smoothing_s:g} s)")
    return window


def _smoothed(values: np.ndarray, period_s: float, window: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(values, first, second derivative) along axis 0: Savitzky-Golay (cubic) over ``window``
    samples, or central differences when ``window`` is 0."""
    if window == 0:
        first = np.gradient(values, period_s, axis=0, edge_order=2)
        return values.copy(), first, np.gradient(first, period_s, axis=0, edge_order=2)
    return tuple(savgol_filter(values, window, 3, deriv=order, delta=period_s, axis=0,
                               mode="interp") for order in range(3))


def _continuous(quaternions: np.ndarray) -> np.ndarray:
    """The quaternions with signs chosen so that neighbours lie on the same hemisphere."""
    result = quaternions.copy()
    for index in range(1, len(result)):
        if np.dot(result[index], result[index - 1]) < 0.0:
            result[index] = -result[index]
    return result


def _slerp_resample(times: np.ndarray, quaternions: np.ndarray, new_times: np.ndarray
                    ) -> np.ndarray:
    """Quaternions at ``new_times``, by slerp between the neighbouring samples."""
    index = np.clip(np.searchsorted(times, new_times, side="right") - 1, 0, len(times) - 2)
    fraction = np.clip((new_times - times[index]) / (times[index + 1] - times[index]), 0.0, 1.0)
    start = quaternions[index]
    step = quaternion_log(quaternion_multiply(quaternion_conjugate(start),
                                              quaternions[index + 1]))
    result = quaternion_multiply(start, quaternion_exp(fraction[:, None] * step))
    # quaternion_log takes the short way, so a result may flip sign; keep the input's sign.
    flip = np.sum(result * start, axis=1) < 0.0
    result[flip] = -result[flip]
    return result


# ------------------------------------------------------------------------------------------------
# Moving a demonstration to a task.


@dataclass(frozen=True)
class SimilarityMap:
    """``p -> start + scale * rotation @ (p - origin)`` (m): a demonstration's positions moved
    so that its start ``origin`` lands on ``start`` and its goal on the task's goal; vectors
    (velocities, accelerations) turn and scale alike, orientations turn by ``rotation``."""

    origin: np.ndarray
    start: np.ndarray
    scale: float
    rotation: np.ndarray

    def positions(self, points: np.ndarray) -> np.ndarray:
        """Positions (n, 3; m) moved."""
        return self.start + self.scale * (points - self.origin) @ self.rotation.T

    def vectors(self, vectors: np.ndarray) -> np.ndarray:
        """Velocities or accelerations (n, 3) moved (turned and scaled)."""
        return self.scale * vectors @ self.rotation.T

    def turned(self, vectors: np.ndarray) -> np.ndarray:
        """Angular velocities or accelerations (n, 3) turned (not scaled)."""
        return vectors @ self.rotation.T


def similarity_map(demo_start: np.ndarray, demo_goal: np.ndarray, start: np.ndarray,
                   goal: np.ndarray, min_length_m: float) -> SimilarityMap:
    """The rotation and uniform scale that carry the demonstration's start-to-goal vector onto
    the task's (the shortest rotation between the two; for opposite vectors, half a turn about
    the axis nearest world z that is normal to them, so a stroke drawn in a horizontal plane
    stays in it). If either vector is shorter than ``min_length_m`` only the start moves, and the
    task's goal must then be the demonstration's goal moved with it.

    Raises:
        ValueError: a task goal other than the translated one for a demonstration (or task)
            whose start and goal nearly coincide (no direction to turn or scale by).
    """
    demo_start, demo_goal = np.asarray(demo_start, float), np.asarray(demo_goal, float)
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    demo_vector, vector = demo_goal - demo_start, goal - start
    demo_length, length = float(np.linalg.norm(demo_vector)), float(np.linalg.norm(vector))
    if demo_length < min_length_m or length < min_length_m:
        gap = float(np.linalg.norm(vector - demo_vector))
        if gap > min_length_m:
            raise ValueError(
                f"the demonstration's start and goal are {demo_length:.4g} m apart and the "
                f"task's {length:.4g} m: with either under {min_length_m:.4g} m there is no "
                f"direction to turn the demonstration by, so the task's goal must be its start "
                f"plus the demonstration's displacement {np.round(demo_vector, 5).tolist()} m "
                f"({gap:.4g} m away); leave goal_m and displacement_m out")
        return SimilarityMap(demo_start, start, 1.0, np.eye(3))
    return SimilarityMap(demo_start, start, length / demo_length,
                         _rotation_between(demo_vector / demo_length, vector / length))


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest rotation (3x3) turning unit vector ``a`` onto unit vector ``b``."""
    axis = np.cross(a, b)
    sine, cosine = float(np.linalg.norm(axis)), float(np.dot(a, b))
    if sine < 1e-12:
        if cosine > 0.0:
            return np.eye(3)
        normal = np.array([0.0, 0.0, 1.0]) - a[2] * a
        if np.linalg.norm(normal) < 1e-6:
            normal = np.array([1.0, 0.0, 0.0]) - a[0] * a
        normal /= np.linalg.norm(normal)
        return 2.0 * np.outer(normal, normal) - np.eye(3)
    axis /= sine
    cross = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                      [-axis[1], axis[0], 0.0]])
    angle = math.atan2(sine, cosine)
    return np.eye(3) + math.sin(angle) * cross + (1.0 - math.cos(angle)) * cross @ cross


def _rotation_quaternion(rotation: np.ndarray) -> np.ndarray:
    """The unit quaternion (w x y z) of a rotation matrix."""
    trace = float(np.trace(rotation))
    w = math.sqrt(max(0.0, 1.0 + trace)) / 2.0
    x = math.copysign(math.sqrt(max(0.0, 1.0 + rotation[0, 0] - rotation[1, 1]
                                    - rotation[2, 2])) / 2.0, rotation[2, 1] - rotation[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - rotation[0, 0] + rotation[1, 1]
                                    - rotation[2, 2])) / 2.0, rotation[0, 2] - rotation[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - rotation[0, 0] - rotation[1, 1]
                                    + rotation[2, 2])) / 2.0, rotation[1, 0] - rotation[0, 1])
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


def moved_demonstration(demonstration: PreparedDemonstration, mapping: SimilarityMap,
                        duration_s: float,
                        start_orientation: np.ndarray | None = None) -> PreparedDemonstration:
    """``demonstration`` moved by ``mapping`` and its times scaled to ``duration_s`` (s).

    Orientations turn by the map's rotation; with ``start_orientation`` (w x y z) they are taken
    relative to the demonstration's first one and applied to it instead:
    ``q(t) = r q_demo(t) conj(q_demo(0)) conj(r) q_start``, ``r`` the map's rotation.
    """
    k = float(duration_s) / demonstration.duration_s
    moved = replace(
        demonstration, t=demonstration.t * k,
        position=mapping.positions(demonstration.position),
        velocity=mapping.vectors(demonstration.velocity) / k,
        acceleration=mapping.vectors(demonstration.acceleration) / k**2)
    if demonstration.orientation is None:
        return moved
    r = _rotation_quaternion(mapping.rotation)
    turned = quaternion_multiply(r, demonstration.orientation)
    if start_orientation is not None:
        relative = quaternion_multiply(demonstration.orientation,
                                       quaternion_conjugate(demonstration.orientation[0]))
        turned = quaternion_multiply(quaternion_multiply(
            quaternion_multiply(r, relative), quaternion_conjugate(r)),
            np.asarray(start_orientation, dtype=float))
    return replace(moved, orientation=turned,
                   angular_velocity=mapping.turned(demonstration.angular_velocity) / k,
                   angular_acceleration=mapping.turned(demonstration.angular_acceleration)
                   / k**2)


def position_spread(demonstrations: Sequence[PreparedDemonstration]) -> tuple[float, float]:
    """``(rms, worst)`` distance (m) of the demonstrations' positions from their mean path,
    sample by sample; all on one time grid (moved to one start, goal and duration). Zeros for
    one demonstration."""
    stacked = np.stack([demonstration.position for demonstration in demonstrations])
    distance = np.linalg.norm(stacked - stacked.mean(axis=0), axis=2)
    return float(np.sqrt(np.mean(distance**2))), float(distance.max())


# ------------------------------------------------------------------------------------------------
# Fitting.


def fit_demonstrations(demonstrations: Sequence[PreparedDemonstration], n_kernels: int,
                       alpha_z: float = 48.0, beta_z: float | None = None,
                       alpha_x: float = 2.0,
                       rest_fraction: float = REST_FRACTION) -> DMP | PoseDMP:
    """One DMP fitted to every sample of ``demonstrations`` (all on one time grid: moved to one
    start, goal and duration by :func:`moved_demonstration`): a 3-DOF position ``DMP``, or a
    ``PoseDMP`` (position and orientation on one phase) when they hold orientations. With
    ``rest_fraction`` of the duration fitted at rest after the end (``DMP.fit_several``).

    Raises:
        ValueError: no demonstrations, demonstrations on different time grids, or some with
            orientations and some without.
    """
    if not demonstrations:
        raise ValueError("fit_demonstrations needs at least one demonstration")
    grid = demonstrations[0].t
    for demonstration in demonstrations[1:]:
        if demonstration.t.shape != grid.shape or not np.allclose(demonstration.t, grid,
                                                                  rtol=0.0, atol=1e-9):
            raise ValueError(f"demonstration {demonstration.source}: not on the time grid of "
                             f"{demonstrations[0].source} (move both to one duration first)")
    with_orientation = [d.orientation is not None for d in demonstrations]
    if any(with_orientation) and not all(with_orientation):
        raise ValueError("some demonstrations hold orientations and some do not: "
                         + ", ".join(d.source for d in demonstrations if d.orientation is None)
                         + " have none")
    positions = [(d.t, d.position, d.velocity, d.acceleration) for d in demonstrations]
    if not all(with_orientation):
        dmp = DMP(3, n_kernels=n_kernels, alpha_z=alpha_z, beta_z=beta_z, alpha_x=alpha_x)
        return dmp.fit_several(positions, rest_fraction)
    pose = PoseDMP(n_kernels=n_kernels, alpha_z=alpha_z, beta_z=beta_z, alpha_x=alpha_x)
    pose.position.fit_several(positions, rest_fraction)
    pose.orientation.fit_several([(d.t, d.orientation, d.angular_velocity,
                                   d.angular_acceleration) for d in demonstrations],
                                 rest_fraction)
    return pose
