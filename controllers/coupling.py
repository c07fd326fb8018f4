"""Coupling terms for ``DMP.step``: external limit, force feedback and obstacle avoidance.

Each object returns what ``DMP.step(dt, velocity_coupling=C_v, acceleration_coupling=C_a)``
takes: ``C_v`` is added to ``tau * ydot`` (unit of y, m for tool positions) and ``C_a`` to
``tau * zdot`` (unit of the forcing term, also m). Forces are in N, stiffnesses in N/m, and all
positions are in the frame the DMP runs in (world frame for tool positions), one entry per DOF.

- ``ExternalLimit``: the repulsive velocity term h(y) of Eqs. (7)-(8).
- ``virtual_environment_force``: the penetration force F = k d of Eq. (10).
- ``ForceCoupling``: force feedback at the velocity level (Eq. 9), at both levels (Eqs. 11-13) or
  at the acceleration level only (Eq. 6), for comparison.
- ``ObstacleAvoidance``: the steering-angle term of Hoffmann, Pastor, Park and Schaal (ICRA 2009),
  the paper's ref. [16], an acceleration-level coupling in 3-D.
"""

from __future__ import annotations

import math

import numpy as np

from coupled_dmp.controllers.validation import (
    as_dof_vector,
    as_finite_array,
    require_int_at_least,
    require_non_negative,
    require_one_of,
    require_positive,
)

FREE_SIDES = ("above", "below")
FORCE_COUPLING_LEVELS = ("velocity", "velocity_acceleration", "acceleration")


class ExternalLimit:
    """Velocity-level repulsion from a known limit y_L, Eq. (8): h(y) = -1 / (gamma (y_L - y)^3).

    The term pushes y away from the limit on whichever side y is: positive (towards +y) above the
    limit, negative below it. It grows without bound at the limit, so its magnitude is clipped to
    ``max_coupling``; exactly at the limit (y == y_L, where Eq. (8) has no sign) it is
    ``+max_coupling``, as if y were just above the limit, the case of Fig. 1.

    Args:
        limit: y_L per DOF (m), a scalar or shape (n_dofs,).
        gamma: steepness gamma (1/m^2 so that h is in m), > 0. Fig. 1 uses 1e5.
        max_coupling: cap on |h(y)| (m), > 0. The default 1e3 is reached 2.2 mm from the limit
            for gamma = 1e5, well inside the ~3 cm where the Fig. 1 motion comes to rest.
    """

    def __init__(self, limit: np.ndarray | float, gamma: float = 1e5, max_coupling: float = 1e3):
        limit = np.atleast_1d(np.asarray(limit, dtype=float))
        self.limit = as_finite_array("limit", limit, (None,))
        self.n_dofs = self.limit.size
        self.gamma = require_positive("gamma", gamma)
        self.max_coupling = require_positive("max_coupling", max_coupling)

    def __call__(self, y: np.ndarray | float) -> np.ndarray:
        """C_v = h(y) (m), shape (n_dofs,), for the position ``y`` (m), a scalar or (n_dofs,)."""
        y = as_dof_vector("y", y, self.n_dofs)
        gap = self.limit - y
        with np.errstate(divide="ignore", over="ignore"):
            h = -1.0 / (self.gamma * gap**3)
        h[gap == 0.0] = self.max_coupling
        return np.clip(h, -self.max_coupling, self.max_coupling)


