"""PeriodicDMPSystem and the per-period ILC of ILCMemorySystem (issue 26), in Drake."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from coupled_dmp.controllers.periodic import PeriodicDMP
from coupled_dmp.controllers.periodic_ilc import PeriodicILCMemory
from coupled_dmp.controllers.systems.ilc_memory_system import ILCMemorySystem
from coupled_dmp.controllers.systems.periodic_dmp_system import PeriodicDMPSystem

RATE_HZ = 200.0
FREQUENCY_HZ = 0.5


def _circle_dmp() -> PeriodicDMP:
    t = np.arange(0.0, 2.0 / FREQUENCY_HZ + 1e-9, 0.005)
    w = 2.0 * math.pi * FREQUENCY_HZ
    y = np.column_stack([0.6 + 0.05 * np.cos(w * t), 0.4 + 0.05 * np.sin(w * t),
                         0.9 + 0.01 * np.sin(2 * w * t)])
    return PeriodicDMP(3, n_kernels=30).fit(t, y, frequency_hz=FREQUENCY_HZ)


class _Surface(LeafSystem):
    """A 1-DOF wiping contact on z: e = F - F_d of a surface at ``height`` (m) of 1000 N/m
    under the DMP's position, F_d = 5 N; the coupling C_v = c e + F_c on z (m)."""

    def __init__(self, height: float, c: float):
        super().__init__()
        self._height, self._c = height, c
        self._position = self.DeclareVectorInputPort("position", 3)
        self._learned = self.DeclareVectorInputPort("learned", 1)
        self.DeclareVectorOutputPort("error", 1, self._error)
        self.DeclareVectorOutputPort("coupling", 3, self._coupling)

    def _error(self, context, output):
        depth = self._height - self._position.Eval(context)[2]
        output.SetFromVector([1000.0 * max(depth, 0.0) - 5.0])

    def _coupling(self, context, output):
        depth = self._height - self._position.Eval(context)[2]
        error = 1000.0 * max(depth, 0.0) - 5.0
        output.SetFromVector([0.0, 0.0, self._c * error + self._learned.Eval(context)[0]])


def test_periodic_dmp_system_matches_the_core_step_and_wraps_its_phase():
    dmp = _circle_dmp()
    builder = DiagramBuilder()
    system = builder.AddSystem(PeriodicDMPSystem(dmp, RATE_HZ, orientation=RotationMatrix()))
    coupling = np.array([0.001, -0.002, 0.003])
    source = builder.AddSystem(ConstantVectorSource(coupling))
    zeros = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    builder.Connect(source.get_output_port(), system.GetInputPort("velocity_coupling"))
    builder.Connect(zeros.get_output_port(), system.GetInputPort("acceleration_coupling"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = system.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    start = np.array([0.65, 0.4, 0.9])
    system.start_epoch(context, start)
    simulator.AdvanceTo(2.5 / FREQUENCY_HZ)  # 1000 steps (t = 0 to 4.995 s), 2.5 periods
    y, z, phase, periods = system.get_state(context)

    core = _circle_dmp()
    core.reset(start, np.zeros(3))
    for _ in range(1000):
        core.step(1.0 / RATE_HZ, coupling, np.zeros(3))
    np.testing.assert_allclose(y, core.y, atol=1e-12)
    np.testing.assert_allclose(z, core.z, atol=1e-12)
    assert periods == core.periods == 2
    assert phase == pytest.approx(core.phase, abs=1e-9) and phase == pytest.approx(math.pi)
    assert system.GetOutputPort("phase").Eval(context)[0] == pytest.approx(math.pi)
    np.testing.assert_allclose(system.GetOutputPort("pose").Eval(context).translation(), y)
    with pytest.raises(ValueError, match="PeriodicDMP"):
        PeriodicDMPSystem(object(), RATE_HZ)


def _wiping_diagram(per_period: bool):
    dmp = _circle_dmp()
    memory = PeriodicILCMemory(1, n_kernels=30, c=0.0107, l=2.0)
    builder = DiagramBuilder()
    system = builder.AddSystem(PeriodicDMPSystem(dmp, RATE_HZ))
    surface = builder.AddSystem(_Surface(0.89, 0.0107))
    ilc = builder.AddSystem(ILCMemorySystem(memory, RATE_HZ, per_period=per_period))
    zeros = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    builder.Connect(system.GetOutputPort("position"), surface.GetInputPort("position"))
    builder.Connect(surface.GetOutputPort("coupling"), system.GetInputPort("velocity_coupling"))
    builder.Connect(zeros.get_output_port(), system.GetInputPort("acceleration_coupling"))
    builder.Connect(system.GetOutputPort("phase"), ilc.GetInputPort("phase"))
    builder.Connect(surface.GetOutputPort("error"), ilc.GetInputPort("error"))
    builder.Connect(ilc.GetOutputPort("learned_coupling"), surface.GetInputPort("learned"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    system.start_epoch(system.GetMyMutableContextFromRoot(root), dmp.y0)
    ilc.start_epoch(ilc.GetMyMutableContextFromRoot(root))
    return simulator, system, surface, ilc, memory


def _rms_per_period(simulator, surface, periods: int) -> list[float]:
    context = surface.GetMyContextFromRoot(simulator.get_context())
    rms = []
    for index in range(periods):
        errors = []
        for step in range(int(RATE_HZ / FREQUENCY_HZ)):
            simulator.AdvanceTo((index / FREQUENCY_HZ) + (step + 1) / RATE_HZ)
            errors.append(surface.GetOutputPort("error").Eval(context)[0])
        rms.append(float(np.sqrt(np.mean(np.square(errors)))))
    return rms


def test_the_ilc_learns_at_the_end_of_every_period_inside_the_epoch():
    simulator, _, surface, ilc, memory = _wiping_diagram(per_period=True)
    rms = _rms_per_period(simulator, surface, 6)
    # One update per completed period (the sixth's comes with the seventh's first sample).
    assert memory.n_updates == 5
    assert rms[5] < 0.1 * rms[0] and rms[5] < 0.5
    weights = memory.weights_.copy()
    returned = ilc.end_epoch(ilc.GetMyMutableContextFromRoot(simulator.get_mutable_context()))
    np.testing.assert_array_equal(returned, weights)  # the partial period is dropped
    assert memory.n_updates == 5
    # Per epoch instead: nothing is learned inside it, so the error stays as in period 1.
    simulator, _, surface, ilc, memory = _wiping_diagram(per_period=False)
    rms_epoch = _rms_per_period(simulator, surface, 3)
    assert memory.n_updates == 0 and rms_epoch[2] == pytest.approx(rms_epoch[1], rel=0.05)
    ilc.end_epoch(ilc.GetMyMutableContextFromRoot(simulator.get_mutable_context()))
    assert memory.n_updates == 1


def test_per_period_needs_a_periodic_memory():
    from coupled_dmp.controllers.ilc import ILCMemory

    with pytest.raises(ValueError, match="per_period needs a PeriodicILCMemory"):
        ILCMemorySystem(ILCMemory(3), RATE_HZ, per_period=True)
