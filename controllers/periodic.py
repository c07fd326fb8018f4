"""Periodic (rhythmic) DMPs coupled like the discrete ones, and learned period by period.

The rhythmic DMP of Ijspeert, Nakanishi, Hoffmann, Pastor and Schaal (Neural Computation 25,
2013), with the transformation system of the discrete DMP (``controllers/dmp.py``) unchanged and
the phase, the kernels and the goal replaced. For every DOF ``j`` of one DMP, sharing one
phase ``phi``::

    tau * zdot = alpha_z * (beta_z * (g - y) - z) + r * f(phi) + C_a
    tau * ydot = z + C_v
    phidot     = Omega,  tau = 1 / Omega                         (phi in rad, wrapped to [0, 2 pi))

    f(phi) = sum_i w_i psi_i(phi) / sum_i psi_i(phi),  psi_i(phi) = exp(h (cos(phi - c_i) - 1))

with ``c_i = 2 pi i / N`` (von Mises kernels, periodic in phi, no factor that fades) and ``g``
the *anchor*: the centre the motion oscillates about (the mean over whole periods after ``fit``),
not a point it reaches. Units: ``y``, ``g`` in the demonstration's unit (m for tool positions),
``Omega`` in rad/s, ``tau`` in s/rad (the discrete DMP's seconds per unit of phase), ``z = tau
ydot`` and ``C_v`` in the unit of y, ``f`` and ``C_a`` in that unit too. The couplings enter
exactly as in the discrete DMP, so ``ForceCoupling``, the virtual spring of Eqs. (14)-(21) and
the ILC act on it unchanged, and the gain check is that of the discrete DMP with tau = 1/Omega
(``stability.check_periodic_gains``).

Amplitude: ``amplitude`` (r, unitless, 1 after ``fit``) scales the forcing term. The
transformation system is linear in ``(y - g, z)`` and the forcing term is its only periodic
input, so the uncoupled limit cycle about the anchor scales exactly by r; the anchor moves the
whole cycle. ``frequency`` may be changed at any time (the cycle is then run faster or slower
along the same path, as tau scales the discrete DMP).

Integration: exactly as ``DMP.step``, the linear part by its zero-order-hold matrices
(``dmp.zoh_matrices``), ``f`` taken at the phase of the middle of the step; ``step`` and the
vectorised ``rollout`` agree to round-off.

Frequency of a demonstration, ``controllers.frequency.estimate_frequency``: a spectral
estimate. A zero-padded, Hann-windowed FFT of the detrended signal (resampled onto a uniform
grid) gives the strongest peak, refined by parabolic interpolation of the log power; that
estimate is then refined by least squares on the original (possibly uneven) samples: the
frequency minimising the residual of a harmonic series (a trend plus ``max_harmonics``
harmonics) fitted to all DOFs, which is the maximum-likelihood frequency for white noise. A
sub-harmonic whose series explains clearly more (a weak fundamental under a strong second or
third harmonic) replaces the peak. Measured accuracy: see ``estimate_frequency``.

Orientations: ``controllers.periodic_pose`` (``PeriodicOrientationDMP``, ``PeriodicPoseDMP``).
The learned coupling per period: ``controllers.periodic_ilc.PeriodicILCMemory``, the ILC of
``controllers/ilc.py`` with the memory indexed by the phase within a period (von Mises kernels)
and updated at the end of every period from that period's error, its lead and Q filter taken
circularly over the period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from coupled_dmp.controllers.dmp import (
    Rollout,
    _least_squares,
    zoh_matrices,
    zoh_response,
    zoh_step_map,
)
from coupled_dmp.controllers.frequency import estimate_frequency
from coupled_dmp.controllers.validation import (
    as_dof_vector,
    as_finite_array,
    as_sample_times,
    require_finite,
    require_int_at_least,
    require_positive,
)

TWO_PI = 2.0 * math.pi
#: Kernel exponents are floored here (as in ``dmp``): no kernel value is subnormal.
_EXPONENT_FLOOR = -345.0


# ---------------------------------------------------------------------- the phase basis
class VonMisesBasis:
    """Normalised von Mises kernels over the phase ``phi`` (rad), periodic in 2 pi.

    ``psi_i(phi) = exp(h (cos(phi - c_i) - 1))``, ``c_i = 2 pi i / N``; the features
    ``psi_i / sum_k psi_k`` are a partition of unity, so a constant is encoded exactly.

    Args:
        n_kernels: N (>= 2).
        width: h (unitless, > 0); default ``2.5 N``: neighbouring kernels then cross at
            ``exp(-h (1 - cos(pi / N)))``, 0.78 of their peak for N = 50.
    """

    def __init__(self, n_kernels: int = 50, width: float | None = None):
        self.n_kernels = require_int_at_least("n_kernels", n_kernels, 2)
        self.width = 2.5 * self.n_kernels if width is None else require_positive(
            "kernel_width", width)
        self.centers = TWO_PI * np.arange(self.n_kernels) / self.n_kernels
        # h cos(phi - c) - h = (h cos c) cos phi + (h sin c) sin phi - h: one cos and one sin
        # of the phase per evaluation, whatever N.
        self._cos = self.width * np.cos(self.centers)
        self._sin = self.width * np.sin(self.centers)
        self._floored = 2.0 * self.width > -_EXPONENT_FLOOR

    def design(self, phi: np.ndarray) -> np.ndarray:
        """Features of phases ``phi`` (rad), shape (n,): shape (N, n), kernels along rows."""
        phi = np.asarray(phi, dtype=float)
        exponent = np.multiply.outer(self._cos, np.cos(phi))
        exponent += np.multiply.outer(self._sin, np.sin(phi))
        exponent -= self.width
        if self._floored:
            np.maximum(exponent, _EXPONENT_FLOOR, out=exponent)
        np.exp(exponent, out=exponent)
        exponent /= exponent.sum(axis=0)
        return exponent

    def features(self, phi: np.ndarray | float) -> np.ndarray:
        """Feature matrix of shape ``phi.shape + (N,)`` for phases ``phi`` (rad)."""
        phi = np.asarray(phi, dtype=float)
        return self.design(phi.reshape(-1)).T.reshape(phi.shape + (self.n_kernels,))

    def evaluate(self, weights: np.ndarray, phi: np.ndarray | float) -> np.ndarray:
        """The encoded signal at ``phi`` (rad): shape ``phi.shape + (n_dofs,)`` for weights
        (n_dofs, N)."""
        if isinstance(phi, float):
            return self._evaluate_at(weights, phi)
        phi = np.asarray(phi, dtype=float)
        flat = (np.asarray(weights, dtype=float) @ self.design(phi.reshape(-1))).T
        return flat.reshape(phi.shape + (flat.shape[-1],))

    def _evaluate_at(self, weights: np.ndarray, phi: float) -> np.ndarray:
        """``evaluate`` at one phase, shape (n_dofs,): the closed-loop path."""
        exponent = self._cos * math.cos(phi)
        exponent += self._sin * math.sin(phi)
        exponent -= self.width
        if self._floored:
            np.maximum(exponent, _EXPONENT_FLOOR, out=exponent)
        np.exp(exponent, out=exponent)
        return (weights @ exponent) / np.add.reduce(exponent)

    def fit(self, phi: np.ndarray, targets: np.ndarray, ridge: float = 0.0) -> np.ndarray:
        """Least-squares weights (n_dofs, N) so that ``evaluate(w, phi)`` matches ``targets``
        (n, n_dofs); ``ridge`` relative to the mean diagonal of the Gram matrix keeps kernels
        that no sample excites at zero."""
        design = self.design(phi)
        targets = np.asarray(targets, dtype=float)
        if ridge > 0.0:
            gram = design @ design.T
            gram[np.diag_indices_from(gram)] += ridge * np.trace(gram) / self.n_kernels
            return np.ascontiguousarray(np.linalg.solve(gram, design @ targets).T)
        return np.ascontiguousarray(_least_squares(design, targets))


def _whole_periods(name: str, t: np.ndarray, frequency_hz: float) -> tuple[int, float]:
    """The number of whole periods in ``t`` (at least one) and the period (s)."""
    period = 1.0 / frequency_hz
    count = int(math.floor((t[-1] - t[0]) / period + 1e-9))
    if count < 1:
        raise ValueError(f"{name} must span at least one period ({period:.6g} s at "
                         f"{frequency_hz:.6g} Hz), got {float(t[-1] - t[0]):.6g} s")
    return count, period


def _whole_period_mean(t: np.ndarray, values: np.ndarray, frequency_hz: float) -> np.ndarray:
    """The time average of ``values`` (n, d) over the whole periods from ``t[0]``, on a uniform
    grid (linear interpolation of uneven samples)."""
    count, period = _whole_periods("t", t, frequency_hz)
    points = max(256 * count, t.size)
    grid = t[0] + count * period * np.arange(points) / points
    return np.array([np.mean(np.interp(grid, t, column)) for column in values.T])


def _demonstration_phases(t: np.ndarray, frequency_hz: float, phase: float = 0.0) -> np.ndarray:
    return np.mod(phase + TWO_PI * frequency_hz * (t - t[0]), TWO_PI)


def _fundamental(t: np.ndarray, values: np.ndarray, frequency_hz: float,
                 harmonics: int = 6) -> np.ndarray:
    """Complex amplitudes (d,) of the fundamental of ``values`` (n, d), time from ``t[0]``,
    fitted with the next harmonics too (so that a part period does not bias it)."""
    angles = TWO_PI * frequency_hz * (t - t[0])
    columns = [np.ones(t.size)]
    for k in range(1, harmonics + 1):
        columns += [np.cos(k * angles), np.sin(k * angles)]
    coefficients = np.linalg.lstsq(np.column_stack(columns), values, rcond=None)[0]
    return coefficients[1] - 1j * coefficients[2]


def _aligned_phases(demonstrations: Sequence[tuple[np.ndarray, np.ndarray]],
                    frequency_hz: float) -> list[float]:
    """The phase (rad) at the first sample of each demonstration ``(t, values)`` that lines its
    fundamental up with the first demonstration's (which starts at phase 0)."""
    reference = _fundamental(*demonstrations[0], frequency_hz)
    phases = [0.0]
    for t, values in demonstrations[1:]:
        amplitude = _fundamental(t, values, frequency_hz)
        # amplitude ~ reference * exp(i phi0): the fundamental runs phi0 ahead at t[0].
        phases.append(float(np.mod(np.angle(np.sum(np.conj(reference) * amplitude)), TWO_PI)))
    return phases


