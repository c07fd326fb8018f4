"""Can a hand's orientation keep a pad-held box level when the hands end at different heights?

Run: ``python tools/lift_tilt_probe.py`` (after ``pip install -e .``; about a minute). It runs one
epoch of ``bimanual-lift`` (shortened: the grasp in 0.8 s, the lift in 1.6 s, 0.5 s to settle)
in several variants and prints, at the last sample: the hands' height difference dz (left minus
right tool_tip, m), the box's tilt from level, the tilt of the line between the two tool tips
(atan(dz / their distance across), deg), each pad's turn about world x and y from its start
(deg, forward kinematics of the measured joints) and each wrist's torque about x and y (N m).

The variants: the scenario as it is (virtual spring in x and z); the spring in x only, so the
3 cm height difference its goals leave in this short run stays; and that with each hand's
orientation coupled to the torque it measures about world x (the axis the box tilts about) or
about world y (the squeeze axis), with desired torques that turn the pads either way.
The numbers it printed are in the session note of the orientation issue.
"""

from __future__ import annotations

import math
import tempfile

import numpy as np

from coupled_dmp.experiments.lift import tilt_deg
from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.station.runs.results import read_results
from coupled_dmp.station.scenario import apply_overrides, load_scenario
from coupled_dmp.station.world.station import make_controller_plant, tool_model_name

SHORT = ("{task: {settle_time_s: 0.5, arms: {"
         "left: {motion: {via_time_s: 0.8, duration_s: 2.4}}, "
         "right: {motion: {via_time_s: 0.8, duration_s: 2.4}}}}}")
# The spring in x only, the right goal 3 cm lower than the left's 1.23 m (it is 1.03 m).
X_ONLY = ("{task: {arms: {left: {coupling: {coupled_axes: [true, false, false]}}, "
          "right: {motion: {goal_m: [0.62, -0.14, 1.20]}, "
          "coupling: {coupled_axes: [true, false, false]}}}}}")


def _orientation(axis: int, desired_nm: float, c: float = 3.0) -> str:
    """Both hands' orientation coupled about world ``axis`` with desired torque ``desired_nm``."""
    axes = ", ".join("true" if index == axis else "false" for index in range(3))
    torque = ", ".join(f"{desired_nm:g}" if index == axis else "0" for index in range(3))
    arm = (f"{{orientation_coupling: {{enabled: true, coupled_axes: [{axes}], c: {c:g}, "
           f"desired_torque_nm: [{torque}], stiffness_nm_per_rad: 2}}}}")
    return f"{{task: {{arms: {{left: {arm}, right: {arm}}}}}}}"


VARIANTS = [
    ("spring in x and z (the scenario)", []),
    ("spring in x only", [X_ONLY]),
    ("x only + orientation about x, tau_d = 0", [X_ONLY, _orientation(0, 0.0)]),
    ("x only + orientation about x, tau_d = -2 N m", [X_ONLY, _orientation(0, -2.0)]),
    ("x only + orientation about x, tau_d = +3 N m", [X_ONLY, _orientation(0, 3.0)]),
    ("x only + orientation about y, tau_d = 0", [X_ONLY, _orientation(1, 0.0)]),
    ("x only + orientation about y, tau_d = +1 N m", [X_ONLY, _orientation(1, 1.0)]),
]


def _pad_turns(scenario, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Each pad's rotation vector from its first to its last measured sample (deg, world)."""
    turns = {}
    for arm in ("left", "right"):
        plant = make_controller_plant(arm, scenario.arms[arm])
        context = plant.CreateDefaultContext()
        frame = plant.GetFrameByName("tool_tip", plant.GetModelInstanceByName(tool_model_name(arm)))
        rotations = []
        for index in (0, -1):
            plant.SetPositions(context, arrays[f"{arm}.joint_positions_rad"][index])
            rotations.append(frame.CalcPoseInWorld(context).rotation())
        relative = rotations[1].multiply(rotations[0].inverse()).ToAngleAxis()
        turns[arm] = np.degrees(relative.angle() * relative.axis())
    return turns


def main() -> None:
    """Prints one line per variant."""
    print(f"{'variant':46s} {'dz mm':>6s} {'tilt':>6s} {'line':>6s}  "
          "pad turn x, y (deg) L | R        torque x, y (N m) L | R")
    for label, overrides in VARIANTS:
        scenario = apply_overrides(load_scenario("bimanual-lift"), SHORT)
        for text in overrides:
            scenario = apply_overrides(scenario, text)
        with tempfile.TemporaryDirectory() as out:
            run_experiment(scenario, 1, out, quiet=True)
            _, (arrays,) = read_results(out)
        left = arrays["left.measured_position_m"][-1]
        right = arrays["right.measured_position_m"][-1]
        dz = float(left[2] - right[2])
        line = math.degrees(math.atan2(dz, float(np.linalg.norm((left - right)[:2]))))
        tilt = float(tilt_deg(arrays["box.quaternion_wxyz"][-1:])[0])
        turns = _pad_turns(scenario, arrays)
        torque = {arm: arrays[f"{arm}.wrist_torque_nm"][-1] for arm in ("left", "right")}
        print(f"{label:46s} {dz * 1e3:6.1f} {tilt:6.2f} {line:6.2f}  "
              f"{turns['left'][0]:5.1f} {turns['left'][1]:5.1f} | "
              f"{turns['right'][0]:5.1f} {turns['right'][1]:5.1f}    "
              f"{torque['left'][0]:5.2f} {torque['left'][1]:5.2f} | "
              f"{torque['right'][0]:5.2f} {torque['right'][1]:5.2f}")


if __name__ == "__main__":
    main()
