"""Wall time per simulated second of the full closed loop against the station alone, same scene.

Run: ``python bench/loop.py [--repeats 3] [--rates 200,1000] [--scenes contact,free-air]
[--json]`` (after ``pip install -e .``; or ``python -m bench.loop`` from the repository root).
Not part of the tests. With ``--json`` the only output, on stdout, is one JSON object mapping
each scene to ``{rate in Hz: loop / station wall-time ratio over the whole epoch}``, e.g.
``{"contact": {"200": 1.98}, "free-air": {"200": 4.2}}``.

For each scene and controller rate, in one process:

- ``loop``: the Diagram of ``coupled_dmp.station.loop.control_loop.build_diagram`` (DMPs, couplings,
  ILC, differential IK, command filters, logs), one epoch from ``start_epoch`` as the harness
  runs it (first epoch: the ILC memory is empty);
- ``station``: the station alone in the same scene (``make_station_parts``), each arm driven by a
  C++ ``TrajectorySource`` replaying the loop's own joint command (first-order hold through the
  logged controller samples, which is what the loop's moving average sends), so it meets the same
  contacts for the same time.

Runs alternate (loop, station, loop, ...) so that load bursts on the shared machine hit both;
the fastest of ``--repeats`` runs of each is kept. ``s/s`` is wall time per simulated second over
the whole epoch; ``cpu ratio`` the same ratio in CPU time of this process; ``ratio there`` the
wall-time ratio over the stretch in contact only, from the first controller sample whose wrist
force exceeds ``CONTACT_FORCE_N`` to the end. The ratio is loop over station; the target
(contact scene) is ``<= 1.3``. BLAS threads are limited to one, as the harness does.

Scenes: ``contact`` = ``contact-short`` (the pad's 3 s descent onto the soft box, in contact
for the last second or so), ``free-air`` = ``bimanual-spring-short`` (two arms in free air,
coupled by the virtual spring), and ``contact-uncoupled``: ``contact-short`` with its coupling
and ILC switched off, so that the loop is only the DMP, the differential IK, the command filter,
the holds and the logs (the pad then presses the box deeper, as planned). That is the least any
loop built from these systems costs, a floor under the ``contact`` ratio.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial
from threadpoolctl import threadpool_limits

from coupled_dmp.controllers.wrench import FORCE_W
from coupled_dmp.station.loop.control_loop import build_diagram
from coupled_dmp.station.scenario import Scenario, apply_overrides, load_scenario
from coupled_dmp.station.world.station import make_station_parts, set_initial_state

#: Scene -> (scenario name, overrides applied to it).
SCENES: dict[str, tuple[str, str | None]] = {
    "contact": ("contact-short", None),
    "contact-uncoupled": ("contact-short", "{task: {arms: {left: {coupling: {mode: none}, "
                                           "ilc: {enabled: false}}}}}"),
    "free-air": ("bimanual-spring-short", None),
}
#: Largest loop / station ratio wanted per scene (the hardware-ready issue's targets).
TARGET_RATIO = {"contact": 1.3, "free-air": 1.8}
#: A wrist force above this (N) marks the start of the contact stretch.
CONTACT_FORCE_N = 1.0


def _timed(simulator: Simulator, ends_s: list[float]) -> list[tuple[float, float]]:
    """(wall, CPU) seconds of advancing to each of ``ends_s`` in turn."""
    timings = []
    for end_s in ends_s:
        wall, cpu = time.perf_counter(), time.process_time()
        simulator.AdvanceTo(end_s)
        timings.append((time.perf_counter() - wall, time.process_time() - cpu))
    return timings


class LoopRun:
    """The closed loop of a scenario, ready to run epochs; keeps the last epoch's commands."""

    def __init__(self, scenario: Scenario, label: str) -> None:
        self.diagram, self.parts = build_diagram(scenario, label=label)
        self.simulator = Simulator(self.diagram)
        ApplySimulatorConfig(scenario.simulator_config, self.simulator)
        self.commands: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def run(self, ends_s: list[float]) -> list[tuple[float, float]]:
        context = self.simulator.get_mutable_context()
        self.parts.start_epoch(context)
        self.simulator.Initialize()
        timing = _timed(self.simulator, ends_s)
        times, signals = self.parts.read_logs(context)
        self.commands = {name: (times, arm["joint_command"]) for name, arm in signals.items()}
        force = np.max([np.linalg.norm(arm["wrench"][:, FORCE_W], axis=1)
                        for arm in signals.values()], axis=0)
        touching = np.flatnonzero(force > CONTACT_FORCE_N)
        self.contact_s = float(times[touching[0]]) if touching.size else None
        return timing


