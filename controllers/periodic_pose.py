"""Periodic orientation and pose DMPs: :class:`PeriodicOrientationDMP` (unit quaternions about an
anchor orientation, on the phase of ``controllers.periodic``) and :class:`PeriodicPoseDMP` (a
periodic position DMP and a periodic orientation DMP on one phase), as ``controllers.orientation``
holds the discrete ones."""

from __future__ import annotations

import numpy as np

from coupled_dmp.controllers.frequency import (
    estimate_frequency,
)
from coupled_dmp.controllers.orientation import (
    _coupling,
    _pose_coupling,
    as_unit_quaternion,
    orientation_step,
    quaternion_exp,
    quaternion_multiply,
    rotation_vector_between,
)
from coupled_dmp.controllers.periodic import (
    TWO_PI,
    PeriodicDMP,
    VonMisesBasis,
    _demonstration_phases,
    _whole_period_mean,
    _whole_periods,
)
from coupled_dmp.controllers.validation import (
    as_finite_array,
    as_sample_times,
    require_finite,
    require_positive,
)


# ---------------------------------------------------------------------- orientation
def _karcher_mean(t: np.ndarray, q: np.ndarray, frequency_hz: float) -> np.ndarray:
    """The orientation about which ``q`` (n, 4) oscillates: the rotation vectors from it
    average to zero over the whole periods (a few Gauss-Newton steps from ``q[0]``)."""
    mean = q[0].copy()
    for _ in range(8):
        offset = _whole_period_mean(t, rotation_vector_between(mean, q), frequency_hz)
        mean = quaternion_multiply(quaternion_exp(0.5 * offset), mean)
        mean /= np.linalg.norm(mean)
        if np.linalg.norm(offset) < 1e-13:
            break
    return mean


