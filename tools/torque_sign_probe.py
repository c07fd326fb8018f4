"""The sign of the simulated iiwa's ``torque_measured`` (Drake issue #13374), on the station.

Run: ``python tools/torque_sign_probe.py``. It runs the in-process loop of ``contact-short`` to
t = 3.4 s (the pad at rest on the stiff box, in the settle phase) and prints the left arm's
``torque_measured``, ``torque_external`` (the station's, i.e. its ``SimIiwaDriver``'s and what
``sim-hardware`` sends in ``lcmt_iiwa_status``) and the plant's gravity generalized forces on
the arm's joints, and the sum of the three. At rest the sum is near zero: the simulated
``torque_measured`` is the actuation Drake applies, minus the torques gravity and the contact
apply, so it has the opposite sign of ``torque_external``'s share, where a real iiwa's measured
joint torque has the same sign as its external torque (the issue's table). Units: N m.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import Simulator

from coupled_dmp.station.loop.control_loop import build_diagram
from coupled_dmp.station.scenario import load_scenario

#: The time (s) of the reading: the pad rests on the box.
AT_S = 3.4


def main() -> None:
    """Runs and prints."""
    scenario = load_scenario("contact-short")
    diagram, parts = build_diagram(scenario)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    parts.start_epoch(context, sensor_seed=0)
    simulator.Initialize()
    simulator.AdvanceTo(AT_S)
    station = parts.station.diagram
    station_context = station.GetMyContextFromRoot(context)

    def read(name: str) -> np.ndarray:
        return station.GetOutputPort(f"left.{name}").Eval(station_context).copy()

    plant = parts.station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    arm = parts.station.arms["left"].model_instance
    gravity = plant.GetVelocitiesFromArray(arm, plant.CalcGravityGeneralizedForces(plant_context))
    measured, external = read("torque_measured"), read("torque_external")
    print(f"t = {AT_S} s: wrist force {np.linalg.norm(read('wrench')[3:6]):.1f} N, largest "
          f"joint speed {np.abs(plant.GetVelocities(plant_context, arm)).max():.1e} rad/s")
    print("torque_measured:", np.round(measured, 2).tolist())
    print("torque_commanded equal to it:", bool(np.array_equal(measured, read("torque_commanded"))))
    print("torque_external:", np.round(external, 2).tolist())
    print("gravity:", np.round(gravity, 2).tolist())
    print("torque_measured + torque_external + gravity:",
          np.round(measured + external + gravity, 2).tolist())


if __name__ == "__main__":
    main()
