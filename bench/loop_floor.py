"""What holds the fused loop's cost up: its controllers' work, the wrist sensor's, and the rest.

Run: ``python bench/loop_floor.py [--scene free-air] [--repeats 4]`` (after ``pip install -e .``;
or ``python -m bench.loop_floor`` from the repository root). Not part of the tests.

In one process, alternating (best of ``--repeats``), CPU seconds of one epoch as a ratio to the
station alone replaying the loop's own commands (``bench/loop.py``'s ``replay``), for:

- ``loop``: the closed loop as ``build_diagram`` makes it (the fused controllers);
- ``table``: the same loop, each arm's ``ArmStep`` replaying the samples and updates it computed
  in a first run (a look-up per call instead of the work): its systems, ports, events and holds
  all kept, its computation taken out. ``loop`` - ``table`` is what the controllers' own
  arithmetic costs;
- ``table, no sensor``: as ``table`` with the station's ``<arm>.wrench`` and ``<arm>.true_force``
  read from zeros instead (the wrist sensor's Python per sample taken out). ``table`` - this is
  what the sensor costs; this row itself is the floor of everything else (the holds, the ramp,
  the logs, the ILC's recorders, the extra events, the callbacks themselves).

The replayed commands are those of the first run, so ``table`` moves the arms exactly as
``loop`` does (the script checks it); ``table, no sensor`` reads no force, which in free air
changes nothing the controllers do (the samples are replayed). Scenes as ``bench/loop.py``'s.
BLAS threads are limited to one.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues
from pydrake.systems.primitives import ConstantVectorSource
from threadpoolctl import threadpool_limits

from coupled_dmp.station.loop import control_loop
from coupled_dmp.station.loop.fused_controller import ArmStep
from coupled_dmp.station.scenario import load_scenario

try:  # python -m bench.loop_floor from the repository root
    from bench.loop import SCENES, StationRun
except ImportError:  # python bench/loop_floor.py: bench/ itself is on the path
    from loop import SCENES, StationRun


class _Replayer:
    """Records each ``ArmStep``'s calculations in one run and replays them in others."""

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self.recording: set[int] = set()
        self.replaying: dict[int, int] = {}  # replaying step -> recorded step
        self.samples: dict[tuple[int, int], Any] = {}
        self.updates: dict[tuple[int, int], list[np.ndarray]] = {}
        self._calc, self._update = ArmStep._calc_sample, ArmStep._update

    def install(self) -> None:
        """Route ``ArmStep``'s two callbacks through this object (before any is built)."""
        replayer = self

        def calc(step: ArmStep, context: Context, value) -> None:
            key = round(context.get_time() * replayer.rate_hz)
            source = replayer.replaying.get(id(step))
            if source is not None:
                value.set_value(replayer.samples[(source, key)])
                return
            replayer._calc(step, context, value)
            if id(step) in replayer.recording:
                replayer.samples[(id(step), key)] = value.get_value()

        def update(step: ArmStep, context: Context, state: DiscreteValues) -> None:
            key = round(context.get_time() * replayer.rate_hz)
            source = replayer.replaying.get(id(step))
            if source is not None:
                for group, values in enumerate(replayer.updates[(source, key)]):
                    state.set_value(group, values)
                return
            replayer._update(step, context, state)
            if id(step) in replayer.recording:
                replayer.updates[(id(step), key)] = [
                    state.get_vector(group).CopyToVector() for group in range(state.num_groups())]

        ArmStep._calc_sample = calc
        ArmStep._update = update


class _ZeroSensors:
    """The station as ``add_arm_loop`` sees it, its wrist readings replaced by zeros."""

    def __init__(self, station, builder: DiagramBuilder) -> None:
        self._station, self._builder = station, builder

    def GetOutputPort(self, name: str):  # noqa: N802 (Drake's name)
        if name.endswith(".wrench") or name.endswith(".true_force"):
            size = self._station.GetOutputPort(name).size()
            return self._builder.AddSystem(ConstantVectorSource(np.zeros(size))).get_output_port()
        return self._station.GetOutputPort(name)

    def GetInputPort(self, name: str):  # noqa: N802 (Drake's name)
        return self._station.GetInputPort(name)


def _build(scenario, zero_sensors: bool):
    """The loop's Simulator and parts, with the sensor's outputs zeros when asked."""
    add_arm_loop, port = control_loop.add_arm_loop, control_loop.StationSamples.port
    if zero_sensors:
        def zero_port(samples, port_name):
            return _ZeroSensors(samples._station, samples._builder).GetOutputPort(port_name)

        control_loop.add_arm_loop = lambda builder, station, *args, **kwargs: add_arm_loop(
            builder, _ZeroSensors(station, builder), *args, **kwargs)
        control_loop.StationSamples.port = zero_port
    try:
        diagram, parts = control_loop.build_diagram(scenario)
    finally:
        control_loop.add_arm_loop, control_loop.StationSamples.port = add_arm_loop, port
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    return simulator, parts


def _epoch_cpu(simulator: Simulator, parts) -> float:
    context = simulator.get_mutable_context()
    parts.start_epoch(context)
    simulator.Initialize()
    start = time.process_time()
    simulator.AdvanceTo(parts.epoch_duration_s)
    return time.process_time() - start


def main() -> None:
    """Measure the rows for one scene and print them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="free-air", choices=sorted(SCENES))
    parser.add_argument("--repeats", type=int, default=4, help="timed runs of each, best kept")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")
    name, overrides = SCENES[args.scene]
    scenario = load_scenario(name, overrides_text=overrides)
    replayer = _Replayer(float(scenario.controller_rate_hz))
    replayer.install()
    with threadpool_limits(limits=1, user_api="blas"):
        runs = {"loop": _build(scenario, False), "table": _build(scenario, False),
                "table, no sensor": _build(scenario, True)}
        loop_simulator, loop_parts = runs["loop"]
        replayer.recording = {id(arm.controller.step) for arm in loop_parts.arms.values()}
        _epoch_cpu(loop_simulator, loop_parts)
        replayer.recording = set()
        for label in ("table", "table, no sensor"):
            for recorded, replaying in zip(loop_parts.arms.values(), runs[label][1].arms.values()):
                replayer.replaying[id(replaying.controller.step)] = id(recorded.controller.step)
        times, signals = loop_parts.read_logs(loop_simulator.get_mutable_context())
        commands = {arm: (times, arm_signals["joint_command"])
                    for arm, arm_signals in signals.items()}
        _epoch_cpu(*runs["table"])
        _, replayed = runs["table"][1].read_logs(runs["table"][0].get_mutable_context())
        worst = max(float(np.max(np.abs(replayed[arm]["joint_command"] - commands[arm][1])))
                    for arm in commands)
        if worst > 0.0:
            raise RuntimeError(f"the table's commands differ from the loop's by {worst:.3g} rad")
        station = StationRun(scenario, commands, loop_parts.epoch_duration_s)
        best = {label: float("inf") for label in ("station", *runs)}
        for _ in range(args.repeats):
            best["station"] = min(best["station"],
                                  sum(cpu for _, cpu in station.run([loop_parts.epoch_duration_s])))
            for label, (simulator, parts) in runs.items():
                best[label] = min(best[label], _epoch_cpu(simulator, parts))
    print(f"{args.scene} ({name}), {loop_parts.epoch_duration_s:g} s simulated; CPU s per epoch, "
          f"best of {args.repeats}, and the ratio to the station alone:")
    for label, seconds in best.items():
        print(f"  {label:18s} {seconds:7.3f} s  {seconds / best['station']:5.2f}x")


if __name__ == "__main__":
    main()
