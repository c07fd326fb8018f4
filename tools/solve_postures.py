"""Initial arm configurations by inverse kinematics, for the scenarios in ``scenarios.yaml``.

The joint positions stored in ``scenarios.yaml`` were computed once with
``coupled_dmp.station.world.kinematics.solve_arm_ik``; ``python tools/solve_postures.py [--table]``
recomputes and prints them, and a reachability table of the work area (see
``docs/station_layout.md``). Nothing here runs when the station is built.

Frames: W world (z up, x forward from the arms' base line, y to the left arm); T the tool's
``tool_tip`` frame (z out of the tool: the pad's face normal, the grip's approach direction).
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.math import RigidTransform

from coupled_dmp.station.scenario import load_scenario
from coupled_dmp.station.world.kinematics import (
    R_WT_DOWN,
    R_WT_facing,
    manipulability,
    reachability_table,
    solve_arm_ik,
)


def _format(q: np.ndarray) -> str:
    return "[" + ", ".join(f"{value:.6f}" for value in q) + "]"


def main() -> None:
    """Prints the scenarios' initial configurations and a reachability table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", action="store_true", help="print the reachability table")
    args = parser.parse_args()

    free_air = load_scenario("free-air")
    press_box = load_scenario("press-box")
    hold_bar = load_scenario("hold-bar")
    squeeze_box = load_scenario("squeeze-box")
    targets = []
    for arm_name in ("left", "right"):
        y = free_air.arms[arm_name].base.xyz_m[1]
        targets.append(("free-air", free_air, arm_name,
                        RigidTransform(R_WT_DOWN, [0.6, y, 1.2])))
    box = press_box.boxes["box"]
    box_top = box.pose.xyz_m[2] + box.size_xyz_m[2] / 2.0
    targets.append(("press-box", press_box, "left", RigidTransform(
        R_WT_DOWN, [box.pose.xyz_m[0], box.pose.xyz_m[1], box_top + 0.27])))
    for arm_name in ("left", "right"):
        arm = hold_bar.arms[arm_name]
        bar = hold_bar.bars[arm.hold.object_name]
        grip_y = bar.length_m / 2.0 - 0.03
        sign = 1.0 if arm.hold.object_frame == "left_grip" else -1.0
        p = np.asarray(bar.pose.xyz_m) + [0.0, sign * grip_y, 0.0]
        targets.append(("hold-bar", hold_bar, arm_name, RigidTransform(R_WT_DOWN, p)))
    box = squeeze_box.boxes["box"]
    for arm_name, sign in (("left", 1.0), ("right", -1.0)):
        p = np.asarray(box.pose.xyz_m) + [0.0, sign * (box.size_xyz_m[1] / 2.0 + 0.01), 0.0]
        targets.append(("squeeze-box", squeeze_box, arm_name,
                        RigidTransform(R_WT_facing([0.0, -sign, 0.0]), p)))
    for scenario_name, scenario, arm_name, X_WT in targets:
        arm = scenario.arms[arm_name]
        q = solve_arm_ik(arm_name, arm, X_WT)
        print(f"{scenario_name:12s} {arm_name:5s} p_WT={np.round(X_WT.translation(), 4)} "
              f"w={manipulability(arm_name, arm, q):.3f}  initial_positions_rad: {_format(q)}")
    if args.table:
        xs = [0.4, 0.5, 0.6, 0.7, 0.8]
        zs = [0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5]
        print("Tool pointing down, left arm, y = base y; columns x =", xs)
        print("\n".join(reachability_table(free_air, "left", R_WT_DOWN, xs, zs)))
        print("Tool facing -y (towards the other arm), left arm, y = 0.15; columns x =", xs)
        print("\n".join(reachability_table(free_air, "left", R_WT_facing([0, -1, 0]), xs, zs,
                                           y_offset=-0.25)))


if __name__ == "__main__":
    main()
