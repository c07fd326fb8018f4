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

``step`` caches one 4x4 map per (dt, tau) from ``[y, z, u_z, C_v]`` to ``[y, z, yd, ydd]``
after the step and raises on bad couplings before the state changes; ``fit`` solves the normal
equations by Cholesky, falling back to ``lstsq`` when they are badly conditioned.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, lapack
from scipy.signal import lfilter

from coupled_dmp.controllers.basis import PhaseBasis
from coupled_dmp.controllers.validation import (
    as_dof_vector,
    as_finite_array,
    as_sample_times,
    require_int_at_least,
    require_non_negative,
    require_positive,
    require_same_duration,
)

# Kernel exponents are floored here: exp(-345) = 1.1e-150 keeps every kernel value, and the
# product of two, clear of the subnormal range. A value that small is nothing next to the nearest
# kernel, whose value is at least exp(-0.3) for phases between the centres.
_EXPONENT_FLOOR = -345.0
# Phases whose kernels sum below this are far outside the centres; they go to PhaseBasis.features,
# which handles them (nearest kernel when every kernel underflows).
_FAR_TOTAL = 1e-100
# The normal equations of ``fit`` are solved directly while their reciprocal condition number
# stays above this (condition of the design below 1e4, so at most ~1e-8 relative error);
# otherwise ``lstsq`` on the design itself.
_MIN_RECIPROCAL_CONDITION = 1e-8


