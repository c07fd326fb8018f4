"""Cooperative DMPs, Eqs. (14)-(21): two DMPs coupled per axis through a virtual spring.

For every coupled axis, with the actual distance d_a = y1 - y2 (m) and the desired one d_d::

    F12 = k (d_d - d_a),  F21 = -F12                        (N, Eqs. 14-15)
    e   = F12 - F_d                                          (N, force error)
    C   = c e + F_c                                          (m, Eq. 22; c F12 if F_c = F_d = 0)
    DMP 1:  tau * y1dot = z1 + lf1 C,   tau * z1dot = ... + c2 d(lf1 C)/dt     (Eqs. 16-18)
    DMP 2:  tau * y2dot = z2 - lf2 C,   tau * z2dot = ... + c2 d(-lf2 C)/dt    (Eqs. 19-21)

that is, "C_i instead of c F12 in Eq. (18) and -C_i instead of c F21 in Eq. (21)". F12 > 0 when
the two are closer than d_d; with c > 0 the coupling then moves DMP 1 up and DMP 2 down, which
restores the distance. The leader-follower factors ``lf`` say who adapts: (1, 1) both, (0, 1)
DMP 1 leads and DMP 2 follows. Both DMPs run in the same frame (the world frame for tool
positions) and share one phase, that of ``dmp_1``.
"""

from __future__ import annotations

import numpy as np

from coupled_dmp.controllers.dmp import DMP
from coupled_dmp.controllers.validation import (
    as_dof_vector,
    as_finite_array,
    require_finite,
    require_non_negative,
    require_positive,
)


