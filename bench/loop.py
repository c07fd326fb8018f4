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

Per part (issue 23's probe, printed after the table; ``--no-parts`` leaves it out, ``--json``
too): the station driven through each of ``PARTS`` in turn, each replaying the loop's commands,
as a ratio to the station with the ``TrajectorySource`` alone, beside the full loop's ratio and
the ratio of the same loop with its controllers in the Diagram form (``controller_form:
diagram``, one system per part; the loop itself runs each scenario's default, the fused form):
what one per-sample part costs against the plant, measured in the same run with every change.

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
from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, ZeroOrderHold
from pydrake.trajectories import PiecewisePolynomial
from threadpoolctl import threadpool_limits

from coupled_dmp.controllers.wrench import FORCE_W
from coupled_dmp.station.loop.arm_controller import ToolPose
from coupled_dmp.station.loop.control_loop import build_diagram
from coupled_dmp.station.scenario import Scenario, apply_overrides, load_scenario
from coupled_dmp.station.world.kinematics import add_differential_ik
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


#: The parts each arm of the station is driven through in the per-part rows (issue 23's probe),
#: each replaying the loop's own commands: ``replay`` the C++ ``TrajectorySource`` alone (the
#: station baseline), ``zoh`` that source sampled by a C++ ``ZeroOrderHold`` at the controller
#: rate (the event alone), ``python`` a Python LeafSystem with a periodic update at the
#: controller rate that looks the command up in a table, ``diff_ik`` a Python source of the
#: tool poses of those commands (forward kinematics, looked up per sample) into Drake's
#: ``DifferentialInverseKinematicsIntegrator`` at the controller rate (the IK's QP alone).
PARTS = ("replay", "zoh", "python", "diff_ik")


class _TableCommand(LeafSystem):
    """Python: a periodic update at ``period`` (s) that stores the table's row for the time."""

    def __init__(self, values: np.ndarray, period: float) -> None:
        super().__init__()
        self._values, self._period = values, period
        state = self.DeclareDiscreteState(values[0])
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("command", state)

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        index = min(int(round(context.get_time() / self._period)), len(self._values) - 1)
        discrete_state.get_mutable_vector(0).SetFromVector(self._values[index])


class _TablePose(LeafSystem):
    """Python: the tool pose X_WT of the table's row for the time (abstract output)."""

    def __init__(self, poses: list[RigidTransform], period: float) -> None:
        super().__init__()
        self._poses, self._period = poses, period
        self.DeclareAbstractOutputPort("pose", lambda: AbstractValue.Make(RigidTransform()),
                                       self._calc)

    def _calc(self, context: Context, output: AbstractValue) -> None:
        index = min(int(round(context.get_time() / self._period)), len(self._poses) - 1)
        output.set_value(self._poses[index])


class StationRun:
    """The station alone, each arm replaying a joint command (or holding its initial joints)
    through one of ``PARTS``."""

    def __init__(self, scenario: Scenario, commands: dict[str, tuple[np.ndarray, np.ndarray]],
                 duration_s: float, part: str = "replay", plans: dict | None = None) -> None:
        self.scenario, self.duration_s = scenario, duration_s
        period = 1.0 / float(scenario.controller_rate_hz)
        builder = DiagramBuilder()
        station = builder.AddSystem(make_station_parts(scenario).diagram)
        self.diff_iks = []
        for name, arm in scenario.arms.items():
            if name not in commands:
                source = builder.AddSystem(ConstantVectorSource(arm.initial_positions_rad))
                builder.Connect(source.get_output_port(), station.GetInputPort(f"{name}.position"))
                continue
            times, command = commands[name]
            if part == "python":
                port = builder.AddSystem(_TableCommand(command, period)).get_output_port()
            elif part == "diff_ik":
                plan = plans[name]
                tool = ToolPose(plan.controller_plant, plan.tool_frame)
                poses = [tool.pose(q) for q in command]
                pose = builder.AddSystem(_TablePose(poses, period))
                diff_ik = add_differential_ik(builder, plan.controller_plant,
                                              plan.tool_frame_name, period, plan.q0,
                                              name=f"{name}.probe_diff_ik")
                builder.Connect(pose.get_output_port(), diff_ik.GetInputPort("X_AE_desired"))
                self.diff_iks.append((diff_ik, plan.q0))
                port = diff_ik.GetOutputPort("joint_positions")
            else:
                trajectory = PiecewisePolynomial.FirstOrderHold(times, command.T)
                port = builder.AddSystem(TrajectorySource(trajectory)).get_output_port()
                if part == "zoh":
                    hold = builder.AddSystem(ZeroOrderHold(period, command.shape[1]))
                    builder.Connect(port, hold.get_input_port())
                    port = hold.get_output_port()
            builder.Connect(port, station.GetInputPort(f"{name}.position"))
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        ApplySimulatorConfig(scenario.simulator_config, self.simulator)

    def run(self, ends_s: list[float]) -> list[tuple[float, float]]:
        context = self.simulator.get_mutable_context()
        context.SetTime(0.0)
        set_initial_state(self.diagram, context, self.scenario)
        for diff_ik, q0 in self.diff_iks:
            diff_ik.SetPositions(diff_ik.GetMyMutableContextFromRoot(context), q0)
        self.simulator.Initialize()
        return _timed(self.simulator, ends_s)


def measure(scene: str, rate_hz: float | None, repeats: int,
            with_parts: bool = True) -> dict[str, Any]:
    """Best-of-``repeats`` wall and CPU seconds per simulated second of loop and station, over
    the whole epoch and, where a wrist force first exceeds ``CONTACT_FORCE_N``, over the
    stretch in contact (from that time to the end); with ``with_parts`` also the station driven
    through each of ``PARTS`` (``parts_wall``, wall seconds per simulated second), all runs
    alternating."""
    name, overrides = SCENES[scene]
    scenario = load_scenario(name, overrides_text=overrides)
    if rate_hz is not None:
        scenario = apply_overrides(scenario, f"controller_rate_hz: {rate_hz}", name)
    loop = LoopRun(scenario, name)
    duration = loop.parts.epoch_duration_s
    loop.run([duration])  # warm-up; the commands the station replays; the contact time
    split = loop.contact_s
    ends = [duration] if split is None else [split, duration]
    plans = {name: arm.plan for name, arm in loop.parts.arms.items()}
    stations = {part: StationRun(scenario, loop.commands, duration, part, plans)
                for part in (PARTS if with_parts else PARTS[:1])}
    for station in stations.values():
        station.run(ends)
    # The same loop with the Diagram form of the controllers (one system per part), beside.
    diagram_loop = None
    if with_parts:
        diagram_loop = LoopRun(apply_overrides(scenario, "controller_form: diagram", name), name)
        diagram_loop.run(ends)
    loop_runs, part_runs = [], {part: [] for part in stations}
    diagram_runs = []
    for _ in range(repeats):
        loop_runs.append(loop.run(ends))
        for part, station in stations.items():
            part_runs[part].append(station.run(ends))
        if diagram_loop is not None:
            diagram_runs.append(diagram_loop.run(ends))
    station_runs = part_runs["replay"]

    def best(runs: list[list[tuple[float, float]]], segment: slice, index: int) -> float:
        return min(sum(timing[index] for timing in run[segment]) for run in runs)

    result = {"rate_hz": float(scenario.controller_rate_hz), "duration_s": duration,
              "contact_s": split}
    for label, runs in (("loop", loop_runs), ("station", station_runs)):
        result[f"{label}_wall"] = best(runs, slice(None), 0) / duration
        result[f"{label}_cpu"] = best(runs, slice(None), 1) / duration
        if split is not None:
            result[f"{label}_contact_wall"] = best(runs, slice(1, 2), 0) / (duration - split)
    result["parts_wall"] = {part: best(runs, slice(None), 0) / duration
                            for part, runs in part_runs.items()}
    if diagram_runs:
        result["parts_wall"]["diagram"] = best(diagram_runs, slice(None), 0) / duration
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
    parser.add_argument("--no-parts", action="store_true",
                        help="leave out the per-part rows (the station through each of PARTS)")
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
    part_rows: list[tuple[str, dict[str, Any]]] = []
    if not args.json:
        print(f"{'scene':17s} {'rate Hz':>7s} {'sim s':>6s} {'station s/s':>11s} {'loop s/s':>9s} "
          f"{'ratio':>6s} {'cpu ratio':>9s} {'in contact from':>15s} {'ratio there':>11s} "
          f"{'target':>6s}")
    with threadpool_limits(limits=1, user_api="blas"):
        for scene in scenes:
            for rate in rates:
                result = measure(scene, rate, args.repeats, not args.no_parts and not args.json)
                part_rows.append((scene, result))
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
    elif not args.no_parts:
        print("\nper part (wall time over the station replaying the commands, same run):")
        print(f"{'scene':17s} {'rate Hz':>7s} " + " ".join(f"{part:>8s}" for part in PARTS)
              + f" {'loop':>8s} {'diagram':>8s}")
        for scene, result in part_rows:
            base = result["parts_wall"]["replay"]
            cells = " ".join(f"{result['parts_wall'][part] / base:7.2f}x" for part in PARTS)
            diagram = result["parts_wall"].get("diagram")
            diagram_cell = "-" if diagram is None else f"{diagram / base:.2f}x"
            print(f"{scene:17s} {result['rate_hz']:7.0f} {cells} "
                  f"{result['loop_wall'] / base:7.2f}x {diagram_cell:>8s}")


if __name__ == "__main__":
    main()
