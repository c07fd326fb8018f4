"""``CouplingSystem``: the coupling terms (C_v, C_a) of one arm's DMP, from that arm's ports.

One system per arm, with no central controller: an arm that is coupled to the other reads the
other tool's pose (virtual spring) or its own wrist force (measured force along a carried object),
never the other arm's DMP. Per coupled world axis, with ``lf`` this arm's leader-follower factor::

    F    force on this tool along the axis (N), from the configured source:
         MeasuredForce   the environment's (or the carried object's) force on the tool, world frame
         MeasuredTorque  its torque about the tool's tip (N m, world): an orientation coupling,
                         C in rad, c in rad/(N m)
         VirtualSpring   F = k (d_d - (p - p_other)), Eq. (14) seen from this arm (Eq. 15 for the
                         other: its own VirtualSpring with -d_d gives -F)
         VirtualSurface  F = k d, Eq. (10), from ``coupling.virtual_environment_force``
    e    = F - F_d                  force error (N), F_d from a ``ForceSchedule`` over time or phase
    C    = lf (c e + F_c)           Eqs. (18)/(21) with Eq. (22); F_c the ILC's learned coupling (m)
    C_v, C_a from ``ForceCoupling`` at its level: velocity (Eq. 9) C_v = C; velocity_acceleration
         (Eqs. 11-13) C_v = C, C_a = c2 dC/dt (backward difference over one period, zero on the
         first sample of an epoch); acceleration (Eq. 6) C_a = C.
    C_a += obstacle avoidance (``coupling.ObstacleAvoidance``, all three axes) when configured.

The force is signed so that ``c e`` pushes the tool away from the contact (Eq. 9): a force of the
environment on the tool along +z (a table below the tool) with c > 0 moves the DMP up.
Uncoupled axes (``coupled_axes`` False) get zero C and zero error; obstacle avoidance is not masked.

Timing: the outputs are direct feedthrough of the inputs at the sample time ``t_k`` and of the
state ``C_{k-1}``; a periodic discrete update at ``rate_hz`` (the DMP's rate) stores ``C_k``. The
DMP's update at ``t_k`` therefore uses ``C_k`` and ``C_a = c2 (C_k - C_{k-1}) / dt``, exactly the
core's order (``ForceCoupling`` called once per step with this step's force). Only the
velocity_acceleration level uses ``C_{k-1}``; at the other levels nothing is stored, which saves
a Python call per sample.
"""

from __future__ import annotations

import copy
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem, ValueProducer

from coupled_dmp.controllers.coupling import (
    ForceCoupling,
    ObstacleAvoidance,
    virtual_environment_force,
)
from coupled_dmp.controllers.force_sources import (
    CARTESIAN_DOFS,
    ForceSchedule,
    ForceSource,
    MeasuredForce,
    MeasuredTorque,
    VirtualSpring,
    VirtualSurface,
)
from coupled_dmp.controllers.wrench import FORCE_W, TORQUE_W, WRENCH_SIZE


