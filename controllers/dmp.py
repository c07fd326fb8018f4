"""Discrete dynamic movement primitive, Eqs. (1)-(5) of Gams et al. (IROS 2013).

For every DOF ``j`` of one DMP, sharing a single phase ``x``::

    tau * zdot = alpha_z * (beta_z * (g - y) - z) + f(x) + C_a      (acceleration level, Eq. 6)
    tau * ydot = z + C_v                                             (velocity level, Eq. 7)
    tau * xdot = -alpha_x * x,  x(0) = 1                             (Eq. 5)

Units follow the demonstration: ``y`` and ``g`` in the demonstration's unit (metres for tool
positions), ``z`` in that unit (``z = tau * ydot``), times and ``tau`` in seconds. ``C_v`` has the
unit of ``y`` (it is divided by tau like z); ``C_a`` that of ``f``.

Integration: between samples the linear part is integrated exactly (zero-order hold on the
forcing term and the couplings, matrix exponential of the 2x2 system), with ``f`` taken at the
phase of the middle of the step. That makes the closed-loop ``step`` and the vectorised
``rollout`` agree to round-off, and both follow the continuous system to O(dt^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter

from controllers._validation import (
    as_dof_vector,
    as_finite_array,
    require_increasing,
    require_int_at_least,
    require_positive,
)
from controllers.basis import PhaseBasis


@dataclass(frozen=True)
class Rollout:
    """An open-loop trajectory: ``t`` (s), ``x`` phase, ``y``/``yd``/``ydd`` of shape (n, n_dofs)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    ydd: np.ndarray