def angular_velocity(t: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame angular velocity (rad/s) and acceleration (rad/s^2), (n, 3) each, of unit
    quaternions ``q`` (n, 4) at times ``t`` (s), as ``OrientationDMP.fit`` computes them."""
    relative = rotation_vector_between(q[:-1], q[1:]) / np.diff(t)[:, None]
    midpoints = 0.5 * (t[:-1] + t[1:])
    omega = np.stack([np.interp(t, midpoints, relative[:, axis]) for axis in range(3)], axis=1)
    return omega, np.gradient(omega, t, axis=0, edge_order=2)


class PeriodicOrientationDMP:
    """A periodic DMP on unit quaternions about an anchor orientation, the construction of
    ``OrientationDMP`` with the periodic phase (``eta = tau omega``, rad, world frame)::

        tau eta' = alpha_z (beta_z 2 log(g * conj(q)) - eta) + r f(phi) + C_a
        tau q'   = 1/2 (eta + C_v) * q,        phi' = Omega = 1 / tau

    ``g`` is the anchor orientation (about which the rotation vectors average to zero over
    whole periods after ``fit``). Integration as ``OrientationDMP.step``.

    Args:
        n_kernels, alpha_z, beta_z, kernel_width, frequency: as for ``PeriodicDMP``.

    Attributes: ``weights_`` (3, N) (rad); ``anchor``, ``q0`` (w, x, y, z); ``omega0`` (rad/s);
    ``amplitude``; state ``q``, ``eta``, ``phase``, ``periods``, ``t``.
    """

    def __init__(self, n_kernels: int = 50, alpha_z: float = 48.0, beta_z: float | None = None,
                 kernel_width: float | None = None, frequency: float = TWO_PI):
        self.alpha_z = require_positive("alpha_z", alpha_z)
        self.beta_z = require_positive("beta_z", alpha_z / 4.0 if beta_z is None else beta_z)
        self.basis = VonMisesBasis(n_kernels, kernel_width)
        self.frequency = frequency
        self.amplitude = 1.0
        self.weights_ = np.zeros((3, self.basis.n_kernels))
        self.anchor = np.array([1.0, 0.0, 0.0, 0.0])
        self.q0 = self.anchor.copy()
        self.omega0 = np.zeros(3)
        self.reset()

    @property
    def frequency(self) -> float:
        """Omega (rad/s)."""
        return self._frequency

    @frequency.setter
    def frequency(self, value: float) -> None:
        self._frequency = require_positive("frequency", value)

    @property
    def tau(self) -> float:
        """1 / Omega (s/rad)."""
        return 1.0 / self._frequency

    @property
    def amplitude(self) -> float:
        """r (unitless, > 0), the scale of the forcing term."""
        return self._amplitude

    @amplitude.setter
    def amplitude(self, value: float) -> None:
        self._amplitude = require_positive("amplitude", value)

    @property
    def anchor(self) -> np.ndarray:
        """The anchor orientation (w, x, y, z)."""
        return np.array(self._anchor)

    @anchor.setter
    def anchor(self, value: np.ndarray) -> None:
        self._anchor = [float(v) for v in as_unit_quaternion("anchor", value)]

    def fit(self, t: np.ndarray, q: np.ndarray, omega: np.ndarray | None = None,
            omega_dot: np.ndarray | None = None, frequency_hz: float | None = None
            ) -> PeriodicOrientationDMP:
        """Learn from one demonstration of one or more periods.

        Args:
            t: sample times (s), (n,), strictly increasing, n >= 8.
            q: unit quaternions (w, x, y, z), (n, 4).
            omega, omega_dot: world angular velocity (rad/s) and acceleration (rad/s^2),
                (n, 3); by finite differences of the rotation when omitted.
            frequency_hz: the frequency (Hz); estimated from the rotation vectors from
                ``q[0]`` when omitted.

        Sets ``frequency``, ``anchor``, ``q0``, ``omega0`` and phase 0 at the first sample.
        """
        t = as_sample_times("t", t, minimum=8)
        q = as_unit_quaternion("q", q)
        if q.shape != (t.size, 4):
            raise ValueError(f"q must have shape ({t.size}, 4), got {q.shape}")
        if omega is None or omega_dot is None:
            differenced = angular_velocity(t, q)
            omega = differenced[0] if omega is None else omega
            omega_dot = differenced[1] if omega_dot is None else omega_dot
        omega = as_finite_array("omega", omega, (t.size, 3))
        omega_dot = as_finite_array("omega_dot", omega_dot, (t.size, 3))
        if frequency_hz is None:
            try:
                frequency_hz = estimate_frequency(t, rotation_vector_between(q[0], q))
            except ValueError as error:
                raise ValueError(f"the frequency of q (its rotation vectors from q[0] as y): "
                                 f"{error}") from None
        frequency_hz = require_positive("frequency_hz", frequency_hz)
        _whole_periods("t", t, frequency_hz)
        self.frequency = TWO_PI * frequency_hz
        self.amplitude = 1.0
        self.anchor = _karcher_mean(t, q, frequency_hz)
        tau = self.tau
        targets = (tau**2 * omega_dot + self.alpha_z * tau * omega
                   - self.alpha_z * self.beta_z * rotation_vector_between(q, self.anchor))
        self.weights_ = self.basis.fit(_demonstration_phases(t, frequency_hz), targets)
        self.q0, self.omega0 = q[0].copy(), omega[0].copy()
        self.reset()
        return self

    def forcing(self, phi: np.ndarray | float) -> np.ndarray:
        """``r f(phi)`` (rad), shape ``phi.shape + (3,)``."""
        return self._amplitude * self.basis.evaluate(self.weights_, phi)

    def reset(self, q0: np.ndarray | None = None, phase: float = 0.0) -> None:
        """``q = q0`` (the stored start unless given), ``eta = tau omega0``, ``phase``."""
        if q0 is not None:
            self.q0 = as_unit_quaternion("q0", q0).copy()
        self._q = [float(v) for v in self.q0]
        self._eta = [float(v) for v in self.tau * self.omega0]
        self.phase = float(np.mod(require_finite("phase", phase), TWO_PI))
        self.periods = 0
        self.t = 0.0

    @property
    def q(self) -> np.ndarray:
        """The orientation (w, x, y, z)."""
        return np.array(self._q)

    @property
    def eta(self) -> np.ndarray:
        """``eta = tau omega`` (rad), world frame."""
        return np.array(self._eta)

    def step(self, dt: float, velocity_coupling: np.ndarray | float | None = None,
             acceleration_coupling: np.ndarray | float | None = None,
             phase: float | None = None) -> np.ndarray:
        """Advance by ``dt`` (s) with the couplings (rad, scalar or per world axis) held over
        the step; returns ``q``. ``phase``: the phase (rad) at the start of the step when
        another DMP's is shared (the pose DMP passes its position DMP's); None: its own."""
        dt = require_positive("dt", dt)
        c_v = _coupling("velocity_coupling", velocity_coupling)
        c_a = _coupling("acceleration_coupling", acceleration_coupling)
        start = self.phase if phase is None else float(phase)
        turn = self._frequency * dt
        forcing = (self._amplitude * self.basis._evaluate_at(self.weights_, start + 0.5 * turn)
                   ).tolist()
        self._eta, self._q = orientation_step(self._q, self._eta, self._anchor, forcing, c_v,
                                              c_a, dt, self.tau, self.alpha_z, self.beta_z)
        advanced = start + turn
        wraps = int(advanced // TWO_PI)
        self.periods += wraps
        self.phase = advanced - wraps * TWO_PI
        self.t += dt
        return np.array(self._q)

    def rollout(self, dt: float, duration: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The uncoupled motion from the start: times (s) and orientations (n + 1, 4) every
        ``dt`` for ``duration`` s (default one period). Leaves the state at the end."""
        duration = TWO_PI * self.tau if duration is None else require_positive(
            "duration", duration)
        steps = int(round(duration / require_positive("dt", dt)))
        self.reset()
        q = [self.q]
        for _ in range(steps):
            q.append(self.step(dt))
        return np.arange(steps + 1) * dt, np.array(q)