def virtual_environment_force(
    y: np.ndarray | float,
    surface: np.ndarray | float,
    stiffness: np.ndarray | float,
    free_side: str = "above",
) -> np.ndarray | float:
    """Force of a virtual elastic surface on the tool, Eq. (10): F = k d (N), along +y.

    The penetration depth is d = max(surface - y, 0) when the free space lies above the surface
    (``free_side="above"``) and d = max(y - surface, 0) when it lies below. The returned force is
    signed along +y and pushes back towards the free side: F = +k d >= 0 for "above", F = -k d <= 0
    for "below". With c > 0 the coupling C = c F then moves the DMP out of the surface (Eq. 9).

    Args:
        y: tool position (m), any shape.
        surface: position of the surface (m), broadcastable with ``y``.
        stiffness: k (N/m), >= 0, broadcastable with ``y``.
        free_side: "above" or "below".

    Returns:
        F (N), a float for scalar inputs, else an array of the broadcast shape.
    """
    require_one_of("free_side", free_side, FREE_SIDES)
    y = _finite_array("y", y)
    surface = _finite_array("surface", surface)
    stiffness = _finite_array("stiffness", stiffness)
    if np.any(stiffness < 0.0):
        raise ValueError(f"stiffness must be >= 0 N/m, got {stiffness.tolist()!r}")
    if free_side == "above":
        force = stiffness * np.maximum(surface - y, 0.0)
    else:
        force = -stiffness * np.maximum(y - surface, 0.0)
    return float(force) if force.ndim == 0 else force


def _finite_array(name: str, value: object) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    return as_finite_array(name, array, (None,) * array.ndim)


def level_c2(level: str, c2: float) -> float:
    """The derivative gain that acts at coupling ``level`` (s): ``c2`` at
    "velocity_acceleration" (Eqs. 11-13), 0 at the other levels, which have no C_a = c2 dC/dt."""
    return float(c2) if level == "velocity_acceleration" else 0.0


