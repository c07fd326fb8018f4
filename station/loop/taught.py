"""A motion taught by recorded demonstrations, resolved for one arm's task.

:func:`taught_motion` reads the files of ``motion.demonstration`` (``station.scenario.recorded``),
scales each one's times to ``motion.duration_s``, resamples it to the controller period and
smooths it (``controllers.demonstration.prepare_demonstration``), moves its path onto the task's
start and goal (the similarity map: turned about the normal of the two start-to-goal vectors and
scaled uniformly, or only translated for a closed stroke), and fits one DMP to all of them at
once. Orientations, when the files hold them and ``use_orientation`` is on, go into a
``PoseDMP`` on the position's phase.

Frames: positions of the tool's ``tool_tip`` frame T in world W (m); orientations R_WT as unit
quaternions (w, x, y, z).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from coupled_dmp.controllers.demonstration import (
    PreparedDemonstration,
    checked_demonstration,
    fit_demonstrations,
    moved_demonstration,
    position_spread,
    prepare_demonstration,
    similarity_map,
)
from coupled_dmp.controllers.dmp import DMP
from coupled_dmp.controllers.orientation import (
    PoseDMP,
    mean_quaternion,
    rotation_vector_between,
)
from coupled_dmp.station.scenario import MotionConfig
from coupled_dmp.station.scenario.recorded import motion_demonstrations

#: A recording that starts or ends faster than this fraction of its peak speed is warned about.
MOVING_END_FRACTION = 0.1
#: Largest distance between a world-frame demonstration's first position and the motion's
#: start (m), and angle between its first orientation and the tool's there (deg).
WORLD_START_TOLERANCE_M = 0.01
WORLD_ORIENTATION_TOLERANCE_DEG = 2.0


@dataclass(frozen=True)
class TaughtMotion:
    """A motion's recorded demonstrations moved onto its task, and the DMP fitted to them.

    Attributes:
        demonstrations: each file's demonstration, on one time grid (the controller period, the
            motion's duration), moved onto the task's start and goal.
        mean: their sample-by-sample mean (what the fit reproduces; for one file, that file's).
        dmp: the fitted 3-DOF position DMP.
        pose_dmp: the fitted pose DMP (its ``position`` is ``dmp``) when orientations are used.
        spread_rms_m, spread_worst_m: the RMS and the largest distance (m) of the
            demonstrations' positions from their mean (zeros for one file).
        scale: the uniform scale of the map onto the task (1 for a translation).
        fit_rms_m: the RMS distance (m) between ``mean`` and the DMP's uncoupled run from rest
            (the station starts every motion at rest; a recording that starts at speed is
            followed with a lag at first).
    """

    demonstrations: list[PreparedDemonstration]
    mean: PreparedDemonstration
    dmp: DMP
    pose_dmp: PoseDMP | None
    spread_rms_m: float
    spread_worst_m: float
    scale: float
    fit_rms_m: float

    def summary(self) -> dict[str, object]:
        """What ``summary.json`` records of the taught motion (lengths in m)."""
        return {"files": [d.source for d in self.demonstrations],
                "duration_s": float(self.mean.t[-1]), "scale": self.scale,
                "spread_rms_m": self.spread_rms_m, "spread_worst_m": self.spread_worst_m,
                "fit_rms_m": self.fit_rms_m, "orientation": self.pose_dmp is not None}


def demonstrated_goal(motion: MotionConfig, start_m: np.ndarray) -> np.ndarray:
    """The goal a recorded motion has when neither ``goal_m`` nor ``displacement_m`` is given
    (m, world): the start plus the demonstrations' mean displacement (``frame: relative``), or
    their mean last position (``frame: world``)."""
    demonstrations = motion_demonstrations(motion)
    if motion.demonstration.frame == "world":
        return np.mean([d.position[-1] for d in demonstrations], axis=0)
    displacement = np.mean([d.position[-1] - d.position[0] for d in demonstrations], axis=0)
    return np.asarray(start_m, dtype=float) + displacement


def moved_recordings(motion: MotionConfig, start_m: np.ndarray, goal_m: np.ndarray,
                     start_orientation: np.ndarray, rate_hz: float,
                     path: str = "motion.demonstration"
                     ) -> tuple[list[PreparedDemonstration], float]:
    """``motion``'s recorded demonstrations, each time-scaled to its duration, resampled at
    ``rate_hz`` (Hz), smoothed and moved onto the task's start and goal (m, world; orientations
    relative to ``start_orientation``, w x y z, for ``frame: relative``), all on one time grid;
    and the mean scale of their maps. The arguments and errors are :func:`taught_motion`'s."""
    config = motion.demonstration
    duration = float(motion.duration_s)
    start, goal = np.asarray(start_m, dtype=float), np.asarray(goal_m, dtype=float)
    moved, scales = [], []
    for recorded in motion_demonstrations(motion):
        orientation = recorded.orientation if config.use_orientation else None
        scaled = checked_demonstration(recorded.t * (duration / recorded.duration_s),
                                       recorded.position, orientation, recorded.source)
        prepared = prepare_demonstration(scaled, 1.0 / float(rate_hz), float(config.smoothing_s))
        _warn_if_moving_at_an_end(prepared, path)
        if config.frame == "world":
            _require_world_start(prepared, start, start_orientation, path)
        try:
            mapping = similarity_map(prepared.start, prepared.goal, start, goal,
                                     float(config.min_scaling_length_m))
        except ValueError as error:
            raise ValueError(f"{path}: demonstration {recorded.source}: {error}") from None
        moved.append(moved_demonstration(
            prepared, mapping, prepared.duration_s,
            start_orientation if config.frame == "relative" else None))
        scales.append(mapping.scale)
    # Numerically the same grid for every file: the duration and period are the same.
    grid = moved[0].t
    return [replace(demonstration, t=grid) for demonstration in moved], float(np.mean(scales))


