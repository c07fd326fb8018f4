"""The station and one force-coupled arm loop in your own DiagramBuilder, with a system of yours.

Run it with::

    python examples/own_diagram.py                       # writes own_diagram_log.npz here
    python examples/own_diagram.py --out log.npz --log-rate 100 --json

What it builds, in one ``DiagramBuilder`` of its own: the station and the left arm's loop
(``coupled_dmp.station.loop.control_loop.add_control_loop``), plus a system of this file::

    DMPSystem --X_WT--> differential IK --q--> CommandFilter --> station  left.position
        ^ C_v, C_a                                                  |
    CouplingSystem <-- ZeroOrderHold (200 Hz) <-- left.wrench ------+
                                                                    |
    WristForceLogger (this file) <-- left.wrench, contact_results --+

The scenario is the package's ``contact-short`` with a 1.5 s motion and the soft box of
``contact-box`` (hydroelastic modulus 2.27e4 Pa, about 1e3 N/m under the pad): the left pad,
pointing down, moves 1.35 m -> 1.07 m onto the box whose top is at 1.08 m, force-coupled on z
with c = 0.01 m/N and F_d = 0, one epoch (the ILC learns only between epochs).
``WristForceLogger`` is a LeafSystem written here: at its own rate it records the station's
wrist force (``left.wrench``, world frame) and, as a cross-check, the contact force on the pad
computed from the plant's contact results; the sensor here reads the environment's wrench alone
(``sensor.reads_tool_weight: false``; a raw reading would carry the pad's weight too, which the
controllers take out). The script simulates the 1.8 s epoch with Drake's
``Simulator`` and saves the log (``times_s``, ``wrist_force_n``, ``contact_force_n``,
``final_port_force_n``) to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import SceneGraphInspector
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import RigidBody
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context, DiagramBuilder, EventStatus, LeafSystem

from coupled_dmp.controllers.wrench import FORCE_W, WRENCH_SIZE
from coupled_dmp.station.loop.control_loop import add_control_loop
from coupled_dmp.station.scenario import load_scenario
from coupled_dmp.station.world.station import contact_force_on_body

ARM = "left"
#: contact-short with contact-box's soft box and a shorter motion: 1.5 s down, 0.3 s to settle.
OVERRIDES = ("{boxes: {box: {hydroelastic_modulus_pa: 2.27e+4}}, "
             "sensor: {reads_tool_weight: false}, "
             "task: {settle_time_s: 0.3, arms: {left: {motion: {duration_s: 1.5}, "
             "coupling: {stiffness_n_per_m: 1000}}}}}")


class WristForceLogger(LeafSystem):
    """Records one arm's wrist force and the contact force on its tool, every ``1 / rate_hz`` s.

    Input ports:

    - ``wrench`` (12): the station's ``<arm>.wrench``, ``[torque_W, force_W, torque_T,
      force_T]`` (N m, N), the environment's wrench on the tool about its tip.
    - ``contact_results`` (abstract ``ContactResults``): the station's ``contact_results``.

    A periodic publish event at ``t = k / rate_hz`` (from t = 0) appends the time (s), the world
    frame force ``force_W`` (N) and the total contact force on ``tool_body`` (N, world) to
    ``times``, ``wrist_forces`` and ``contact_forces``. Publish events may not change the context,
    so the samples live on the system object: one simulation at a time; ``clear()`` before
    reusing it.
    """

    def __init__(self, plant: MultibodyPlant, inspector: SceneGraphInspector,
                 tool_body: RigidBody, rate_hz: float):
        super().__init__()
        self._plant, self._inspector, self._tool_body = plant, inspector, tool_body
        self._wrench = self.DeclareVectorInputPort("wrench", WRENCH_SIZE)
        self._contact = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self.DeclarePeriodicPublishEvent(1.0 / rate_hz, 0.0, self._record)
        self.times: list[float] = []
        self.wrist_forces: list[np.ndarray] = []
        self.contact_forces: list[np.ndarray] = []

    def clear(self) -> None:
        """Forget every sample."""
        self.times, self.wrist_forces, self.contact_forces = [], [], []

    def _record(self, context: Context) -> EventStatus:
        wrench = self._wrench.Eval(context)
        contact = contact_force_on_body(self._plant, self._inspector,
                                        self._contact.Eval(context), self._tool_body)
        self.times.append(context.get_time())
        self.wrist_forces.append(np.array(wrench[FORCE_W]))
        self.contact_forces.append(contact)
        return EventStatus.Succeeded()


def run(duration_s: float | None, log_rate_hz: float) -> dict[str, np.ndarray]:
    """Build the diagram, simulate ``duration_s`` (s; None: the motion plus its settle time)
    and return the logger's samples (``log_rate_hz``, Hz).

    Returns ``times_s`` (n,), ``wrist_force_n`` and ``contact_force_n`` (n, 3; N, world) as the
    logger recorded them, ``final_port_force_n`` (3,): the station's ``left.wrench`` force
    evaluated in the final context, and ``peak_force_n`` (the largest |wrist force|, N).
    """
    scenario = load_scenario("contact-short", overrides_text=OVERRIDES)
    builder = DiagramBuilder()
    # The station and the left arm's loop (DMP -> differential IK -> command filter, the
    # coupling reading the held wrist force). Before anything is built this fits the DMP and
    # checks the gains and the path's reachability, raising if one fails.
    loop = add_control_loop(builder, scenario, label="contact-short")
    station = loop.station.diagram

    # Our own system, reading the station's ports directly (not through the loop's holds).
    logger = builder.AddNamedSystem("wrist_force_logger", WristForceLogger(
        loop.station.plant, loop.station.scene_graph.model_inspector(),
        loop.station.arms[ARM].tool_body, log_rate_hz))
    builder.Connect(station.GetOutputPort(f"{ARM}.wrench"), logger.GetInputPort("wrench"))
    builder.Connect(station.GetOutputPort("contact_results"),
                    logger.GetInputPort("contact_results"))
    loop.diagram = builder.Build()

    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    # The start of an epoch: the arm at rest at its initial joints, the DMP at its start, the
    # IK and command filter at the initial joints, the coupling with no previous value.
    loop.start_epoch(context)
    simulator.Initialize()
    if duration_s is None:
        duration_s = loop.epoch_duration_s
    simulator.AdvanceTo(duration_s)

    station_context = station.GetMyContextFromRoot(context)
    final = station.GetOutputPort(f"{ARM}.wrench").Eval(station_context)[FORCE_W]
    wrist = np.array(logger.wrist_forces)
    return {
        "times_s": np.array(logger.times),
        "wrist_force_n": wrist,
        "contact_force_n": np.array(logger.contact_forces),
        "final_port_force_n": np.array(final),
        "peak_force_n": np.array(np.linalg.norm(wrist, axis=1).max()),
    }


def main(argv: list[str] | None = None) -> int:
    """Simulate, save the log to ``--out`` and print what the logger recorded."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("own_diagram_log.npz"),
                        help="where to save the log (.npz)")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time (s); default the motion and its settling, 1.8 s")
    parser.add_argument("--log-rate", type=float, default=100.0, help="logger rate (Hz)")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    args = parser.parse_args(argv)

    log = run(args.duration, args.log_rate)
    np.savez(args.out, **log)
    times, wrist = log["times_s"], log["wrist_force_n"]
    touching = np.flatnonzero(np.linalg.norm(wrist, axis=1) > 1.0)
    summary = {
        "samples": int(times.size),
        "first_time_s": float(times[0]),
        "last_time_s": float(times[-1]),
        "peak_force_n": float(log["peak_force_n"]),
        "first_contact_s": float(times[touching[0]]) if touching.size else None,
        "final_force_z_n": float(wrist[-1, 2]),
        "final_port_force_z_n": float(log["final_port_force_n"][2]),
        "out": str(args.out),
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"logged {summary['samples']} samples from {summary['first_time_s']:.3f} s to "
              f"{summary['last_time_s']:.3f} s at {args.log_rate:g} Hz")
        print(f"first contact at {summary['first_contact_s']} s, peak wrist force "
              f"{summary['peak_force_n']:.2f} N, final F_z {summary['final_force_z_n']:.2f} N "
              f"(station port: {summary['final_port_force_z_n']:.2f} N)")
        print(f"saved {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