class ForceCoupling:
    """Force feedback for one DMP, C = c F, applied at the chosen level.

    ``level`` selects the equations:

    - ``"velocity"``, Eq. (9): C_v = c F, C_a = 0.
    - ``"velocity_acceleration"``, Eqs. (11)-(13): C_v = C = c F and C_a = c2 dC/dt, the
      derivative a backward difference (C_k - C_{k-1}) / dt over the step, zero on the first call
      after construction or ``reset``.
    - ``"acceleration"``, Eq. (6), for comparison: C_v = 0, C_a = c F.

    ``c2`` is used by ``"velocity_acceleration"`` only.

    Args:
        c: force gain (m/N), >= 0. With F signed as ``virtual_environment_force`` signs it (pushing
            the tool out of the contact), c > 0 moves the DMP away from the contact; a negative
            gain would drive it into the contact and is rejected.
        c2: derivative gain (s), >= 0; Fig. 2 uses 30.
        level: one of ``FORCE_COUPLING_LEVELS``.
        n_dofs: number of DOFs of the DMP it drives (>= 1).

    After each call, ``coupling`` holds the latest C = c F (m), shape (n_dofs,).
    """

    def __init__(
        self,
        c: float,
        c2: float = 0.0,
        level: str = "velocity_acceleration",
        n_dofs: int = 1,
    ):
        require_one_of("level", level, FORCE_COUPLING_LEVELS)
        self.c = require_non_negative("c", c)
        self.c2 = require_non_negative("c2", c2)
        self.level = level
        self.n_dofs = require_int_at_least("n_dofs", n_dofs, 1)
        self.reset()

    def reset(self) -> None:
        """Forget the previous coupling, so the next derivative term is zero."""
        self.coupling = np.zeros(self.n_dofs)
        self._has_previous = False

    def __call__(self, force: np.ndarray | float, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Couplings ``(C_v, C_a)`` (m, m), each of shape (n_dofs,), for this step.

        Args:
            force: F (N) per DOF, a scalar or shape (n_dofs,), measured or virtual.
            dt: the step (s) since the previous call, > 0.
        """
        force = as_dof_vector("force", force, self.n_dofs)
        dt = require_positive("dt", dt)
        coupling = self.c * force
        zeros = np.zeros(self.n_dofs)
        if self.level == "velocity":
            result = (coupling, zeros)
        elif self.level == "acceleration":
            result = (zeros, coupling.copy())
        else:
            rate = (coupling - self.coupling) / dt if self._has_previous else zeros
            result = (coupling, self.c2 * rate)
        self.coupling = coupling.copy()
        self._has_previous = True
        return result


class ObstacleAvoidance:
    """Steering-angle obstacle avoidance in 3-D (Hoffmann et al., ICRA 2009), summed over obstacles.

    For each obstacle o, with a = o - y and v = ydot::

        C = gamma * R(r, +90 deg) v * phi * exp(-beta * phi) * exp(-distance_decay * d),
        phi = angle between a and v (rad, in [0, pi]),  r = a x v,  d = |a|

    or, when the call gives ``distances``, d = the obstacle's distance to the nearest point of
    the moving geometry (the arm, its tool and its bar; ``__call__``).

    R(r, +90 deg) v = (r / |r|) x v has the length of v and points perpendicular to v, away from
    the obstacle. The term vanishes when heading straight at the obstacle (phi = 0) and is
    negligible when moving away (phi near pi: pi * exp(-20) = 6.5e-9 for beta = 20/pi).

    Guards, where r has no direction:

    - |v| <= ``min_speed`` (1e-12 m/s): the obstacle contributes zero (the term scales with |v|).
    - y at the obstacle (|a| == 0): zero.
    - a parallel to v (|r| <= 1e-12 |a| |v|): the rotation axis is taken as
      r = unit(v x e_k), e_k the coordinate axis least aligned with v (lowest index on ties); the
      term is then R(r, +90 deg) v = unit(v x e_k) x v. At phi = 0 it is zero anyway; at phi = pi
      this fixes the direction of the tiny residual.

    Args:
        obstacles: obstacle centres (m), shape (n, 3) or (3,), in the DMP's frame.
        gamma: gain (s, so that C is in m for v in m/s), >= 0.
        beta: angular decay (1/rad), >= 0.
        distance_decay: spatial decay (1/m), >= 0; 0 gives the original term.
    """

    min_speed = 1e-12
    _collinear_tolerance = 1e-12

    def __init__(
        self,
        obstacles: np.ndarray,
        gamma: float = 1000.0,
        beta: float = 20.0 / math.pi,
        distance_decay: float = 0.0,
    ):
        obstacles = np.asarray(obstacles, dtype=float)
        if obstacles.ndim == 1:
            obstacles = obstacles[None, :]
        self.obstacles = as_finite_array("obstacles", obstacles, (None, 3))
        self.gamma = require_non_negative("gamma", gamma)
        self.beta = require_non_negative("beta", beta)
        self.distance_decay = require_non_negative("distance_decay", distance_decay)

    def __call__(self, y: np.ndarray, yd: np.ndarray,
                 distances: np.ndarray | None = None) -> np.ndarray:
        """C_a (m), shape (3,), for position ``y`` (m) and velocity ``yd`` (m/s), each (3,).

        ``distances`` (m, shape (n,), one per obstacle, optional) replaces |a| in the distance
        decay: e.g. the distance from each obstacle's centre to the nearest point of the arm, its
        tool and its carried bar (``station.loop.obstacle_distances``), so that the term grows as
        any of them nears the obstacle while ``y`` and ``yd`` still set its direction and angle.
        Negative values (the centre inside that geometry) count as 0. None: |a|.
        """
        y = as_finite_array("y", y, (3,))
        velocity = as_finite_array("yd", yd, (3,))
        speed = math.sqrt(float(velocity @ velocity))
        if speed <= self.min_speed or self.obstacles.shape[0] == 0:
            return np.zeros(3)
        offsets = self.obstacles - y
        distances_to_y = np.linalg.norm(offsets, axis=1)
        if distances is None:
            decay_distances = distances_to_y
        else:
            decay_distances = np.maximum(
                as_finite_array("distances", distances, (self.obstacles.shape[0],)), 0.0)
        axes = np.cross(offsets, velocity)
        axis_norms = np.linalg.norm(axes, axis=1)
        angles = np.arctan2(axis_norms, offsets @ velocity)
        collinear = axis_norms <= self._collinear_tolerance * distances_to_y * speed
        if np.any(collinear):
            axes[collinear] = np.cross(velocity, np.eye(3)[np.argmin(np.abs(velocity))])
            axis_norms[collinear] = np.linalg.norm(axes[collinear], axis=1)
        gains = self.gamma * angles * np.exp(-self.beta * angles
                                             - self.distance_decay * decay_distances)
        gains[distances_to_y == 0.0] = 0.0
        steering = np.cross(axes / axis_norms[:, None], velocity)
        return gains @ steering
