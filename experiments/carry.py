"""Analysis of the bimanual carry with obstacle avoidance (Gams et al., IROS 2013, Sec. IV-C).

Two arms hold a rigid bar (as in the ``hold-bar`` station, a weld joint to the left grip and a
SAP weld constraint to the right one, here with the grips pointing forward) while moving up on
identical vertical paths; the left arm leads and avoids an obstacle (and in
``bimanual-carry-two-obstacles`` the follower avoids one too), the right one follows through the
force it measures along the bar, learned over epochs by ILC. This module is the scenarios'
``task.analysis`` ("carry"), see ``coupled_dmp.experiments.registry`` and
``station/scenario/scenarios.yaml``.

Per epoch (:func:`epoch_metrics`, from the arrays of ``epoch_NNN.npz``):

- ``peak_bar_force_N``: the largest |axial force| in the bar over the epoch. The axial force is
  taken from both wrists: ``(F_L . a - F_R . a) / 2`` (N, compression positive), with ``F`` the
  force of the bar on each tool (``<arm>.wrist_force_n``, world) and ``a`` the bar's axis (unit,
  world, from the right grip to the left one: the line through the two measured grip positions,
  see :func:`bar_axes`). The two wrists' readings along the axis differ by the mass beyond the
  sensors (bar and grips) times its acceleration along it; their mean difference cancels that.
- ``true_peak_bar_force_N``: the same from the physical forces on the two grips
  (``<arm>.true_force_n``, from the plant: the bar's pull through its weld joint and weld
  constraint, without sensor noise or the grips' inertia); None for result folders written
  before it was logged. The targets are judged on it when every epoch has it.
- ``peak_torque_Nm``: the largest |torque about world z|, the mean of the two wrists' z torques
  (``<arm>.wrist_torque_nm[:, 2]``, about each tool_tip, N m): the bar turning about the
  vertical axis against the orientation both arms hold.
- ``min_obstacle_clearance_m``: the smallest signed distance (m; negative = penetration, a
  collision) between any geometry of the arms, tools and the bar and any obstacle over the epoch,
  with ``obstacle_clearance_m`` per obstacle and the geometry and time of each minimum. Computed
  exactly, not from a bounding shape: the logged joint positions (``<arm>.joint_positions_rad``,
  at the controller samples) are set on a plant of the scenario's station (the bar follows the
  grip it is welded to by a joint; a free bar takes its logged pose) and SceneGraph's
  ``ComputeSignedDistancePairClosestPoints`` is asked for every (obstacle, geometry) pair, every
  ``CLEARANCE_STRIDE_S`` of the epoch and then at every sample within ``CLEARANCE_REFINE_S`` of
  each coarse sample that came within ``CLEARANCE_REFINE_M`` of the coarse minimum.
- per arm (``carry_arms``): the peaks of its own axial force and z torque, and its largest
  deviation from the original straight path in x and y (m, measured tool_tip), and the largest
  and the final turn of its grip about world z from the epoch's start (``peak_grip_turn_z_deg``,
  ``final_grip_turn_z_deg``, deg, see :func:`grip_turns`) and the largest turn its joint command
  asks for (``peak_commanded_turn_z_deg``; the rigid bar turns both grips alike, and the gap
  between a grip's commanded and measured turn is what its wrist's torque about z comes from);
  ``peak_bar_yaw_deg`` (the bar's turn about z from the y axis).

:func:`draw_figures` draws ``<scenario name>.png`` (Fig. 8's y-z view of the paths beside
Fig. 10's 3-D view, the force along the bar and the torque per epoch) and, when an arm's
orientation is coupled to the torque, ``<scenario name>_orientation.png`` (each grip's turn about
z over time per epoch, and the torque and the turns per epoch); :data:`TARGETS` and
:func:`evaluate` serve ``bench/experiments.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.ticker import MaxNLocator
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.yaml import yaml_dump_typed
from pydrake.geometry import GeometryId, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, RigidBody
from pydrake.systems.framework import Context, Diagram

from coupled_dmp.controllers.orientation import rotation_vector_between
from coupled_dmp.experiments.plotting import FINAL_COLOUR, save_figure
from coupled_dmp.experiments.targets import EPOCHS
from coupled_dmp.station.loop.task import motion_goal
from coupled_dmp.station.runs.results import saved_scenario
from coupled_dmp.station.scenario import ArmConfig, Scenario
from coupled_dmp.station.world.station import (
    collision_geometry_names,
    make_station_parts,
    tool_model_name,
)

#: The paper's targets, one line per scenario.
#: The figures of an epoch record a sweep's table shows (``coupled_dmp.experiments.sweep``).
SWEEP_FIGURES = ("peak_bar_force_N", "peak_torque_Nm", "min_obstacle_clearance_m")
TARGETS: dict[str, str] = {
    "bimanual-carry": f"peak force along the bar in epoch {EPOCHS['bimanual-carry']} at most "
    "25 % of epoch 1, and no collision with the obstacle (clearance > 0 in every epoch)",
    "bimanual-carry-two-obstacles": "as bimanual-carry with both obstacles (peak bar force in "
    f"epoch {EPOCHS['bimanual-carry-two-obstacles']} <= 25 % of epoch 1, no collision), and the "
    "torque about the vertical axis reported per epoch",
    "bimanual-carry-two-obstacles-torque": "as bimanual-carry-two-obstacles (peak bar force in "
    f"epoch {EPOCHS['bimanual-carry-two-obstacles-torque']} <= 25 % of epoch 1, no collision), "
    "and the peak torque about z of that epoch <= 25 % of epoch 1's",
}
#: Epoch whose peak force is compared with epoch 1's (the paper's 7 movements).
TARGET_EPOCH = EPOCHS["bimanual-carry"]
#: Largest allowed ratio of the peak bar force in ``TARGET_EPOCH`` to that in epoch 1.
FORCE_RATIO_TARGET = 0.25
#: Scenarios whose orientation is coupled to the torque: their peak torque about z in
#: ``TARGET_EPOCH`` must also fall to at most ``TORQUE_RATIO_TARGET`` of epoch 1's.
TORQUE_TARGET_SCENARIOS = ("bimanual-carry-two-obstacles-torque",)
TORQUE_RATIO_TARGET = 0.25
#: Spacing of the coarse pass of the clearance computation (s).
CLEARANCE_STRIDE_S = 0.1
#: Half-width of the window around each coarse minimum searched at every sample (s).
CLEARANCE_REFINE_S = 0.25
#: Coarse samples within this of the coarse minimum (m) are all refined.
CLEARANCE_REFINE_M = 0.005
#: The bars drawn between the two grips in the path plots, every this many seconds (s).
BAR_EVERY_S = 5.0
#: Shift of each arm's path towards the centre in the y-z plot (m), as the paper's Fig. 8 does
#: (0.2 m there) to make the small lateral deviations visible.
PLOT_SHIFT_M = 0.3

_LEADER_COLOUR = "tab:blue"
_FOLLOWER_COLOUR = "tab:green"
_ORIGINAL_COLOUR = "tab:red"


# ---------------------------------------------------------------------- the station's geometry
@dataclass
class _ClearanceScene:
    """A station plant and its SceneGraph, to evaluate poses and distances at logged joints."""

    # The station Diagram (controllers included; only the plant and SceneGraph are used).
    diagram: Diagram
    # Its plant and SceneGraph, the Diagram's context and theirs inside it.
    plant: MultibodyPlant
    scene_graph: SceneGraph
    context: Context
    plant_context: Context
    scene_graph_context: Context
    # Model instance per arm.
    arm_instances: dict[str, ModelInstanceIndex]
    # Free bodies (their poses come from the epoch's arrays) by name.
    free_bodies: dict[str, RigidBody]
    # Proximity geometries of every obstacle, by obstacle name.
    obstacle_geometries: dict[str, list[GeometryId]]
    # Proximity geometries of the arms, tools and bars, with their names.
    moving_geometries: list[tuple[GeometryId, str]]


_SCENES: dict[str, _ClearanceScene] = {}


def _scene(scenario: Scenario) -> _ClearanceScene:
    """The clearance scene of ``scenario``, built once per distinct station."""
    key = yaml_dump_typed(scenario)
    if key in _SCENES:
        return _SCENES[key]
    parts = make_station_parts(scenario)
    plant, scene_graph = parts.plant, parts.scene_graph
    context = parts.diagram.CreateDefaultContext()

    def geometries(names: list[str]) -> dict[GeometryId, str]:
        """The collision geometries of these model instances, with their names."""
        return collision_geometry_names(plant, scene_graph,
                                        [plant.GetModelInstanceByName(name) for name in names])

    moving = list(geometries([*scenario.arms, *[tool_model_name(arm) for arm in scenario.arms],
                              *scenario.bars]).items())
    scene = _ClearanceScene(
        diagram=parts.diagram,
        plant=plant,
        scene_graph=scene_graph,
        context=context,
        plant_context=plant.GetMyMutableContextFromRoot(context),
        scene_graph_context=scene_graph.GetMyContextFromRoot(context),
        arm_instances={arm: plant.GetModelInstanceByName(arm) for arm in scenario.arms},
        free_bodies=dict(parts.free_bodies),
        obstacle_geometries={name: list(geometries([name])) for name in scenario.obstacles},
        moving_geometries=moving,
    )
    _SCENES[key] = scene
    return scene


def _set_sample(scene: _ClearanceScene, arrays: dict[str, np.ndarray], index: int) -> None:
    """Put the scene's plant at sample ``index`` of an epoch: joints and free objects' poses."""
    plant, plant_context = scene.plant, scene.plant_context
    for arm, instance in scene.arm_instances.items():
        key = f"{arm}.joint_positions_rad"
        if key in arrays:
            plant.SetPositions(plant_context, instance, arrays[key][index])
    for name, body in scene.free_bodies.items():
        position_key, quaternion_key = f"{name}.position_m", f"{name}.quaternion_wxyz"
        if position_key in arrays and quaternion_key in arrays:
            quaternion = arrays[quaternion_key][index]
            pose = RigidTransform(Quaternion(quaternion / np.linalg.norm(quaternion)),
                                  arrays[position_key][index])
            plant.SetFloatingBaseBodyPoseInWorldFrame(plant_context, body, pose)


def _distances(scene: _ClearanceScene, arrays: dict[str, np.ndarray], index: int,
               obstacle: str) -> tuple[float, str]:
    """(smallest signed distance (m), the geometry's name) between ``obstacle`` and the arms,
    tools and bars at sample ``index``."""
    _set_sample(scene, arrays, index)
    query = scene.scene_graph.get_query_output_port().Eval(scene.scene_graph_context)
    best, best_name = math.inf, ""
    for obstacle_geometry in scene.obstacle_geometries[obstacle]:
        for geometry, name in scene.moving_geometries:
            distance = query.ComputeSignedDistancePairClosestPoints(
                obstacle_geometry, geometry).distance
            if distance < best:
                best, best_name = distance, name
    return float(best), best_name


def obstacle_clearances(scenario: Scenario, arrays: dict[str, np.ndarray]
                        ) -> dict[str, dict[str, Any]]:
    """Per obstacle of ``scenario``: its smallest clearance over the epoch ``arrays``.

    Returns ``{obstacle: {"clearance_m": d, "geometry": name, "time_s": t}}``, ``d`` the signed
    distance (m, negative inside) from the obstacle to the nearest geometry of the arms, tools
    and bars (``name``, SceneGraph's), at the sample time ``t`` (s). See the module docstring for
    the search (coarse every ``CLEARANCE_STRIDE_S``, then every sample near each minimum).
    """
    times = np.asarray(arrays["time_s"], dtype=float)
    if not scenario.obstacles or times.size == 0:
        return {}
    scene = _scene(scenario)
    period = float(np.median(np.diff(times))) if times.size > 1 else CLEARANCE_STRIDE_S
    stride = max(int(round(CLEARANCE_STRIDE_S / period)), 1)
    window = max(int(round(CLEARANCE_REFINE_S / period)), 1)
    coarse = sorted(set(range(0, times.size, stride)) | {times.size - 1})
    results = {}
    for obstacle in scenario.obstacles:
        values = {index: _distances(scene, arrays, index, obstacle) for index in coarse}
        lowest = min(value for value, _ in values.values())
        near = [index for index in coarse if values[index][0] <= lowest + CLEARANCE_REFINE_M]
        for centre in near:
            for index in range(max(centre - window, 0), min(centre + window + 1, times.size)):
                if index not in values:
                    values[index] = _distances(scene, arrays, index, obstacle)
        best = min(values, key=lambda index: values[index][0])
        distance, name = values[best]
        results[obstacle] = {"clearance_m": distance, "geometry": name,
                             "time_s": float(times[best])}
    return results


# ---------------------------------------------------------------------- epoch metrics
def _arm_sides(arms: dict[str, ArmConfig]) -> tuple[str, str]:
    """(arm holding the bar's ``left_grip``, arm holding its ``right_grip``) of a scenario's
    ``arms``."""
    sides = {}
    for name, arm in arms.items():
        if arm.hold:
            sides[arm.hold.object_frame] = name
    if set(sides) != {"left_grip", "right_grip"}:
        raise ValueError("the carry analysis needs both grips of a bar held (arms.<arm>.hold), "
                         f"got {sorted(sides)}")
    return sides["left_grip"], sides["right_grip"]


def bar_axes(arrays: dict[str, np.ndarray], left: str = "left",
             right: str = "right") -> np.ndarray:
    """The bar's axis (unit, world) at every sample, shape (n, 3), from the right grip to the
    left one: the grips sit on the bar's axis (its local y) and hold it rigidly, so the line
    through the two measured tool_tip positions (``<arm>.measured_position_m``) is the axis."""
    gap = arrays[f"{left}.measured_position_m"] - arrays[f"{right}.measured_position_m"]
    return gap / np.linalg.norm(gap, axis=1)[:, None]


def bar_force_and_torque(arrays: dict[str, np.ndarray], axes: np.ndarray,
                         left: str = "left", right: str = "right"
                         ) -> tuple[np.ndarray, np.ndarray]:
    """The bar's axial force (N, compression positive) and the torque about world z (N m), each
    the mean of the two wrists, at every sample; shapes (n,).

    Args:
        arrays: an epoch's arrays (``<arm>.wrist_force_n``, ``<arm>.wrist_torque_nm``: the bar's
            wrench on each tool, world frame, about its tool_tip).
        axes: the bar's axis (unit, world, from the ``right`` grip to the ``left`` one), (n, 3).
        left, right: the arms holding the bar's left and right grip.
    """
    torque = 0.5 * (arrays[f"{left}.wrist_torque_nm"][:, 2]
                    + arrays[f"{right}.wrist_torque_nm"][:, 2])
    return axial_force(arrays, axes, left, right), torque


def axial_force(arrays: dict[str, np.ndarray], axes: np.ndarray, left: str = "left",
                right: str = "right", force: str = "wrist_force_n") -> np.ndarray:
    """The bar's axial force (N, compression positive) at every sample, shape (n,): the mean of
    the two grips' forces along ``axes`` (see :func:`bar_force_and_torque`), from the arrays'
    ``<arm>.<force>`` (``wrist_force_n``: the sensors; ``true_force_n``: the plant)."""
    along_left = np.einsum("ij,ij->i", arrays[f"{left}.{force}"], axes)
    along_right = np.einsum("ij,ij->i", arrays[f"{right}.{force}"], axes)
    return 0.5 * (along_left - along_right)


#: The logged joints :func:`grip_turns` reads, by what they are.
GRIP_JOINTS = {"measured": "joint_positions_rad", "commanded": "joint_command_rad"}


def grip_turns(scenario: Scenario, arrays: dict[str, np.ndarray],
               joints: str = "measured") -> dict[str, np.ndarray]:
    """Each arm's tool turn about world z from its first measured sample (deg, shape (n,)): the
    z component of the rotation vector of R_WT(t) R_WT0^T, with R_WT the orientation of the
    arm's ``tool_tip`` (world frame) at the logged joints on the scenario's station plant and
    R_WT0 its measured orientation at the first sample.

    Args:
        scenario: the ``Scenario`` the epoch ran.
        arrays: the epoch's arrays.
        joints: "measured" (``<arm>.joint_positions_rad``: where the grip is) or "commanded"
            (``<arm>.joint_command_rad``: the IK's solution of the pose DMP, where the
            controller puts it; the gap to the measured turn is what the wrist's torque about z
            comes from). Arms without those joints logged are left out.
    """
    if joints not in GRIP_JOINTS:
        raise ValueError(f"joints must be one of {sorted(GRIP_JOINTS)}, got {joints!r}")
    scene = _scene(scenario)
    plant, plant_context = scene.plant, scene.plant_context
    turns = {}
    for arm, instance in scene.arm_instances.items():
        key = f"{arm}.{GRIP_JOINTS[joints]}"
        measured = f"{arm}.{GRIP_JOINTS['measured']}"
        if key not in arrays or measured not in arrays or len(arrays[key]) == 0:
            continue
        frame = plant.GetFrameByName("tool_tip",
                                     plant.GetModelInstanceByName(tool_model_name(arm)))
        plant.SetPositions(plant_context, instance, np.asarray(arrays[measured][0], dtype=float))
        start = frame.CalcPoseInWorld(plant_context).rotation().ToQuaternion().wxyz()
        quaternions = []
        for q in np.asarray(arrays[key], dtype=float):
            plant.SetPositions(plant_context, instance, q)
            quaternions.append(frame.CalcPoseInWorld(plant_context).rotation().ToQuaternion()
                               .wxyz())
        turns[arm] = np.degrees(rotation_vector_between(start, np.asarray(quaternions))[:, 2])
    return turns


def _path_deviation(points: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Offsets (m) of ``points`` (n, 3) from the straight line through ``start`` and ``goal``,
    perpendicular to it, shape (n, 3)."""
    direction = np.asarray(goal, dtype=float) - start
    relative = points - start
    length = float(np.linalg.norm(direction))
    if length == 0.0:
        return relative
    unit = direction / length
    return relative - np.outer(relative @ unit, unit)


def _original_ends(scenario: Scenario, arm: str, arrays: dict[str, np.ndarray]
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Start and goal (m) of the arm's straight original path."""
    motion = scenario.task.arms[arm].motion
    start = (np.asarray(motion.start_m, dtype=float) if motion.start_m is not None
             else np.asarray(arrays[f"{arm}.desired_position_m"][0], dtype=float))
    return start, motion_goal(motion, start)


def _peak(values: np.ndarray, times: np.ndarray) -> tuple[float, float]:
    """(largest |value|, its time (s)); (0, 0) for no samples."""
    if values.size == 0:
        return 0.0, 0.0
    index = int(np.argmax(np.abs(values)))
    return float(abs(values[index])), float(times[index])


def epoch_metrics(scenario: Scenario, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The carry figures of one epoch (see the module docstring); JSON-able.

    Args:
        scenario: the ``Scenario`` the epoch ran (both grips of a bar held).
        arrays: the epoch's arrays, as saved in ``epoch_NNN.npz``.
    """
    left, right = _arm_sides(scenario.arms)
    times = np.asarray(arrays["time_s"], dtype=float)
    axes = bar_axes(arrays, left, right)
    axial, torque = bar_force_and_torque(arrays, axes, left, right)
    peak_force, peak_force_time = _peak(axial, times)
    peak_torque, peak_torque_time = _peak(torque, times)
    yaw = np.degrees(np.arctan2(-axes[:, 0], axes[:, 1]))
    true_keys = (f"{left}.true_force_n", f"{right}.true_force_n")
    true_peak = None
    if all(key in arrays for key in true_keys):
        true_peak = _peak(axial_force(arrays, axes, left, right, "true_force_n"), times)[0]
    metrics: dict[str, Any] = {
        "true_peak_bar_force_N": true_peak,
        "peak_bar_force_N": peak_force,
        "peak_bar_force_time_s": peak_force_time,
        "rms_bar_force_N": float(np.sqrt(np.mean(axial**2))) if axial.size else 0.0,
        "peak_torque_Nm": peak_torque,
        "peak_torque_time_s": peak_torque_time,
        "peak_bar_yaw_deg": _peak(yaw, times)[0],
    }
    arms: dict[str, Any] = {}
    turns = grip_turns(scenario, arrays)
    commanded_turns = grip_turns(scenario, arrays, "commanded")
    for arm in (left, right):
        along = np.einsum("ij,ij->i", arrays[f"{arm}.wrist_force_n"], axes)
        entry: dict[str, Any] = {
            "peak_force_along_bar_N": _peak(along, times)[0],
            "peak_torque_z_Nm": _peak(arrays[f"{arm}.wrist_torque_nm"][:, 2], times)[0],
        }
        if arm in scenario.task.arms:
            deviation = _path_deviation(arrays[f"{arm}.measured_position_m"],
                                        *_original_ends(scenario, arm, arrays))
            entry["max_deviation_x_m"] = float(np.abs(deviation[:, 0]).max(initial=0.0))
            entry["max_deviation_y_m"] = float(np.abs(deviation[:, 1]).max(initial=0.0))
        if arm in turns:
            entry["peak_grip_turn_z_deg"] = _peak(turns[arm], times)[0]
            entry["final_grip_turn_z_deg"] = float(turns[arm][-1])
        if arm in commanded_turns:
            entry["peak_commanded_turn_z_deg"] = _peak(commanded_turns[arm], times)[0]
        arms[arm] = entry
    metrics["carry_arms"] = arms
    clearances = obstacle_clearances(scenario, arrays)
    if clearances:
        metrics["min_obstacle_clearance_m"] = min(entry["clearance_m"]
                                                  for entry in clearances.values())
        for key, field_name in (("obstacle_clearance_m", "clearance_m"),
                                ("obstacle_clearance_geometry", "geometry"),
                                ("obstacle_clearance_time_s", "time_s")):
            metrics[key] = {name: entry[field_name] for name, entry in clearances.items()}
    return metrics


def headline(record: dict[str, Any]) -> dict[str, str]:
    """The carry figures of an epoch record for the progress bar."""
    line = {"peak bar force": f"{record['peak_bar_force_N']:.2f} N",
            "torque z": f"{record['peak_torque_Nm']:.2f} N m"}
    if "min_obstacle_clearance_m" in record:
        line["clearance"] = f"{record['min_obstacle_clearance_m'] * 1000:.1f} mm"
    return line


# ---------------------------------------------------------------------- targets
def evaluate(summary: dict[str, Any]) -> dict[str, tuple[float | bool, str, bool]]:
    """The target of :data:`TARGETS` for the run of ``summary`` (``summary.json``).

    Returns ``{scenario name: (ratio, description, met)}``: ``ratio`` the peak bar force of
    epoch ``TARGET_EPOCH`` (or of the last epoch, if fewer ran) over that of epoch 1; met when
    ``TARGET_EPOCH`` epochs ran, the ratio (of ``true_peak_bar_force_N`` when every epoch has it,
    else of the sensors' ``peak_bar_force_N``) is at most ``FORCE_RATIO_TARGET`` and no epoch came
    closer than 0 m to an obstacle, and for ``TORQUE_TARGET_SCENARIOS`` also the peak torque
    about z of that epoch at most ``TORQUE_RATIO_TARGET`` of epoch 1's. The description gives
    the forces, the clearance and the torque about z of every epoch.
    """
    name = summary.get("scenario_name") or "carry"
    records = summary.get("epochs", [])
    if not records:
        return {name: (False, "no completed epoch", False)}
    by_epoch = {int(record["epoch"]): record for record in records}
    last = by_epoch.get(TARGET_EPOCH, records[-1])
    true = all(record.get("true_peak_bar_force_N") is not None for record in records)
    key, source = ("true_peak_bar_force_N", "true force") if true else ("peak_bar_force_N",
                                                                        "wrist sensors")
    first_force = float(by_epoch.get(1, records[0])[key])
    last_force = float(last[key])
    ratio = last_force / first_force if first_force > 0.0 else math.inf
    clearances = [float(record["min_obstacle_clearance_m"]) for record in records
                  if "min_obstacle_clearance_m" in record]
    lowest = min(clearances) if clearances else math.inf
    torques = ", ".join(f"{float(record['peak_torque_Nm']):.2f}" for record in records)
    description = (
        f"peak force along the bar ({source}) of epoch {last['epoch']} over epoch 1's "
        f"({last_force:.2f} N / {first_force:.2f} N; wrist sensors "
        f"{float(last['peak_bar_force_N']):.2f} N / "
        f"{float(by_epoch.get(1, records[0])['peak_bar_force_N']):.2f} N; smallest obstacle "
        f"clearance over {len(records)} epochs "
        f"{1000.0 * lowest:.1f} mm; peak torque about z per epoch [{torques}] N m)")
    met = (int(last["epoch"]) >= TARGET_EPOCH and ratio <= FORCE_RATIO_TARGET
           and lowest > 0.0)
    if name in TORQUE_TARGET_SCENARIOS:
        first_torque = float(by_epoch.get(1, records[0])["peak_torque_Nm"])
        torque_ratio = float(last["peak_torque_Nm"]) / first_torque if first_torque > 0 else 1.0
        description += (f"; peak torque about z of epoch {last['epoch']} over epoch 1's "
                        f"{torque_ratio:.3f}")
        met = met and torque_ratio <= TORQUE_RATIO_TARGET
    return {name: (float(ratio), description, bool(met))}


# ---------------------------------------------------------------------- figures
def _scenario_arms_with_avoidance(scenario: Scenario) -> list[str]:
    """The arms whose task avoids obstacles."""
    return [arm for arm, task in scenario.task.arms.items() if task.obstacle_avoidance.enabled]


def _epoch_colour(epoch_index: int, n_epochs: int, base: str) -> tuple[str, float]:
    """(colour, alpha) of an epoch's line: the final one red, the others fading in."""
    if epoch_index == n_epochs - 1:
        return FINAL_COLOUR, 1.0
    return base, 0.25 + 0.6 * epoch_index / max(n_epochs - 1, 1)


def _shift(y: np.ndarray) -> np.ndarray:
    """y (m) moved ``PLOT_SHIFT_M`` towards the centre (the y-z plot's presentation)."""
    return y - np.sign(y) * PLOT_SHIFT_M


def _bar_samples(times: np.ndarray) -> list[int]:
    """Indices of the samples every ``BAR_EVERY_S`` (s), from 0 to the end."""
    marks = np.arange(0.0, times[-1] + 1e-9, BAR_EVERY_S)
    return sorted({int(np.argmin(np.abs(times - mark))) for mark in marks})


def _draw_paths(axes: Axes, summary: dict[str, Any], epochs: list[dict[str, np.ndarray]],
                left: str, right: str,
                coordinates: Callable[[np.ndarray], tuple[np.ndarray, ...]],
                path_width: float, labelled: bool) -> None:
    """Both arms' measured paths of every epoch, their original (uncoupled) straight paths
    dotted, and the bar every ``BAR_EVERY_S`` of the final epoch; ``coordinates`` maps points
    (n, 3) in m to the plotted coordinate arrays (the view's projection)."""
    n_epochs = len(epochs)
    for arm, base in ((left, _LEADER_COLOUR), (right, _FOLLOWER_COLOUR)):
        for index, arrays in enumerate(epochs):
            colour, alpha = _epoch_colour(index, n_epochs, base)
            label = None
            if labelled and index == 0:
                label = f"{arm} arm, epochs 1-{n_epochs - 1}" if n_epochs > 1 else f"{arm} arm"
            elif labelled and index == n_epochs - 1:
                label = f"{arm} arm, epoch {n_epochs} (final)"
            axes.plot(*coordinates(arrays[f"{arm}.measured_position_m"]), color=colour,
                      alpha=alpha, lw=path_width, label=label)
        plan = summary.get("task", {}).get(arm)
        if plan:
            ends = np.array([plan["start_m"], plan["goal_m"]])
            axes.plot(*coordinates(ends), color=_ORIGINAL_COLOUR, ls=":", lw=2.0,
                      label="original paths" if labelled and arm == left else None)
    final = epochs[-1]
    for index in _bar_samples(final["time_s"]):
        ends = np.array([final[f"{left}.measured_position_m"][index],
                         final[f"{right}.measured_position_m"][index]])
        axes.plot(*coordinates(ends), color="k", lw=1.0,
                  label=f"bar every {BAR_EVERY_S:g} s (final epoch)"
                  if labelled and index == 0 else None)


def _draw_front_view(axes: Axes, scenario: Scenario, summary: dict[str, Any],
                     epochs: list[dict[str, np.ndarray]], left: str, right: str) -> None:
    """Fig. 8, top: the paths in the y-z plane, each moved towards the centre."""
    _draw_paths(axes, summary, epochs, left, right,
                lambda points: (_shift(points[:, 1]), points[:, 2]), 1.2, labelled=True)
    for name, obstacle in scenario.obstacles.items():
        centre = np.asarray(obstacle.position_m, dtype=float)
        radius = float(obstacle.radius_m)
        axes.add_patch(_circle((_shift(centre[1:2])[0], centre[2]), radius))
        axes.annotate(name, (_shift(centre[1:2])[0], centre[2] + radius), ha="center",
                      va="bottom", fontsize=8)
    points = np.vstack([arrays[f"{arm}.measured_position_m"] for arrays in epochs
                        for arm in (left, right)])
    lateral = np.abs(_shift(points[:, 1])).max() + 0.12
    # Equal scales, and room below the paths for the legend.
    axes.set_xlim(-lateral, lateral)
    axes.set_ylim(points[:, 2].min() - 0.2, points[:, 2].max() + 0.05)
    axes.set_aspect("equal", adjustable="box")
    axes.set(xlabel=f"p_y (m), each path moved {PLOT_SHIFT_M:g} m towards the centre",
             ylabel="p_z (m)", title="paths, front view (y-z plane)")
    axes.legend(fontsize=7, loc="lower center", ncol=2)


def _circle(centre: tuple[float, float], radius: float) -> Circle:
    """An obstacle's outline in a 2-D view (m)."""
    return Circle(centre, radius, facecolor="tab:orange", edgecolor="k", alpha=0.5)


def _draw_3d_view(axes: Axes, scenario: Scenario, summary: dict[str, Any],
                  epochs: list[dict[str, np.ndarray]], left: str, right: str) -> None:
    """Fig. 10, top: the paths in 3-D, the final epoch in red, the bar every 5 s."""
    _draw_paths(axes, summary, epochs, left, right,
                lambda points: (points[:, 0], points[:, 1], points[:, 2]), 1.0, labelled=False)
    u, v = np.meshgrid(np.linspace(0.0, 2.0 * np.pi, 16), np.linspace(0.0, np.pi, 9))
    for obstacle in scenario.obstacles.values():
        centre = np.asarray(obstacle.position_m, dtype=float)
        radius = float(obstacle.radius_m)
        axes.plot_wireframe(centre[0] + radius * np.cos(u) * np.sin(v),
                            centre[1] + radius * np.sin(u) * np.sin(v),
                            centre[2] + radius * np.cos(v), color="tab:orange", lw=0.5)
    # x spans a few centimetres, y and z most of a metre: x is stretched to show the
    # deviations (the spheres look like ellipsoids).
    xs = [arrays[f"{arm}.measured_position_m"][:, 0] for arrays in epochs for arm in (left, right)]
    for obstacle in scenario.obstacles.values():
        radius = float(obstacle.radius_m)
        xs.append(np.asarray(obstacle.position_m[0], dtype=float) + np.array([-radius, radius]))
    x_values = np.concatenate([np.atleast_1d(values) for values in xs])
    axes.set_xlim(x_values.min() - 0.02, x_values.max() + 0.02)
    axes.set_box_aspect((0.8, 1.2, 1.0))
    axes.xaxis.set_major_locator(MaxNLocator(4))
    axes.set(xlabel="p_x (m)", ylabel="p_y (m)", zlabel="p_z (m)",
             title="paths in 3-D, x stretched (final epoch red, original dotted)")
    axes.view_init(elev=20.0, azim=-35.0)


def _draw_over_time(axes: Axes, epochs: list[dict[str, np.ndarray]], series: list[np.ndarray],
                    ylabel: str, title: str) -> None:
    """One curve per epoch of ``series`` (same length as ``epochs``) over its time (s)."""
    n_epochs = len(epochs)
    for index, (arrays, values) in enumerate(zip(epochs, series, strict=True)):
        colour, alpha = _epoch_colour(index, n_epochs, _LEADER_COLOUR)
        label = None
        if index == 0 and n_epochs > 1:
            label = f"epochs 1-{n_epochs - 1} (darker: later)"
        elif index == n_epochs - 1:
            label = f"epoch {n_epochs} (final)"
        axes.plot(arrays["time_s"], values, color=colour, alpha=alpha, lw=1.0, label=label)
    axes.axhline(0.0, color="k", lw=0.5)
    axes.set(xlabel="time t (s)", ylabel=ylabel, title=title)
    axes.legend(fontsize=7)


def draw_figures(out_dir: Path, summary: dict[str, Any],
                 epochs: list[dict[str, np.ndarray]]) -> list[Path]:
    """Draw ``<scenario name>.png`` into ``out_dir`` from a result folder's contents.

    Top left, as the paper's Fig. 8: the tool paths of every epoch in the y-z plane (each arm's
    moved ``PLOT_SHIFT_M`` towards the centre, as the paper does), the original straight paths
    dotted red, the bar every ``BAR_EVERY_S`` of the final epoch, the obstacles; top right, as
    Fig. 10: the same in 3-D. Middle: the bar's axial force and the torque about world z (means
    of both wrists, see :func:`bar_force_and_torque`) over time, per epoch. Bottom: their peaks
    and the obstacle clearances per epoch.

    Args:
        out_dir: folder to write into (the result folder).
        summary: its ``summary.json``.
        epochs: its epochs' arrays, in epoch order.
    """
    if not epochs:
        raise ValueError(f"{out_dir} holds no completed epoch to draw")
    scenario = saved_scenario(summary)
    left, right = _arm_sides(scenario.arms)
    records = summary.get("epochs", [])
    name = summary.get("scenario_name") or "carry"
    series = [bar_force_and_torque(arrays, bar_axes(arrays, left, right), left, right)
              for arrays in epochs]
    figure = Figure(figsize=(12.0, 12.5), layout="constrained")
    grid = figure.add_gridspec(3, 2, height_ratios=[1.5, 1.0, 0.8])
    _draw_front_view(figure.add_subplot(grid[0, 0]), scenario, summary, epochs, left, right)
    _draw_3d_view(figure.add_subplot(grid[0, 1], projection="3d"), scenario, summary, epochs,
                  left, right)
    _draw_over_time(figure.add_subplot(grid[1, 0]), epochs, [force for force, _ in series],
                    "axial force (N), compression > 0",
                    "force along the bar (mean of both wrists)")
    _draw_over_time(figure.add_subplot(grid[1, 1]), epochs, [torque for _, torque in series],
                    "torque about world z (N m)", "torque about the vertical axis "
                    "(mean of both wrists)")
    numbers = [int(record["epoch"]) for record in records] or list(range(1, len(epochs) + 1))
    peaks = figure.add_subplot(grid[2, 0])
    peaks.plot(numbers, [float(np.abs(force).max()) for force, _ in series], "o-",
               color=_LEADER_COLOUR, label="peak |axial force| (N)")
    true_peaks = [record.get("true_peak_bar_force_N") for record in records]
    if true_peaks and all(value is not None for value in true_peaks):
        peaks.plot(numbers[:len(true_peaks)], true_peaks, "o--", color=_LEADER_COLOUR, alpha=0.6,
                   label="peak |axial force|, true force (N)")
    peaks.plot(numbers, [float(np.abs(torque).max()) for _, torque in series], "s-",
               color=_FOLLOWER_COLOUR, label="peak |torque about z| (N m)")
    if len(series) >= 1:
        target = FORCE_RATIO_TARGET * float(np.abs(series[0][0]).max())
        peaks.axhline(target, color=FINAL_COLOUR, ls="--", lw=1.0,
                      label=f"{100 * FORCE_RATIO_TARGET:.0f} % of epoch 1's peak force")
    peaks.set(xlabel="epoch", ylabel="peak (N, N m)", title="peaks per epoch", ylim=(0, None),
              xticks=numbers)
    peaks.legend(fontsize=7)
    clearance = figure.add_subplot(grid[2, 1])
    obstacle_names = list(scenario.obstacles)
    for obstacle in obstacle_names:
        values = [1000.0 * float(record.get("obstacle_clearance_m", {}).get(obstacle, np.nan))
                  for record in records]
        clearance.plot(numbers[:len(values)], values, "o-", label=f"{obstacle}")
    clearance.axhline(0.0, color=FINAL_COLOUR, ls="--", lw=1.0, label="contact")
    clearance.set(xlabel="epoch", ylabel="smallest clearance (mm)", xticks=numbers,
                  title="obstacle clearance (arms, tools, bar; < 0 is a collision)")
    if obstacle_names:
        clearance.legend(fontsize=7)
    headline = ""
    if records and "peak_bar_force_N" in records[0]:
        key = ("true_peak_bar_force_N"
               if all(record.get("true_peak_bar_force_N") is not None for record in records)
               else "peak_bar_force_N")
        first, last = float(records[0][key]), float(records[-1][key])
        headline = (f": peak bar force{' (true)' if key.startswith('true') else ''} "
                    f"{first:.1f} N (epoch 1) -> {last:.2f} N (epoch {records[-1]['epoch']}), "
                    f"{100 * last / first:.1f} %")
    avoiding = ", ".join(_scenario_arms_with_avoidance(scenario)) or "none"
    figure.suptitle(f"{name}{headline}; obstacle avoidance: {avoiding}")
    paths = [save_figure(figure, Path(out_dir) / f"{name}.png")]
    coupled = [arm for arm, task in scenario.task.arms.items()
               if task.orientation_coupling.enabled]
    if coupled:
        paths.append(_draw_orientation(Path(out_dir) / f"{name}_orientation.png", scenario,
                                       summary, epochs, [left, right], coupled, series))
    return paths


def _largest(values: np.ndarray | None) -> float:
    """max |values|; NaN for none."""
    return float(np.abs(values).max()) if values is not None and len(values) else math.nan


def _draw_orientation(path: Path, scenario: Scenario, summary: dict[str, Any],
                      epochs: list[dict[str, np.ndarray]], arms: list[str], coupled: list[str],
                      series: list[tuple[np.ndarray, np.ndarray]]) -> Path:
    """The grips' orientation paths: each arm's commanded grip turn about world z from the
    epoch's start over time (deg, :func:`grip_turns`) per epoch, with the measured one of the
    last epoch; below, the peak torque about z and each grip's peak commanded and measured turn
    per epoch."""
    turns = [grip_turns(scenario, arrays) for arrays in epochs]
    commanded = [grip_turns(scenario, arrays, "commanded") for arrays in epochs]
    records = summary.get("epochs", [])
    numbers = [int(record["epoch"]) for record in records][:len(epochs)]
    numbers = numbers or list(range(1, len(epochs) + 1))
    figure = Figure(figsize=(12.0, 7.5), layout="constrained")
    grid = figure.add_gridspec(2, 2)
    for column, arm in enumerate(arms):
        state = "yaw coupled" if arm in coupled else "yaw held"
        axes = figure.add_subplot(grid[0, column])
        _draw_over_time(axes, epochs, [commanded_turn.get(arm, np.zeros(len(arrays["time_s"])))
                                       for commanded_turn, arrays in zip(commanded, epochs,
                                                                         strict=True)],
                        "turn about world z (deg)",
                        f"{arm} grip ({state}): commanded turn per epoch")
        final_turn = turns[-1].get(arm)
        if final_turn is not None:
            axes.plot(epochs[-1]["time_s"], final_turn, color="k", ls="--", lw=1.0,
                      label=f"measured, epoch {numbers[-1]}")
            axes.legend(fontsize=7)
    torque = figure.add_subplot(grid[1, 0])
    torque.plot(numbers, [float(np.abs(values).max()) for _, values in series], "s-",
                color=_FOLLOWER_COLOUR, label="peak |torque about z| (N m)")
    torque.set(xlabel="epoch", ylabel="peak torque (N m)", ylim=(0, None), xticks=numbers,
               title="torque about the vertical axis per epoch (mean of both wrists)")
    torque.legend(fontsize=7)
    final = figure.add_subplot(grid[1, 1])
    for arm, colour in zip(arms, (_LEADER_COLOUR, _FOLLOWER_COLOUR), strict=True):
        final.plot(numbers, [_largest(turn.get(arm)) for turn in commanded], "o-", color=colour,
                   label=f"{arm} grip, commanded")
        final.plot(numbers, [_largest(turn.get(arm)) for turn in turns], "x:", color=colour,
                   label=f"{arm} grip, measured")
    final.set(xlabel="epoch", ylabel="peak |turn about world z| (deg)", xticks=numbers,
              ylim=(0, None), title="largest turn per epoch (the bar turns both grips alike)")
    final.legend(fontsize=7)
    name = summary.get("scenario_name") or "carry"
    figure.suptitle(f"{name}: the grips' orientation about the vertical axis, per epoch")
    return save_figure(figure, path)
