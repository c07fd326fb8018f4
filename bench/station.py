"""Real-time rate (simulated time / wall time) of the station alone, in three scenes (plus one).

Run: ``python bench/station.py [--duration 3] [--repeats 3] [--integrators euler,rk3,...]``
(after ``pip install -e .``; or ``python -m bench.station`` from the repository root). Not part
of the tests.

Scenes, each driven through ``<arm>.position`` by a C++ TrajectorySource (a cubic spline
through the smooth reference sampled at 100 Hz), so the only Python on the per-step path is what
the station itself holds:

- ``free air``: ``free-air``, both arms; joints 1, 2, 4, 6 swing +-0.15 rad at 0.5 Hz.
- ``pressing``: ``press-box``, the pad in contact with the soft box, commanded 2-10 mm into it
  and back at 0.5 Hz (wrist force about 10-40 N).
- ``bar``: ``hold-bar``, both grips holding the bar (weld joint + weld constraint) move it up and
  down by +-5 cm at 0.25 Hz (joint-space interpolation between IK solutions).
- ``free air (py)``: as ``free air``, with the reference computed by a Python LeafSystem output
  (as a task controller would), to count how often each integrator evaluates it.

Integrators (the plant is discrete at 1 ms; the InverseDynamicsControllers' integral states are
the only continuous states):

- ``euler``: explicit Euler, fixed 1 ms steps (the scenarios' default).
- ``rk3``: Runge-Kutta 3 with fixed 1 ms steps: three derivative evaluations per step, each one
  evaluating the reference.
- ``rk3-zoh``: as ``rk3`` with a 1 ms ZeroOrderHold between the reference and the station, so the
  reference is evaluated once per step (and lags by one step).
- ``rk3-error``: Drake's default (error-controlled RK3, max step 0.1 s).

Targets on one core: free air >= 8x, pressing >= 2x, bar >= 5x. ``rate`` is simulated time over
wall time; ``cpu`` over this process's CPU time, which is what to compare when other processes
share the machine (the verdict uses the better of the two). The table also prints the joint
tracking error (max over time and joints of |q - q_ref|, rad) and, for pressing, the wrist force
range, to show that the integrators agree.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import TrajectorySource, ZeroOrderHold
from pydrake.trajectories import PiecewisePolynomial

from coupled_dmp.controllers.wrench import FORCE_W_Z
from coupled_dmp.station.scenario import Scenario, apply_overrides, load_scenario
from coupled_dmp.station.world.kinematics import R_WT_DOWN, solve_arm_ik
from coupled_dmp.station.world.station import make_station_parts, set_initial_state

TARGETS = {"free air": 8.0, "pressing": 2.0, "bar": 5.0}
INTEGRATORS = {
    "euler": SimulatorConfig(integration_scheme="explicit_euler", max_step_size=1e-3,
                             use_error_control=False),
    "rk3": SimulatorConfig(integration_scheme="runge_kutta3", max_step_size=1e-3,
                           use_error_control=False),
    "rk3-zoh": SimulatorConfig(integration_scheme="runge_kutta3", max_step_size=1e-3,
                               use_error_control=False),
    "rk3-error": SimulatorConfig(),
}


@dataclass
class Scene:
    """A scenario plus a smooth joint reference per arm: q_ref(t) = a + b * sin(2 pi f t)."""

    name: str
    scenario: Scenario
    centre: dict[str, np.ndarray]
    amplitude: dict[str, np.ndarray]
    frequency_hz: float


def _with_initial_positions(scenario: Scenario, positions: dict[str, np.ndarray]) -> Scenario:
    text = "arms: {" + ", ".join(
        f"{name}: {{initial_positions_rad: [{', '.join(repr(float(v)) for v in q)}]}}"
        for name, q in positions.items()) + "}"
    return apply_overrides(scenario, text, "bench")


def free_air_scene() -> Scene:
    scenario = load_scenario("free-air")
    amplitude = np.array([0.15, 0.15, 0.0, 0.15, 0.0, 0.15, 0.0])
    centre = {name: np.asarray(arm.initial_positions_rad) for name, arm in scenario.arms.items()}
    # Start at the reference's value at t = 0 (sin = 0): the centre.
    return Scene("free air", scenario, centre, {n: amplitude for n in centre}, 0.5)


def pressing_scene() -> Scene:
    scenario = load_scenario("press-box")
    box = scenario.boxes["box"]
    top = box.pose.xyz_m[2] + box.size_xyz_m[2] / 2.0
    x, y = box.pose.xyz_m[:2]
    arm = scenario.arms["left"]
    q_shallow = solve_arm_ik("left", arm, RigidTransform(R_WT_DOWN, [x, y, top - 0.002]))
    q_deep = solve_arm_ik("left", arm, RigidTransform(R_WT_DOWN, [x, y, top - 0.010]),
                           q_nominal=q_shallow)
    centre = (q_shallow + q_deep) / 2.0
    scenario = _with_initial_positions(scenario, {"left": centre})
    return Scene("pressing", scenario, {"left": centre}, {"left": (q_deep - q_shallow) / 2.0}, 0.5)


def bar_scene() -> Scene:
    scenario = load_scenario("hold-bar")
    centre, amplitude = {}, {}
    for name, arm in scenario.arms.items():
        q0 = np.asarray(arm.initial_positions_rad)
        X_WT = RigidTransform(R_WT_DOWN, [0.0, 0.0, 0.0])
        bar = scenario.bars[arm.hold.object_name]
        sign = 1.0 if arm.hold.object_frame == "left_grip" else -1.0
        p = np.asarray(bar.pose.xyz_m) + [0.0, sign * (bar.length_m / 2.0 - 0.03), 0.0]
        q_up = solve_arm_ik(name, arm, RigidTransform(X_WT.rotation(), p + [0, 0, 0.05]),
                             q_nominal=q0)
        q_down = solve_arm_ik(name, arm, RigidTransform(X_WT.rotation(), p - [0, 0, 0.05]),
                               q_nominal=q0)
        centre[name], amplitude[name] = q0, (q_up - q_down) / 2.0
    return Scene("bar", scenario, centre, amplitude, 0.25)


class SineReference(LeafSystem):
    """q_ref(t) = centre + amplitude * sin(2 pi f t) (rad), computed in Python when evaluated,
    standing in for a Python task controller; counts its evaluations."""

    def __init__(self, centre: np.ndarray, amplitude: np.ndarray, frequency_hz: float) -> None:
        super().__init__()
        self._centre, self._amplitude = np.asarray(centre), np.asarray(amplitude)
        self._omega = 2.0 * np.pi * frequency_hz
        self.evaluations = 0
        self.DeclareVectorOutputPort("q_ref", len(centre), self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output) -> None:
        self.evaluations += 1
        output.SetFromVector(self._centre + self._amplitude * np.sin(self._omega
                                                                     * context.get_time()))


def run(scene: Scene, integrator: str, duration_s: float,
        python_reference: bool = False) -> dict[str, float]:
    """Simulates ``scene`` for 0.2 s of warm-up plus ``duration_s`` and returns measurements.

    With ``python_reference`` the reference comes from a :class:`SineReference` per arm instead of
    a TrajectorySource, and the result holds its evaluations per plant step.
    """
    parts = make_station_parts(scene.scenario)
    builder = DiagramBuilder()
    station = builder.AddSystem(parts.diagram)
    end = 0.2 + duration_s
    times = np.arange(0.0, end + 0.02, 0.01)
    references, python_sources = {}, []
    for name in scene.centre:
        samples = scene.centre[name][:, None] + scene.amplitude[name][:, None] * np.sin(
            2.0 * np.pi * scene.frequency_hz * times)[None, :]
        references[name] = PiecewisePolynomial.CubicShapePreserving(times, samples, True)
        if python_reference:
            source = builder.AddSystem(SineReference(scene.centre[name], scene.amplitude[name],
                                                     scene.frequency_hz))
            python_sources.append(source)
        else:
            source = builder.AddSystem(TrajectorySource(references[name]))
        command = source.get_output_port()
        if integrator == "rk3-zoh":
            hold = builder.AddSystem(ZeroOrderHold(scene.scenario.plant_config.time_step, 7))
            builder.Connect(command, hold.get_input_port())
            command = hold.get_output_port()
        builder.Connect(command, station.GetInputPort(f"{name}.position"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(INTEGRATORS[integrator], simulator)
    context = simulator.get_mutable_context()
    set_initial_state(diagram, context, scene.scenario)
    simulator.Initialize()
    station_context = station.GetMyContextFromRoot(context)
    simulator.AdvanceTo(0.2)

    tracking_error, forces = 0.0, []
    evaluations_before = sum(source.evaluations for source in python_sources)
    start, start_cpu = time.perf_counter(), time.process_time()
    step = 0.05  # Read the outputs at 20 Hz, as a slow harness would.
    t = 0.2
    while t < end - 1e-9:
        t = min(t + step, end)
        simulator.AdvanceTo(t)
        for name, reference in references.items():
            q = station.GetOutputPort(f"{name}.state").Eval(station_context)[:7]
            tracking_error = max(tracking_error,
                                 float(np.max(np.abs(q - reference.value(t).ravel()))))
        if scene.name == "pressing":
            forces.append(station.GetOutputPort("left.wrench").Eval(station_context)[FORCE_W_Z])
    wall = time.perf_counter() - start
    cpu = time.process_time() - start_cpu
    result = {"rate": duration_s / wall, "cpu_rate": duration_s / cpu, "wall": wall,
              "tracking": tracking_error}
    if forces:
        result["force_min"], result["force_max"] = min(forces), max(forces)
    if python_sources:
        steps = duration_s / scene.scenario.plant_config.time_step
        evaluations = sum(source.evaluations for source in python_sources) - evaluations_before
        result["evaluations_per_step"] = evaluations / len(python_sources) / steps
    return result


def main() -> None:
    """Runs every scene with every chosen integrator and prints the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=3,
                        help="runs per cell; the fastest is printed (the machine is shared)")
    parser.add_argument("--integrators", default="euler,rk3,rk3-zoh,rk3-error",
                        help="comma-separated subset of " + ",".join(INTEGRATORS))
    args = parser.parse_args()
    integrators = [name.strip() for name in args.integrators.split(",") if name.strip()]
    for name in integrators:
        if name not in INTEGRATORS:
            parser.error(f"unknown integrator {name!r}; known: {', '.join(INTEGRATORS)}")

    scenes = [free_air_scene(), pressing_scene(), bar_scene()]
    cells = [(scene, integrator, False) for scene in scenes for integrator in integrators]
    cells += [(scenes[0], integrator, True) for integrator in integrators]
    print(f"{'scene':15s} {'integrator':10s} {'rate':>7s} {'cpu':>7s} {'target':>7s} "
          f"{'wall s':>7s} {'max|q-q_ref| rad':>17s}  notes")
    for scene, integrator, python_reference in cells:
        result = max((run(scene, integrator, args.duration, python_reference)
                      for _ in range(args.repeats)), key=lambda r: r["cpu_rate"])
        target = TARGETS[scene.name]
        best = max(result["rate"], result["cpu_rate"])
        notes = "ok" if best >= target else "BELOW TARGET"
        if "force_min" in result:
            notes += f"; wrist force {result['force_min']:.1f}..{result['force_max']:.1f} N"
        if "evaluations_per_step" in result:
            notes += f"; Python reference: {result['evaluations_per_step']:.2f} calls/step"
        label = scene.name + (" (py)" if python_reference else "")
        print(f"{label:15s} {integrator:10s} {result['rate']:6.2f}x "
              f"{result['cpu_rate']:6.2f}x {target:6.1f}x "
              f"{result['wall']:7.2f} {result['tracking']:17.5f}  {notes}", flush=True)


if __name__ == "__main__":
    main()
