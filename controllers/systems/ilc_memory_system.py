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
sample at the final time of the run. ``ILCMemory.update`` pairs F_c(x_k) with e_{k+1}.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    LeafSystem,
    NumericParameterIndex,
)
from pydrake.systems.primitives import Multiplexer, VectorLogSink

from coupled_dmp.controllers._validation import require_positive
from coupled_dmp.controllers.ilc import ILCMemory


class _LearnedCoupling(LeafSystem):
    """F_c(x) (m) of ``memory`` at the phase on the ``phase`` input; no state.

    The weights are read from the memory at each evaluation. A one-entry numeric parameter
    ``revision`` is bumped by ``ILCMemorySystem`` whenever the memory changes, so that a cached
    output computed with the old weights is never reused.
    """

    def __init__(self, memory: ILCMemory):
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
        revision.SetAtIndex(0, float(self._memory.n_epochs))

    def _calc_learned_coupling(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._memory.learned(float(self._phase_port.Eval(context)[0])))


class ILCMemorySystem(Diagram):
    """The learned coupling of one arm's ILC, and the recorder of its samples.

    Input ports:

    - ``phase`` (1): the DMP phase x (``DMPSystem`` output ``phase``).
    - ``error`` (n_dofs): the force error e = F - F_d (N, world) (``CouplingSystem`` output
      ``error``).

    Output port:

    - ``learned_coupling`` (n_dofs): F_c(x) (m), for ``CouplingSystem``'s ``learned_coupling``
      input. Direct feedthrough of ``phase``; no state.

    Between epochs: ``weights = system.end_epoch(context)``. At the start of an epoch whose
    context was not ended with ``end_epoch`` (an aborted run, or a context that had been used
    for something else), call ``start_epoch(context)``.

    Args:
        memory: the core's ``ILCMemory`` (shared, not copied; ``update`` changes it in place).
        rate_hz: recording rate (Hz), > 0; normally the DMP's rate.
    """

    def __init__(self, memory: ILCMemory, rate_hz: float):
        super().__init__()
        if not isinstance(memory, ILCMemory):
            raise ValueError(f"memory must be an ILCMemory, got {type(memory).__name__}")
        self._memory = memory
        self._rate_hz = require_positive("rate_hz", rate_hz)
        n_dofs = memory.n_dofs
        builder = DiagramBuilder()
        self._learned = builder.AddNamedSystem("learned_coupling", _LearnedCoupling(memory))
        samples = builder.AddNamedSystem("samples", Multiplexer([1, n_dofs]))
        self._log_sink = builder.AddNamedSystem(
            "sample_log", VectorLogSink(1 + n_dofs, 1.0 / self._rate_hz)
        )
        builder.ExportInput(self._learned.get_input_port(0), "phase")
        builder.ConnectInput("phase", samples.get_input_port(0))
        builder.ExportInput(samples.get_input_port(1), "error")
        builder.Connect(samples.get_output_port(0), self._log_sink.get_input_port())
        builder.ExportOutput(self._learned.get_output_port(0), "learned_coupling")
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

    # ------------------------------------------------------------------ epochs
    def samples(self, context: Context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """This epoch's samples in ``context`` (this system's): times t (s), shape (n,), phases
        x, shape (n,), and errors e (N), shape (n, n_dofs)."""
        log = self._log_sink.GetLog(self.GetSubsystemContext(self._log_sink, context))
        data = log.data()
        return log.sample_times().copy(), data[0].copy(), data[1:].T.copy()

    def start_epoch(self, context: Context) -> None:
        """Forget the samples recorded in ``context`` (this system's) and refresh F_c."""
        self._log_sink.GetMutableLog(
            self.GetMutableSubsystemContext(self._log_sink, context)
        ).Clear()
        self._learned.mark_memory_changed(self.GetMutableSubsystemContext(self._learned, context))

    def end_epoch(self, context: Context) -> np.ndarray:
        """Learn from the epoch recorded in ``context`` (this system's) and start the next one.

        Calls ``memory.update(x, e, times)`` with the recorded samples (times only for
        ``update="derivative"`` and for a Q filter), clears the samples and returns the new
        weights (n_dofs, N).
        """
        times, phases, errors = self.samples(context)
        if times.size < 2:
            raise ValueError(
                f"end_epoch needs at least 2 recorded samples, got {times.size}: run the "
                f"simulation for at least one period (1/{self._rate_hz:g} s) first"
            )
        memory = self._memory
        uses_times = memory.update_rule == "derivative" or memory.q_filter_hz > 0.0
        weights = memory.update(phases, errors, times if uses_times else None)
        self.start_epoch(context)
        return weights
