"""Why the soft box's contact force rang at 33 Hz: friction on the walls of the pad's dent.

Run: ``python tools/contact_ripple_probe.py [--gains]`` (after ``pip install -e .``; about
1 min, plus one with ``--gains``). Prints:

1. The station alone (no DMP, no coupling): the left pad of ``contact-force`` held 4 mm deep in
   the soft box (about 4 N), its joint command moved by ``a sin(2 pi f t)`` along the IK's
   direction for a vertical travel (orientation held). For each box friction, frequency and
   amplitude of the commanded travel: the amplitude of the contact force's vertical component
   at f, of the pad's vertical travel, their ratio and phase. A spring-and-damper box gives a
   ratio near its stiffness, with a phase near 180 deg (up against down) that the damper turns
   towards 90 deg as f grows (b = 0.04 s k); a Coulomb relay gives a force amplitude that does
   not depend on the travel's, 90 deg away from it.
2. The linear model of the loop with the arm in it (``coupled_dmp.station.loop.force_loop``), with
   and without 0.3 N of Coulomb friction along the press, at 100, 200 and 1000 Hz: the
   ripple's standard deviation and frequency once it has settled.
3. The whole loop: one epoch of ``contact-force`` (no learning yet) with the box's friction at 0.9
   and at 0 (the scenario's): the true force's ripple over the last 5 s (standard deviation
   after removing a cubic trend) and its strongest frequency.
4. With ``--gains``: ``contact-short`` (the stiff box) with the ILC off and a 1.5 s settle, and
   ``contact-force`` (the soft box), one epoch per gain c, the gain check with the arm in the loop
   skipped so that the gains it refuses run too: the model's damping ratio and frequency for each
   c, and the true force's standard deviation and strongest frequency over the last 1 s / 5 s.
"""

from __future__ import annotations

import sys
import tempfile
import warnings

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import VectorLogSink

from coupled_dmp.station.loop.control_loop import build_diagram
from coupled_dmp.station.loop.force_loop import ContactRippleWarning, arm_axis, ripple
from coupled_dmp.station.loop.task import force_loop, plan_task
from coupled_dmp.station.runs.harness import run_epochs
from coupled_dmp.station.scenario import apply_overrides, load_scenario
from coupled_dmp.station.scenario.drivers import driver_gains
from coupled_dmp.station.world.kinematics import solve_tool_ik
from coupled_dmp.station.world.station import make_station, set_initial_state

SCENARIO = "contact-force"
#: Depth of the pad below the box's top face (m): about 4 N on the 1.0e3 N/m box.
DEPTH_M = 0.004
BOX_TOP_M = 1.08
SETTLE_S = 1.0
RECORD_S = 2.0


class _Command(LeafSystem):
    """q_c + direction a sin(2 pi f t), the sine ramped in over 0.5 s after ``SETTLE_S``."""

    def __init__(self, q_c: np.ndarray, direction: np.ndarray, amplitude: float, frequency: float):
        super().__init__()
        self._q_c, self._direction = q_c, direction
        self._amplitude, self._frequency = amplitude, frequency
        self.DeclareVectorOutputPort("q", q_c.size, self._calc)

    def _calc(self, context, output) -> None:
        t = context.get_time()
        ramp = min(1.0, max(0.0, (t - SETTLE_S) / 0.5))
        output.SetFromVector(self._q_c + self._direction * self._amplitude * ramp
                             * np.sin(2.0 * np.pi * self._frequency * t))


def _phasor(signal: np.ndarray, times: np.ndarray, frequency: float) -> complex:
    """Complex amplitude of ``signal`` at ``frequency`` (Hz) over whole periods."""
    window = times >= times[-1] - RECORD_S
    values = signal[window] - signal[window].mean()
    return complex(2.0 * np.mean(values * np.exp(-2j * np.pi * frequency * times[window])))


