"""Print each arm's Cartesian stiffness at its tool tip in a named scenario's initial posture.

Run: ``python tools/arm_stiffness.py [SCENARIO ...]`` (after ``pip install -e .``; default
``press-box``, ``bimanual-lift`` and ``bimanual-carry``). The station's joint controller is an
inverse-dynamics controller, so a static external force at the tool is held by joint torques
kp M(q) dq (the integral term, ki = 1 1/s^3, takes seconds to add to that): the Cartesian
compliance is J (kp M)^-1 J^T, with M the controller plant's mass matrix and J the tool tip's
translational Jacobian (world frame), and the stiffness along each world axis is the inverse of
its diagonal (N/m): ``coupled_dmp.station.loop.force_loop.ArmAxis.stiffness_n_per_m`` per axis.
"""

from __future__ import annotations

import sys

import numpy as np

from coupled_dmp.station.loop.force_loop import arm_axis
from coupled_dmp.station.scenario import load_scenario
from coupled_dmp.station.scenario.drivers import driver_gains
from coupled_dmp.station.world.station import make_controller_plant, tool_model_name


def tool_stiffness(scenario_name: str) -> dict[str, np.ndarray]:
    """Per arm of the scenario: stiffness along world x, y, z at the tool tip (N/m)."""
    scenario = load_scenario(scenario_name)
    stiffness = {}
    for arm_name, arm in scenario.arms.items():
        plant = make_controller_plant(arm_name, arm)
        tip = plant.GetFrameByName("tool_tip",
                                   plant.GetModelInstanceByName(tool_model_name(arm_name)))
        gains = driver_gains(scenario.model_drivers[arm_name])
        stiffness[arm_name] = np.array([
            arm_axis(plant, tip, arm.initial_positions_rad, axis, *gains).stiffness_n_per_m
            for axis in np.eye(3)])
    return stiffness


def main(names: list[str]) -> None:
    """Prints one line per arm."""
    for name in names or ["press-box", "bimanual-lift", "bimanual-carry"]:
        for arm, values in tool_stiffness(name).items():
            print(f"{name} {arm}: stiffness at the tool tip along world x, y, z "
                  f"{values[0]:.3g}, {values[1]:.3g}, {values[2]:.3g} N/m")


if __name__ == "__main__":
    main(sys.argv[1:])