class Dmp:
    """A multi-DOF discrete DMP with a shared phase.

    Args:
        n_dofs: number of degrees of freedom (>= 1).
        n_kernels: number of radial basis kernels N per DOF (>= 2).
        alpha_z: spring-damper gain (1/s with tau = 1 s).
        beta_z: spring gain; ``alpha_z / 4`` (critical damping) when omitted.
        alpha_x: phase decay constant.
        tau: temporal scaling, the duration of the motion (s).

    Attributes (set by ``fit`` or by hand): ``weights_`` (n_dofs, N), ``y0`` start, ``goal``.
    State for closed-loop use: ``y``, ``z``, ``x`` (and ``t``, the time since ``reset``).
    """

    def __init__(
        self,
        n_dofs: int,
        n_kernels: int = 30,
        alpha_z: float = 48.0,
        beta_z: float | None = None,
        alpha_x: float = 2.0,
        tau: float = 1.0,
    ):
        self.n_dofs = require_int_at_least("n_dofs", n_dofs, 1)
        self.alpha_z = require_positive("alpha_z", alpha_z)
        self.beta_z = self.alpha_z / 4.0 if beta_z is None else require_positive("beta_z", beta_z)
        self.basis = PhaseBasis(n_kernels, alpha_x, multiply_by_phase=True)
        self.alpha_x = self.basis.alpha_x
        self.n_kernels = self.basis.n_kernels
        self._tau = require_positive("tau", tau)
        self.weights_ = np.zeros((self.n_dofs, self.n_kernels))
        self.y0 = np.zeros(self.n_dofs)
        self.goal = np.zeros(self.n_dofs)
        self._discretisations: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}
        self.reset()

    # ------------------------------------------------------------------ parameters
    @property
    def tau(self) -> float:
        """Temporal scaling (s); may be changed between and during runs."""
        return self._tau

    @tau.setter
    def tau(self, value: float) -> None:
        self._tau = require_positive("tau", value)

    def set_goal(self, goal: np.ndarray | float) -> None:
        """Change the goal g (may be done during a run)."""
        self.goal = as_dof_vector("goal", goal, self.n_dofs)

    def set_start(self, y0: np.ndarray | float) -> None:
        """Change the start y0 used by the next ``reset`` and ``rollout``."""
        self.y0 = as_dof_vector("y0", y0, self.n_dofs)

    # ------------------------------------------------------------------ learning
    def fit(
        self,
        t: np.ndarray,
        y: np.ndarray,
        yd: np.ndarray | None = None,
        ydd: np.ndarray | None = None,
    ) -> "Dmp":
        """Learn weights from one demonstration by batch least squares over all samples.

        Args:
            t: sample times (s), shape (n,), strictly increasing, n >= 3.
            y: positions, shape (n, n_dofs) (or (n,) for one DOF).
            yd, ydd: velocities and accelerations of the same shape; computed with second-order
                finite differences when omitted.

        Sets ``tau`` to the demonstration's duration, ``y0`` to its first and ``goal`` to its
        last sample. Returns ``self``.
        """
        t = as_finite_array("t", t, (None,))
        if t.size < 3:
            raise ValueError(f"t must hold at least 3 samples, got {t.size}")
        require_increasing("t", t)
        y = self._as_samples("y", y, t.size)
        yd = np.gradient(y, t, axis=0, edge_order=2) if yd is None else self._as_samples(
            "yd", yd, t.size
        )
        ydd = np.gradient(yd, t, axis=0, edge_order=2) if ydd is None else self._as_samples(
            "ydd", ydd, t.size
        )
        tau = float(t[-1] - t[0])
        self.tau = tau
        self.y0 = y[0].copy()
        self.goal = y[-1].copy()
        x = np.exp(-self.alpha_x * (t - t[0]) / tau)
        f_target = (
            tau**2 * ydd
            + self.alpha_z * tau * yd
            - self.alpha_z * self.beta_z * (self.goal - y)
        )
        self.weights_ = self.basis.fit(x, f_target)
        self.reset()
        return self

    def _as_samples(self, name: str, value: np.ndarray, n: int) -> np.ndarray:
        array = np.asarray(value, dtype=float)
        if array.ndim == 1 and self.n_dofs == 1:
            array = array[:, None]
        return as_finite_array(name, array, (n, self.n_dofs))

    def forcing(self, x: np.ndarray | float) -> np.ndarray:
        """Forcing term f(x), Eq. (3): shape ``x.shape + (n_dofs,)``."""
        return self.basis.evaluate(self.weights_, x)

    # ------------------------------------------------------------------ closed loop
    def reset(self, y0: np.ndarray | float | None = None, yd0: np.ndarray | float | None = None) -> None:
        """Set the state to the start: y = y0, z = tau * yd0 (zero by default), x = 1, t = 0."""
        if y0 is not None:
            self.set_start(y0)
        self.y = self.y0.copy()
        self.z = (
            np.zeros(self.n_dofs)
            if yd0 is None
            else self._tau * as_dof_vector("yd0", yd0, self.n_dofs)
        )
        self.x = 1.0
        self.t = 0.0

    def _discretisation(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact ZOH matrices (Ad, Bd) of the [y, z] system for this dt and tau."""
        key = (dt, self._tau)
        cached = self._discretisations.get(key)
        if cached is None:
            tau = self._tau
            system = np.array([[0.0, 1.0], [-self.alpha_z * self.beta_z, -self.alpha_z]]) / tau
            augmented = np.zeros((4, 4))
            augmented[:2, :2] = system
            augmented[:2, 2:] = np.eye(2) / tau
            exponential = expm(augmented * dt)
            cached = (exponential[:2, :2], exponential[:2, 2:])
            if len(self._discretisations) > 64:
                self._discretisations.clear()
            self._discretisations[key] = cached
        return cached

    def step(
        self,
        dt: float,
        velocity_coupling: np.ndarray | float | None = None,
        acceleration_coupling: np.ndarray | float | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance the state by ``dt`` seconds with the couplings held over the step.

        Args:
            dt: step (s), > 0.
            velocity_coupling: C_v added to ``tau * ydot`` (unit of y), per DOF or scalar.
            acceleration_coupling: C_a added to ``tau * zdot`` (unit of f), per DOF or scalar.

        Returns:
            ``(y, yd, ydd)`` after the step: position, velocity (unit/s) and acceleration
            (unit/s^2), each of shape (n_dofs,).
        """
        dt = require_positive("dt", dt)
        c_v = 0.0 if velocity_coupling is None else np.asarray(velocity_coupling, dtype=float)
        c_a = 0.0 if acceleration_coupling is None else np.asarray(acceleration_coupling, dtype=float)
        tau = self._tau
        decay = np.exp(-self.alpha_x * dt / tau)
        f = self.forcing(self.x * np.sqrt(decay))
        a_d, b_d = self._discretisation(dt)
        u_y = np.broadcast_to(c_v, (self.n_dofs,))
        u_z = self.alpha_z * self.beta_z * self.goal + f + c_a
        y = a_d[0, 0] * self.y + a_d[0, 1] * self.z + b_d[0, 0] * u_y + b_d[0, 1] * u_z
        z = a_d[1, 0] * self.y + a_d[1, 1] * self.z + b_d[1, 0] * u_y + b_d[1, 1] * u_z
        self.y, self.z = y, z
        self.x *= decay
        self.t += dt
        yd = (z + u_y) / tau
        ydd = (self.alpha_z * (self.beta_z * (self.goal - y) - z) + f + c_a) / tau**2
        return y.copy(), yd, ydd

    # ------------------------------------------------------------------ open loop
    def rollout(
        self,
        dt: float,
        duration: float | None = None,
        velocity_coupling: np.ndarray | None = None,
        acceleration_coupling: np.ndarray | None = None,
    ) -> Rollout:
        """Vectorised open-loop run from ``y0`` (at rest) for ``duration`` seconds (default tau).

        Couplings, if given, are arrays of shape (n_steps, n_dofs) (or broadcastable), where
        ``n_steps = round(duration / dt)``; entry k is held over step k. Gives the same samples as
        ``reset()`` followed by ``n_steps`` calls of ``step(dt, ...)``. Does not touch the
        closed-loop state.
        """
        dt = require_positive("dt", dt)
        duration = self._tau if duration is None else require_positive("duration", duration)
        n_steps = int(round(duration / dt))
        if n_steps < 2:
            raise ValueError(f"duration must span at least 2 steps of dt={dt}, got {duration}")
        tau = self._tau
        n = self.n_dofs
        decay = np.exp(-self.alpha_x * dt / tau)
        k = np.arange(n_steps)
        x_mid = decay ** (k + 0.5)
        c_v = np.zeros((n_steps, n)) if velocity_coupling is None else np.broadcast_to(
            np.asarray(velocity_coupling, dtype=float), (n_steps, n)
        )
        c_a = np.zeros((n_steps, n)) if acceleration_coupling is None else np.broadcast_to(
            np.asarray(acceleration_coupling, dtype=float), (n_steps, n)
        )
        f = self.forcing(x_mid)
        u_z = self.alpha_z * self.beta_z * self.goal + f + c_a
        a_d, b_d = self._discretisation(dt)
        trace = a_d[0, 0] + a_d[1, 1]
        determinant = a_d[0, 0] * a_d[1, 1] - a_d[0, 1] * a_d[1, 0]
        denominator = np.array([1.0, -trace, determinant])
        # Input-to-state drive of step k, and the state after one step.
        v_y = b_d[0, 0] * c_v + b_d[0, 1] * u_z
        v_z = b_d[1, 0] * c_v + b_d[1, 1] * u_z
        y_first = a_d[0, 0] * self.y0 + v_y[0]
        z_first = a_d[1, 0] * self.y0 + v_z[0]

        def second_order(first: np.ndarray, zeroth: np.ndarray, drive: np.ndarray) -> np.ndarray:
            # s_{k+2} - tr s_{k+1} + det s_k = drive_k, run as an IIR filter from (s_0, s_1).
            initial = np.stack([-denominator[1] * first - denominator[2] * zeroth,
                                -denominator[2] * first])
            rest, _ = lfilter([1.0], denominator, drive, axis=0, zi=initial)
            return np.vstack([zeroth[None], first[None], rest])

        # (zI - Ad) eliminates the other state: numerators from adj(zI - Ad).
        drive_y = v_y[1:] - a_d[1, 1] * v_y[:-1] + a_d[0, 1] * v_z[:-1]
        drive_z = v_z[1:] - a_d[0, 0] * v_z[:-1] + a_d[1, 0] * v_y[:-1]
        y = second_order(y_first, self.y0, drive_y)[1:]
        z = second_order(z_first, np.zeros(n), drive_z)[1:]
        t = dt * (k + 1)
        x = decay ** (k + 1)
        yd = (z + c_v) / tau
        ydd = (self.alpha_z * (self.beta_z * (self.goal - y) - z) + f + c_a) / tau**2
        return Rollout(t=t, x=x, y=y, yd=yd, ydd=ydd)


def minimum_jerk(
    y0: np.ndarray | float, goal: np.ndarray | float, duration: float, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk path from ``y0`` to ``goal`` in ``duration`` s, sampled at times ``t`` (s).

    Returns ``(y, yd, ydd)`` of shape (len(t), n_dofs); held at the ends outside [0, duration].
    """
    duration = require_positive("duration", duration)
    y0 = np.atleast_1d(np.asarray(y0, dtype=float))
    goal = np.atleast_1d(np.asarray(goal, dtype=float))
    s = np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)[:, None]
    span = goal - y0
    y = y0 + span * (10 * s**3 - 15 * s**4 + 6 * s**5)
    yd = span * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    ydd = span * (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    return y, yd, ydd
