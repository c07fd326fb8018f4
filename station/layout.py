"""Initial arm configurations by inverse kinematics, for the scenarios in ``scenarios.yaml``.

The joint positions stored in ``scenarios.yaml`` were computed once with :func:`solve_tool_ik`;
``python -m station.layout`` recomputes and prints them, and prints a reachability table of the
work area (see ``station/README_layout.md``). Nothing here runs when the station is built.

Frames: W world (z up, x forward from the arms' base line, y to the left arm); T the tool's
``tool_tip`` frame (z out of the tool: the pad's face normal, the grip's approach direction).
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from controllers import diff_ik
from station.scenario import ArmConfig, Scenario, load_scenario
from station.station import make_controller_plant, tool_model_name

#: Elbow-up, wrist-down posture used as IK seed and nominal (rad).
NOMINAL_POSITIONS_RAD = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0])

#: Tool z pointing down (-z_W), tool x along -x_W, y along +y_W.
R_WT_DOWN = RotationMatrix(np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]))


def R_WT_facing(direction_W: np.ndarray) -> RotationMatrix:
    """Tool orientation with z along ``direction_W`` (horizontal) and x pointing down."""
    z = np.asarray(direction_W, float) / np.linalg.norm(direction_W)
    x = np.array([0.0, 0.0, -1.0])
    y = np.cross(z, x)
    return RotationMatrix(np.column_stack([x, y, z]))


def solve_tool_ik(
    arm_name: str,
    arm: ArmConfig,
    X_WT: RigidTransform,
    q_nominal: np.ndarray = NOMINAL_POSITIONS_RAD,
    position_tolerance_m: float = 1e-6,
    angle_tolerance_rad: float = 1e-5,
    joint_margin_rad: float = 0.15,
) -> np.ndarray:
    """Joint positions (rad) that put the arm's ``tool_tip`` at ``X_WT`` (m, in world).

    ``controllers.diff_ik.solve_tool_ik`` on the arm's controller plant, with tight tolerances:
    minimises ``|q - q_nominal|^2`` subject to the pose (within the tolerances) and to the joint
    limits shrunk by ``joint_margin_rad``. Raises ``RuntimeError`` if the solver fails.
    """
    plant = make_controller_plant(arm_name, arm)
    q = diff_ik.solve_tool_ik(plant, f"{tool_model_name(arm_name)}::tool_tip",
                              X_WT.translation(), X_WT.rotation(), q_nominal,
                              position_tolerance=position_tolerance_m,
                              orientation_tolerance=angle_tolerance_rad,
                              joint_margin=joint_margin_rad)
    if q is None:
        raise RuntimeError(f"IK failed for arm {arm_name!r} at p_WT = {X_WT.translation()}")
    return q


def manipulability(arm_name: str, arm: ArmConfig, q: np.ndarray) -> float:
    """Yoshikawa's measure sqrt(det(J J^T)) of the tool_tip's translational Jacobian (m)."""
    from pydrake.multibody.tree import JacobianWrtVariable

    plant = make_controller_plant(arm_name, arm)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    tool_tip = plant.GetFrameByName("tool_tip", plant.GetModelInstanceByName(
        tool_model_name(arm_name)))
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kQDot, tool_tip, np.zeros(3), plant.world_frame(),
        plant.world_frame())
    return float(np.sqrt(np.linalg.det(J @ J.T)))


def reachability_table(scenario: Scenario, arm_name: str, R_WT: RotationMatrix,
                       xs: list[float], zs: list[float], y_offset: float = 0.0) -> list[str]:
    """Rows 'x z manipulability' over a grid of tool positions (blank where IK fails)."""
    arm = scenario.arms[arm_name]
    y = arm.base.xyz_m[1] + y_offset
    rows = []
    for z in zs:
        cells = []
        for x in xs:
            try:
                q = solve_tool_ik(arm_name, arm, RigidTransform(R_WT, [x, y, z]))
                cells.append(f"{manipulability(arm_name, arm, q):6.3f}")
            except RuntimeError:
                cells.append("   -  ")
        rows.append(f"z={z:4.2f}  " + " ".join(cells))
    return rows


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
        q = solve_tool_ik(arm_name, arm, X_WT)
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
