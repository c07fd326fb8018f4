"""Orientation DMPs on unit quaternions (Ude, Nemec, Petric, Morimoto, ICRA 2014), and the pose
DMP that shares one phase between a position DMP and an orientation DMP.

For a unit quaternion ``q`` (w, x, y, z; Hamilton product, world-frame angular velocity ``omega``
with ``q' = 1/2 omega * q``), goal ``g`` and ``eta = tau omega`` (rad)::

    tau eta' = alpha_z (beta_z 2 log(g * conj(q)) - eta) + f(x) + C_a
    tau q'   = 1/2 (eta + C_v) * q
    tau x'   = -alpha_x x

``2 log(g * conj(q))`` is the rotation vector (rad, world frame) that turns ``q`` into ``g``;
``C_v`` (rad) couples at the angular-velocity level and ``C_a`` at the acceleration level, as
the position terms do (Eqs. 9, 11-13). Integration: over a step, ``f`` is taken at the phase of
the middle of the step and the log term at its start, so ``eta`` follows its linear dynamics
exactly; ``q`` advances by the exponential map of the step's mean ``eta + C_v`` and stays a unit
quaternion (no renormalised Euler step).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from coupled_dmp.controllers.basis import PhaseBasis
from coupled_dmp.controllers.dmp import DMP, minimum_jerk, rest_phases
from coupled_dmp.controllers.validation import (
    as_finite_array,
    as_sample_times,
    require_int_at_least,
    require_non_negative,
    require_positive,
    require_same_duration,
)

#: Below this rotation (rad) the log and exp maps use their series, not a division by ~0.
_SMALL_ANGLE = 1e-12


def as_unit_quaternion(name: str, value: object) -> np.ndarray:
    """``value`` as a float array (..., 4) of unit quaternions (w, x, y, z); ``ValueError``
    naming ``name`` and the offending value when one is not finite or not of unit norm."""
    array = np.asarray(value, dtype=float)
    if array.shape[-1:] != (4,):
        raise ValueError(f"{name} must have a last axis of 4 (w, x, y, z), got shape "
                         f"{array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {np.array2string(array, threshold=8)}")
    norms = np.linalg.norm(array, axis=-1)
    if not np.allclose(norms, 1.0, atol=1e-6):
        worst = float(norms.flat[int(np.argmax(np.abs(norms - 1.0)))])
        raise ValueError(f"{name} must be unit quaternions (w, x, y, z), got one of norm {worst}")
    return array / norms[..., None]


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions (w, x, y, z), broadcast over leading axes."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def quaternion_conjugate(q: np.ndarray) -> np.ndarray:
    """``conj(q)``: the inverse of a unit quaternion (w, x, y, z)."""
    return np.asarray(q, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def quaternion_log(q: np.ndarray) -> np.ndarray:
    """``log(q)`` of unit quaternions, shape (..., 3): half the rotation vector (rad), taken on
    the short way round (``q`` and ``-q`` give the same result)."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0.0, -q, q)
    vector = q[..., 1:]
    sine = np.linalg.norm(vector, axis=-1, keepdims=True)
    angle = np.arctan2(sine, q[..., :1])
    scale = np.where(sine > _SMALL_ANGLE, angle / np.maximum(sine, _SMALL_ANGLE), 1.0)
    return vector * scale


def quaternion_exp(r: np.ndarray) -> np.ndarray:
    """``exp(r)`` of 3-vectors ``r`` (rad), shape (..., 4): the unit quaternion of the rotation
    by ``2 |r|`` about ``r``."""
    r = np.asarray(r, dtype=float)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    scale = np.where(angle > _SMALL_ANGLE, np.sin(angle) / np.maximum(angle, _SMALL_ANGLE), 1.0)
    return np.concatenate([np.cos(angle), r * scale], axis=-1)


def rotation_vector_between(q: np.ndarray, g: np.ndarray) -> np.ndarray:
    """``2 log(g * conj(q))``: the rotation vector (rad, world frame) that turns ``q`` into
    ``g``."""
    return 2.0 * quaternion_log(quaternion_multiply(g, quaternion_conjugate(q)))