class StationRun:
    """The station alone, each arm replaying a joint command (or holding its initial joints)."""

    def __init__(self, scenario: Scenario, commands: dict[str, tuple[np.ndarray, np.ndarray]],
                 duration_s: float) -> None:
        self.scenario, self.duration_s = scenario, duration_s
        builder = DiagramBuilder()
        station = builder.AddSystem(make_station_parts(scenario).diagram)
        for name, arm in scenario.arms.items():
            if name in commands:
                times, command = commands[name]
                trajectory = PiecewisePolynomial.FirstOrderHold(times, command.T)
                source = builder.AddSystem(TrajectorySource(trajectory))
            else:
                source = builder.AddSystem(ConstantVectorSource(arm.initial_positions_rad))
            builder.Connect(source.get_output_port(),
                            station.GetInputPort(f"{name}.position"))
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        ApplySimulatorConfig(scenario.simulator_config, self.simulator)

    def run(self, ends_s: list[float]) -> list[tuple[float, float]]:
        context = self.simulator.get_mutable_context()
        context.SetTime(0.0)
        set_initial_state(self.diagram, context, self.scenario)
        self.simulator.Initialize()
        return _timed(self.simulator, ends_s)


def measure(scene: str, rate_hz: float | None, repeats: int) -> dict[str, float]:
    """Best-of-``repeats`` wall and CPU seconds per simulated second of loop and station, over
    the whole epoch and, where a wrist force first exceeds ``CONTACT_FORCE_N``, over the
    stretch in contact (from that time to the end)."""
    name, overrides = SCENES[scene]
    scenario = load_scenario(name, overrides_text=overrides)
    if rate_hz is not None:
        scenario = apply_overrides(scenario, f"controller_rate_hz: {rate_hz}", name)
    loop = LoopRun(scenario, name)
    duration = loop.parts.epoch_duration_s
    loop.run([duration])  # warm-up; the commands the station replays; the contact time
    split = loop.contact_s
    ends = [duration] if split is None else [split, duration]
    station = StationRun(scenario, loop.commands, duration)
    station.run(ends)
    loop_runs, station_runs = [], []
    for _ in range(repeats):
        loop_runs.append(loop.run(ends))
        station_runs.append(station.run(ends))

    def best(runs: list[list[tuple[float, float]]], segment: slice, index: int) -> float:
        return min(sum(timing[index] for timing in run[segment]) for run in runs)

    result = {"rate_hz": float(scenario.controller_rate_hz), "duration_s": duration,
              "contact_s": split}
    for label, runs in (("loop", loop_runs), ("station", station_runs)):
        result[f"{label}_wall"] = best(runs, slice(None), 0) / duration
        result[f"{label}_cpu"] = best(runs, slice(None), 1) / duration
        if split is not None:
            result[f"{label}_contact_wall"] = best(runs, slice(1, 2), 0) / (duration - split)
    return result


def main() -> None:
    """Measure every chosen scene at every chosen rate and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each, best kept")
    parser.add_argument("--rates", default="",
                        help="comma-separated controller rates (Hz); default the scenarios' own")
    parser.add_argument("--scenes", default=",".join(SCENES),
                        help="comma-separated subset of " + ",".join(SCENES))
    parser.add_argument("--json", action="store_true",
                        help="print only a JSON object {scene: {rate_hz: ratio}}")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")
    scenes = [scene.strip() for scene in args.scenes.split(",") if scene.strip()]
    for scene in scenes:
        if scene not in SCENES:
            parser.error(f"unknown scene {scene!r}; known: {', '.join(SCENES)}")
    try:
        rates = [float(rate) for rate in args.rates.split(",") if rate.strip()] or [None]
    except ValueError:
        parser.error(f"--rates must be comma-separated numbers (Hz), got {args.rates!r}")
    if any(rate is not None and not rate > 0.0 for rate in rates):
        parser.error(f"--rates must be positive (Hz), got {args.rates!r}")
    ratios: dict[str, dict[str, float]] = {}
    if not args.json:
        print(f"{'scene':17s} {'rate Hz':>7s} {'sim s':>6s} {'station s/s':>11s} {'loop s/s':>9s} "
          f"{'ratio':>6s} {'cpu ratio':>9s} {'in contact from':>15s} {'ratio there':>11s} "
          f"{'target':>6s}")
    with threadpool_limits(limits=1, user_api="blas"):
        for scene in scenes:
            for rate in rates:
                result = measure(scene, rate, args.repeats)
                ratio = result["loop_wall"] / result["station_wall"]
                ratios.setdefault(scene, {})[f"{result['rate_hz']:.0f}"] = round(ratio, 3)
                if args.json:
                    continue
                cpu_ratio = result["loop_cpu"] / result["station_cpu"]
                target = TARGET_RATIO.get(scene)
                verdict = "" if target is None else (
                    f"{target:5.1f}x {'ok' if min(ratio, cpu_ratio) <= target else 'ABOVE'}")
                if result["contact_s"] is None:
                    contact = f"{'-':>15s} {'-':>11s}"
                else:
                    contact_ratio = result["loop_contact_wall"] / result["station_contact_wall"]
                    contact = f"{result['contact_s']:13.2f} s {contact_ratio:10.2f}x"
                print(f"{scene:17s} {result['rate_hz']:7.0f} {result['duration_s']:6.2f} "
                      f"{result['station_wall']:11.3f} {result['loop_wall']:9.3f} "
                      f"{ratio:5.2f}x {cpu_ratio:8.2f}x {contact} {verdict}", flush=True)
    if args.json:
        print(json.dumps(ratios))


if __name__ == "__main__":
    main()
