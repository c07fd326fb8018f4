"""The learned coupling of a periodic DMP, learned period by period: :class:`PeriodicILCMemory`
(the ILC of ``controllers/ilc.py`` indexed by the phase within a period)."""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import butter, freqz

from coupled_dmp.controllers.ilc import require_arrays, restore_weights, start_from
from coupled_dmp.controllers.periodic import (
    TWO_PI,
    VonMisesBasis,
)
from coupled_dmp.controllers.validation import (
    as_dof_vector,
    as_finite_array,
    require_finite,
    require_in_half_open_unit,
    require_increasing,
    require_int_at_least,
    require_non_negative,
    require_positive,
)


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

    Epochs: a run may update the memory several times per epoch (per period, the station's
    ``learn_per_period``) or once (per epoch). :meth:`end_epoch` marks where each epoch ended,
    appending the update count :attr:`n_updates` then to ``epoch_ends_``, so that
    :meth:`load_state` can roll a saved memory back to its state at the end of any epoch
    (``history_[epoch_ends_[k - 1]]`` for epoch ``k``), however many updates each epoch made.

    Attributes: ``weights_`` (n_dofs, N) (m); ``history_`` (the weights after each update,
    ``history_[0]`` the initial zeros, ``history_[i]`` those used from update ``i`` on);
    ``epoch_ends_`` (the updates done by the end of each epoch, non-decreasing, at most
    ``n_updates``); ``basis``.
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
        self.epoch_ends_: list[int] = []
        self.start_period()

    @property
    def n_updates(self) -> int:
        """Updates done so far (periods or epochs learned from)."""
        return len(self.history_) - 1

    @property
    def n_epochs(self) -> int:
        """Epochs ended so far (:meth:`end_epoch` calls)."""
        return len(self.epoch_ends_)

    def end_epoch(self) -> None:
        """End an epoch: forget a partly recorded period and note the updates done by now
        (``epoch_ends_``), the state :meth:`load_state` rolls back to. Call it after the
        epoch's last :meth:`update` (``ILCMemorySystem.end_epoch`` does)."""
        self.start_period()
        self.epoch_ends_.append(self.n_updates)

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

    def start_from(self, weights: np.ndarray) -> None:
        """Start learning from ``weights`` (n_dofs x n_kernels, m; e.g. a skill's prediction)
        instead of zeros (``history_[0]``); only before any update."""
        start_from(self, weights)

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
            "epoch_ends": np.array(self.epoch_ends_, dtype=np.int64),
        }

    def load_state(self, saved: PeriodicILCMemory, n_epochs: int | None = None) -> None:
        """Take over the learned weights, history and epoch ends of ``saved`` (a memory of the
        same shape), keeping its first ``n_epochs`` epochs (all when None, with any updates
        after the last epoch's end): the memory is then as it was at the end of epoch
        ``n_epochs`` (``history_`` cut after update ``epoch_ends_[n_epochs - 1]``, or to the
        initial zeros for 0). Raises ``ValueError`` naming the shape or count that does not fit.
        """
        if (saved.n_dofs, saved.n_kernels) != (self.n_dofs, self.n_kernels):
            raise ValueError(f"saved memory has shape {(saved.n_dofs, saved.n_kernels)}, this "
                             f"one {(self.n_dofs, self.n_kernels)} (n_dofs, n_kernels)")
        if n_epochs is None:
            ends, updates = list(saved.epoch_ends_), saved.n_updates
        else:
            if (isinstance(n_epochs, bool) or not isinstance(n_epochs, int)
                    or not 0 <= n_epochs <= saved.n_epochs):
                raise ValueError(f"n_epochs must be an integer in [0, {saved.n_epochs}] (the "
                                 f"saved memory's epochs), got {n_epochs!r}")
            ends = list(saved.epoch_ends_[:n_epochs])
            updates = ends[-1] if ends else 0
        self.history_ = [entry.copy() for entry in saved.history_[:updates + 1]]
        self.weights_ = self.history_[-1].copy()
        self.epoch_ends_ = ends
        self.start_period()

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> PeriodicILCMemory:
        """Rebuild a memory from ``to_arrays()`` output (or an opened ``.npz``); arrays saved
        before ``epoch_ends`` existed give a memory of no ended epoch. Raises ``ValueError``
        naming the key that is missing or does not fit."""
        require_arrays(arrays, ("n_dofs", "n_kernels", "kernel_width", "q", "l", "c", "ridge",
                                "q_filter_hz", "lead_samples", "weights", "history"))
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
        restore_weights(memory, arrays)
        if not memory.history_:
            raise ValueError("history must hold at least the initial weights, got 0 entries")
        ends = np.asarray(arrays["epoch_ends"]) if "epoch_ends" in arrays else np.zeros(0, int)
        if (ends.ndim != 1 or (ends.size and not np.issubdtype(ends.dtype, np.integer))
                or np.any(ends < 0) or np.any(np.diff(ends) < 0)
                or np.any(ends > memory.n_updates)):
            raise ValueError(f"epoch_ends must be non-decreasing update counts in [0, "
                             f"{memory.n_updates}] (the history's updates), got "
                             f"{ends.tolist()!r}")
        memory.epoch_ends_ = [int(end) for end in ends]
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
