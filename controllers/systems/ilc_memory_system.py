"""``ILCMemorySystem``: the ILC's learned coupling F_c(x) during an epoch and its samples.

One system per coupled arm, wrapping the core's ``coupled_dmp.controllers.ilc.ILCMemory``:

- during an epoch it outputs ``F_c(x)`` (``ILCMemory.learned``) at the DMP phase on its input,
  and records the samples ``(t, x, e)`` at its rate;
- between epochs the harness calls ``end_epoch(context)``, which hands that epoch's samples to
  ``ILCMemory.update`` (the core's refit, Eq. 23 in the form the core implements) and returns the
  new weights. The memory object, not the context, holds the weights: it is what a harness
  carries from epoch to epoch and saves (``ILCMemory.to_arrays``).

Design of the recorded samples: a Drake ``VectorLogSink`` (C++) logs the vector [x, e] with a
periodic publish at ``rate_hz``. Its log lives in the context's cache (Drake's own per-context
logging), so two contexts record independently and nothing is copied per step; ``end_epoch`` and
``start_epoch`` clear it. Sample ``k`` is taken at ``t_k = k / rate_hz`` from the same values the
DMP's update at ``t_k`` uses (the phase x_k at which F_c was applied and the error e_k), plus one
sample at the final time of the run. ``ILCMemory.update`` pairs F_c(x_k) with e_{k+d}.

The tool's inertia (``tool_mass_kg > 0``): a wrist sensor reads the environment's force on the
tool minus the tool's own inertia, ``F_read = F_env - m a`` (world, N), ``a`` the tool's
acceleration. Within an epoch the coupling can only use the reading, but the ILC learns between
epochs, so it can take the acceleration from the whole epoch's tool positions: with a tool mass
the system also records the tool's position (input ``tool_position``, m, world) and
``end_epoch`` learns from ``e + m a`` on the coupled axes, ``a`` the central second difference of
those positions (zero at the epoch's first and last samples). Without it the learning answers the
sensor's view of the tool's own accelerations: where the learned term shapes an impact sharply,
it accelerates the tool before the contact, the sensor reads ``-m a`` as a force, and the next
update works against the shaping that caused it.

The values given (rate, memory settings) are checked where they are made: the scenario
(``validate_scenario``) and the core (``ILCMemory``); this system checks only what is its own
(the tool mass, and that a tool mass comes with a memory of the 3 world axes).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
    NumericParameterIndex,
)
from pydrake.systems.primitives import Multiplexer, VectorLogSink

from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.periodic_ilc import PeriodicILCMemory
from coupled_dmp.controllers.validation import require_non_negative


class _LearnedCoupling(LeafSystem):
    """F_c(x) (m) of ``memory`` at the phase on the ``phase`` input; no state.

    The weights are read from the memory at each evaluation. A one-entry numeric parameter
    ``revision`` is bumped by ``ILCMemorySystem`` whenever the memory changes, so that a cached
    output computed with the old weights is never reused.
    """

    def __init__(self, memory: ILCMemory | PeriodicILCMemory):
        super().__init__()
        self._memory = memory
        self._phase_port = self.DeclareVectorInputPort("phase", 1)
        self._revision_index = self.DeclareNumericParameter(BasicVector([0.0]))
        self.DeclareVectorOutputPort(
            "learned_coupling",
            memory.n_dofs,
            self._calc_learned_coupling,
            prerequisites_of_calc={
                self._phase_port.ticket(),
                self.numeric_parameter_ticket(NumericParameterIndex(self._revision_index)),
            },
        )

    def mark_memory_changed(self, context: Context) -> None:
        """Invalidate the cached output in ``context`` (this leaf's) after a memory update."""
        revision = context.get_mutable_numeric_parameter(self._revision_index)
        memory = self._memory
        revision.SetAtIndex(0, float(memory.n_updates if isinstance(memory, PeriodicILCMemory)
                                     else memory.n_epochs))

    def _calc_learned_coupling(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._memory.learned(float(self._phase_port.Eval(context)[0])))


class _PeriodLearner(LeafSystem):
    """The per-period update of a ``PeriodicILCMemory`` inside an epoch (issue 26).

    A periodic discrete update at ``rate_hz`` records each sample ``(phi_k, e_k, t_k)`` (the
    phase at which the learned term was applied and the error then) into the memory
    (``PeriodicILCMemory.record``); at the first sample of a new period (the phase has wrapped)
    it first ends the period just recorded (``PeriodicILCMemory.update``: the learned term of the
    next period). The memory's recorded samples are Python state, not the context's: one
    simulation at a time per memory (as the harness runs it). The discrete state counts the
    updates. The memory changes inside a discrete update: at the tick of the wrap the learned
    coupling the DMP's own update reads at that same tick may be the old period's or the new
    one's (Drake's order of the leaves' updates, and whether ``learned_coupling`` was cached
    earlier at that time, decide; deterministic, one sample per period); from the next tick on
    the phase has changed, so the output is recomputed with the new weights.
    """

    def __init__(self, memory: PeriodicILCMemory, rate_hz: float):
        super().__init__()
        self._memory = memory
        self._phase_port = self.DeclareVectorInputPort("phase", 1)
        self._error_port = self.DeclareVectorInputPort("error", memory.n_dofs)
        # [updates in this epoch, phase of the last sample (rad; -1: none yet)]
        self._state_index = self.DeclareDiscreteState(BasicVector([0.0, -1.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=1.0 / rate_hz, offset_sec=0.0,
                                                update=self._record)

    def start_epoch(self, context: Context) -> None:
        """Forget a partly recorded period; no update yet in ``context`` (this leaf's)."""
        self._memory.start_period()
        context.get_mutable_discrete_state(self._state_index).SetFromVector([0.0, -1.0])

    def updates(self, context: Context) -> int:
        """Periods learned from so far in this epoch."""
        return int(context.get_discrete_state(self._state_index).GetAtIndex(0))

    def _record(self, context: Context, discrete_state: DiscreteValues) -> None:
        updates, last_phase = context.get_discrete_state(self._state_index).value()
        phase = float(self._phase_port.Eval(context)[0])
        if 0.0 <= phase < last_phase and len(self._memory._phases) >= 2:
            self._memory.update()
            updates += 1.0
        self._memory.record(phase, self._error_port.Eval(context), context.get_time())
        discrete_state.set_value(self._state_index, [updates, phase])


class ILCMemorySystem(Diagram):
    """The learned coupling of one arm's ILC, and the recorder of its samples.

    Input ports:

    - ``phase`` (1): the DMP phase x (``DMPSystem`` output ``phase``); with a
      ``PeriodicILCMemory``, the phase within the period phi (rad, ``PeriodicDMPSystem``).
    - ``error`` (n_dofs): the force error e = F - F_d (N, world) (``CouplingSystem`` output
      ``error``).
    - ``tool_position`` (3), with ``tool_mass_kg > 0`` only: the tool's position (m, world) at
      the same samples, for the inertia its sensor reads (module docstring).

    Output port:

    - ``learned_coupling`` (n_dofs): F_c(x) (m), for ``CouplingSystem``'s ``learned_coupling``
      input. Direct feedthrough of ``phase``; no state.

    Between epochs: ``weights = system.end_epoch(context)``. At the start of an epoch whose
    context was not ended with ``end_epoch`` (an aborted run, or a context that had been used
    for something else), call ``start_epoch(context)``.

    Args:
        memory: the core's ``ILCMemory`` (shared, not copied; ``update`` changes it in place),
            or a ``PeriodicILCMemory`` (issue 26): learned over the phase within a period,
            either per period (``per_period``) or per epoch, ``end_epoch`` then refitting the
            one learned term of every period from all the epoch's periods.
        per_period: with a ``PeriodicILCMemory``: update it at the end of every period inside
            the epoch (``_PeriodLearner``), ``end_epoch`` only dropping the partial period.
        rate_hz: recording rate (Hz), > 0; normally the DMP's rate.
        tool_mass_kg: mass (kg, >= 0) beyond the wrist sensor whose inertia is added back to the
            error between epochs; 0: none. Needs a memory of 3 DOFs (the world axes).
        coupled_axes: with a tool mass, the world axes (3 booleans) whose error is learned; the
            others stay zero.
    """

    def __init__(self, memory: ILCMemory | PeriodicILCMemory, rate_hz: float,
                 tool_mass_kg: float = 0.0, coupled_axes: np.ndarray | None = None,
                 per_period: bool = False):
        super().__init__()
        if not isinstance(memory, (ILCMemory, PeriodicILCMemory)):
            raise ValueError(f"memory must be an ILCMemory or a PeriodicILCMemory, got "
                             f"{type(memory).__name__}")
        self._memory = memory
        self._rate_hz = float(rate_hz)
        n_dofs = memory.n_dofs
        self._tool_mass = require_non_negative("tool_mass_kg", tool_mass_kg)
        self._axes = np.ones(n_dofs, dtype=bool)
        if self._tool_mass > 0.0:
            if n_dofs != 3:
                raise ValueError(f"tool_mass_kg > 0 needs a memory of the 3 world axes, got one "
                                 f"of {n_dofs} DOFs")
            self._axes = np.array(coupled_axes if coupled_axes is not None else [True] * 3,
                                  dtype=bool).reshape(3)
        positions = 3 if self._tool_mass > 0.0 else 0
        builder = DiagramBuilder()
        self._learned = builder.AddNamedSystem("learned_coupling", _LearnedCoupling(memory))
        samples = builder.AddNamedSystem(
            "samples", Multiplexer([1, n_dofs] + ([positions] if positions else [])))
        self._log_sink = builder.AddNamedSystem(
            "sample_log", VectorLogSink(1 + n_dofs + positions, 1.0 / self._rate_hz)
        )
        builder.ExportInput(self._learned.get_input_port(0), "phase")
        builder.ConnectInput("phase", samples.get_input_port(0))
        builder.ExportInput(samples.get_input_port(1), "error")
        if positions:
            builder.ExportInput(samples.get_input_port(2), "tool_position")
        builder.Connect(samples.get_output_port(0), self._log_sink.get_input_port())
        builder.ExportOutput(self._learned.get_output_port(0), "learned_coupling")
        self._period_learner: _PeriodLearner | None = None
        if per_period:
            if not isinstance(memory, PeriodicILCMemory) or self._tool_mass > 0.0:
                raise ValueError(f"per_period needs a PeriodicILCMemory and no tool mass, got a "
                                 f"{type(memory).__name__} and tool_mass_kg={self._tool_mass!r}")
            self._period_learner = builder.AddNamedSystem("period_learner",
                                                          _PeriodLearner(memory, self._rate_hz))
            builder.ConnectInput("phase", self._period_learner.GetInputPort("phase"))
            builder.ConnectInput("error", self._period_learner.GetInputPort("error"))
        builder.BuildInto(self)

    # ------------------------------------------------------------------ properties
    @property
    def memory(self) -> ILCMemory:
        """The core memory (weights ``weights_``, ``history_``)."""
        return self._memory

    @property
    def rate_hz(self) -> float:
        """Recording rate (Hz)."""
        return self._rate_hz

    @property
    def tool_mass_kg(self) -> float:
        """Mass (kg) whose inertia is added back to the error between epochs (0: none)."""
        return self._tool_mass

    # ------------------------------------------------------------------ epochs
    def samples(self, context: Context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """This epoch's samples in ``context`` (this system's): times t (s), shape (n,), phases
        x, shape (n,), and the errors learned from (N), shape (n, n_dofs): e as recorded, plus
        the tool's inertia ``m a`` on the coupled axes with a tool mass (module docstring)."""
        log = self._log_sink.GetLog(self.GetSubsystemContext(self._log_sink, context))
        data = log.data()
        times = log.sample_times().copy()
        n_dofs = self._memory.n_dofs
        errors = data[1:1 + n_dofs].T.copy()
        if self._tool_mass > 0.0:
            inertia = self._tool_mass * second_difference(data[1 + n_dofs:].T, times)
            errors[:, self._axes] += inertia[:, self._axes]
        return times, data[0].copy(), errors

    @property
    def per_period(self) -> bool:
        """Whether the memory learns at the end of every period, inside the epoch."""
        return self._period_learner is not None

    def start_epoch(self, context: Context) -> None:
        """Forget the samples recorded in ``context`` (this system's) and refresh F_c."""
        self._log_sink.GetMutableLog(
            self.GetMutableSubsystemContext(self._log_sink, context)
        ).Clear()
        if self._period_learner is not None:
            self._period_learner.start_epoch(
                self.GetMutableSubsystemContext(self._period_learner, context))
        self._learned.mark_memory_changed(self.GetMutableSubsystemContext(self._learned, context))

    def end_epoch(self, context: Context) -> np.ndarray:
        """Learn from the epoch recorded in ``context`` (this system's) and start the next one.

        Calls ``memory.update(x, e, times)`` with the recorded samples (times only for
        ``update="derivative"``, a Q filter and the noise gain), clears the samples and returns
        the new weights (n_dofs, N). With ``per_period`` the memory learned at every period's
        end already and only the partial last period is dropped. A ``PeriodicILCMemory`` is
        told the epoch ended (``PeriodicILCMemory.end_epoch``: where ``load_state`` can roll
        it back to).
        """
        if self._period_learner is not None:
            # Learned at every period's end already; the last, partial period is dropped.
            self._memory.end_epoch()
            self.start_epoch(context)
            return self._memory.weights_.copy()
        times, phases, errors = self.samples(context)
        if times.size < 2:
            raise ValueError(
                f"end_epoch needs at least 2 recorded samples, got {times.size}: run the "
                f"simulation for at least one period (1/{self._rate_hz:g} s) first"
            )
        memory = self._memory
        if isinstance(memory, PeriodicILCMemory):
            uses_times = memory.q_filter_hz > 0.0
        else:
            uses_times = (memory.update_rule == "derivative" or memory.q_filter_hz > 0.0
                          or memory.noise_gain)
        weights = memory.update(phases, errors, times if uses_times else None)
        if isinstance(memory, PeriodicILCMemory):
            memory.end_epoch()
        self.start_epoch(context)
        return weights


def second_difference(positions: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Acceleration (m/s^2), shape (n, 3), of ``positions`` (n, 3) sampled at ``times`` (s,
    increasing, possibly unevenly spaced) by the three-point central difference; zero at the
    first and last samples (and everywhere for fewer than 3 samples). Raises ``ValueError`` when
    the times are not strictly increasing."""
    positions = np.asarray(positions, dtype=float)
    times = np.asarray(times, dtype=float)
    if times.size > 1 and not np.all(np.diff(times) > 0.0):
        raise ValueError(f"times must be strictly increasing, got a step of "
                         f"{float(np.diff(times).min())!r} s")
    acceleration = np.zeros_like(positions)
    if times.size < 3:
        return acceleration
    before = np.diff(times)[:-1, None]
    after = np.diff(times)[1:, None]
    slope_before = (positions[1:-1] - positions[:-2]) / before
    slope_after = (positions[2:] - positions[1:-1]) / after
    acceleration[1:-1] = 2.0 * (slope_after - slope_before) / (before + after)
    return acceleration