def taught_motion(motion: MotionConfig, start_m: np.ndarray, goal_m: np.ndarray,
                  start_orientation: np.ndarray, rate_hz: float,
                  path: str = "motion.demonstration") -> TaughtMotion:
    """Fit ``motion``'s recorded demonstrations onto the task (module docstring).

    Args:
        motion: a checked motion whose ``demonstration`` is a ``DemonstrationConfig``.
        start_m, goal_m: the task's start and goal (m, world).
        start_orientation: the tool's orientation at the start (w, x, y, z).
        rate_hz: the controller rate the demonstrations are resampled to (Hz).
        path: the motion's demonstration key, for error messages.

    Raises:
        ValueError: naming the key: a world-frame demonstration that starts away from the
            arm's start, or a closed stroke given a goal of its own.
    """
    moved, scale = moved_recordings(motion, start_m, goal_m, start_orientation, rate_hz, path)
    fitted = fit_demonstrations(moved, int(motion.n_kernels), motion.alpha_z, motion.beta_z,
                                motion.alpha_x)
    spread_rms, spread_worst = position_spread(moved)
    pose = fitted if isinstance(fitted, PoseDMP) else None
    dmp = pose.position if pose is not None else fitted
    mean = mean_demonstration(moved)
    # The rollout's sample k is the state after step k + 1, at grid[k + 1].
    grid = mean.t
    rollout = dmp.rollout(float(grid[1] - grid[0]), float(grid[-1]))
    n = min(len(rollout.y), len(mean.position) - 1)
    fit_rms = float(np.sqrt(np.mean(np.sum((rollout.y[:n] - mean.position[1:n + 1]) ** 2,
                                           axis=1))))
    return TaughtMotion(moved, mean, dmp, pose, spread_rms, spread_worst, scale, fit_rms)


class MovingDemonstrationWarning(UserWarning):
    """A recorded demonstration that starts or ends while still moving: the DMP starts and ends
    at rest, so it lags at the start, or runs on past the recording's end towards its goal."""


def _warn_if_moving_at_an_end(demonstration: PreparedDemonstration, path: str) -> None:
    speed = np.linalg.norm(demonstration.velocity, axis=1)
    peak = float(speed.max())
    consequences = {"starts": "starts at rest, so it lags the recording at first",
                    "ends": "ends at rest, so it runs on past the recording towards its goal"}
    for end, value in (("starts", float(speed[0])), ("ends", float(speed[-1]))):
        if peak > 0.0 and value > MOVING_END_FRACTION * peak:
            warnings.warn(MovingDemonstrationWarning(
                f"{path}: demonstration {demonstration.source} {end} at {1e3 * value:.0f} mm/s "
                f"({100 * value / peak:.0f} % of its peak speed, at the motion's duration): the "
                f"DMP {consequences[end]}; record from rest to rest, or trim the file"),
                stacklevel=3)


def _require_world_start(demonstration: PreparedDemonstration, start: np.ndarray,
                         start_orientation: np.ndarray, path: str) -> None:
    gap = float(np.linalg.norm(demonstration.start - start))
    if gap > WORLD_START_TOLERANCE_M:
        raise ValueError(
            f"{path}.frame: world: demonstration {demonstration.source} starts at "
            f"{np.round(demonstration.start, 4).tolist()} m, {gap:.3f} m from the motion's "
            f"start {np.round(start, 4).tolist()} m (the tool at the arm's initial joints; at "
            f"most {WORLD_START_TOLERANCE_M} m): set the arm's initial_positions_rad there, or "
            "use frame: relative")
    if demonstration.orientation is not None:
        angle = float(np.rad2deg(np.linalg.norm(rotation_vector_between(
            np.asarray(start_orientation, dtype=float), demonstration.orientation[0]))))
        if angle > WORLD_ORIENTATION_TOLERANCE_DEG:
            raise ValueError(
                f"{path}.frame: world: demonstration {demonstration.source} starts "
                f"{angle:.1f} deg from the tool's orientation at the arm's initial joints (at "
                f"most {WORLD_ORIENTATION_TOLERANCE_DEG} deg): use frame: relative, or "
                "use_orientation: false")


def mean_demonstration(demonstrations: list[PreparedDemonstration]) -> PreparedDemonstration:
    """The sample-by-sample mean of demonstrations on one grid (orientations:
    ``orientation.mean_quaternion`` at each sample); one demonstration is its own mean."""
    first = demonstrations[0]
    if len(demonstrations) == 1:
        return first

    def mean(name: str) -> np.ndarray | None:
        values = [getattr(d, name) for d in demonstrations]
        return None if values[0] is None else np.mean(values, axis=0)

    orientation = (None if first.orientation is None else
                   mean_quaternion([d.orientation for d in demonstrations]))
    return PreparedDemonstration(first.t, mean("position"), mean("velocity"),
                                 mean("acceleration"), orientation, mean("angular_velocity"),
                                 mean("angular_acceleration"), "mean of " + ", ".join(
                                     d.source for d in demonstrations))