def mean_quaternion(quaternions: Sequence[np.ndarray]) -> np.ndarray:
    """The normalised sum of unit quaternions (w, x, y, z; each of shape (..., 4), averaged
    element by element over the sequence), each signed to the first's hemisphere."""
    first = np.asarray(quaternions[0], dtype=float)
    total = np.zeros_like(first)
    for q in quaternions:
        q = np.asarray(q, dtype=float)
        total = total + np.where(np.sum(q * first, axis=-1, keepdims=True) < 0.0, -q, q)
    return total / np.linalg.norm(total, axis=-1, keepdims=True)


def minimum_jerk_orientation(q0: np.ndarray, goal: np.ndarray, duration: float,
                             t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The minimum-jerk rotation from ``q0`` to ``goal`` about one fixed axis in ``duration`` s,
    sampled at ``t`` (s): ``(q (n, 4), omega (n, 3) rad/s, omega' (n, 3) rad/s^2)``, world
    frame, held at the ends outside [0, duration]."""
    q0 = as_unit_quaternion("q0", q0)
    goal = as_unit_quaternion("goal", goal)
    rotation = rotation_vector_between(q0, goal)
    s, sd, sdd = minimum_jerk(0.0, 1.0, duration, np.asarray(t, dtype=float))
    q = quaternion_multiply(quaternion_exp(0.5 * s * rotation), q0)
    return q, sd * rotation, sdd * rotation


class OrientationDMP:
    """One orientation DMP (see the module docstring), learned from a demonstration.

    Args:
        n_kernels: kernels N of the forcing term (>= 2).
        alpha_z, beta_z: the spring-damper gains (alpha_z / 4 = beta_z is critical damping).
        alpha_x: the phase decay.

    Attributes:
        weights_: (3, N) weights of ``f`` (rad), zero before ``fit``.
        tau: the temporal scaling (s), the demonstration's duration after ``fit``.
        q0, goal: start and goal (unit quaternions, w x y z).
        q, eta, x, t: the state of the closed loop (``reset``, ``step``).
    """

    def __init__(self, n_kernels: int = 30, alpha_z: float = 48.0, beta_z: float | None = None,
                 alpha_x: float = 2.0):
        self.alpha_z = require_positive("alpha_z", alpha_z)
        self.beta_z = require_positive("beta_z", alpha_z / 4.0 if beta_z is None else beta_z)
        self.basis = PhaseBasis(require_int_at_least("n_kernels", n_kernels, 2),
                                require_positive("alpha_x", alpha_x), multiply_by_phase=True)
        self.alpha_x = self.basis.alpha_x
        self.weights_ = np.zeros((3, self.basis.n_kernels))
        self.tau = 1.0
        self.q0 = np.array([1.0, 0.0, 0.0, 0.0])
        self.goal = self.q0.copy()
        self.reset()

    # ------------------------------------------------------------------ learning
    def fit(self, t: np.ndarray, q: np.ndarray, omega: np.ndarray | None = None,
            omega_dot: np.ndarray | None = None) -> OrientationDMP:
        """Learn the weights from one demonstration by batch least squares over all samples.

        Args:
            t: sample times (s), shape (n,), strictly increasing, n >= 3.
            q: orientations, unit quaternions (w, x, y, z), shape (n, 4).
            omega, omega_dot: angular velocity (rad/s) and acceleration (rad/s^2) in world,
                shape (n, 3); by second-order finite differences of the rotation when omitted.

        Sets ``tau`` to the demonstration's duration, ``q0`` to its first and ``goal`` to its
        last sample. Returns ``self``.
        """
        t = as_sample_times("t", t)
        q = as_unit_quaternion("q", q)
        if q.shape != (t.size, 4):
            raise ValueError(f"q must have shape ({t.size}, 4), got {q.shape}")
        if omega is None:
            # 2 log(q_k+1 conj(q_k)) / dt between samples, then central differences of that.
            relative = rotation_vector_between(q[:-1], q[1:]) / np.diff(t)[:, None]
            midpoints = 0.5 * (t[:-1] + t[1:])
            omega = np.stack([np.interp(t, midpoints, relative[:, axis]) for axis in range(3)],
                             axis=1)
        omega = as_finite_array("omega", omega, (t.size, 3))
        omega_dot = (np.gradient(omega, t, axis=0, edge_order=2) if omega_dot is None
                     else as_finite_array("omega_dot", omega_dot, (t.size, 3)))
        self.tau = float(t[-1] - t[0])
        self.q0, self.goal = q[0].copy(), q[-1].copy()
        x = np.exp(-self.alpha_x * (t - t[0]) / self.tau)
        f_target = (self.tau**2 * omega_dot + self.alpha_z * self.tau * omega
                    - self.alpha_z * self.beta_z * rotation_vector_between(q, self.goal))
        self.weights_ = self.basis.fit(x, f_target)
        self.reset()
        return self

    def fit_several(self, demonstrations: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         np.ndarray]],
                    rest_fraction: float = 0.0) -> OrientationDMP:
        """Learn the weights from several demonstrations at once: one least-squares problem
        over the samples of all of them.

        Args:
            demonstrations: ``(t, q, omega, omega_dot)`` each, as :meth:`fit` takes them (all
                four given), all of one duration (the shared ``tau``).
            rest_fraction: also fit a rest on the goal for this fraction of ``tau`` after the
                end, as ``DMP.fit_several`` does.

        Sets ``tau`` to the duration, ``q0`` and ``goal`` to the normalised mean of the first
        and of the last samples (signs aligned with the first demonstration's). Returns
        ``self``.
        """
        if not demonstrations:
            raise ValueError("fit_several needs at least one demonstration")
        checked = []
        for index, (t, q, omega, omega_dot) in enumerate(demonstrations):
            t = as_sample_times(f"demonstrations[{index}].t", t)
            q = as_unit_quaternion(f"demonstrations[{index}].q", q)
            if q.shape != (t.size, 4):
                raise ValueError(f"demonstrations[{index}].q must have shape ({t.size}, 4), "
                                 f"got {q.shape}")
            checked.append((t, q, as_finite_array(f"demonstrations[{index}].omega", omega,
                                                  (t.size, 3)),
                            as_finite_array(f"demonstrations[{index}].omega_dot", omega_dot,
                                            (t.size, 3))))
        duration = require_same_duration("demonstrations", [item[0] for item in checked])
        self.tau = duration
        self.q0 = mean_quaternion([q[0] for _, q, _, _ in checked])
        self.goal = mean_quaternion([q[-1] for _, q, _, _ in checked])
        phases, targets = [], []
        for t, q, omega, omega_dot in checked:
            phases.append(np.exp(-self.alpha_x * (t - t[0]) / self.tau))
            targets.append(self.tau**2 * omega_dot + self.alpha_z * self.tau * omega
                           - self.alpha_z * self.beta_z * rotation_vector_between(q, self.goal))
        if require_non_negative("rest_fraction", rest_fraction) > 0.0:
            phases.append(rest_phases(checked[0][0], rest_fraction, self.alpha_x))
            targets.append(np.zeros((phases[-1].size, 3)))
        self.weights_ = self.basis.fit(np.concatenate(phases), np.vstack(targets))
        self.reset()
        return self

    def forcing(self, x: np.ndarray | float) -> np.ndarray:
        """``f(x)`` (rad), shape ``x.shape + (3,)``."""
        return self.basis.evaluate(self.weights_, x)

    # ------------------------------------------------------------------ closed loop
    def reset(self, q0: np.ndarray | None = None) -> None:
        """Set the state to the start: ``q = q0`` (the demonstration's by default, a given one
        also becomes ``q0``), ``eta = 0``, ``x = 1``, ``t = 0``."""
        if q0 is not None:
            self.q0 = as_unit_quaternion("q0", q0).copy()
        self.q = self.q0
        self.eta = np.zeros(3)
        self.x = 1.0
        self.t = 0.0

    @property
    def omega(self) -> np.ndarray:
        """The angular velocity of the DMP without coupling, ``eta / tau`` (rad/s, world)."""
        return self.eta / self.tau

    def step(self, dt: float, velocity_coupling: np.ndarray | float | None = None,
             acceleration_coupling: np.ndarray | float | None = None,
             x: float | None = None) -> np.ndarray:
        """Advance the state by ``dt`` (s) with the couplings held over the step; returns ``q``.

        Args:
            dt: the step (s), > 0.
            velocity_coupling: ``C_v`` (rad), scalar or per world axis.
            acceleration_coupling: ``C_a`` (rad), scalar or per world axis.
            x: the phase at the start of the step, when another DMP's phase is shared (the pose
                DMP passes its position DMP's); None: this DMP's own.
        """
        dt = require_positive("dt", dt)
        c_v = _coupling("velocity_coupling", velocity_coupling)
        c_a = _coupling("acceleration_coupling", acceleration_coupling)
        tau = self.tau
        start_phase = self.x if x is None else float(x)
        middle_phase = start_phase * math.exp(-0.5 * self.alpha_x * dt / tau)
        forcing = self.basis.evaluate(self.weights_, middle_phase).tolist()
        self._eta, self._q = orientation_step(self._q, self._eta, self._goal, forcing, c_v, c_a,
                                              dt, tau, self.alpha_z, self.beta_z)
        self.x = start_phase * math.exp(-self.alpha_x * dt / tau)
        self.t += dt
        return np.array(self._q)

    @property
    def q(self) -> np.ndarray:
        """The orientation (w, x, y, z)."""
        return np.array(self._q)

    @q.setter
    def q(self, value: np.ndarray) -> None:
        self._q = [float(v) for v in as_unit_quaternion("q", value)]

    @property
    def eta(self) -> np.ndarray:
        """``eta = tau omega`` (rad), world frame."""
        return np.array(self._eta)

    @eta.setter
    def eta(self, value: np.ndarray) -> None:
        self._eta = [float(v) for v in as_finite_array("eta", value, (3,))]

    @property
    def goal(self) -> np.ndarray:
        """The goal orientation (w, x, y, z)."""
        return np.array(self._goal)

    @goal.setter
    def goal(self, value: np.ndarray) -> None:
        self._goal = [float(v) for v in as_unit_quaternion("goal", value)]

    def rollout(self, dt: float, duration: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The uncoupled motion from the start: times (s) and orientations (n, 4) every ``dt``
        for ``duration`` s (default ``tau``). Leaves the state at the end."""
        duration = self.tau if duration is None else require_positive("duration", duration)
        steps = int(round(duration / require_positive("dt", dt)))
        self.reset()
        q = [self.q]
        for _ in range(steps):
            q.append(self.step(dt))
        return np.arange(steps + 1) * dt, np.array(q)


def _coupling(name: str, value: np.ndarray | float | None) -> list[float]:
    """A coupling as three floats (one per world axis); ``ValueError`` naming a bad one."""
    if value is None:
        return [0.0, 0.0, 0.0]
    if isinstance(value, np.ndarray) and value.shape == (3,):
        values = value.tolist()
    else:
        array = np.asarray(value, dtype=float)
        if array.shape not in ((), (3,)):
            raise ValueError(f"{name} must be a scalar or have shape (3,), got shape "
                             f"{array.shape}")
        values = np.broadcast_to(array, (3,)).tolist()
    if not all(map(math.isfinite, values)):
        raise ValueError(f"{name} must be finite, got {values!r}")
    return values


def orientation_step(q: list[float], eta: list[float], target: list[float],
                     forcing: list[float], c_v: list[float], c_a: list[float], dt: float,
                     tau: float, alpha_z: float, beta_z: float
                     ) -> tuple[list[float], list[float]]:
    """One step of ``dt`` (s) of the orientation transformation system towards ``target`` (a
    discrete DMP's goal, a periodic one's anchor; w, x, y, z), the forcing term and the
    couplings (rad, per world axis) held over it: ``eta`` exactly by its zero-order hold, the
    rotation by its mean over the step. On plain floats (a controller calls it once per sample,
    on 3- and 4-vectors). Returns the new ``eta`` and the new ``q`` (normalised)."""
    qw, qx, qy, qz = q
    to_target = _rotation_between(qw, qx, qy, qz, *target)
    gain = alpha_z * beta_z
    rate = alpha_z * dt / tau
    decay = math.exp(-rate)
    mean_factor = (1.0 - decay) / rate
    step = 0.5 * dt / tau
    new_eta, turn = [], []
    for axis in range(3):
        settled = (gain * to_target[axis] + forcing[axis] + c_a[axis]) / alpha_z
        offset = eta[axis] - settled
        new_eta.append(settled + offset * decay)
        turn.append(step * (settled + offset * mean_factor + c_v[axis]))
    return new_eta, _normalised(_multiply(*_exp(*turn), qw, qx, qy, qz))


def _multiply(aw: float, ax: float, ay: float, az: float, bw: float, bx: float, by: float,
              bz: float) -> tuple[float, float, float, float]:
    """The Hamilton product of two quaternions given as floats."""
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def _exp(rx: float, ry: float, rz: float) -> tuple[float, float, float, float]:
    """``exp(r)`` of one 3-vector of floats (see :func:`quaternion_exp`)."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    scale = math.sin(angle) / angle if angle > _SMALL_ANGLE else 1.0
    return math.cos(angle), rx * scale, ry * scale, rz * scale


def _rotation_between(qw: float, qx: float, qy: float, qz: float, gw: float, gx: float,
                      gy: float, gz: float) -> tuple[float, float, float]:
    """``2 log(g * conj(q))`` of floats (see :func:`rotation_vector_between`)."""
    w, x, y, z = _multiply(gw, gx, gy, gz, qw, -qx, -qy, -qz)
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    sine = math.sqrt(x * x + y * y + z * z)
    scale = 2.0 * math.atan2(sine, w) / sine if sine > _SMALL_ANGLE else 2.0
    return x * scale, y * scale, z * scale


def _normalised(q: tuple[float, float, float, float]) -> list[float]:
    """``q / |q|``: removes the round-off of a product of unit quaternions."""
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return [q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm]


class PoseDMP:
    """A tool pose as one DMP: a 3-DOF position DMP and an orientation DMP on one phase.

    Both are fitted to one demonstration (same ``tau``, same ``alpha_x``); :meth:`step` advances
    the position DMP and then the orientation DMP with the phase the position DMP started the
    step from, so the two stay on one phase. Couplings are 6-vectors ``[position (m), rotation
    (rad)]`` at the velocity and acceleration levels.
    """

    def __init__(self, n_kernels: int = 30, alpha_z: float = 48.0, beta_z: float | None = None,
                 alpha_x: float = 2.0):
        beta_z = alpha_z / 4.0 if beta_z is None else beta_z
        self.position = DMP(3, n_kernels=n_kernels, alpha_z=alpha_z, beta_z=beta_z,
                            alpha_x=alpha_x)
        self.orientation = OrientationDMP(n_kernels, alpha_z, beta_z, alpha_x)
        # The position's velocity after the last step, (z + C_v) / tau (m/s).
        self.velocity = np.zeros(3)

    def fit(self, t: np.ndarray, p: np.ndarray, q: np.ndarray) -> PoseDMP:
        """Learn both from one demonstration: positions ``p`` (n, 3; m) and orientations ``q``
        (n, 4) at times ``t`` (s). Returns ``self``."""
        self.position.fit(t, p)
        self.orientation.fit(t, q)
        return self

    def reset(self) -> None:
        """Both DMPs to their starts at rest, the phase to 1."""
        self.position.reset()
        self.orientation.reset()
        self.velocity = np.zeros(3)

    @property
    def x(self) -> float:
        """The shared phase."""
        return self.position.x

    def step(self, dt: float, velocity_coupling: np.ndarray | None = None,
             acceleration_coupling: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance both by ``dt`` (s); couplings are (6,) ``[m, m, m, rad, rad, rad]``. Returns
        the position (m) and orientation (w, x, y, z)."""
        c_v = np.zeros(6) if velocity_coupling is None else _pose_coupling(
            "velocity_coupling", velocity_coupling)
        c_a = np.zeros(6) if acceleration_coupling is None else _pose_coupling(
            "acceleration_coupling", acceleration_coupling)
        phase = self.position.x
        _, self.velocity, _ = self.position.step(dt, velocity_coupling=c_v[:3],
                                                 acceleration_coupling=c_a[:3])
        q = self.orientation.step(dt, c_v[3:], c_a[3:], x=phase)
        return self.position.y.copy(), q


def _pose_coupling(name: str, value: np.ndarray) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (6,):
        raise ValueError(f"{name} must have shape (6,) [position (m), rotation (rad)], got "
                         f"shape {array.shape}")
    return array