@dataclass(frozen=True)
class Rollout:
    """An open-loop trajectory: ``t`` (s), ``x`` phase, ``y``/``yd``/``ydd`` of shape
    (n, n_dofs)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    ydd: np.ndarray


class DMP:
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
        self._discretisations: dict[tuple[float, ...], tuple[np.ndarray, np.ndarray]] = {}
        self._negative_widths = -self.basis.widths
        # What ``step`` needs for the current (dt, tau, gains): see ``_prepare_step``.
        self._step_key: tuple[float, ...] | None = None
        self._step_constants: tuple[float, float, np.ndarray] | None = None
        # The step map and its rows as lists, for ``advance``.
        self._step_rows: tuple[np.ndarray, list[list[float]]] | None = None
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
    ) -> DMP:
        """Learn weights from one demonstration by batch least squares over all samples.

        Args:
            t: sample times (s), shape (n,), strictly increasing, n >= 3.
            y: positions, shape (n, n_dofs) (or (n,) for one DOF).
            yd, ydd: velocities and accelerations of the same shape; computed with second-order
                finite differences when omitted.

        Sets ``tau`` to the demonstration's duration, ``y0`` to its first and ``goal`` to its
        last sample. Returns ``self``.
        """
        t = as_sample_times("t", t)
        y = self._as_samples("y", y, t.size)
        yd = np.gradient(y, t, axis=0, edge_order=2) if yd is None else self._as_samples(
            "yd", yd, t.size
        )
        ydd = np.gradient(yd, t, axis=0, edge_order=2) if ydd is None else self._as_samples(
            "ydd", ydd, t.size
        )
        return self._fit_samples([(t, y, yd, ydd)])

    def fit_several(self, demonstrations: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         np.ndarray]],
                    rest_fraction: float = 0.0) -> DMP:
        """Learn weights from several demonstrations at once: one least-squares problem over
        the samples of all of them.

        Args:
            demonstrations: ``(t, y, yd, ydd)`` each, as :meth:`fit` takes them (all four
                given), all of the same duration (the shared ``tau``) and, to mean one motion,
                the same start and goal.
            rest_fraction: also fit, for this fraction of ``tau`` after the end (at the
                demonstrations' sample period), a DMP at rest on its goal (a forcing term of
                zero): a recording that stops while still decelerating would otherwise leave
                ``f`` non-zero after ``tau``, and the DMP would run on past its goal and back.

        Sets ``tau`` to the duration, ``y0`` and ``goal`` to the mean first and last samples.
        Returns ``self``.

        Raises:
            ValueError: no demonstrations, a bad array (named with its index), or durations
                that differ by more than 1e-9 of the first.
        """
        if not demonstrations:
            raise ValueError("fit_several needs at least one demonstration")
        checked = []
        for index, (t, y, yd, ydd) in enumerate(demonstrations):
            t = as_sample_times(f"demonstrations[{index}].t", t)
            checked.append((t, *(self._as_samples(f"demonstrations[{index}].{name}", value,
                                                  t.size)
                                 for name, value in (("y", y), ("yd", yd), ("ydd", ydd)))))
        require_same_duration("demonstrations", [item[0] for item in checked])
        return self._fit_samples(checked, require_non_negative("rest_fraction", rest_fraction))

    def _fit_samples(self, demonstrations: list[tuple[np.ndarray, ...]],
                     rest_fraction: float = 0.0) -> DMP:
        """The fit of checked ``(t, y, yd, ydd)`` demonstrations of one duration, with a rest
        of ``rest_fraction`` tau after them."""
        t = demonstrations[0][0]
        tau = float(t[-1] - t[0])
        self.tau = tau
        self.y0 = np.mean([y[0] for _, y, _, _ in demonstrations], axis=0)
        self.goal = np.mean([y[-1] for _, y, _, _ in demonstrations], axis=0)
        features, targets = [], []
        for t, y, yd, ydd in demonstrations:
            x = np.exp(-self.alpha_x * (t - t[0]) / tau)
            features.append(self._features(x))
            targets.append(tau**2 * ydd + self.alpha_z * tau * yd
                           - self.alpha_z * self.beta_z * (self.goal - y))
        if rest_fraction > 0.0:
            x = rest_phases(demonstrations[0][0], rest_fraction, self.alpha_x)
            features.append(self._features(x))
            targets.append(np.zeros((x.size, self.n_dofs)))
        self.weights_ = _least_squares(np.hstack(features), np.vstack(targets))
        self.reset()
        return self

    def _as_samples(self, name: str, value: np.ndarray, n: int) -> np.ndarray:
        array = np.asarray(value, dtype=float)
        if array.ndim == 1 and self.n_dofs == 1:
            array = array[:, None]
        return as_finite_array(name, array, (n, self.n_dofs))

    def _features(self, x: np.ndarray) -> np.ndarray:
        """``basis.features(x).T`` for phases ``x`` of shape (n,): shape (N, n).

        Kernel values are floored at exp(-345) before normalisation, so none is subnormal.
        Kernels along rows, samples along columns: every pass runs over long contiguous rows.
        """
        features = np.subtract.outer(self.basis.centers, x)
        features *= features
        features *= self._negative_widths[:, None]
        np.maximum(features, _EXPONENT_FLOOR, out=features)
        np.exp(features, out=features)
        total = features.sum(axis=0)
        features *= x / total
        far = total < _FAR_TOTAL
        if np.any(far):
            features[:, far] = self.basis.features(x[far]).T
        return features

    def forcing(self, x: np.ndarray | float) -> np.ndarray:
        """Forcing term f(x), Eq. (3): shape ``x.shape + (n_dofs,)``."""
        x = np.asarray(x, dtype=float)
        flat = (self.weights_ @ self._features(x.reshape(-1))).T
        return flat.reshape(x.shape + (self.n_dofs,))

    def _forcing_at(self, x: float) -> np.ndarray:
        """f(x) for one phase value, shape (n_dofs,): the closed-loop path of ``forcing``."""
        kernels = self.basis.centers - x
        kernels *= kernels
        kernels *= self._negative_widths
        np.exp(kernels, out=kernels)
        total = np.add.reduce(kernels)
        if total < _FAR_TOTAL:
            return self.forcing(x)
        return (self.weights_ @ kernels) * (x / total)

    # ------------------------------------------------------------------ closed loop
    def reset(self, y0: np.ndarray | float | None = None,
              yd0: np.ndarray | float | None = None) -> None:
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
        """Exact ZOH matrices (Ad, Bd) of the [y, z] system for this dt, tau and gains."""
        key = (dt, self._tau, self.alpha_z, self.beta_z)
        cached = self._discretisations.get(key)
        if cached is None:
            cached = zoh_matrices(self.alpha_z, self.beta_z, self._tau, dt)
            if len(self._discretisations) > 64:
                self._discretisations.clear()
            self._discretisations[key] = cached
        return cached

    def _prepare_step(self, dt: float) -> None:
        """Validate ``dt`` and cache the step map of this (dt, tau, alpha_z, beta_z, alpha_x).

        The map takes the columns ``[y, z, u_z, C_v]`` (u_z = alpha_z beta_z g + f + C_a, all
        held over the step) to the rows ``[y, z, yd, ydd]`` after the step, so one small matrix
        product does the whole update.
        """
        dt = require_positive("dt", dt)
        tau = self._tau
        step_map = zoh_step_map(*self._discretisation(dt), self.alpha_z, self.beta_z, tau)
        decay = math.exp(-self.alpha_x * dt / tau)
        self._step_constants = (decay, math.sqrt(decay), step_map)
        self._step_key = (dt, tau, self.alpha_z, self.beta_z, self.alpha_x)

    def _coupling_vector(self, name: str, value: object) -> np.ndarray:
        """A coupling as a float array of shape () or (n_dofs,); finiteness is checked later."""
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{name} must be numeric, got {value!r}") from error
        if array.ndim != 0 and array.shape != (self.n_dofs,):
            raise ValueError(
                f"{name} must have shape ({self.n_dofs},) or be a scalar, got shape {array.shape}"
            )
        return array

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

        Raises:
            ValueError: for a bad ``dt`` or a mis-shaped or non-finite coupling, before the
                state changes.
        """
        tau = self._tau
        if (dt.__class__ is not float and dt.__class__ is not np.float64) or self._step_key != (
            dt, tau, self.alpha_z, self.beta_z, self.alpha_x
        ):
            self._prepare_step(dt)
        decay, half_decay, step_map = self._step_constants
        c_a = None if acceleration_coupling is None else self._coupling_vector(
            "acceleration_coupling", acceleration_coupling
        )
        inputs = np.empty((4, self.n_dofs))
        if velocity_coupling is None:
            c_v = None
            inputs[3] = 0.0
        else:
            c_v = self._coupling_vector("velocity_coupling", velocity_coupling)
            inputs[3] = c_v
        inputs[0] = self.y
        inputs[1] = self.z
        u_z = inputs[2]
        np.multiply(self.goal, self.alpha_z * self.beta_z, out=u_z)
        u_z += self._forcing_at(self.x * half_decay)
        if c_a is not None:
            u_z += c_a
        y, z, yd, ydd = step_map @ inputs
        # A non-finite coupling reaches z through a non-zero entry of the map; nothing has been
        # changed yet when this raises.
        if not math.isfinite(np.add.reduce(z)):
            for name, value in (("velocity_coupling", c_v), ("acceleration_coupling", c_a)):
                if value is not None and not np.all(np.isfinite(value)):
                    raise ValueError(f"{name} must be finite, got {value!r}")
        self.y, self.z = y, z
        self.x *= decay
        self.t += dt
        return y.copy(), yd, ydd

    def advance(self, dt: float, y: list[float], z: list[float], x: float,
                velocity_coupling: list[float], acceleration_coupling: list[float],
                goal: list[float] | None = None
                ) -> tuple[list[float], list[float], float, list[float]]:
        """``step`` from a given state on plain floats, the DMP's own state untouched: the
        controller's sample (``coupled_dmp.station.loop.fused_controller``), where numpy's
        per-call cost on 3-vectors is most of the work.

        Args:
            dt: step (s), > 0.
            y, z, x: the state (``y``, ``tau * ydot``, the phase) before the step.
            velocity_coupling, acceleration_coupling: C_v, C_a (one float per DOF), held over
                the step.
            goal: the goal (one float per DOF); the DMP's ``goal`` when omitted.

        Returns:
            ``(y, z, x, yd)`` after the step, as ``step`` leaves them (to round-off: the same
            products, summed in order).

        Raises:
            ValueError: for a bad ``dt`` or a non-finite coupling (``step``'s checks).
        """
        tau = self._tau
        if (dt.__class__ is not float and dt.__class__ is not np.float64) or self._step_key != (
            dt, tau, self.alpha_z, self.beta_z, self.alpha_x
        ):
            self._prepare_step(dt)
        decay, half_decay, step_map = self._step_constants
        rows = self._step_rows
        if rows is None or rows[0] is not step_map:
            rows = (step_map, step_map.tolist())
            self._step_rows = rows
        m_y, m_z, m_yd, _ = rows[1]
        gain = self.alpha_z * self.beta_z
        forcing = self._forcing_at(x * half_decay).tolist()
        goal = self.goal.tolist() if goal is None else goal
        u_z = [g * gain + f + c for g, f, c in zip(goal, forcing, acceleration_coupling)]
        columns = list(zip(y, z, u_z, velocity_coupling))
        y_next = [m_y[0] * a + m_y[1] * b + m_y[2] * c + m_y[3] * d for a, b, c, d in columns]
        z_next = [m_z[0] * a + m_z[1] * b + m_z[2] * c + m_z[3] * d for a, b, c, d in columns]
        yd = [m_yd[0] * a + m_yd[1] * b + m_yd[2] * c + m_yd[3] * d for a, b, c, d in columns]
        if not math.isfinite(sum(z_next) + sum(y_next)):
            for name, value in (("velocity_coupling", velocity_coupling),
                                ("acceleration_coupling", acceleration_coupling)):
                if not all(math.isfinite(v) for v in value):
                    raise ValueError(f"{name} must be finite, got {value!r}")
        return y_next, z_next, x * decay, yd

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
        c_v = self._coupling_series("velocity_coupling", velocity_coupling, n_steps)
        c_a = self._coupling_series("acceleration_coupling", acceleration_coupling, n_steps)
        decay = np.exp(-self.alpha_x * dt / tau)
        k = np.arange(n_steps)
        x_mid = decay ** (k + 0.5)
        f = self.forcing(x_mid)
        u_z = self.alpha_z * self.beta_z * self.goal + f + c_a
        y, z = zoh_response(*self._discretisation(dt), self.y0, np.zeros(n), c_v, u_z)
        t = dt * (k + 1)
        x = decay ** (k + 1)
        yd = (z + c_v) / tau
        ydd = (self.alpha_z * (self.beta_z * (self.goal - y) - z) + f + c_a) / tau**2
        return Rollout(t=t, x=x, y=y, yd=yd, ydd=ydd)

    def _coupling_series(self, name: str, value: object, n_steps: int) -> np.ndarray:
        """A coupling for ``rollout``: (n_steps, n_dofs), zero when omitted, finite."""
        shape = (n_steps, self.n_dofs)
        if value is None:
            return np.zeros(shape)
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{name} must be numeric, got {value!r}") from error
        try:
            array = np.broadcast_to(array, shape)
        except ValueError as error:
            raise ValueError(
                f"{name} must broadcast to shape {shape} (n_steps, n_dofs), got shape "
                f"{array.shape}"
            ) from error
        return as_finite_array(name, array, shape)