def station_response(friction: float, frequency: float, travel_m: float) -> tuple[float, ...]:
    """(|F_z| N, |z| m, |F_z / z| N/m, phase deg) of the pressed pad shaken at ``frequency``."""
    scenario = apply_overrides(load_scenario(SCENARIO), f"boxes: {{box: {{friction: {friction}}}}}",
                               SCENARIO)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ContactRippleWarning)
        plan = plan_task(scenario, SCENARIO, check_reachability=False)["left"]
    target = plan.goal_m.copy()
    target[2] = BOX_TOP_M - DEPTH_M
    q_c = solve_tool_ik(plan.controller_plant, plan.tool_frame, target, plan.orientation, plan.q0)
    axis = arm_axis(plan.controller_plant, plan.tool_frame, q_c, [0.0, 0.0, 1.0],
                    *driver_gains(scenario.model_drivers["left"]))
    scenario.arms["left"].initial_positions_rad = [float(v) for v in q_c]
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario))
    station.set_name("station")
    command = builder.AddSystem(_Command(q_c, axis.ik_direction, travel_m, frequency))
    builder.Connect(command.get_output_port(), station.GetInputPort("left.position"))
    force_log = builder.AddSystem(VectorLogSink(3, scenario.plant_config.time_step))
    builder.Connect(station.GetOutputPort("left.true_force"), force_log.get_input_port())
    state_log = builder.AddSystem(VectorLogSink(14, scenario.plant_config.time_step))
    builder.Connect(station.GetOutputPort("left.state"), state_log.get_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    set_initial_state(diagram, context, scenario)
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    simulator.AdvanceTo(SETTLE_S + 0.5 + RECORD_S)
    forces = force_log.FindLog(context)
    times = forces.sample_times()
    heights = plan.tool_positions(state_log.FindLog(context).data().T[:, :7])[:, 2]
    force = _phasor(forces.data()[2], times, frequency)
    height = _phasor(heights, times, frequency)
    return abs(force), abs(height), abs(force / height), float(np.angle(force / height, deg=True))


def model_ripple(rate_hz: float, friction: float) -> tuple[float, float]:
    """(std N, frequency Hz) of the modelled loop's force at ``rate_hz`` with ``friction`` N."""
    scenario = load_scenario(SCENARIO)
    plan = plan_task(scenario, SCENARIO, check_reachability=False)["left"]
    loop = force_loop(scenario, plan, 2, rate_hz=rate_hz)
    times, forces = loop.simulate(float(plan.task.coupling.c), 6.0, friction)
    return ripple(forces[times >= 3.0], loop.period)


def loop_ripple(friction: float) -> tuple[float, float]:
    """(std N, frequency Hz) of the true force's ripple over the last 5 s of one epoch of
    ``contact-force`` with the box's friction at ``friction``."""
    scenario = apply_overrides(load_scenario(SCENARIO), f"boxes: {{box: {{friction: {friction}}}}}",
                               SCENARIO)
    with warnings.catch_warnings(), tempfile.TemporaryDirectory() as out:
        warnings.simplefilter("ignore", ContactRippleWarning)
        run_epochs(scenario, 1, out, quiet=True, scenario_name=SCENARIO, replays="none")
        arrays = np.load(f"{out}/epoch_001.npz")
        times, force = arrays["time_s"], arrays["left.true_force_n"][:, 2]
    window = times >= times[-1] - 5.0
    t, f = times[window], force[window]
    return ripple(f - np.polyval(np.polyfit(t, f, 3), t), t[1] - t[0])


STIFF_BOX_GAINS = (0.006, 0.008, 0.0093, 0.01, 0.011, 0.014)
SOFT_BOX_GAINS = (0.5, 1.0, 2.0)


def gain_ripple(name: str, overrides: str, c: float,
                window_s: float) -> tuple[float, float, float, float]:
    """(damping ratio, its Hz, std N, strongest Hz) of one epoch of scenario ``name`` with
    ``overrides`` at gain ``c`` (m/N), the arm-aware check skipped: the model's least damped
    pole, and the true force over the epoch's last ``window_s`` s."""
    scenario = apply_overrides(load_scenario(name), overrides, name)
    scenario = apply_overrides(scenario, f"task: {{arms: {{left: {{coupling: {{c: {c}}}}}}}}}",
                               name)
    plans = plan_task(scenario, name, check_with_arm=False)
    loop = force_loop(scenario, plans["left"], 2)
    zeta, ringing = loop.least_damping(c)
    diagram, parts = build_diagram(scenario, plans=plans)
    context = diagram.CreateDefaultContext()
    simulator = Simulator(diagram, context)
    parts.start_epoch(context)
    simulator.Initialize()
    simulator.AdvanceTo(parts.epoch_duration_s)
    times, signals = parts.read_logs(context)
    window = times >= times[-1] - window_s
    std, frequency = ripple(signals["left"]["true_force"][window, 2], times[1] - times[0])
    return zeta, ringing, std, frequency


def main(gains: bool = False) -> None:
    """Prints the tables (the fourth with ``gains``)."""
    print("station alone, pad 4 mm deep in the soft box, shaken along z:")
    for friction in (0.9, 0.0):
        for frequency, travel in ((1.0, 5e-5), (33.33, 5e-5), (33.33, 1.5e-5)):
            force, height, ratio, phase = station_response(friction, frequency, travel)
            print(f"  box friction {friction:g}, {frequency:5.2f} Hz, commanded travel "
                  f"{travel:.0e} m: |F_z| {force:.3f} N, |z| {1e6 * height:.1f} um, "
                  f"|F_z/z| {ratio:.3g} N/m, phase {phase:.0f} deg")
    print("model of the loop (c = 0.5 m/N, k = 1.0e3 N/m), settled ripple of the force read:")
    for rate in (100.0, 200.0, 1000.0):
        for friction in (0.3, 0.0):
            std, frequency = model_ripple(rate, friction)
            print(f"  {rate:g} Hz, friction {friction:g} N: std {std:.3f} N at {frequency:.1f} Hz")
    print("the whole loop, one epoch of contact-force, true force over the last 5 s:")
    for friction in (0.9, 0.0):
        std, frequency = loop_ripple(friction)
        print(f"  box friction {friction:g}: ripple std {std:.4f} N, strongest at "
              f"{frequency:.1f} Hz")
    if not gains:
        return
    tables = (("contact-short (stiff box), ILC off, 1.5 s settle, true force over the last 1 s",
               "contact-short",
               "{task: {settle_time_s: 1.5, arms: {left: {ilc: {enabled: false}}}}}",
               STIFF_BOX_GAINS, 1.0),
              ("contact-force (soft box), one epoch, true force over the last 5 s",
               "contact-force", "{}", SOFT_BOX_GAINS, 5.0))
    for title, name, overrides, values, window in tables:
        print(f"{title}:")
        for c in values:
            zeta, ringing, std, frequency = gain_ripple(name, overrides, c, window)
            print(f"  c {c:g} m/N: model damping ratio {zeta:.3f} at {ringing:.1f} Hz; station "
                  f"std {std:.3f} N, strongest at {frequency:.1f} Hz")


if __name__ == "__main__":
    main("--gains" in sys.argv[1:])
