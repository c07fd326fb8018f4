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

Frequency of a demonstration, :func:`estimate_frequency`: a spectral estimate. A zero-padded,
Hann-windowed FFT of the detrended signal (resampled onto a uniform grid) gives the strongest
peak, refined by parabolic interpolation of the log power; that estimate is then refined by
least squares on the original (possibly uneven) samples: the frequency minimising the residual
of a harmonic series (a trend plus ``max_harmonics`` harmonics) fitted to all DOFs, which is the
maximum-likelihood frequency for white noise. A sub-harmonic whose series explains clearly more
(a weak fundamental under a strong second or third harmonic) replaces the peak. Measured
accuracy: see ``estimate_frequency``.

The learned coupling per period, :class:`PeriodicILCMemory`: the ILC of ``controllers/ilc.py``
with the memory indexed by the phase within a period (von Mises kernels) and updated at the end
of every period from that period's error, its lead and Q filter taken circularly over the
period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.signal import butter, freqz
from scipy.signal.windows import hann

from coupled_dmp.controllers.dmp import (
    Rollout,
    _least_squares,
    zoh_matrices,
    zoh_response,
    zoh_step_map,
)
from coupled_dmp.controllers.orientation import (
    _coupling,
    _exp,
    _multiply,
    _normalised,
    _pose_coupling,
    _rotation_between,
    as_unit_quaternion,
    quaternion_exp,
    quaternion_multiply,
    rotation_vector_between,
)
from coupled_dmp.controllers.validation import (
    as_dof_vector,
    as_finite_array,
    as_sample_times,
    require_finite,
    require_in_half_open_unit,
    require_increasing,
    require_int_at_least,
    require_non_negative,
    require_positive,
)

TWO_PI = 2.0 * math.pi
#: Kernel exponents are floored here (as in ``dmp``): no kernel value is subnormal.
_EXPONENT_FLOOR = -345.0
#: ``estimate_frequency`` refuses fewer periods than this in the demonstration.
MIN_PERIODS = 1.5
#: ... and a signal whose harmonic series explains less than this fraction of its variance.
MIN_EXPLAINED = 0.5
#: ... and one that, shifted by its period, differs from itself by more than this fraction of
#: twice its variance (0 for a periodic signal, 1 for an uncorrelated one).
MAX_MISMATCH = 0.5
#: A sub-harmonic replaces the spectral peak when its series explains this much more of the
#: (normalised) variance, and clearly more than its extra parameters would from noise.
SUBHARMONIC_GAIN = 0.03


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