def rest_phases(t: np.ndarray, rest_fraction: float, alpha_x: float) -> np.ndarray:
    """The phases of the samples after a demonstration at times ``t`` (s), at its mean sample
    period, for ``rest_fraction`` of its duration: ``exp(-alpha_x t / tau)`` past ``t[-1]``."""
    duration = float(t[-1] - t[0])
    period = duration / (t.size - 1)
    count = max(1, int(round(rest_fraction * duration / period)))
    return np.exp(-alpha_x * (duration + period * np.arange(1, count + 1)) / duration)


def _least_squares(features: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Weights w (n_dofs, N) minimising |features^T w^T - targets| for features (N, n).

    The normal equations by Cholesky when well conditioned, else ``lstsq`` on the design.
    """
    gram = features @ features.T
    factor, info = lapack.dpotrf(gram)
    if info == 0:
        reciprocal_condition, info = lapack.dpocon(factor, np.abs(gram).sum(axis=0).max())
        if info == 0 and reciprocal_condition > _MIN_RECIPROCAL_CONDITION:
            # (targets^T features^T)^T, not features @ targets: the same numbers, but OpenBLAS
            # runs this orientation of the long, thin product many times faster when loaded.
            weights, info = lapack.dpotrs(factor, (targets.T @ features.T).T)
            if info == 0:
                return weights.T
    weights, *_ = np.linalg.lstsq(features.T, targets, rcond=None)
    return weights.T


def zoh_step_map(a_d: np.ndarray, b_d: np.ndarray, alpha_z: float, beta_z: float, tau: float
                 ) -> np.ndarray:
    """The 4x4 map of one exact ZOH step (matrices of :func:`zoh_matrices`) from the columns
    ``[y, z, u_z, C_v]`` (u_z = alpha_z beta_z g + f + C_a, all held over the step) to the rows
    ``[y, z, yd, ydd]`` after the step: one small matrix product does the whole update."""
    (a00, a01), (a10, a11) = a_d
    (b00, b01), (b10, b11) = b_d
    y_row = np.array([a00, a01, b01, b00])
    z_row = np.array([a10, a11, b11, b10])
    yd_row = (z_row + [0.0, 0.0, 0.0, 1.0]) / tau
    ydd_row = (np.array([0.0, 0.0, 1.0, 0.0]) - alpha_z * beta_z * y_row - alpha_z * z_row
               ) / tau**2
    return np.array([y_row, z_row, yd_row, ydd_row])


def zoh_response(a_d: np.ndarray, b_d: np.ndarray, y0: np.ndarray, z0: np.ndarray,
                 c_v: np.ndarray, u_z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The states ``(y, z)`` (n_steps, n_dofs) after each step of the exact ZOH system
    ``s_{k+1} = Ad s_k + Bd [C_v,k, u_z,k]`` from ``(y0, z0)``, for the matrices of
    :func:`zoh_matrices` and inputs ``c_v``, ``u_z`` of shape (n_steps, n_dofs) held over step k.

    Vectorised: each state obeys ``s_{k+2} - tr(Ad) s_{k+1} + det(Ad) s_k = drive_k`` and is run
    as an IIR filter, so the samples are those of ``n_steps`` single steps to round-off.
    """
    trace = a_d[0, 0] + a_d[1, 1]
    determinant = a_d[0, 0] * a_d[1, 1] - a_d[0, 1] * a_d[1, 0]
    denominator = np.array([1.0, -trace, determinant])
    # Input-to-state drive of step k, and the state after one step.
    v_y = b_d[0, 0] * c_v + b_d[0, 1] * u_z
    v_z = b_d[1, 0] * c_v + b_d[1, 1] * u_z
    y_first = a_d[0, 0] * y0 + a_d[0, 1] * z0 + v_y[0]
    z_first = a_d[1, 0] * y0 + a_d[1, 1] * z0 + v_z[0]

    def second_order(first: np.ndarray, zeroth: np.ndarray, drive: np.ndarray) -> np.ndarray:
        # s_{k+2} - tr s_{k+1} + det s_k = drive_k, run as an IIR filter from (s_0, s_1).
        initial = np.stack([-denominator[1] * first - denominator[2] * zeroth,
                            -denominator[2] * first])
        rest, _ = lfilter([1.0], denominator, drive, axis=0, zi=initial)
        return np.vstack([zeroth[None], first[None], rest])

    # (zI - Ad) eliminates the other state: numerators from adj(zI - Ad).
    drive_y = v_y[1:] - a_d[1, 1] * v_y[:-1] + a_d[0, 1] * v_z[:-1]
    drive_z = v_z[1:] - a_d[0, 0] * v_z[:-1] + a_d[1, 0] * v_y[:-1]
    y = second_order(y_first, y0, drive_y)[1:]
    z = second_order(z_first, z0, drive_z)[1:]
    return y, z


def zoh_matrices(alpha_z: float, beta_z: float, tau: float, dt: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold matrices ``(Ad, Bd)`` (2x2 each) of the DMP's linear part over a
    step of ``dt`` s: ``[y, z]`` with ``tau y' = z``, ``tau z' = -alpha_z (beta_z y + z)``, and
    inputs ``[u_y, u_z]`` added to ``tau y'`` and ``tau z'``, held over the step."""
    system = np.array([[0.0, 1.0], [-alpha_z * beta_z, -alpha_z]]) / tau
    augmented = np.zeros((4, 4))
    augmented[:2, :2] = system
    augmented[:2, 2:] = np.eye(2) / tau
    exponential = expm(augmented * dt)
    return exponential[:2, :2], exponential[:2, 2:]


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


def minimum_jerk_via(
    y0: np.ndarray | float, via: np.ndarray | float, via_time: float,
    goal: np.ndarray | float, duration: float, t: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk path from ``y0`` to ``via`` in ``via_time`` s, at rest there, then on to
    ``goal`` by ``duration`` s, sampled at times ``t`` (s); ``0 < via_time < duration``.

    Returns ``(y, yd, ydd)`` of shape (len(t), n_dofs), as :func:`minimum_jerk`.
    """
    duration = require_positive("duration", duration)
    via_time = require_positive("via_time", via_time)
    if via_time >= duration:
        raise ValueError(f"via_time must lie in (0, duration = {duration}) s, got {via_time}")
    via = np.atleast_1d(np.asarray(via, dtype=float))
    t = np.asarray(t, dtype=float)
    # Each segment is held at its ends outside its own span, so the sum minus the via point is
    # the first segment until via_time and the second one after it.
    first = minimum_jerk(y0, via, via_time, t)
    second = minimum_jerk(via, goal, duration - via_time, t - via_time)
    return first[0] + second[0] - via, first[1] + second[1], first[2] + second[2]
