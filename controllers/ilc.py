"""Current-iteration iterative learning control of the coupling term, Eqs. (22)-(24).

In epoch ``i`` the coupling fed to the DMP at phase ``x`` is (Eq. 22)::

    C_i = c e_i + F_c,i(x),          e_i = F_i - F_d,i            (N; Eq. 24, sign below)

the first term being feedback within the epoch, the second the feed-forward learned from the
previous epochs. Sign: the paper prints ``e = F_d - F``; here ``e = F - F_d`` so that ``c e`` pushes
away from the contact as Eq. (9) does (a positive force pushes the tool back, and ``C`` is added
to ``tau y'``). ``C`` and ``F_c`` are in the unit of the velocity-level coupling, i.e. of ``y``
(m for tool positions); ``c`` is in m/N.

After an epoch ``update`` refits ``F_c`` from that epoch's samples ``(x_k, e_k)``:

- ``update="error"`` (default): Bristow's P-type learning with a time-shifted error,
  ``F_c,i(x_k) = Q (F_c,i-1(x_k) + L c e_i-1(k + d))``, ``d = lead_samples`` (default 1). ``C``
  held over step ``k`` first shows in the error of sample ``k + 1``, hence the shift; on an arm,
  whose joint servo and command path delay the force's answer further, a longer lead (Bristow et
  al.'s time-shift learning function) keeps the update in phase with what caused the error up to
  higher frequencies. This is the variant that converges: the sustained contact force at the end
  of an approach (the DMP's attractor lies beyond the surface) is itself learned away.
- ``update="derivative"``: Eq. (23) taken literally, ``F_c,i = Q (F_c,i-1 + L c de_i-1/dt)``.
  The derivative of a sustained force integrates to zero over the contact, so the steady part of
  the force is never learned, and ``c de/dt`` (m/s) is added to a term in m. Kept for comparison.

Encoding: ``F_c`` is stored as kernel weights over the phase, ``weights_`` (n_dofs, N), on the
same radial basis as ``f(x)`` (``PhaseBasis``, same centres and widths), refitted by ridge least
squares. The fit acts as the low-pass Q-filter and removes sensor noise. The basis is used with
``multiply_by_phase=False``: ``f(x)`` carries a factor ``x`` so that it vanishes at the end of
the motion, but a contact force that persists to the end of the motion (and beyond, while the
phase keeps decaying) must stay representable. Without the factor the normalised kernels form a
partition of unity: a constant is encoded exactly, and the value at the last kernel holds
as ``x -> 0``. With the factor the encoded coupling would fade like ``x`` exactly when the force
is largest.

Q filter (``q_filter_hz > 0``): the update targets ``F_c,i-1(x_k) + L c e_i-1(k+1)`` are first
low-passed over the epoch's samples by a second-order Butterworth filter at ``q_filter_hz`` run
forwards and then backwards (zero phase, unit gain at 0 Hz), then scaled by ``Q`` and fitted.
This is Bristow et al.'s Q filter: it stops the learning at the frequencies where the plant cannot
be trusted (a contact's impact lasts one or two samples), while with ``Q = 1`` nothing learned at
low frequency is forgotten. ``q_filter_hz = 0`` (default) is the paper's scalar ``Q``, the kernel
fit being then the only low-pass.

Noise gain (``noise_gain``, with the sensor's noise given by ``set_noise_std``): a correction
that the sensor's noise alone could have made is not learned in full. Before the update, the
correction ``L c e(k + d)`` and ``NOISE_PROBES`` draws of white noise of the sensor's standard
deviation (through the same ``L c``) go through the update's own Q filter and kernel fit; at each
sample the correction is scaled by the Wiener gain ``max(0, 1 - V / P)``, ``P`` the fitted
correction's power and ``V`` the fitted noise's, both averaged over ``NOISE_WINDOW`` of the
update's resolutions (the Q filter's period ``1 / q_filter_hz`` or the epoch's length over the
kernels, the larger) around the sample. Where the error repeats above the noise the gain is about
1 and the learning is as without it; where the correction is of the noise's size the gain goes to
0, so that a converged memory stops taking in each epoch's noise (the stochastic learning gains of
Saab, IEEE TAC 46(6), 2001, shrink with the measurement noise's covariance in the same spirit).
Without noise (``set_noise_std`` of zeros, the default) the update is exactly as above.

The same memory serves one DMP against the environment (``n_dofs`` DOFs of one DMP) and the
cooperative pair, where one memory learns ``C_i``, passed to DMP 1 as ``l_f1 C_i`` and to DMP 2 as
``-l_f2 C_i``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.signal import butter, filtfilt

from coupled_dmp.controllers.basis import PhaseBasis
from coupled_dmp.controllers.validation import (
    as_dof_vector,
    as_finite_array,
    require_finite,
    require_in_half_open_unit,
    require_increasing,
    require_int_at_least,
    require_non_negative,
    require_one_of,
    require_positive,
)

UPDATES = ("error", "derivative")
#: Draws of white noise that measure the noise's power after the update's filter and fit.
NOISE_PROBES = 8
#: Width of the noise gain's averaging window, in resolutions of the update.
NOISE_WINDOW = 4.0


class ILCMemory:
    """Learned coupling ``F_c(x)`` with the current-iteration ILC law of Eqs. (22)-(24).

    Args:
        n_dofs: number of coupled DOFs (>= 1).
        n_kernels: kernels N of the phase basis (>= 2).
        alpha_x: phase decay constant of the DMP whose phase is used (as in ``DMP``).
        q: Q of Eq. (23), in (0, 1]; Q < 1 forgets a little each epoch (robustness).
        l: learning gain L of Eq. (23), > 0 (unitless).
        c: force gain of Eq. (22), > 0 (m/N).
        update: ``"error"`` (P-type, converges) or ``"derivative"`` (Eq. 23 as printed).
        ridge: Tikhonov term of the refit, relative to the mean diagonal of the Gram matrix, >= 0.
        q_filter_hz: cut-off (Hz) of the zero-phase Q filter of the update, >= 0; 0: none. When
            > 0, ``update`` needs the sample times, and the cut-off must lie below half their
            rate.
        lead_samples: d of ``update="error"``, the error ``d`` samples ahead drives F_c at a
            sample (an integer >= 1; 1: the next sample's). The memory knows no rate: the
            station's scenario gives the lead in seconds (``ilc.lead_s``) and converts it.
        noise_gain: scale each correction by the Wiener gain of the sensor's noise (see the
            module docstring); it needs the sample times and acts once ``set_noise_std`` gave a
            noise.

    Attributes:
        weights_: (n_dofs, N) weights of ``F_c`` (m), zero before the first update.
        history_: list of weights, ``history_[i]`` being the weights used in epoch ``i + 1``
            (``history_[0]`` the initial zeros); ``update`` appends the new weights.
        basis: the ``PhaseBasis`` (``multiply_by_phase=False``).
    """

    def __init__(
        self,
        n_dofs: int,
        n_kernels: int = 30,
        alpha_x: float = 2.0,
        q: float = 0.99,
        l: float = 1.0,  # noqa: E741 - the paper's symbol L
        c: float = 0.5,
        update: str = "error",
        ridge: float = 1e-6,
        q_filter_hz: float = 0.0,
        lead_samples: int = 1,
        noise_gain: bool = False,
    ):
        self.n_dofs = require_int_at_least("n_dofs", n_dofs, 1)
        self.q = require_in_half_open_unit("q", q)
        self.l = require_positive("l", l)
        self.c = require_positive("c", c)
        require_one_of("update", update, UPDATES)
        self.update_rule = update
        self.ridge = require_non_negative("ridge", ridge)
        self.q_filter_hz = require_non_negative("q_filter_hz", q_filter_hz)
        self.lead_samples = require_int_at_least("lead_samples", lead_samples, 1)
        if update != "error" and self.lead_samples != 1:
            raise ValueError(f"lead_samples applies to update='error' only, got lead_samples="
                             f"{lead_samples!r} with update={update!r}")
        if not isinstance(noise_gain, bool):
            raise ValueError(f"noise_gain must be True or False, got {noise_gain!r}")
        self.noise_gain = noise_gain
        self.noise_std_ = np.zeros(self.n_dofs)
        self.basis = PhaseBasis(n_kernels, alpha_x, multiply_by_phase=False)
        self.n_kernels = self.basis.n_kernels
        self.alpha_x = self.basis.alpha_x
        self.weights_ = np.zeros((self.n_dofs, self.n_kernels))
        self.history_: list[np.ndarray] = [self.weights_.copy()]
        self._x: list[float] = []
        self._errors: list[np.ndarray] = []
        self._times: list[float] = []

    # ------------------------------------------------------------------ during an epoch
    @property
    def n_epochs(self) -> int:
        """Number of updates done so far."""
        return len(self.history_) - 1

    def learned(self, x: np.ndarray | float) -> np.ndarray:
        """``F_c`` (m) at phase ``x``: shape (n_dofs,) for a scalar, ``x.shape + (n_dofs,)``."""
        if isinstance(x, float):  # one phase value, once per controller sample: no array checks
            if not (math.isfinite(x) and x >= 0.0):
                raise ValueError(f"x must be finite phase values >= 0, got {x!r}")
            return self.basis.evaluate(self.weights_, x)
        x = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(x)) or np.any(x < 0.0):
            raise ValueError(f"x must be finite phase values >= 0, got {x!r}")
        return self.basis.evaluate(self.weights_, x)

    def coupling(self, error: np.ndarray | float, x: float) -> np.ndarray:
        """Eq. (22): ``C = c e + F_c(x)`` (m), shape (n_dofs,).

        Args:
            error: force error ``e = F - F_d`` (N) per DOF (a scalar is broadcast).
            x: phase at which the coupling is applied (unitless, >= 0).
        """
        error = as_dof_vector("error", error, self.n_dofs)
        x = require_finite("x", x)
        if x < 0.0:
            raise ValueError(f"x must be >= 0, got {x!r}")
        return self.c * error + self.basis.evaluate(self.weights_, x)

    def record(self, x: float, error: np.ndarray | float, t: float | None = None) -> None:
        """Store one sample of this epoch: the phase ``x`` the coupling was applied at and the
        error ``e = F - F_d`` (N) measured there; ``t`` (s) is needed by ``update="derivative"``.
        """
        x = require_finite("x", x)
        error = as_dof_vector("error", error, self.n_dofs)
        if self._x and (t is not None) != bool(self._times):
            raise ValueError(
                f"t must be given for every sample of an epoch or for none, got t={t!r} after "
                f"{len(self._x)} samples {'with' if self._times else 'without'} it"
            )
        if t is not None:
            self._times.append(require_finite("t", t))
        self._x.append(x)
        self._errors.append(error)

    def set_noise_std(self, noise_std: np.ndarray | float) -> None:
        """The standard deviation (N) of the white noise on the recorded errors, per DOF (a
        scalar is broadcast), e.g. measured at a tare; used by the noise gain."""
        std = as_dof_vector("noise_std", noise_std, self.n_dofs)
        if np.any(std < 0.0):
            raise ValueError(f"noise_std must be >= 0, got {std.tolist()!r}")
        self.noise_std_ = std.copy()

    def start_epoch(self) -> None:
        """Start an epoch: forget the samples recorded so far."""
        self._x, self._errors, self._times = [], [], []

    def start_from(self, weights: np.ndarray) -> None:
        """Start learning from ``weights`` (n_dofs x n_kernels, m; e.g. a skill's prediction)
        instead of zeros: they are the weights of the first epoch, ``history_[0]``. Only before
        any update; ``ValueError`` naming the shape or the updates otherwise."""
        start_from(self, weights)

    # ------------------------------------------------------------------ between epochs
    def update(
        self,
        x_samples: np.ndarray | None = None,
        error_samples: np.ndarray | None = None,
        times: np.ndarray | None = None,
    ) -> np.ndarray:
        """End an epoch: refit ``F_c`` from its samples and return the new ``weights_``.

        Args:
            x_samples: phase of each sample, shape (n,), n >= 2, in the order they were taken.
                Omit together with ``error_samples`` to use what ``record`` stored.
            error_samples: ``e = F - F_d`` (N), shape (n, n_dofs) (or (n,) for one DOF).
            times: sample times (s), shape (n,), strictly increasing; required by
                ``update="derivative"`` and by a Q filter (``q_filter_hz > 0``).
        """
        if (x_samples is None) != (error_samples is None):
            raise ValueError(
                "x_samples and error_samples must be given together, got "
                f"x_samples={'None' if x_samples is None else 'array'}, "
                f"error_samples={'None' if error_samples is None else 'array'}"
            )
        if x_samples is None:
            x_samples = np.asarray(self._x, dtype=float)
            error_samples = np.asarray(self._errors, dtype=float).reshape(-1, self.n_dofs)
            if times is None and self._times:
                times = np.asarray(self._times, dtype=float)
        x = as_finite_array("x_samples", x_samples, (None,))
        if x.size < 2:
            raise ValueError(f"x_samples must hold at least 2 samples, got {x.size}")
        if np.any(x < 0.0):
            raise ValueError(f"x_samples must be >= 0, got minimum {x.min()!r}")
        errors = np.asarray(error_samples, dtype=float)
        if errors.ndim == 1 and self.n_dofs == 1:
            errors = errors[:, None]
        errors = as_finite_array("error_samples", errors, (x.size, self.n_dofs))
        if times is not None:
            times = as_finite_array("times", times, (x.size,))
            require_increasing("times", times)
        if self.update_rule == "error":
            # e(k + d) drives F_c(k); the last d samples have no such successor and take the
            # epoch's last error.
            lead = min(self.lead_samples, x.size - 1)
            innovation = np.vstack([errors[lead:], np.repeat(errors[-1:], lead, axis=0)])
        else:
            if times is None:
                raise ValueError("times must be given for update='derivative', got None")
            innovation = np.gradient(errors, times, axis=0)
        correction = self.l * self.c * innovation
        if self.noise_gain and np.any(self.noise_std_ > 0.0):
            if times is None:
                raise ValueError("times must be given for the noise gain (noise_gain=True with "
                                 "a noise std set), got None")
            correction = correction * self.noise_gains(x, correction, times)
        targets = self.basis.evaluate(self.weights_, x) + correction
        if self.q_filter_hz > 0.0:
            targets = self._q_filtered(targets, times)
        self.weights_ = self.basis.fit(x, self.q * targets, ridge=self.ridge)
        self.history_.append(self.weights_.copy())
        self.start_epoch()
        return self.weights_.copy()

    def noise_gains(self, x: np.ndarray, correction: np.ndarray, times: np.ndarray
                    ) -> np.ndarray:
        """The noise gain (n, n_dofs), in [0, 1], of ``correction`` (n, n_dofs; m) at the samples
        of phase ``x`` and ``times`` (s): see the module docstring. The noise draws are seeded by
        the update's number, so a resumed run draws the same."""
        n, dofs = correction.shape
        rng = np.random.default_rng([20261224, self.n_epochs])
        scale = np.tile(self.l * self.c * self.noise_std_, NOISE_PROBES)
        probes = rng.standard_normal((n, dofs * NOISE_PROBES)) * scale
        stacked = np.hstack([correction, probes])
        if self.q_filter_hz > 0.0:
            stacked = self._q_filtered(stacked, times)
        fitted = self.basis.evaluate(self.basis.fit(x, stacked, ridge=self.ridge), x)
        signal_power = fitted[:, :dofs] ** 2
        noise_power = (fitted[:, dofs:].reshape(n, NOISE_PROBES, dofs) ** 2).mean(axis=1)
        duration = float(times[-1] - times[0])
        resolution = max(duration / self.n_kernels,
                         1.0 / self.q_filter_hz if self.q_filter_hz > 0.0 else 0.0)
        width = max(1, round(NOISE_WINDOW * resolution * (n - 1) / duration))
        signal_power = uniform_filter1d(signal_power, width, axis=0, mode="nearest")
        noise_power = uniform_filter1d(noise_power, width, axis=0, mode="nearest")
        with np.errstate(divide="ignore", invalid="ignore"):
            gains = np.where(signal_power > noise_power, 1.0 - noise_power / signal_power, 0.0)
        gains[:, self.noise_std_ == 0.0] = 1.0
        return gains

    def _q_filtered(self, targets: np.ndarray, times: np.ndarray | None) -> np.ndarray:
        """``targets`` (n, n_dofs) low-passed at ``q_filter_hz`` forwards and backwards over
        ``times`` (s): zero phase, unit gain at 0 Hz."""
        if times is None:
            raise ValueError(f"times must be given when q_filter_hz > 0 (got q_filter_hz="
                             f"{self.q_filter_hz:g} Hz and times=None)")
        rate_hz = (times.size - 1) / (times[-1] - times[0])
        if self.q_filter_hz >= 0.5 * rate_hz:
            raise ValueError(f"q_filter_hz must be below half the sampling rate, "
                             f"{0.5 * rate_hz:g} Hz, got {self.q_filter_hz:g} Hz")
        numerator, denominator = butter(2, self.q_filter_hz / (0.5 * rate_hz))
        pad = 3 * max(numerator.size, denominator.size)
        if targets.shape[0] <= pad:
            raise ValueError(f"a Q filter needs more than {pad} samples in an epoch, got "
                             f"{targets.shape[0]}")
        return filtfilt(numerator, denominator, targets, axis=0)

    # ------------------------------------------------------------------ persistence
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Everything needed to rebuild the memory, as numpy arrays (for ``np.savez``)."""
        return {
            "n_dofs": np.array(self.n_dofs),
            "n_kernels": np.array(self.n_kernels),
            "alpha_x": np.array(self.alpha_x),
            "q": np.array(self.q),
            "l": np.array(self.l),
            "c": np.array(self.c),
            "update": np.array(self.update_rule),
            "ridge": np.array(self.ridge),
            "q_filter_hz": np.array(self.q_filter_hz),
            "lead_samples": np.array(self.lead_samples),
            "weights": self.weights_.copy(),
            "history": np.stack(self.history_),
        }

    def load_state(self, saved: ILCMemory, n_epochs: int | None = None) -> None:
        """Take over the learned weights and history of ``saved`` (a memory of the same shape),
        keeping its first ``n_epochs`` updates (all when None): the memory is then as it was
        after epoch ``n_epochs``. Raises ``ValueError`` naming the shape or count that does not
        fit."""
        if (saved.n_dofs, saved.n_kernels) != (self.n_dofs, self.n_kernels):
            raise ValueError(f"saved memory has shape {(saved.n_dofs, saved.n_kernels)}, this "
                             f"one {(self.n_dofs, self.n_kernels)} (n_dofs, n_kernels)")
        count = saved.n_epochs if n_epochs is None else n_epochs
        if (isinstance(count, bool) or not isinstance(count, int)
                or not 0 <= count <= saved.n_epochs):
            raise ValueError(f"n_epochs must be an integer in [0, {saved.n_epochs}] (the saved "
                             f"memory's updates), got {n_epochs!r}")
        self.history_ = [entry.copy() for entry in saved.history_[:count + 1]]
        self.weights_ = self.history_[-1].copy()
        self.start_epoch()

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> ILCMemory:
        """Rebuild a memory from ``to_arrays()`` output (or an opened ``.npz``)."""
        require_arrays(arrays, ("n_dofs", "n_kernels", "alpha_x", "q", "l", "c", "update",
                                "ridge", "weights", "history"))
        memory = cls(
            n_dofs=int(np.asarray(arrays["n_dofs"])),
            n_kernels=int(np.asarray(arrays["n_kernels"])),
            alpha_x=float(np.asarray(arrays["alpha_x"])),
            q=float(np.asarray(arrays["q"])),
            l=float(np.asarray(arrays["l"])),
            c=float(np.asarray(arrays["c"])),
            update=str(np.asarray(arrays["update"])),
            ridge=float(np.asarray(arrays["ridge"])),
            # Saved before the Q filter existed: none.
            q_filter_hz=float(np.asarray(arrays["q_filter_hz"])) if "q_filter_hz" in arrays
            else 0.0,
            # Saved before the lead existed: the next sample's error.
            lead_samples=int(np.asarray(arrays["lead_samples"])) if "lead_samples" in arrays
            else 1,
        )
        restore_weights(memory, arrays)
        return memory


def require_arrays(arrays: dict[str, np.ndarray], required: tuple[str, ...]) -> None:
    """``ValueError`` naming the keys of ``required`` that ``arrays`` (a memory's
    ``to_arrays()`` output) lacks."""
    missing = [key for key in required if key not in arrays]
    if missing:
        raise ValueError(f"arrays is missing {missing}, got keys {sorted(arrays)}")


def restore_weights(memory: ILCMemory | Any, arrays: dict[str, np.ndarray]) -> None:
    """The ``weights`` and ``history`` of ``to_arrays()`` output into ``memory``
    (``ILCMemory`` or ``PeriodicILCMemory``), checked against its shape (n_dofs, n_kernels)."""
    shape = (memory.n_dofs, memory.n_kernels)
    memory.weights_ = as_finite_array("weights", arrays["weights"], shape).copy()
    history = as_finite_array("history", arrays["history"], (None,) + shape)
    memory.history_ = [entry.copy() for entry in history]


def start_from(memory: ILCMemory | Any, weights: np.ndarray) -> None:
    """``memory.start_from``: ``weights`` as the first epoch's (``history_[0]``) of a memory
    (``ILCMemory`` or ``PeriodicILCMemory``) that has not been updated yet."""
    shape = (memory.n_dofs, memory.n_kernels)
    weights = as_finite_array("weights", weights, shape)
    if len(memory.history_) != 1:
        raise ValueError(f"start_from needs a memory with no update yet, this one has "
                         f"{len(memory.history_) - 1}")
    memory.weights_ = np.array(weights, dtype=float)
    memory.history_ = [memory.weights_.copy()]