class CooperativeDMPs:
    """Two DMPs of equal ``n_dofs``, ``tau`` and ``alpha_x``, coupled by the spring of Eq. (14).

    Args:
        dmp_1, dmp_2: the two DMPs (fitted or with weights set); they are stepped by ``step``.
        stiffness: virtual spring constant k (N/m), >= 0, a scalar or per DOF.
        desired_distance: d_d = desired y1 - y2 (m), a scalar or per DOF.
        c: force gain (m/N), >= 0. The sign is fixed by Eq. (15): c < 0 makes the pair unstable
            (Appendix) and is rejected.
        c2: derivative gain (s), >= 0; 0 leaves out the acceleration-level terms.
        leader_follower: (lf1, lf2), each in [0, 1].
        desired_force: F_d (N), a scalar or per DOF. May be changed between steps through the
            attribute of the same name.
        coupled_axes: boolean mask (n_dofs,); axes set False get zero coupling. All by default.

    After each ``step``: ``force`` (F12 used, N), ``error`` (e, N), ``coupling`` (C, m, zero on
    uncoupled axes), each of shape (n_dofs,), and ``x`` (the shared phase).
    """

    def __init__(
        self,
        dmp_1: DMP,
        dmp_2: DMP,
        stiffness: np.ndarray | float,
        desired_distance: np.ndarray | float,
        c: float = 0.5,
        c2: float = 0.0,
        leader_follower: tuple[float, float] = (1.0, 1.0),
        desired_force: np.ndarray | float = 0.0,
        coupled_axes: np.ndarray | None = None,
    ):
        for name, dmp in (("dmp_1", dmp_1), ("dmp_2", dmp_2)):
            if not isinstance(dmp, DMP):
                raise ValueError(f"{name} must be a DMP, got {type(dmp).__name__}")
        if dmp_1.n_dofs != dmp_2.n_dofs:
            raise ValueError(
                f"dmp_1 and dmp_2 must have equal n_dofs, got {dmp_1.n_dofs} and {dmp_2.n_dofs}"
            )
        self.dmp_1 = dmp_1
        self.dmp_2 = dmp_2
        self.n_dofs = dmp_1.n_dofs
        self._check_shared_phase()
        self.stiffness = as_dof_vector("stiffness", stiffness, self.n_dofs)
        if np.any(self.stiffness < 0.0):
            raise ValueError(f"stiffness must be >= 0 N/m, got {self.stiffness.tolist()!r}")
        self.desired_distance = as_dof_vector("desired_distance", desired_distance, self.n_dofs)
        c = require_finite("c", c)
        if c < 0.0:
            raise ValueError(
                f"c must be >= 0, got {c!r}: Eq. (15) fixes its sign, and with c < 0 the virtual "
                "spring pushes the two DMPs further from the desired distance (unstable, Appendix)"
            )
        self.c = c
        self.c2 = require_non_negative("c2", c2)
        self.leader_follower = _leader_follower(leader_follower)
        self.desired_force = as_dof_vector("desired_force", desired_force, self.n_dofs)
        if coupled_axes is None:
            self.coupled_axes = np.ones(self.n_dofs, dtype=bool)
        else:
            mask = np.asarray(coupled_axes)
            if mask.dtype != bool or mask.shape != (self.n_dofs,):
                raise ValueError(
                    f"coupled_axes must be a boolean array of shape ({self.n_dofs},), got "
                    f"dtype {mask.dtype} and shape {mask.shape}"
                )
            self.coupled_axes = mask.copy()
        self.reset()

    def _check_shared_phase(self) -> None:
        # Equal tau and alpha_x keep the two phases equal step by step: one shared phase.
        for name in ("tau", "alpha_x"):
            first, second = getattr(self.dmp_1, name), getattr(self.dmp_2, name)
            if first != second:
                raise ValueError(
                    f"dmp_1 and dmp_2 must share {name} (one phase), got {first!r} and {second!r}"
                )

    @property
    def x(self) -> float:
        """The shared phase (that of ``dmp_1``)."""
        return self.dmp_1.x

    def reset(self) -> None:
        """Reset both DMPs to their starts and forget the previous couplings."""
        self.dmp_1.reset()
        self.dmp_2.reset()
        zeros = np.zeros(self.n_dofs)
        self.force = zeros.copy()
        self.error = zeros.copy()
        self.coupling = zeros.copy()
        self._previous_velocity_couplings: tuple[np.ndarray, np.ndarray] | None = None

    def virtual_force(self) -> np.ndarray:
        """F12 = k (d_d - (y1 - y2)) (N) at the current state, per DOF, Eq. (14)."""
        return self.stiffness * (self.desired_distance - (self.dmp_1.y - self.dmp_2.y))

    def step(
        self,
        dt: float,
        measured_force: np.ndarray | float | None = None,
        learned_coupling: np.ndarray | float | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance both DMPs by ``dt`` seconds with the coupling of the current state.

        Args:
            dt: step (s), > 0.
            measured_force: F12 (N) per DOF from a real sensor along a carried object, signed
                like the virtual F12 (positive when the object pushes DMP 1 towards +y); replaces
                the virtual spring when given.
            learned_coupling: F_c (m) per DOF, e.g. from the ILC; zero when omitted.

        Returns:
            ``(y1, yd1, y2, yd2)`` after the step (m, m/s), each of shape (n_dofs,).
        """
        dt = require_positive("dt", dt)
        self._check_shared_phase()
        if measured_force is None:
            force = self.virtual_force()
        else:
            force = as_dof_vector("measured_force", measured_force, self.n_dofs)
        learned = (
            0.0
            if learned_coupling is None
            else as_dof_vector("learned_coupling", learned_coupling, self.n_dofs)
        )
        error = force - self.desired_force
        coupling = np.where(self.coupled_axes, self.c * error + learned, 0.0)
        lf1, lf2 = self.leader_follower
        velocity_1 = lf1 * coupling
        velocity_2 = -lf2 * coupling
        if self.c2 > 0.0 and self._previous_velocity_couplings is not None:
            previous_1, previous_2 = self._previous_velocity_couplings
            acceleration_1 = self.c2 * (velocity_1 - previous_1) / dt
            acceleration_2 = self.c2 * (velocity_2 - previous_2) / dt
        else:
            acceleration_1 = acceleration_2 = None
        y1, yd1, _ = self.dmp_1.step(dt, velocity_1, acceleration_1)
        y2, yd2, _ = self.dmp_2.step(dt, velocity_2, acceleration_2)
        self._previous_velocity_couplings = (velocity_1, velocity_2)
        self.force, self.error, self.coupling = force, error, coupling
        return y1, yd1, y2, yd2


def _leader_follower(value: tuple[float, float]) -> tuple[float, float]:
    pair = as_finite_array("leader_follower", value, (2,))
    if np.any((pair < 0.0) | (pair > 1.0)):
        raise ValueError(f"leader_follower values must lie in [0, 1], got {pair.tolist()!r}")
    return float(pair[0]), float(pair[1])