# ---------------------------------------------------------------------- position DMP
class PeriodicDMP:
    """A multi-DOF periodic DMP on one phase (see the module docstring).

    Args:
        n_dofs: number of degrees of freedom (>= 1).
        n_kernels: von Mises kernels N per DOF (>= 2).
        alpha_z: spring-damper gain (1/s with tau = 1 s/rad).
        beta_z: spring gain; ``alpha_z / 4`` (critical damping) when omitted.
        kernel_width: the von Mises h (unitless); ``2.5 N`` when omitted.
        frequency: Omega (rad/s), > 0; ``fit`` sets it from the demonstration.

    Attributes (set by ``fit`` or by hand): ``weights_`` (n_dofs, N); ``anchor`` g, the centre
    of oscillation; ``y0``, ``yd0`` the start state used by ``reset`` and ``rollout`` (the
    demonstration's first sample and velocity after ``fit``); ``amplitude`` r. State:
    ``y``, ``z``, ``phase`` (rad, in [0, 2 pi)), ``periods`` (completed periods since
    ``reset``), ``t`` (s since ``reset``).
    """

    def __init__(self, n_dofs: int, n_kernels: int = 50, alpha_z: float = 48.0,
                 beta_z: float | None = None, kernel_width: float | None = None,
                 frequency: float = TWO_PI):
        self.n_dofs = require_int_at_least("n_dofs", n_dofs, 1)
        self.alpha_z = require_positive("alpha_z", alpha_z)
        self.beta_z = self.alpha_z / 4.0 if beta_z is None else require_positive(
            "beta_z", beta_z)
        self.basis = VonMisesBasis(n_kernels, kernel_width)
        self.n_kernels = self.basis.n_kernels
        self.kernel_width = self.basis.width
        self._frequency = require_positive("frequency", frequency)
        self._amplitude = 1.0
        self.weights_ = np.zeros((self.n_dofs, self.n_kernels))
        self.anchor = np.zeros(self.n_dofs)
        self.y0 = np.zeros(self.n_dofs)
        self.yd0 = np.zeros(self.n_dofs)
        self._step_key: tuple[float, ...] | None = None
        self._step_constants: tuple[float, float, np.ndarray] | None = None
        self.reset()

    # ------------------------------------------------------------------ parameters
    @property
    def frequency(self) -> float:
        """Omega (rad/s); may be changed between and during runs."""
        return self._frequency

    @frequency.setter
    def frequency(self, value: float) -> None:
        self._frequency = require_positive("frequency", value)

    @property
    def frequency_hz(self) -> float:
        """Omega / (2 pi) (Hz)."""
        return self._frequency / TWO_PI

    @property
    def period(self) -> float:
        """2 pi / Omega (s)."""
        return TWO_PI / self._frequency

    @property
    def tau(self) -> float:
        """1 / Omega (s/rad), the tau of the transformation system; setting it sets Omega."""
        return 1.0 / self._frequency

    @tau.setter
    def tau(self, value: float) -> None:
        self._frequency = 1.0 / require_positive("tau", value)

    @property
    def amplitude(self) -> float:
        """r (unitless, > 0): scales the forcing term, hence the cycle about the anchor."""
        return self._amplitude

    @amplitude.setter
    def amplitude(self, value: float) -> None:
        self._amplitude = require_positive("amplitude", value)

    def set_anchor(self, anchor: np.ndarray | float) -> None:
        """Move the centre of oscillation g (may be done during a run)."""
        self.anchor = as_dof_vector("anchor", anchor, self.n_dofs)

    # ------------------------------------------------------------------ learning
    def fit(self, t: np.ndarray, y: np.ndarray, yd: np.ndarray | None = None,
            ydd: np.ndarray | None = None, frequency_hz: float | None = None) -> PeriodicDMP:
        """Learn from one demonstration of one or more periods, by batch least squares.

        Args:
            t: sample times (s), shape (n,), strictly increasing (may be uneven), n >= 8.
            y: positions, shape (n, n_dofs) (or (n,) for one DOF).
            yd, ydd: velocities and accelerations of the same shape; second-order finite
                differences when omitted.
            frequency_hz: the demonstration's frequency (Hz); estimated by
                :func:`estimate_frequency` when omitted.

        Sets ``frequency``, ``anchor`` (the mean over the whole periods), ``y0`` and ``yd0``
        (the first sample), ``amplitude = 1``, and the phase of the first sample to 0.
        Returns ``self``.
        """
        t, y, yd, ydd = self._demonstration("", t, y, yd, ydd)
        return self._fit_samples([(t, y, yd, ydd)], frequency_hz, aligned=False)

    def fit_several(self, demonstrations: Sequence[tuple[np.ndarray, np.ndarray,
                                                         np.ndarray | None,
                                                         np.ndarray | None]],
                    frequency_hz: float | None = None) -> PeriodicDMP:
        """Learn from several demonstrations of one rhythm at once: one least-squares problem
        over all their samples.

        Args:
            demonstrations: ``(t, y, yd, ydd)`` each, as :meth:`fit` takes them (``yd``,
                ``ydd`` may be None); of any durations of at least one period, starting
                anywhere in the cycle: each is put on the phase that lines its fundamental up
                with the first demonstration's.
            frequency_hz: the shared frequency (Hz); when omitted, the mean of the estimates of
                the demonstrations weighted by their durations.

        ``anchor`` is the mean of the demonstrations' whole-period means, ``y0`` / ``yd0`` the
        first demonstration's first sample. Returns ``self``.
        """
        if not demonstrations:
            raise ValueError("fit_several needs at least one demonstration")
        checked = [self._demonstration(f"demonstrations[{index}].", *demonstration)
                   for index, demonstration in enumerate(demonstrations)]
        return self._fit_samples(checked, frequency_hz, aligned=True)

    def _demonstration(self, prefix: str, t: np.ndarray, y: np.ndarray,
                       yd: np.ndarray | None, ydd: np.ndarray | None
                       ) -> tuple[np.ndarray, ...]:
        t = as_sample_times(prefix + "t", t, minimum=8)
        y = self._as_samples(prefix + "y", y, t.size)
        yd = (np.gradient(y, t, axis=0, edge_order=2) if yd is None
              else self._as_samples(prefix + "yd", yd, t.size))
        ydd = (np.gradient(yd, t, axis=0, edge_order=2) if ydd is None
               else self._as_samples(prefix + "ydd", ydd, t.size))
        return t, y, yd, ydd

    def _fit_samples(self, demonstrations: list[tuple[np.ndarray, ...]],
                     frequency_hz: float | None, aligned: bool) -> PeriodicDMP:
        if frequency_hz is None:
            estimates = [estimate_frequency(t, y) for t, y, _, _ in demonstrations]
            durations = [float(t[-1] - t[0]) for t, _, _, _ in demonstrations]
            frequency_hz = float(np.average(estimates, weights=durations))
        else:
            frequency_hz = require_positive("frequency_hz", frequency_hz)
        for index, (t, _, _, _) in enumerate(demonstrations):
            _whole_periods("t" if not aligned else f"demonstrations[{index}].t", t,
                           frequency_hz)
        self._frequency = TWO_PI * frequency_hz
        self._amplitude = 1.0
        tau = self.tau
        self.anchor = np.mean([_whole_period_mean(t, y, frequency_hz)
                               for t, y, _, _ in demonstrations], axis=0)
        starts = (_aligned_phases([(t, y) for t, y, _, _ in demonstrations], frequency_hz)
                  if aligned and len(demonstrations) > 1 else [0.0])
        designs, targets = [], []
        for (t, y, yd, ydd), start in zip(demonstrations, starts):
            designs.append(self.basis.design(_demonstration_phases(t, frequency_hz, start)))
            targets.append(tau**2 * ydd + self.alpha_z * tau * yd
                           - self.alpha_z * self.beta_z * (self.anchor - y))
        self.weights_ = _least_squares(np.hstack(designs), np.vstack(targets))
        self.y0 = demonstrations[0][1][0].copy()
        self.yd0 = demonstrations[0][2][0].copy()
        self.reset()
        return self

    def _as_samples(self, name: str, value: np.ndarray, n: int) -> np.ndarray:
        array = np.asarray(value, dtype=float)
        if array.ndim == 1 and self.n_dofs == 1:
            array = array[:, None]
        return as_finite_array(name, array, (n, self.n_dofs))

    def forcing(self, phi: np.ndarray | float) -> np.ndarray:
        """``r f(phi)`` (unit of y): shape ``phi.shape + (n_dofs,)`` for phases (rad)."""
        if isinstance(phi, float):
            return self._amplitude * self.basis._evaluate_at(self.weights_, phi)
        return self._amplitude * self.basis.evaluate(self.weights_, phi)

    # ------------------------------------------------------------------ closed loop
    def reset(self, y0: np.ndarray | float | None = None, yd0: np.ndarray | float | None = None,
              phase: float = 0.0) -> None:
        """Set the state to the start: ``y = y0``, ``z = tau yd0`` (the stored start unless
        given; given ones become the stored start), ``phase`` (rad), ``periods = 0``,
        ``t = 0``."""
        if y0 is not None:
            self.y0 = as_dof_vector("y0", y0, self.n_dofs)
        if yd0 is not None:
            self.yd0 = as_dof_vector("yd0", yd0, self.n_dofs)
        self.y = self.y0.copy()
        self.z = self.tau * self.yd0
        self.phase = float(np.mod(require_finite("phase", phase), TWO_PI))
        self.periods = 0
        self.t = 0.0

    def _prepare_step(self, dt: float) -> None:
        dt = require_positive("dt", dt)
        tau = self.tau
        step_map = zoh_step_map(*zoh_matrices(self.alpha_z, self.beta_z, tau, dt),
                                self.alpha_z, self.beta_z, tau)
        turn = self._frequency * dt
        self._step_constants = (turn, 0.5 * turn, step_map)
        self._step_key = (dt, self._frequency, self.alpha_z, self.beta_z)

    def _coupling_vector(self, name: str, value: object) -> np.ndarray:
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{name} must be numeric, got {value!r}") from error
        if array.ndim != 0 and array.shape != (self.n_dofs,):
            raise ValueError(
                f"{name} must have shape ({self.n_dofs},) or be a scalar, got shape {array.shape}"
            )
        return array

    def step(self, dt: float, velocity_coupling: np.ndarray | float | None = None,
             acceleration_coupling: np.ndarray | float | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance the state by ``dt`` seconds with the couplings held over the step, exactly
        as ``DMP.step``.

        Args:
            dt: step (s), > 0.
            velocity_coupling: C_v added to ``tau * ydot`` (unit of y), per DOF or scalar.
            acceleration_coupling: C_a added to ``tau * zdot`` (unit of y), per DOF or scalar.

        Returns:
            ``(y, yd, ydd)`` after the step (unit, unit/s, unit/s^2), each (n_dofs,).

        Raises:
            ValueError: for a bad ``dt`` or a mis-shaped or non-finite coupling, before the
                state changes.
        """
        if (dt.__class__ is not float and dt.__class__ is not np.float64) or self._step_key != (
                dt, self._frequency, self.alpha_z, self.beta_z):
            self._prepare_step(dt)
        turn, half_turn, step_map = self._step_constants
        inputs = np.empty((4, self.n_dofs))
        c_a = None if acceleration_coupling is None else self._coupling_vector(
            "acceleration_coupling", acceleration_coupling)
        if velocity_coupling is None:
            c_v = None
            inputs[3] = 0.0
        else:
            c_v = self._coupling_vector("velocity_coupling", velocity_coupling)
            inputs[3] = c_v
        inputs[0] = self.y
        inputs[1] = self.z
        u_z = inputs[2]
        np.multiply(self.anchor, self.alpha_z * self.beta_z, out=u_z)
        u_z += self._amplitude * self.basis._evaluate_at(self.weights_, self.phase + half_turn)
        if c_a is not None:
            u_z += c_a
        y, z, yd, ydd = step_map @ inputs
        if not math.isfinite(np.add.reduce(z)):
            for name, value in (("velocity_coupling", c_v), ("acceleration_coupling", c_a)):
                if value is not None and not np.all(np.isfinite(value)):
                    raise ValueError(f"{name} must be finite, got {value!r}")
        self.y, self.z = y, z
        phase = self.phase + turn
        if phase >= TWO_PI:
            wraps = int(phase // TWO_PI)
            self.periods += wraps
            phase -= wraps * TWO_PI
        self.phase = phase
        self.t += dt
        return y.copy(), yd, ydd

    # ------------------------------------------------------------------ open loop
    def rollout(self, dt: float, duration: float | None = None,
                velocity_coupling: np.ndarray | None = None,
                acceleration_coupling: np.ndarray | None = None) -> Rollout:
        """Vectorised open-loop run from ``(y0, yd0)`` at phase 0 for ``duration`` s (default:
        one period); couplings as for ``DMP.rollout`` ((n_steps, n_dofs), entry k held over
        step k). The samples of ``reset()`` and ``n_steps`` calls of ``step(dt, ...)``, to
        round-off; ``Rollout.x`` holds the phase (rad, wrapped). The state is left alone."""
        dt = require_positive("dt", dt)
        duration = self.period if duration is None else require_positive("duration", duration)
        n_steps = int(round(duration / dt))
        if n_steps < 2:
            raise ValueError(f"duration must span at least 2 steps of dt={dt}, got {duration}")
        tau = self.tau
        c_v = _coupling_series("velocity_coupling", velocity_coupling, n_steps, self.n_dofs)
        c_a = _coupling_series("acceleration_coupling", acceleration_coupling, n_steps,
                               self.n_dofs)
        k = np.arange(n_steps)
        turn = self._frequency * dt
        f = self.forcing(np.mod((k + 0.5) * turn, TWO_PI))
        u_z = self.alpha_z * self.beta_z * self.anchor + f + c_a
        a_d, b_d = zoh_matrices(self.alpha_z, self.beta_z, tau, dt)
        y, z = zoh_response(a_d, b_d, self.y0, tau * self.yd0, c_v, u_z)
        yd = (z + c_v) / tau
        ydd = (self.alpha_z * (self.beta_z * (self.anchor - y) - z) + f + c_a) / tau**2
        return Rollout(t=dt * (k + 1), x=np.mod((k + 1) * turn, TWO_PI), y=y, yd=yd, ydd=ydd)


def _coupling_series(name: str, value: object, n_steps: int, n_dofs: int) -> np.ndarray:
    shape = (n_steps, n_dofs)
    if value is None:
        return np.zeros(shape)
    try:
        array = np.broadcast_to(np.asarray(value, dtype=float), shape)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must broadcast to shape {shape} (n_steps, n_dofs), got "
                         f"{np.shape(value)}") from error
    return as_finite_array(name, array, shape)
