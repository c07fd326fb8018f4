"""Wall time per 1 kHz step of the Python controller systems, alone and stacked.

Run: ``python bench/systems_step_cost.py`` (after ``pip install -e .``). Each configuration is
simulated for 1 s at 1 kHz with constant C++ sources in place of the station; the best of five
runs is printed, with the increment over the previous line, and the cost of the numpy core calls
the systems wrap.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from coupled_dmp.controllers.coupling import ForceCoupling, ObstacleAvoidance
from coupled_dmp.controllers.dmp import DMP, minimum_jerk
from coupled_dmp.controllers.force_sources import MeasuredForce, VirtualSpring
from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.systems.coupling_system import CouplingSystem
from coupled_dmp.controllers.systems.dmp_system import DMPSystem
from coupled_dmp.controllers.systems.ilc_memory_system import ILCMemorySystem

RATE_HZ = 1000.0
DURATION_S = 1.0


def _dmp() -> DMP:
    t = np.linspace(0.0, 5.0, 501)
    y, yd, ydd = minimum_jerk([0.5, 0.3, 1.3], [0.6, 0.2, 1.0], 5.0, t)
    return DMP(3).fit(t, y, yd, ydd)


def _build(force_source: str | None, obstacles: bool = False, learned: bool = False):
    builder = DiagramBuilder()
    dmp_system = builder.AddSystem(DMPSystem(_dmp(), RATE_HZ, RotationMatrix()))
    if force_source is None:
        zeros = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
        for name in ("velocity_coupling", "acceleration_coupling"):
            builder.Connect(zeros.get_output_port(), dmp_system.GetInputPort(name))
        return builder.Build()
    source = MeasuredForce() if force_source == "measured" else VirtualSpring(100.0, [0, 0.8, 0])
    coupling = builder.AddSystem(CouplingSystem(
        ForceCoupling(0.01, 1.0, n_dofs=3),
        RATE_HZ,
        source,
        learned_coupling=learned,
        obstacle_avoidance=ObstacleAvoidance([[0.7, 0.45, 1.0]]) if obstacles else None,
    ))
    if force_source == "measured":
        wrench = builder.AddSystem(ConstantVectorSource(np.r_[np.zeros(5), 2.0, np.zeros(6)]))
        builder.Connect(wrench.get_output_port(), coupling.GetInputPort("wrench"))
    else:
        other = builder.AddSystem(
            ConstantValueSource(AbstractValue.Make(RigidTransform([0.5, -0.5, 1.0])))
        )
        builder.Connect(dmp_system.GetOutputPort("pose"), coupling.GetInputPort("tool_pose"))
        builder.Connect(other.get_output_port(), coupling.GetInputPort("other_tool_pose"))
    for name in ("velocity_coupling", "acceleration_coupling"):
        builder.Connect(coupling.GetOutputPort(name), dmp_system.GetInputPort(name))
    if obstacles:
        builder.Connect(dmp_system.GetOutputPort("position"), coupling.GetInputPort("dmp_position"))
        builder.Connect(dmp_system.GetOutputPort("velocity"), coupling.GetInputPort("dmp_velocity"))
    if learned:
        ilc = builder.AddSystem(ILCMemorySystem(ILCMemory(3), RATE_HZ))
        builder.Connect(dmp_system.GetOutputPort("phase"), ilc.GetInputPort("phase"))
        builder.Connect(coupling.GetOutputPort("error"), ilc.GetInputPort("error"))
        builder.Connect(ilc.GetOutputPort("learned_coupling"),
                        coupling.GetInputPort("learned_coupling"))
    return builder.Build()


def _microseconds_per_step(make_diagram: Callable, repeats: int = 5) -> float:
    best = np.inf
    for _ in range(repeats):
        simulator = Simulator(make_diagram())
        simulator.Initialize()
        start = time.perf_counter()
        simulator.AdvanceTo(DURATION_S)
        best = min(best, (time.perf_counter() - start) / (DURATION_S * RATE_HZ))
    return best * 1e6


def _microseconds_per_call(function: Callable[[], object], calls: int = 20000) -> float:
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(calls):
            function()
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e6


def main() -> None:
    configurations = [
        ("DMPSystem (zero couplings)", lambda: _build(None)),
        ("+ CouplingSystem, measured force", lambda: _build("measured")),
        ("+ ILCMemorySystem (F_c and log)", lambda: _build("measured", learned=True)),
        ("DMPSystem + CouplingSystem, virtual spring", lambda: _build("spring")),
        ("DMPSystem + CouplingSystem, measured + obstacles", lambda: _build("measured", True)),
    ]
    previous = 0.0
    for index, (label, make_diagram) in enumerate(configurations):
        cost = _microseconds_per_step(make_diagram)
        increment = f"  (+{cost - previous:5.1f})" if index in (1, 2) else ""
        print(f"{label:50s} {cost:6.1f} us/step{increment}")
        previous = cost
    dmp, zeros = _dmp(), np.zeros(3)
    coupling, avoidance, memory = ForceCoupling(0.01, 1.0, n_dofs=3), ObstacleAvoidance(
        [[0.7, 0.45, 1.0]]), ILCMemory(3)
    position, velocity = np.array([0.6, 0.3, 1.0]), np.array([0.0, 0.1, -0.1])
    print("numpy core, per call:")
    calls = {
        "DMP.step": lambda: dmp.step(1e-3, zeros, zeros),
        "ForceCoupling": lambda: coupling(zeros, 1e-3),
        "ObstacleAvoidance": lambda: avoidance(position, velocity),
        "ILCMemory.learned": lambda: memory.learned(0.5),
    }
    for label, function in calls.items():
        print(f"  {label:20s} {_microseconds_per_call(function):6.1f} us")


if __name__ == "__main__":
    main()