class PeriodicPoseDMP:
    """A tool pose as one periodic DMP: a 3-DOF ``PeriodicDMP`` and a
    ``PeriodicOrientationDMP`` on one phase and one frequency, as ``PoseDMP`` for the discrete
    ones. Couplings are 6-vectors ``[position (m), rotation (rad)]``."""

    def __init__(self, n_kernels: int = 50, alpha_z: float = 48.0, beta_z: float | None = None,
                 kernel_width: float | None = None):
        self.position = PeriodicDMP(3, n_kernels, alpha_z, beta_z, kernel_width)
        self.orientation = PeriodicOrientationDMP(n_kernels, alpha_z, beta_z, kernel_width)
        self.velocity = np.zeros(3)

    def fit(self, t: np.ndarray, p: np.ndarray, q: np.ndarray,
            frequency_hz: float | None = None) -> PeriodicPoseDMP:
        """Learn both from one demonstration: positions ``p`` (n, 3; m), orientations ``q``
        (n, 4) at times ``t`` (s). One frequency (Hz), estimated from the positions and the
        rotation vectors from ``q[0]`` together when omitted."""
        t = as_sample_times("t", t, minimum=8)
        p = as_finite_array("p", p, (t.size, 3))
        q = as_unit_quaternion("q", q)
        if q.shape != (t.size, 4):
            raise ValueError(f"q must have shape ({t.size}, 4), got {q.shape}")
        if frequency_hz is None:
            try:
                frequency_hz = estimate_frequency(
                    t, np.hstack([p, rotation_vector_between(q[0], q)]))
            except ValueError as error:
                raise ValueError(f"the frequency of p and q (p and the rotation vectors of q "
                                 f"from q[0] as y): {error}") from None
        self.position.fit(t, p, frequency_hz=frequency_hz)
        self.orientation.fit(t, q, frequency_hz=frequency_hz)
        self.velocity = self.position.yd0.copy()
        return self

    @property
    def frequency(self) -> float:
        """Omega (rad/s) of both."""
        return self.position.frequency

    @frequency.setter
    def frequency(self, value: float) -> None:
        self.position.frequency = value
        self.orientation.frequency = value

    @property
    def phase(self) -> float:
        """The shared phase (rad)."""
        return self.position.phase

    def reset(self) -> None:
        """Both to their starts, phase 0."""
        self.position.reset()
        self.orientation.reset()
        self.velocity = self.position.yd0.copy()

    def step(self, dt: float, velocity_coupling: np.ndarray | None = None,
             acceleration_coupling: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance both by ``dt`` (s); couplings (6,) ``[m, m, m, rad, rad, rad]``. Returns the
        position (m) and the orientation (w, x, y, z)."""
        c_v = np.zeros(6) if velocity_coupling is None else _pose_coupling(
            "velocity_coupling", velocity_coupling)
        c_a = np.zeros(6) if acceleration_coupling is None else _pose_coupling(
            "acceleration_coupling", acceleration_coupling)
        phase = self.position.phase
        _, self.velocity, _ = self.position.step(dt, c_v[:3], c_a[:3])
        q = self.orientation.step(dt, c_v[3:], c_a[3:], phase=phase)
        self.orientation.phase, self.orientation.periods = (self.position.phase,
                                                            self.position.periods)
        return self.position.y.copy(), q