# ---------------------------------------------------------------------- the system
class CouplingSystem(LeafSystem):
    """(C_v, C_a) and the force error e of one arm, from port inputs (see the module docstring).

    Input ports, declared only when the configuration needs them (all then required):

    - ``wrench`` (12): the station's ``<arm>.wrench`` (layout in
      ``coupled_dmp.controllers.wrench``), for ``MeasuredForce`` and ``MeasuredTorque``.
    - ``tool_pose`` (abstract ``RigidTransform`` X_WT, m): this tool, for ``VirtualSpring`` and
      ``VirtualSurface``.
    - ``other_tool_pose`` (abstract ``RigidTransform`` X_WT, m): the other arm's tool, for
      ``VirtualSpring``.
    - ``phase`` (1): the DMP phase x, for a ``ForceSchedule`` over the phase.
    - ``learned_coupling`` (3): F_c (m) from ``ILCMemorySystem``, when ``learned_coupling=True``.
    - ``dmp_position`` (3, m) and ``dmp_velocity`` (3, m/s): the DMP's ``position`` and
      ``velocity`` outputs, when ``obstacle_avoidance`` is given.
    - ``obstacle_distances`` (n, m): per obstacle of the avoidance, the distance its decay is
      taken from (e.g. to the arm's nearest geometry), when ``obstacle_distances=True``.

    Output ports (world frame, per axis):

    - ``velocity_coupling`` (3): C_v (m).
    - ``acceleration_coupling`` (3): C_a (m).
    - ``error`` (3): e = F - F_d (N), zero on uncoupled axes, for the ILC to record (not scaled by
      ``lf``: a leader with lf = 0 still reports its error).

    State: ``previous_coupling`` (3, the last C, m) and ``has_previous`` (1, 0 or 1), written by
    a periodic discrete update at ``rate_hz`` at the velocity_acceleration level (the only one
    whose outputs depend on them; at the others they stay zero and there is no update);
    ``start_epoch(context)`` starts an epoch (zero derivative on its first sample).

    Args:
        force_coupling: the core's ``ForceCoupling`` with n_dofs = 3 (gains c in m/N, c2 in s,
            and the level); copied, the copy's previous coupling is loaded from the context at
            each evaluation.
        rate_hz: controller rate (Hz), equal to the DMP's; the derivative uses dt = 1 / rate_hz.
        force_source: ``MeasuredForce()``, ``MeasuredTorque()``, ``VirtualSpring(...)`` or
            ``VirtualSurface(...)``.
        desired_force: F_d (N, world): a scalar, a (3,) vector or a ``ForceSchedule``.
        coupled_axes: boolean mask (3,) of the world axes that are coupled; all by default.
        leader_follower: lf of this arm, in [0, 1]: 1 adapts, 0 leads (zero force coupling).
        learned_coupling: declare the ``learned_coupling`` input and add F_c (needs c > 0: the
            learned term enters ``ForceCoupling`` as the force F_c / c).
        obstacle_avoidance: the core's ``ObstacleAvoidance`` for an arm that avoids obstacles.
        obstacle_distances: declare the ``obstacle_distances`` input: per obstacle, the distance
            its decay is taken from (``ObstacleAvoidance``'s ``distances`` argument).

    The values are not checked again here: the scenario (``validate_scenario``) and the core
    (``ForceCoupling``, ``ForceSchedule``, the force sources) check them where they are made.
    """

    def __init__(
        self,
        force_coupling: ForceCoupling,
        rate_hz: float,
        force_source: ForceSource,
        desired_force: ForceSchedule | np.ndarray | float = 0.0,
        coupled_axes: np.ndarray | tuple[bool, bool, bool] | None = None,
        leader_follower: float = 1.0,
        learned_coupling: bool = False,
        obstacle_avoidance: ObstacleAvoidance | None = None,
        obstacle_distances: bool = False,
    ):
        super().__init__()
        if not isinstance(force_coupling, ForceCoupling):
            raise ValueError(
                f"force_coupling must be a ForceCoupling, got {type(force_coupling).__name__}"
            )
        if force_coupling.n_dofs != CARTESIAN_DOFS:
            raise ValueError(
                f"force_coupling must have n_dofs={CARTESIAN_DOFS}, got {force_coupling.n_dofs}"
            )
        if not isinstance(force_source,
                          (MeasuredForce, MeasuredTorque, VirtualSpring, VirtualSurface)):
            raise ValueError(
                "force_source must be MeasuredForce, MeasuredTorque, VirtualSpring or "
                f"VirtualSurface, got {type(force_source).__name__}"
            )
        if obstacle_avoidance is not None and not isinstance(
            obstacle_avoidance, ObstacleAvoidance
        ):
            raise ValueError(
                "obstacle_avoidance must be an ObstacleAvoidance or None, got "
                f"{type(obstacle_avoidance).__name__}"
            )
        self._rate_hz = float(rate_hz)
        self._time_step = 1.0 / self._rate_hz
        self._force_source = force_source
        self._desired_force = (
            desired_force
            if isinstance(desired_force, ForceSchedule)
            else ForceSchedule.constant(desired_force)
        )
        self._coupled_axes = _axis_mask(coupled_axes)
        self._leader_follower = float(leader_follower)
        self._learned_coupling = bool(learned_coupling)
        self._obstacle_avoidance = obstacle_avoidance
        self._force_coupling = copy.deepcopy(force_coupling)
        # Floats for ``_calc_terms``: the mask, a constant F_d, the virtual spring's constants.
        self._mask = self._coupled_axes.tolist()
        self._constant_desired = (
            self._desired_force.values[0].tolist()
            if self._desired_force.breaks.size == 1
            else None
        )
        if isinstance(force_source, VirtualSpring):
            self._spring = (
                force_source.stiffness.tolist(),
                force_source.desired_distance.tolist(),
            )
        # Arm the copy: after any call its "has a previous value" flag stays set, so loading the
        # previous coupling from the context (attribute ``coupling``) is all a later call needs.
        self._force_coupling(np.zeros(CARTESIAN_DOFS), self._time_step)

        prerequisites = {self.xd_ticket()}
        self._wrench_port = None
        self._tool_pose_port = None
        self._other_tool_pose_port = None
        self._wrench_part = TORQUE_W if isinstance(force_source, MeasuredTorque) else FORCE_W
        if isinstance(force_source, (MeasuredForce, MeasuredTorque)):
            self._wrench_port = self.DeclareVectorInputPort("wrench", WRENCH_SIZE)
            prerequisites.add(self._wrench_port.ticket())
        else:
            self._tool_pose_port = self.DeclareAbstractInputPort(
                "tool_pose", AbstractValue.Make(RigidTransform())
            )
            prerequisites.add(self._tool_pose_port.ticket())
            if isinstance(force_source, VirtualSpring):
                self._other_tool_pose_port = self.DeclareAbstractInputPort(
                    "other_tool_pose", AbstractValue.Make(RigidTransform())
                )
                prerequisites.add(self._other_tool_pose_port.ticket())
        self._phase_port = None
        if self._desired_force.variable == "phase":
            self._phase_port = self.DeclareVectorInputPort("phase", 1)
            prerequisites.add(self._phase_port.ticket())
        elif self._desired_force.breaks.size > 1:
            prerequisites.add(self.time_ticket())
        self._learned_coupling_port = None
        if self._learned_coupling:
            self._learned_coupling_port = self.DeclareVectorInputPort(
                "learned_coupling", CARTESIAN_DOFS
            )
            prerequisites.add(self._learned_coupling_port.ticket())
        self._dmp_position_port = None
        self._dmp_velocity_port = None
        if obstacle_avoidance is not None:
            self._dmp_position_port = self.DeclareVectorInputPort("dmp_position", CARTESIAN_DOFS)
            self._dmp_velocity_port = self.DeclareVectorInputPort("dmp_velocity", CARTESIAN_DOFS)
            prerequisites.add(self._dmp_position_port.ticket())
            prerequisites.add(self._dmp_velocity_port.ticket())
        self._obstacle_distances_port = None
        if obstacle_distances:
            if obstacle_avoidance is None:
                raise ValueError("obstacle_distances needs an obstacle_avoidance, got None")
            self._obstacle_distances_port = self.DeclareVectorInputPort(
                "obstacle_distances", obstacle_avoidance.obstacles.shape[0])
            prerequisites.add(self._obstacle_distances_port.ticket())

        self._previous_index = self.DeclareDiscreteState(CARTESIAN_DOFS)
        self._has_previous_index = self.DeclareDiscreteState(1)
        # Only C_a = c2 dC/dt needs the previous C; other levels store nothing (no Python call
        # per sample for an update whose result no output reads).
        self._uses_previous = self._force_coupling.level == "velocity_acceleration"
        if self._uses_previous:
            self.DeclarePeriodicDiscreteUpdateEvent(
                period_sec=self._time_step, offset_sec=0.0, update=self._store_coupling
            )

        # One calculation per sample, rows [C_v, C_a, e, C] (lists of floats); the three outputs
        # copy rows of it.
        self._terms = self.DeclareCacheEntry(
            "coupling terms [C_v, C_a, error, C]",
            ValueProducer(
                allocate=lambda: AbstractValue.Make([[0.0] * CARTESIAN_DOFS] * 4),
                calc=self._calc_terms,
            ),
            prerequisites_of_calc=prerequisites,
        )
        terms_ticket = {self._terms.ticket()}
        for row, name in enumerate(("velocity_coupling", "acceleration_coupling", "error")):
            self.DeclareVectorOutputPort(
                name,
                CARTESIAN_DOFS,
                lambda context, output, row=row: output.SetFromVector(
                    self._terms.Eval(context)[row]
                ),
                prerequisites_of_calc=terms_ticket,
            )

    # ------------------------------------------------------------------ properties
    @property
    def rate_hz(self) -> float:
        """Controller rate (Hz)."""
        return self._rate_hz

    @property
    def force_coupling(self) -> ForceCoupling:
        """This system's copy of the core ``ForceCoupling`` (gains and level)."""
        return self._force_coupling

    # ------------------------------------------------------------------ epochs
    def start_epoch(self, context: Context) -> None:
        """Start an epoch in ``context`` (this system's): forget the previous coupling."""
        self.ValidateContext(context)
        state = context.get_mutable_discrete_state()
        state.get_mutable_vector(self._previous_index).SetZero()
        state.get_mutable_vector(self._has_previous_index).SetAtIndex(0, 0.0)

    # ------------------------------------------------------------------ callbacks
    def _force(self, context: Context) -> np.ndarray:
        source = self._force_source
        if isinstance(source, (MeasuredForce, MeasuredTorque)):
            return self._wrench_port.Eval(context)[self._wrench_part]
        position = self._tool_pose_port.Eval(context).translation()
        if isinstance(source, VirtualSpring):
            other = self._other_tool_pose_port.Eval(context).translation()
            return source.stiffness * (source.desired_distance - (position - other))
        return virtual_environment_force(
            position, source.surface, source.stiffness, source.free_side
        )

    def _calc_terms(self, context: Context, value: AbstractValue) -> None:
        previous = None
        if (self._uses_previous
                and context.get_discrete_state(self._has_previous_index).GetAtIndex(0) > 0.0):
            previous = context.get_discrete_state(self._previous_index).value().tolist()
        learned = (self._learned_coupling_port.Eval(context).tolist() if self._learned_coupling
                   else None)
        avoidance = (self._avoidance(context).tolist() if self._obstacle_avoidance is not None
                     else None)
        terms = self.terms(self._force_values(context), self.desired_force_at(
            context.get_time(),
            None if self._phase_port is None else float(self._phase_port.Eval(context)[0])),
            learned, previous, avoidance)
        if terms is None:  # not finite: the core's checks name the culprit
            self._calc_terms_with_core(context, value)
            return
        value.set_value(terms)

    # ------------------------------------------------------------------ the terms on values
    # The per-sample arithmetic on plain values, which ``_calc_terms`` reads from the ports and
    # which a controller that runs the whole sample in one system
    # (``coupled_dmp.station.loop.fused_controller``) calls with its own values.
    @property
    def uses_previous(self) -> bool:
        """Whether the terms depend on the previous sample's C (the velocity_acceleration
        level), which the caller then keeps."""
        return self._uses_previous

    @property
    def desired_force_varies_in_time(self) -> bool:
        """Whether F_d is a schedule over the epoch's time (the terms then depend on it)."""
        return self._desired_force.variable != "phase" and self._constant_desired is None

    @property
    def obstacle_avoidance(self) -> ObstacleAvoidance | None:
        """The obstacle avoidance whose C_a the terms add, or None."""
        return self._obstacle_avoidance

    @property
    def avoids_obstacles(self) -> bool:
        """Whether the terms add an obstacle avoidance's C_a."""
        return self._obstacle_avoidance is not None

    def avoidance_at(self, dmp_position: np.ndarray, dmp_velocity: np.ndarray,
                     distances: np.ndarray | None) -> np.ndarray:
        """The obstacle avoidance's C_a (m, 3) at the DMP's position (m) and velocity (m/s),
        its decay from ``distances`` (m, per obstacle) when given."""
        return self._obstacle_avoidance(dmp_position, dmp_velocity, distances)

    def desired_force_at(self, time_s: float, phase: float | None) -> list[float]:
        """F_d (N, world, 3 floats) at ``time_s`` (s of the epoch) or, for a schedule over the
        phase, at ``phase``."""
        if self._desired_force.variable == "phase":
            return self._desired_force(float(phase)).tolist()
        if self._constant_desired is not None:
            return self._constant_desired
        return self._desired_force(time_s).tolist()

    def force_from(self, wrench: list[float], position: list[float] | None = None,
                   other_position: list[float] | None = None) -> list[float]:
        """The coupled force F (3 floats; N, or N m for a torque) from the 12 floats of the
        world-frame ``wrench`` (``[torque_W, force_W, torque_T, force_T]``) or, for a spring or
        a surface, the tool position ``position`` (m, world) and the other tool's."""
        source = self._force_source
        if isinstance(source, (MeasuredForce, MeasuredTorque)):
            return wrench[self._wrench_part]
        if isinstance(source, VirtualSpring):
            stiffness, desired_distance = self._spring
            return [k * (d - (p - q)) for k, d, p, q in
                    zip(stiffness, desired_distance, position, other_position)]
        return virtual_environment_force(np.asarray(position, dtype=float), source.surface,
                                         source.stiffness, source.free_side).tolist()

    def terms(self, force: list[float], desired: list[float], learned: list[float] | None,
              previous: list[float] | None, avoidance: list[float] | None
              ) -> list[list[float]] | None:
        """``[C_v, C_a, e, C]`` (3 floats each; m, m, N, m) from the force F and F_d (3 floats
        each), the ILC's F_c (m; None without learning), the previous sample's C (None on the
        epoch's first sample, or when the level does not use it) and the obstacle avoidance's
        C_a (None without avoidance): the module docstring's formulas, element by element on
        Python floats, in the same order as ``_calc_terms_with_core`` (to round-off; numpy may
        fuse or reorder a product; floats keep numpy's per-call cost off the sample,
        docs/performance.md). None when C is not finite (the core's checks then name the
        culprit)."""
        mask = self._mask
        error = [value - wanted if coupled else 0.0
                 for value, wanted, coupled in zip(force, desired, mask)]
        force_coupling = self._force_coupling
        gain = force_coupling.c
        drive = error
        if learned is not None:
            # C = c e + F_c, fed to ForceCoupling (C = c * force) as the force e + F_c / c.
            drive = [e + (f_c if coupled else 0.0) / gain
                     for e, f_c, coupled in zip(drive, learned, mask)]
        leader_follower = self._leader_follower
        coupling = [gain * (leader_follower * d) for d in drive]
        if not math.isfinite(sum(coupling)):
            return None
        zeros = [0.0] * CARTESIAN_DOFS
        if force_coupling.level == "velocity":
            velocity, acceleration = coupling, zeros
        elif force_coupling.level == "acceleration":
            velocity, acceleration = zeros, coupling
        else:
            velocity, acceleration = coupling, zeros
            if previous is not None:
                step, c2 = self._time_step, force_coupling.c2
                acceleration = [c2 * ((now - before) / step)
                                for now, before in zip(coupling, previous)]
        if avoidance is not None:
            acceleration = [a + o for a, o in zip(acceleration, avoidance)]
        return [velocity, acceleration, error, coupling]

    def _avoidance(self, context: Context) -> np.ndarray:
        """The obstacle avoidance's C_a (m) at the DMP's position and velocity, its decay from
        ``obstacle_distances`` when that input is declared."""
        distances = None
        if self._obstacle_distances_port is not None:
            distances = self._obstacle_distances_port.Eval(context)
        return self.avoidance_at(self._dmp_position_port.Eval(context),
                                 self._dmp_velocity_port.Eval(context), distances)

    def _force_values(self, context: Context) -> list[float]:
        """``_force`` as floats."""
        source = self._force_source
        if isinstance(source, (MeasuredForce, MeasuredTorque)):
            return self._wrench_port.Eval(context).tolist()[self._wrench_part]
        position = self._tool_pose_port.Eval(context).translation().tolist()
        other = (self._other_tool_pose_port.Eval(context).translation().tolist()
                 if isinstance(source, VirtualSpring) else None)
        return self.force_from([], position, other)

    def _calc_terms_with_core(self, context: Context, value: AbstractValue) -> None:
        """``_calc_terms`` through the numpy core (``ForceCoupling``), with its checks."""
        previous = None
        if (self._uses_previous
                and context.get_discrete_state(self._has_previous_index).GetAtIndex(0) > 0.0):
            previous = context.get_discrete_state(self._previous_index).value().copy()
        value.set_value(self.terms_with_core(
            self._force(context), context.get_time(),
            None if self._phase_port is None else float(self._phase_port.Eval(context)[0]),
            self._learned_coupling_port.Eval(context) if self._learned_coupling else None,
            previous, self._avoidance(context) if self._obstacle_avoidance is not None else None))

    def terms_with_core(self, force: np.ndarray, time_s: float, phase: float | None,
                        learned: np.ndarray | None, previous: np.ndarray | None,
                        avoidance: np.ndarray | None) -> list[list[float]]:
        """``terms`` through the numpy core (``ForceCoupling``), whose checks raise a
        ``ValueError`` naming a non-finite value; arguments as ``terms``'s, F_d from
        ``time_s`` or ``phase``."""
        schedule = self._desired_force
        desired = schedule(float(phase) if schedule.variable == "phase" else time_s)
        mask = self._coupled_axes
        error = np.where(mask, np.asarray(force, dtype=float) - desired, 0.0)
        force_coupling = self._force_coupling
        drive = error
        if learned is not None:
            # C = c e + F_c, fed to ForceCoupling (C = c * force) as the force e + F_c / c.
            drive = error + np.where(mask, learned, 0.0) / force_coupling.c
        drive = self._leader_follower * drive
        if self._uses_previous:  # the other levels' outputs do not depend on it
            if previous is not None:
                force_coupling.coupling = np.array(previous, dtype=float)
            else:
                force_coupling.reset()
        velocity_coupling, acceleration_coupling = force_coupling(drive, self._time_step)
        if avoidance is not None:
            acceleration_coupling = acceleration_coupling + np.asarray(avoidance, dtype=float)
        return [velocity_coupling.tolist(), acceleration_coupling.tolist(), error.tolist(),
                force_coupling.coupling.tolist()]

    def _store_coupling(self, context: Context, discrete_state: DiscreteValues) -> None:
        discrete_state.get_mutable_vector(self._previous_index).SetFromVector(
            self._terms.Eval(context)[3]
        )
        discrete_state.get_mutable_vector(self._has_previous_index).SetAtIndex(0, 1.0)


def _axis_mask(value: np.ndarray | tuple[bool, bool, bool] | None) -> np.ndarray:
    """The coupled axes as a boolean array (3,); all of them for None."""
    if value is None:
        return np.ones(CARTESIAN_DOFS, dtype=bool)
    return np.array(value, dtype=bool).reshape(CARTESIAN_DOFS)