# ---------------------------------------------------------------------- frequency
def estimate_frequency(t: np.ndarray, y: np.ndarray, max_harmonics: int = 6) -> float:
    """The fundamental frequency (Hz) of a periodic demonstration.

    A spectral estimate (see the module docstring): the FFT peak of the detrended, resampled,
    Hann-windowed and zero-padded signal, refined by parabolic interpolation, then by least
    squares of a harmonic series (trend + up to ``max_harmonics`` harmonics, fewer where they
    would pass half the median sampling rate) on the original samples, every DOF normalised
    to unit variance and fitted at one frequency. A sub-harmonic (1/2, 1/3 of the peak) whose
    series explains ``SUBHARMONIC_GAIN`` more of the variance is taken instead. DOFs that the
    series explains less than ``MIN_EXPLAINED`` of (at rest, noise only) are then left out and
    the estimate repeated on the others, when there are others.

    Measured accuracy, ``python bench/periodic_frequency.py`` (400 seeded cases: 2 to 5
    periods of 0.2-3 Hz; 1-3 DOFs of 1-4 harmonics of random amplitudes and phases, the first
    DOF's second harmonic 2-3x its fundamental in one case of four of those with harmonics; a
    linear drift; white noise of 5 % of the signal's RMS; 100-400 samples per period, each
    sample time jittered by up to 40 % of the mean sample period): relative error median
    0.0126 %, 95th percentile 0.0517 %, worst 0.1144 %; with 20 % noise (``--noise 0.2``)
    median 0.0507 %, worst 0.4426 %. 13-18 ms per estimate there (on a shared machine).

    Args:
        t: sample times (s), shape (n,), strictly increasing, n >= 8; may be uneven.
        y: samples, shape (n,) or (n, n_dofs).
        max_harmonics: harmonics of the refining series (>= 1).

    Raises:
        ValueError: for bad arrays; a constant (or only linearly drifting) ``y``; a signal that
            holds fewer than ``MIN_PERIODS`` periods of its fundamental (too short, or no
            oscillation at all); one whose harmonic series explains less than
            ``MIN_EXPLAINED`` of its variance, or that does not repeat itself a period later
            (more than ``MAX_MISMATCH``) (not periodic).
    """
    t = as_sample_times("t", t, minimum=8)
    samples = np.asarray(y, dtype=float)
    if samples.ndim == 1:
        samples = samples[:, None]
    samples = as_finite_array("y", samples, (t.size, None))
    max_harmonics = require_int_at_least("max_harmonics", max_harmonics, 1)
    duration = float(t[-1] - t[0])
    scaled_t = (t - 0.5 * (t[0] + t[-1])) / duration
    trend = np.column_stack([np.ones(t.size), scaled_t])
    residual = samples - trend @ np.linalg.lstsq(trend, samples, rcond=None)[0]
    spread = np.sqrt(np.mean(residual**2, axis=0))
    level = float(np.max(np.abs(samples))) if samples.size else 0.0
    if not np.any(spread > 1e-12 * max(level, 1e-300)):
        raise ValueError(f"y must oscillate, got a constant (or linearly drifting) signal of "
                         f"{samples.shape[1]} DOF(s) over {duration:g} s")
    keep = spread > 1e-9 * spread.max()
    normalised = residual[:, keep] / spread[keep]
    median_step = float(np.median(np.diff(t)))

    def search(normalised: np.ndarray) -> tuple[float, float]:
        """The frequency (Hz) of the columns ``normalised`` and its series' residual."""
        # Coarse: the spectral peak, on a uniform grid.
        n_grid = max(t.size, 64)
        grid = np.linspace(t[0], t[-1], n_grid)
        uniform = np.column_stack([np.interp(grid, t, column) for column in normalised.T])
        n_fft = 16 * 2 ** math.ceil(math.log2(n_grid))
        spectrum = np.fft.rfft(uniform * hann(n_grid, sym=False)[:, None], n_fft, axis=0)
        power = np.sum(np.abs(spectrum) ** 2, axis=1)
        frequencies = np.fft.rfftfreq(n_fft, d=duration / (n_grid - 1))
        first = int(np.searchsorted(frequencies, 0.5 / duration))
        peak = first + int(np.argmax(power[first:]))
        coarse = float(frequencies[peak])
        if first < peak < power.size - 1:
            left, middle, right = np.log(np.maximum(power[peak - 1:peak + 2], 1e-300))
            curvature = left - 2.0 * middle + right
            if curvature < 0.0:
                offset = 0.5 * (left - right) / curvature
                coarse += float(np.clip(offset, -0.5, 0.5)) * (frequencies[1] - frequencies[0])

        def harmonics(frequency: float) -> int:
            return max(1, min(max_harmonics, int(0.5 / (frequency * median_step))))

        elapsed = t - t[0]
        # The grid searches run on every stride-th sample (at most ~2000), the final polish on all.
        stride = max(1, t.size // 2000)

        def residual_of(frequency: float, count: int, every: int = 1) -> float:
            # The harmonics by powers of one complex exponential; the residual of the least-squares
            # fit through its normal equations (columns nearly orthogonal: well conditioned).
            times, values = elapsed[::every], normalised[::every]
            rotation = np.exp(1j * TWO_PI * frequency * times)
            design = np.empty((times.size, 2 * count + 2))
            design[:, :2] = trend[::every]
            power = rotation.copy()
            for k in range(count):
                design[:, 2 * k + 2] = power.real
                design[:, 2 * k + 3] = power.imag
                if k + 1 < count:
                    power *= rotation
            gram = design.T @ design
            projection = design.T @ values
            energy = float(np.sum(values**2))
            try:
                solved = np.linalg.solve(gram, projection)
            except np.linalg.LinAlgError:
                return energy * every
            # Scaled to the full sample count, so that strided and full residuals compare.
            return max(energy - float(np.sum(projection * solved)), 0.0) * every

        def refine(centre: float, half_width: float, count: int) -> tuple[float, float]:
            low = max(centre - half_width, 0.25 / duration)
            candidates = np.linspace(low, centre + half_width, 41)
            costs = [residual_of(f, count, stride) for f in candidates]
            best = int(np.argmin(costs))
            step = candidates[1] - candidates[0]
            result = minimize_scalar(
                lambda f: residual_of(f, count), method="bounded",
                bounds=(max(candidates[best] - step, 0.25 / duration), candidates[best] + step),
                options={"xatol": 1e-9 * candidates[best]})
            at_grid = residual_of(float(candidates[best]), count)
            if result.fun < at_grid:
                return float(result.x), float(result.fun)
            return float(candidates[best]), at_grid

        total = float(normalised.size)
        frequency, cost = refine(coarse, 0.5 / duration, harmonics(coarse))
        for _ in range(3):  # a weak fundamental under a strong harmonic (at most 3 halvings)
            best_gain, best_candidate = 0.0, None
            for divisor in (2, 3):
                candidate = frequency / divisor
                if candidate * duration < MIN_PERIODS:
                    continue
                count = min(harmonics(candidate), divisor * harmonics(frequency))
                sub_frequency, sub_cost = refine(candidate, 0.02 * candidate, count)
                extra = 2 * normalised.shape[1] * max(count - harmonics(frequency), 1)
                gain = (cost - sub_cost) / total
                if (gain > SUBHARMONIC_GAIN and cost - sub_cost > 10.0 * extra * cost / t.size
                        and gain > best_gain):
                    best_gain, best_candidate = gain, (sub_frequency, sub_cost)
            if best_candidate is None:
                break
            frequency, cost = best_candidate
        return frequency, cost

    frequency, cost = search(normalised)
    # DOFs that the series does not explain (not moving, noise only) are left out, if others
    # are periodic: they would only dilute the checks below.
    explained_per_dof = 1.0 - _series_residuals(t, trend, normalised, frequency,
                                                max(1, min(max_harmonics, int(
                                                    0.5 / (frequency * median_step))))) / t.size
    periodic = explained_per_dof >= MIN_EXPLAINED
    if np.any(periodic) and not np.all(periodic):
        keep[np.flatnonzero(keep)[~periodic]] = False
        normalised = normalised[:, periodic]
        frequency, cost = search(normalised)
    total = float(normalised.size)
    periods = frequency * duration
    if periods < MIN_PERIODS:
        raise ValueError(
            f"y holds {periods:.3g} periods of its fundamental ({frequency:.4g} Hz) over "
            f"{duration:g} s; at least {MIN_PERIODS:g} are needed (too short, or not "
            f"oscillating)")
    explained = 1.0 - cost / total
    if explained < MIN_EXPLAINED:
        raise ValueError(
            f"y is not periodic: a harmonic series at its best frequency ({frequency:.4g} Hz) "
            f"explains {100 * explained:.3g} % of its variance, at least "
            f"{100 * MIN_EXPLAINED:g} % needed")
    # The harmonic series can also fit one step or one bump (detrended, a step is a sawtooth);
    # a periodic signal repeats itself a period later. Without detrending, per DOF.
    period = 1.0 / frequency
    overlap = t[t <= t[-1] - period]
    centred = samples[:, keep] - samples[:, keep].mean(axis=0)
    centred /= np.sqrt(np.mean(centred**2, axis=0))
    shifted = np.column_stack([np.interp(overlap + period, t, column) - column[:overlap.size]
                               for column in centred.T])
    mismatch = float(np.mean(shifted**2)) / 2.0
    if mismatch > MAX_MISMATCH:
        raise ValueError(
            f"y is not periodic: shifted by its period ({period:.4g} s at {frequency:.4g} Hz) "
            f"it differs from itself by {100 * mismatch:.3g} % of twice its variance, at most "
            f"{100 * MAX_MISMATCH:g} % allowed")
    return frequency


def _series_residuals(t: np.ndarray, trend: np.ndarray, values: np.ndarray, frequency: float,
                      count: int) -> np.ndarray:
    """Per column of ``values`` (n, d), the residual sum of squares of its least-squares fit by
    ``trend`` plus ``count`` harmonics of ``frequency`` (Hz)."""
    angles = TWO_PI * frequency * (t - t[0])
    columns = [trend]
    for k in range(1, count + 1):
        columns.append(np.column_stack([np.cos(k * angles), np.sin(k * angles)]))
    design = np.hstack(columns)
    fitted = design @ np.linalg.lstsq(design, values, rcond=None)[0]
    return np.sum((values - fitted) ** 2, axis=0)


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
        tau, alpha_z = self.tau, self.alpha_z
        start = self.phase if phase is None else float(phase)
        turn = self._frequency * dt
        forcing = (self._amplitude * self.basis._evaluate_at(self.weights_, start + 0.5 * turn)
                   ).tolist()
        qw, qx, qy, qz = self._q
        to_anchor = _rotation_between(qw, qx, qy, qz, *self._anchor)
        gain = alpha_z * self.beta_z
        rate = alpha_z * dt / tau
        decay = math.exp(-rate)
        mean_factor = (1.0 - decay) / rate
        half = 0.5 * dt / tau
        eta, rotation = [], []
        for axis in range(3):
            settled = (gain * to_anchor[axis] + forcing[axis] + c_a[axis]) / alpha_z
            offset = self._eta[axis] - settled
            eta.append(settled + offset * decay)
            rotation.append(half * (settled + offset * mean_factor + c_v[axis]))
        self._eta = eta
        self._q = _normalised(_multiply(*_exp(*rotation), qw, qx, qy, qz))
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


# ---------------------------------------------------------------------- ILC per period
class PeriodicILCMemory:
    """The learned coupling ``F_c(phi)`` of Eqs. (22)-(24) over the phase within a period.

    In period ``i`` the coupling at phase ``phi`` is ``C_i = c e_i + F_c,i(phi)`` (m), with
    ``e = F - F_d`` (N, signed as in ``ILCMemory``). At the end of every period (or of an
    epoch of several whole periods) :meth:`update` refits ``F_c`` from the samples
    ``(phi_k, e_k)`` of that period, P-type with a lead ``d`` (``lead_samples``)::

        F_c,i+1(phi_k) = Q (F_c,i(phi_k) + L c e_i(k + d))

    the index ``k + d`` taken circularly over the period (the last samples learn from the first
    ones of the same period, which stand for those of the next). ``F_c`` is stored as weights
    on von Mises kernels over the phase (``VonMisesBasis``), refitted by ridge least squares.
    The Q filter (``q_filter_hz > 0``): the update's targets are low-passed by the
    second-order Butterworth filter of ``ILCMemory`` run forwards and backwards, applied
    circularly over the period (its squared magnitude at each harmonic of the samples' FFT), so
    that it is zero-phase and has no start or end transient; it needs the sample times and
    assumes the samples cover whole periods at an even rate.

    Args:
        n_dofs: coupled DOFs (>= 1).
        n_kernels, kernel_width: the von Mises basis (as for ``PeriodicDMP``).
        q: Q, in (0, 1]; l: L, > 0; c: the feedback gain (m/N), > 0.
        ridge: Tikhonov term of the refit (relative), >= 0.
        q_filter_hz: cut-off (Hz) of the zero-phase circular Q filter, >= 0; 0: none.
        lead_samples: d (integer >= 1).

    Attributes: ``weights_`` (n_dofs, N) (m); ``history_`` (the weights used in each period,
    ``history_[0]`` the initial zeros); ``basis``.
    """

    def __init__(self, n_dofs: int, n_kernels: int = 50, kernel_width: float | None = None,
                 q: float = 0.99, l: float = 1.0,  # noqa: E741 - the paper's symbol L
                 c: float = 0.5, ridge: float = 1e-6, q_filter_hz: float = 0.0,
                 lead_samples: int = 1):
        self.n_dofs = require_int_at_least("n_dofs", n_dofs, 1)
        self.basis = VonMisesBasis(n_kernels, kernel_width)
        self.n_kernels = self.basis.n_kernels
        self.q = require_in_half_open_unit("q", q)
        self.l = require_positive("l", l)
        self.c = require_positive("c", c)
        self.ridge = require_non_negative("ridge", ridge)
        self.q_filter_hz = require_non_negative("q_filter_hz", q_filter_hz)
        self.lead_samples = require_int_at_least("lead_samples", lead_samples, 1)
        self.weights_ = np.zeros((self.n_dofs, self.n_kernels))
        self.history_: list[np.ndarray] = [self.weights_.copy()]
        self.start_period()

    @property
    def n_updates(self) -> int:
        """Updates done so far (periods or epochs learned from)."""
        return len(self.history_) - 1

    def learned(self, phi: np.ndarray | float) -> np.ndarray:
        """``F_c`` (m) at phase ``phi`` (rad): (n_dofs,) for a float, else
        ``phi.shape + (n_dofs,)``."""
        if isinstance(phi, float):
            if not math.isfinite(phi):
                raise ValueError(f"phi must be finite, got {phi!r}")
            return self.basis._evaluate_at(self.weights_, phi)
        phi = np.asarray(phi, dtype=float)
        if not np.all(np.isfinite(phi)):
            raise ValueError(f"phi must be finite, got {phi!r}")
        return self.basis.evaluate(self.weights_, phi)

    def coupling(self, error: np.ndarray | float, phi: float) -> np.ndarray:
        """Eq. (22): ``C = c e + F_c(phi)`` (m), (n_dofs,), for the force error ``e = F - F_d``
        (N, per DOF or scalar) at phase ``phi`` (rad)."""
        error = as_dof_vector("error", error, self.n_dofs)
        return self.c * error + self.learned(require_finite("phi", phi))

    def record(self, phi: float, error: np.ndarray | float, t: float | None = None) -> None:
        """Store one sample of this period: the phase (rad) the coupling was applied at, the
        error ``e = F - F_d`` (N) and the time (s; needed by the Q filter)."""
        phi = require_finite("phi", phi)
        error = as_dof_vector("error", error, self.n_dofs)
        if self._phases and (t is not None) != bool(self._times):
            raise ValueError(f"t must be given for every sample of a period or for none, got "
                             f"t={t!r} after {len(self._phases)} samples")
        if t is not None:
            self._times.append(require_finite("t", t))
        self._phases.append(phi)
        self._errors.append(error)

    def start_period(self) -> None:
        """Forget the samples recorded so far."""
        self._phases: list[float] = []
        self._errors: list[np.ndarray] = []
        self._times: list[float] = []

    def update(self, phases: np.ndarray | None = None, errors: np.ndarray | None = None,
               times: np.ndarray | None = None) -> np.ndarray:
        """End a period (or an epoch of whole periods): refit ``F_c`` and return the weights.

        Args:
            phases: phase of each sample (rad), (n,), n >= 2, in the order taken; omit with
                ``errors`` to use what ``record`` stored.
            errors: ``e = F - F_d`` (N), (n, n_dofs) (or (n,) for one DOF).
            times: sample times (s), (n,), strictly increasing; needed by the Q filter.
        """
        if (phases is None) != (errors is None):
            raise ValueError("phases and errors must be given together, got "
                             f"phases={'None' if phases is None else 'array'}, "
                             f"errors={'None' if errors is None else 'array'}")
        if phases is None:
            phases = np.asarray(self._phases, dtype=float)
            errors = np.asarray(self._errors, dtype=float).reshape(-1, self.n_dofs)
            if times is None and self._times:
                times = np.asarray(self._times, dtype=float)
        phi = as_finite_array("phases", phases, (None,))
        if phi.size < 2:
            raise ValueError(f"phases must hold at least 2 samples, got {phi.size}")
        errors = np.asarray(errors, dtype=float)
        if errors.ndim == 1 and self.n_dofs == 1:
            errors = errors[:, None]
        errors = as_finite_array("errors", errors, (phi.size, self.n_dofs))
        if times is not None:
            times = as_finite_array("times", times, (phi.size,))
            require_increasing("times", times)
        innovation = np.roll(errors, -(self.lead_samples % phi.size), axis=0)
        targets = self.basis.evaluate(self.weights_, phi) + self.l * self.c * innovation
        if self.q_filter_hz > 0.0:
            targets = self._q_filtered(targets, times)
        self.weights_ = self.basis.fit(phi, self.q * targets, ridge=self.ridge)
        self.history_.append(self.weights_.copy())
        self.start_period()
        return self.weights_.copy()

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Everything needed to rebuild the memory, as numpy arrays (for ``np.savez``)."""
        return {
            "n_dofs": np.array(self.n_dofs),
            "n_kernels": np.array(self.n_kernels),
            "kernel_width": np.array(self.basis.width),
            "q": np.array(self.q),
            "l": np.array(self.l),
            "c": np.array(self.c),
            "ridge": np.array(self.ridge),
            "q_filter_hz": np.array(self.q_filter_hz),
            "lead_samples": np.array(self.lead_samples),
            "weights": self.weights_.copy(),
            "history": np.stack(self.history_),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> PeriodicILCMemory:
        """Rebuild a memory from ``to_arrays()`` output (or an opened ``.npz``)."""
        required = ("n_dofs", "n_kernels", "kernel_width", "q", "l", "c", "ridge",
                    "q_filter_hz", "lead_samples", "weights", "history")
        missing = [key for key in required if key not in arrays]
        if missing:
            raise ValueError(f"arrays is missing {missing}, got keys {sorted(arrays)}")
        memory = cls(
            n_dofs=int(np.asarray(arrays["n_dofs"])),
            n_kernels=int(np.asarray(arrays["n_kernels"])),
            kernel_width=float(np.asarray(arrays["kernel_width"])),
            q=float(np.asarray(arrays["q"])),
            l=float(np.asarray(arrays["l"])),
            c=float(np.asarray(arrays["c"])),
            ridge=float(np.asarray(arrays["ridge"])),
            q_filter_hz=float(np.asarray(arrays["q_filter_hz"])),
            lead_samples=int(np.asarray(arrays["lead_samples"])),
        )
        shape = (memory.n_dofs, memory.n_kernels)
        memory.weights_ = as_finite_array("weights", arrays["weights"], shape).copy()
        history = as_finite_array("history", arrays["history"], (None,) + shape)
        memory.history_ = [entry.copy() for entry in history]
        return memory

    def _q_filtered(self, targets: np.ndarray, times: np.ndarray | None) -> np.ndarray:
        """The zero-phase Butterworth Q filter, circular over the samples (whole periods)."""
        if times is None:
            raise ValueError(f"times must be given when q_filter_hz > 0 (got q_filter_hz="
                             f"{self.q_filter_hz:g} Hz and times=None)")
        n = targets.shape[0]
        rate_hz = (n - 1) / (times[-1] - times[0])
        if self.q_filter_hz >= 0.5 * rate_hz:
            raise ValueError(f"q_filter_hz must be below half the sampling rate, "
                             f"{0.5 * rate_hz:g} Hz, got {self.q_filter_hz:g} Hz")
        numerator, denominator = butter(2, self.q_filter_hz / (0.5 * rate_hz))
        _, response = freqz(numerator, denominator, worN=TWO_PI * np.fft.rfftfreq(n))
        gain = np.abs(response) ** 2
        return np.fft.irfft(np.fft.rfft(targets, axis=0) * gain[:, None], n, axis=0)
