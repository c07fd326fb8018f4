"""The frequency of a periodic demonstration: :func:`estimate_frequency`, a spectral estimate
refined by least squares (the method and its measured accuracy: its docstring and
``controllers/periodic.py``'s module docstring)."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.signal.windows import hann

from coupled_dmp.controllers.validation import (
    as_finite_array,
    as_sample_times,
    require_int_at_least,
)

TWO_PI = 2.0 * math.pi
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
