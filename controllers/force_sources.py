"""What a coupling reads as its force (the force sources) and wants it to be (the desired-force
schedule), for one arm's Cartesian coupling (3 world axes).

Force sources, each giving F (N, world, per axis) on the tool:

- ``MeasuredForce``: the force the environment or a carried object exerts on the tool, as the
  wrist sensor measures it;
- ``MeasuredTorque``: the torque it exerts about the tool's tip, for orientation couplings;
- ``VirtualSpring``: ``F = k (d_d - (p - p_other))``, Eq. (14) seen from this arm;
- ``VirtualSurface``: ``F = k d``, Eq. (10), a virtual elastic surface.

``ForceSchedule`` gives the desired force F_d over time or over the DMP phase.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coupled_dmp.controllers.coupling import FREE_SIDES
from coupled_dmp.controllers.validation import (
    as_dof_vector,
    as_finite_array,
    require_increasing,
    require_one_of,
)

#: Cartesian DOFs of a tool position.
CARTESIAN_DOFS = 3
SCHEDULE_VARIABLES = ("time", "phase")
SCHEDULE_INTERPOLATIONS = ("linear", "previous")


# ---------------------------------------------------------------------- force sources
@dataclass(frozen=True)
class MeasuredForce:
    """F = the force the environment (a surface, or a carried object) exerts on the tool (N).

    Read from the station's ``<arm>.wrench`` output (its world-frame force,
    ``coupled_dmp.controllers.wrench.FORCE_W``). For a rigidly carried object this is the force
    along the object of the paper's Section IV-C; for contact with the environment that of
    Section IV-A.
    """


@dataclass(frozen=True)
class MeasuredTorque:
    """tau = the torque the environment (or a carried object) exerts on the tool about its tip
    (N m, world frame), as the wrist sensor measures it (``coupled_dmp.controllers.wrench.
    TORQUE_W``): the source of an orientation coupling, whose ``C`` is in rad (added to
    ``eta = tau omega`` of an ``OrientationDMP``) and whose gain ``c`` is in rad/(N m).
    """


@dataclass(frozen=True)
class VirtualSpring:
    """F = k (d_d - (p - p_other)) per axis (N), Eq. (14) from this arm's side.

    ``p`` and ``p_other`` are the translations of the ``tool_pose`` and ``other_tool_pose``
    inputs (X_WT, m, world): connect the station's measured tool poses, or the two DMPs' ``pose``
    outputs for the paper's ideal tracking (Appendix: p = y).

    Args:
        stiffness: k (N/m), >= 0, scalar or per axis.
        desired_distance: d_d = desired ``p - p_other`` (m, world), scalar or per axis. The
            other arm uses ``-desired_distance``.
    """

    stiffness: np.ndarray | float
    desired_distance: np.ndarray | float

    def __post_init__(self) -> None:
        stiffness = as_dof_vector("stiffness", self.stiffness, CARTESIAN_DOFS)
        if np.any(stiffness < 0.0):
            raise ValueError(f"stiffness must be >= 0 N/m, got {stiffness.tolist()!r}")
        object.__setattr__(self, "stiffness", stiffness)
        object.__setattr__(
            self,
            "desired_distance",
            as_dof_vector("desired_distance", self.desired_distance, CARTESIAN_DOFS),
        )


@dataclass(frozen=True)
class VirtualSurface:
    """F = k d per axis (N), Eq. (10), of a virtual elastic surface at ``surface`` (m, world).

    Uses ``coupling.virtual_environment_force`` on the ``tool_pose`` translation; see there for
    the sign (``free_side="above"`` gives F >= 0 along +axis).
    """

    surface: np.ndarray | float
    stiffness: np.ndarray | float
    free_side: str = "above"

    def __post_init__(self) -> None:
        require_one_of("free_side", self.free_side, FREE_SIDES)
        stiffness = as_dof_vector("stiffness", self.stiffness, CARTESIAN_DOFS)
        if np.any(stiffness < 0.0):
            raise ValueError(f"stiffness must be >= 0 N/m, got {stiffness.tolist()!r}")
        object.__setattr__(self, "stiffness", stiffness)
        object.__setattr__(
            self, "surface", as_dof_vector("surface", self.surface, CARTESIAN_DOFS)
        )


ForceSource = MeasuredForce | MeasuredTorque | VirtualSpring | VirtualSurface


# ---------------------------------------------------------------------- desired force
@dataclass(frozen=True)
class ForceSchedule:
    """Desired force F_d (N, world, per axis) over time or over the DMP phase.

    Piecewise linear (``interpolation="linear"``) or piecewise constant, each value holding from
    its break on (``"previous"``); held at the first and last value outside the breaks.

    Args:
        breaks: times (s since the epoch start, i.e. context time when the harness starts each
            epoch at t = 0) or phase values, shape (n,), n >= 1, strictly increasing in time, or
            strictly decreasing in phase (the phase falls from 1 to 0).
        values: F_d at the breaks (N), shape (n, 3).
        variable: "time" or "phase" (read from the ``phase`` input port).
        interpolation: "linear" or "previous".

    Example: F_d = 4 N along +z from t = 6 s on: ``ForceSchedule([0, 6], [[0, 0, 0], [0, 0, 4]],
    interpolation="previous")``.
    """

    breaks: np.ndarray
    values: np.ndarray
    variable: str = "time"
    interpolation: str = "linear"
    _ascending_breaks: np.ndarray = field(init=False, repr=False, compare=False)
    _ascending_values: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        require_one_of("variable", self.variable, SCHEDULE_VARIABLES)
        require_one_of("interpolation", self.interpolation, SCHEDULE_INTERPOLATIONS)
        breaks = as_finite_array("breaks", np.atleast_1d(self.breaks), (None,))
        if breaks.size < 1:
            raise ValueError("breaks must hold at least 1 value, got 0")
        values = as_finite_array(
            "values", np.atleast_2d(self.values), (breaks.size, CARTESIAN_DOFS)
        )
        if self.variable == "time":
            require_increasing("breaks", breaks)
            ascending_breaks, ascending_values = breaks, values
        else:
            require_increasing("breaks (reversed, phase falls over time)", breaks[::-1])
            ascending_breaks, ascending_values = breaks[::-1], values[::-1]
        object.__setattr__(self, "breaks", breaks)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "_ascending_breaks", ascending_breaks.copy())
        object.__setattr__(self, "_ascending_values", ascending_values.copy())

    @classmethod
    def constant(cls, value: np.ndarray | float) -> ForceSchedule:
        """A constant F_d (N, world), scalar or per axis."""
        return cls([0.0], [as_dof_vector("value", value, CARTESIAN_DOFS)])

    def __call__(self, s: float) -> np.ndarray:
        """F_d (N), shape (3,), at time ``s`` (s) or phase ``s``, whichever ``variable`` says."""
        breaks, values = self._ascending_breaks, self._ascending_values
        if breaks.size == 1:
            return values[0].copy()
        if self.variable == "time":
            index = int(np.searchsorted(breaks, s, side="right")) - 1
        else:
            # In phase, "from its break on" means for every phase at or below the break.
            index = int(np.searchsorted(breaks, s, side="left"))
        if self.interpolation == "previous":
            return values[min(max(index, 0), breaks.size - 1)].copy()
        return np.array([np.interp(s, breaks, values[:, axis]) for axis in range(CARTESIAN_DOFS)])
