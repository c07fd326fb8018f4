"""Radial basis over the DMP phase, Eqs. (3)-(4), with the kernel layout of Ude et al.

Centres ``c_i = exp(-alpha_x (i - 1) / (N - 1))`` spread the kernels evenly in time over one
``tau``; widths ``h_i = 1 / (c_{i+1} - c_i)^2`` with ``h_N = h_{N-1}``. The same basis encodes
the forcing term ``f(x)`` of a DMP and the learned coupling ``F_c(x)`` of the ILC.
"""

from __future__ import annotations

import numpy as np

from coupled_dmp.controllers.validation import require_int_at_least, require_positive


class PhaseBasis:
    """Normalised Gaussian kernels over the phase ``x`` in (0, 1].

    Args:
        n_kernels: number of kernels N (>= 2).
        alpha_x: phase decay constant of ``tau * xdot = -alpha_x * x`` (1/s when tau = 1 s).
        multiply_by_phase: if True the features are ``psi_i(x) x / sum_k psi_k(x)`` as in Eq. (3),
            so the encoded signal vanishes as x -> 0; if False they are the plain normalised
            kernels, a partition of unity that can hold a constant value to the end.
    """

    def __init__(self, n_kernels: int = 30, alpha_x: float = 2.0, multiply_by_phase: bool = True):
        self.n_kernels = require_int_at_least("n_kernels", n_kernels, 2)
        self.alpha_x = require_positive("alpha_x", alpha_x)
        self.multiply_by_phase = bool(multiply_by_phase)
        index = np.arange(self.n_kernels)
        self.centers = np.exp(-self.alpha_x * index / (self.n_kernels - 1))
        widths = 1.0 / np.diff(self.centers) ** 2
        self.widths = np.append(widths, widths[-1])

    def features(self, x: np.ndarray | float) -> np.ndarray:
        """Feature matrix of shape ``x.shape + (N,)`` for phase values ``x`` (unitless)."""
        x = np.asarray(x, dtype=float)
        psi = np.exp(-self.widths * (x[..., None] - self.centers) ** 2)
        total = psi.sum(axis=-1, keepdims=True)
        # Far outside the centres every kernel underflows; fall back to the nearest kernel.
        empty = total[..., 0] < 1e-300
        if np.any(empty):
            nearest = np.argmin(np.abs(x[empty][..., None] - self.centers), axis=-1)
            psi[empty] = 0.0
            psi[empty, nearest] = 1.0
            total[empty] = 1.0
        features = psi / total
        if self.multiply_by_phase:
            features = features * x[..., None]
        return features

    def evaluate(self, weights: np.ndarray, x: np.ndarray | float) -> np.ndarray:
        """Encoded signal at phase ``x``: shape ``x.shape + (n_dofs,)`` for weights (n_dofs, N)."""
        if isinstance(x, float):
            return self._evaluate_at(np.asarray(weights, dtype=float), x)
        return self.features(x) @ np.asarray(weights, dtype=float).T

    def _evaluate_at(self, weights: np.ndarray, x: float) -> np.ndarray:
        """``evaluate`` for one phase value, shape (n_dofs,): the closed-loop path (a controller
        calls it once per sample). The same operations as ``features``, so the same numbers
        bit for bit, without the broadcasting and the checks a batch needs."""
        offsets = x - self.centers
        psi = np.exp(-self.widths * (offsets * offsets))
        total = psi.sum()
        if total < 1e-300:
            return self.features(x) @ weights.T
        features = psi / total
        if self.multiply_by_phase:
            features *= x
        return features @ weights.T

    def fit(self, x: np.ndarray, targets: np.ndarray, ridge: float = 0.0) -> np.ndarray:
        """Least-squares weights (n_dofs, N) so that ``evaluate(w, x)`` matches ``targets``.

        Args:
            x: phase samples, shape (n_samples,).
            targets: values to encode, shape (n_samples, n_dofs).
            ridge: Tikhonov regularisation relative to the mean diagonal of A^T A; keeps kernels
                that no sample excites at zero instead of at an arbitrary value.
        """
        design = self.features(np.asarray(x, dtype=float))
        targets = np.asarray(targets, dtype=float)
        # Weights in C order, as they are when loaded back from a file: a resumed run then sums
        # in the same order, bit for bit.
        if ridge > 0.0:
            gram = design.T @ design
            gram[np.diag_indices_from(gram)] += ridge * np.trace(gram) / self.n_kernels
            return np.ascontiguousarray(np.linalg.solve(gram, design.T @ targets).T)
        weights, *_ = np.linalg.lstsq(design, targets, rcond=None)
        return np.ascontiguousarray(weights.T)
