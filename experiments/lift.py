"""Analysis of the bimanual box lift (Gams et al., IROS 2013, Sec. IV-B, Figs. 6 and 7).

Two arms squeeze a free box between their pad tools (held by friction only, not welded) and lift
it on DMPs whose original goals differ: the left hand's ends higher and further forward than the
right hand's. A virtual spring (Eq. 14) between the measured tool positions couples the DMPs in
x (forward) and z (up), both arms adapting (lf = 1, 1), learned over the epochs by ILC. This
module is the scenario's ``task.analysis`` ("lift"), see ``coupled_dmp.experiments.registry``.

Per epoch (:func:`epoch_metrics`, from the arrays of ``epoch_NNN.npz``; frames: world, positions
of the tools' ``tool_tip`` from the logged joint positions, the box's body frame from its logged
pose):

- ``final_height_difference_m`` / ``final_forward_difference_m``: left minus right tool
  position in z / x at the epoch's last sample (m, signed); ``max_height_difference_m`` /
  ``max_forward_difference_m``: the largest magnitudes over the epoch.
- ``final_object_tilt_deg``: the angle between the box's z axis and the world's z axis at the
  last sample (deg): how far the box is from level, whatever its heading;
  ``max_object_tilt_deg`` its largest value over the epoch; ``final_object_yaw_deg``: the box's
  turn about the vertical from its start (deg, from its x axis projected on the floor).
- ``object_lift_m``: the box centre's rise from its start to the last sample (m);
  ``hands_lift_m``: the same for the midpoint of the two tools.
- ``max_object_slip_m``: how far the box centre moved relative to the midpoint of the two tools
  (m, the largest distance over the epoch from where it was at the first sample). A box held
  without slipping, even when it turns between the pads, keeps its centre at that midpoint.
- ``object_dropped``: the box counts as dropped when it slipped more than ``SLIP_LIMIT_M``
  relative to the hands at any sample, or ended having risen less than ``LIFT_FRACTION`` of the
  hands' rise (a box that fell back onto its stand or the floor fails both).
- ``final_squeeze_force_N``: the mean over both wrists of the force pressing each pad along the
  line from one tool to the other (N) at the last sample.

:func:`draw_figures` draws, from a result folder alone: ``<name>_distances.png`` (Fig. 7: the
distance between the hands in x and z over time per epoch, the original uncoupled DMPs dotted,
the last epoch red), ``<name>_snapshots.png`` (Fig. 6: the arms and the box at the end of the
uncoupled DMPs and of every epoch, from the logged joint positions and box pose, arms drawn as
lines through their joints) and ``<name>_box.png`` (box tilt, slip and squeeze over time per
epoch). :data:`TARGETS` and :func:`evaluate` serve ``bench/experiments.py``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from coupled_dmp.experiments.plotting import FINAL_COLOUR, save_figure
from coupled_dmp.experiments.targets import EPOCHS
from coupled_dmp.station.runs.results import saved_scenario
from coupled_dmp.station.scenario import ARM_NAMES, Scenario

#: The scenario this analysis was written for.
SCENARIO_NAME = "bimanual-lift"
#: The targets, one line per scenario.
#: The figures of an epoch record a sweep's table shows (``coupled_dmp.experiments.sweep``).
SWEEP_FIGURES = ("final_height_difference_m", "final_forward_difference_m", "final_object_tilt_deg",
                 "object_dropped")
TARGETS: dict[str, str] = {
    SCENARIO_NAME: f"after {EPOCHS[SCENARIO_NAME]} epochs the hands end at a common height and "
    "depth (final left - right difference below 1 cm in z and in x), the box ends level (tilt "
    "below 2 deg), and the box is dropped in no epoch",
}
#: Epoch at which the targets are judged (the paper's 5 movements).
TARGET_EPOCH = EPOCHS[SCENARIO_NAME]
#: Largest final height (z) difference of the hands (m).
HEIGHT_DIFFERENCE_TARGET_M = 0.01
#: Largest final forward (x) difference of the hands (m).
FORWARD_DIFFERENCE_TARGET_M = 0.01
#: Largest final tilt of the box from level (deg).
TILT_TARGET_DEG = 2.0
#: Slip of the box relative to the hands beyond which it counts as dropped (m).
SLIP_LIMIT_M = 0.02
#: Fraction of the hands' rise the box must have risen at the end not to count as dropped.
LIFT_FRACTION = 0.5

#: The snapshots' camera: elevation above the floor and azimuth from world x (deg).
VIEW_ELEVATION_DEG = 14.0
VIEW_AZIMUTH_DEG = 12.0

_ORIGINAL_COLOUR = "black"


# ---------------------------------------------------------------------- geometry of the samples
def rotation_matrices(quaternions_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrices R_WB, shape (n, 3, 3), of quaternions [w, x, y, z], shape (n, 4)
    (normalised here)."""
    q = np.atleast_2d(np.asarray(quaternions_wxyz, dtype=float))
    norms = np.linalg.norm(q, axis=1)
    if np.any(~np.isfinite(norms)) or np.any(norms < 1e-12):
        raise ValueError(f"quaternions must be finite and non-zero, got norms {norms!r}")
    w, x, y, z = (q / norms[:, None]).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=1)


def tilt_deg(quaternions_wxyz: np.ndarray) -> np.ndarray:
    """Angle between the body's z axis and the world's z axis (deg), shape (n,): 0 for a level
    box, whatever its heading."""
    cosine = rotation_matrices(quaternions_wxyz)[:, 2, 2]
    return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))


def yaw_deg(quaternions_wxyz: np.ndarray) -> np.ndarray:
    """Heading of the body's x axis projected on the floor, from world x about world z (deg),
    shape (n,)."""
    rotations = rotation_matrices(quaternions_wxyz)
    return np.degrees(np.arctan2(rotations[:, 1, 0], rotations[:, 0, 0]))


def _object_name(scenario: Scenario) -> str:
    """The free box the arms lift (the scenario's only box that is not welded)."""
    names = [name for name, box in scenario.boxes.items() if not box.fixed]
    if len(names) != 1:
        raise ValueError(f"the lift analysis needs exactly one free box in the scenario, got "
                         f"{names!r}")
    return names[0]


def _require_arrays(arrays: dict[str, np.ndarray], keys: list[str]) -> None:
    missing = [key for key in keys if key not in arrays]
    if missing:
        raise ValueError(f"the epoch's arrays lack {missing} (have {sorted(arrays)})")


def lift_metrics(arrays: dict[str, np.ndarray], object_name: str = "box") -> dict[str, Any]:
    """The per-epoch figures of the module docstring, from one epoch's arrays.

    Args:
        arrays: ``time_s`` (n,), ``left./right.measured_position_m`` (n, 3, m, world),
            ``left./right.wrist_force_n`` (n, 3, N, world), ``<object>.position_m`` (n, 3) and
            ``<object>.quaternion_wxyz`` (n, 4), as in ``epoch_NNN.npz``.
        object_name: the lifted box.

    Raises:
        ValueError: an array is missing, or the epoch holds no sample.
    """
    keys = [f"{arm}.{name}" for arm in ARM_NAMES for name in ("measured_position_m",
                                                          "wrist_force_n")]
    keys += [f"{object_name}.position_m", f"{object_name}.quaternion_wxyz"]
    _require_arrays(arrays, keys)
    left = np.asarray(arrays["left.measured_position_m"], dtype=float)
    right = np.asarray(arrays["right.measured_position_m"], dtype=float)
    position = np.asarray(arrays[f"{object_name}.position_m"], dtype=float)
    quaternion = np.asarray(arrays[f"{object_name}.quaternion_wxyz"], dtype=float)
    if left.shape[0] == 0:
        raise ValueError("the epoch's arrays hold no sample")
    difference = left - right
    midpoint = (left + right) / 2.0
    relative = position - midpoint
    slip = np.linalg.norm(relative - relative[0], axis=1)
    tilt = tilt_deg(quaternion)
    yaw = yaw_deg(quaternion)
    object_lift = float(position[-1, 2] - position[0, 2])
    hands_lift = float(midpoint[-1, 2] - midpoint[0, 2])
    max_slip = float(slip.max())
    dropped = max_slip > SLIP_LIMIT_M or object_lift < LIFT_FRACTION * hands_lift
    # Unit vector from the left tool to the right one: the left pad is pressed along -that.
    across = -difference[-1] / max(float(np.linalg.norm(difference[-1])), 1e-12)
    squeeze = (float(-np.dot(arrays["left.wrist_force_n"][-1], across))
               + float(np.dot(arrays["right.wrist_force_n"][-1], across))) / 2.0
    return {
        "final_height_difference_m": float(difference[-1, 2]),
        "final_forward_difference_m": float(difference[-1, 0]),
        "max_height_difference_m": float(np.abs(difference[:, 2]).max()),
        "max_forward_difference_m": float(np.abs(difference[:, 0]).max()),
        "final_object_tilt_deg": float(tilt[-1]),
        "max_object_tilt_deg": float(tilt.max()),
        "final_object_yaw_deg": float((yaw[-1] - yaw[0] + 180.0) % 360.0 - 180.0),
        "object_lift_m": object_lift,
        "hands_lift_m": hands_lift,
        "max_object_slip_m": max_slip,
        "object_dropped": bool(dropped),
        "final_squeeze_force_N": squeeze,
    }


def epoch_metrics(scenario: Scenario, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The lift figures of one epoch (see the module docstring), for the registry.

    Args:
        scenario: the run's ``Scenario`` (its one free box is the lifted object).
        arrays: the epoch's arrays, the content of ``epoch_NNN.npz``.
    """
    return lift_metrics(arrays, _object_name(scenario))


def headline(record: dict[str, Any]) -> dict[str, str]:
    """The lift figures of an epoch record for the progress bar."""
    return {"final dz": f"{record['final_height_difference_m'] * 1000:.1f} mm",
            "dx": f"{record['final_forward_difference_m'] * 1000:.1f} mm",
            "tilt": f"{record['final_object_tilt_deg']:.2f} deg",
            "dropped": "yes" if record["object_dropped"] else "no"}


# ---------------------------------------------------------------------- targets
def evaluate(summary: dict[str, Any]) -> dict[str, tuple[float | bool, str, bool]]:
    """The targets of :data:`TARGETS` judged on a result folder's ``summary.json``.

    Returns ``{scenario name: (figure, description, met)}``: the figure is the larger of the
    ``TARGET_EPOCH``'s |height| and |forward| difference (m; the last epoch's if fewer ran); met
    needs ``TARGET_EPOCH`` epochs, both differences and the tilt within their targets in that
    epoch, and no epoch up to it with the box dropped.
    """
    name = summary.get("scenario_name") or SCENARIO_NAME
    records = summary.get("epochs", [])
    if not records:
        return {name: (math.nan, "no completed epoch", False)}
    by_epoch = {int(record["epoch"]): record for record in records}
    last = by_epoch.get(TARGET_EPOCH, records[-1])
    records = [record for record in records if int(record["epoch"]) <= int(last["epoch"])]
    height = abs(float(last["final_height_difference_m"]))
    forward = abs(float(last["final_forward_difference_m"]))
    tilt = float(last["final_object_tilt_deg"])
    dropped = [int(record["epoch"]) for record in records if record["object_dropped"]]
    met = (int(last["epoch"]) == TARGET_EPOCH and height < HEIGHT_DIFFERENCE_TARGET_M
           and forward < FORWARD_DIFFERENCE_TARGET_M and tilt < TILT_TARGET_DEG and not dropped)
    first = records[0]
    description = (
        f"epoch {int(last['epoch'])} of {len(records)}: final height / forward difference of the "
        f"hands {height * 1000:.1f} / {forward * 1000:.1f} mm (epoch 1: "
        f"{abs(float(first['final_height_difference_m'])) * 1000:.1f} / "
        f"{abs(float(first['final_forward_difference_m'])) * 1000:.1f} mm), box tilt "
        f"{tilt:.2f} deg (epoch 1: {float(first['final_object_tilt_deg']):.2f} deg), box dropped "
        + (f"in epochs {dropped}" if dropped else "in no epoch")
        + "; the larger final difference (m)")
    return {name: (max(height, forward), description, bool(met))}


# ---------------------------------------------------------------------- figures
def original_paths(summary: dict[str, Any], times: np.ndarray) -> dict[str, np.ndarray]:
    """Each arm's uncoupled DMP path (m, world), shape (len(times), 3), at ``times`` (s): the
    saved DMP fitted again to its demonstration
    (``coupled_dmp.station.loop.task.fit_motion_dmp``) and rolled out without coupling, held at
    its last value after the rollout's end."""
    from coupled_dmp.station.loop.task import fit_motion_dmp

    scenario = saved_scenario(summary)
    paths = {}
    for arm in ARM_NAMES:
        resolved = summary["task"][arm]
        rate = float(resolved["controller_rate_hz"])
        dmp = fit_motion_dmp(scenario.task.arms[arm].motion, np.asarray(resolved["start_m"]),
                             np.asarray(resolved["goal_m"]))
        duration = max(float(times[-1]), 2.0 / rate)
        rollout = dmp.rollout(1.0 / rate, duration=duration)
        paths[arm] = np.column_stack([np.interp(times, rollout.t, rollout.y[:, axis])
                                      for axis in range(3)])
    return paths


def _epoch_colours(count: int) -> list[Any]:
    from matplotlib import colormaps

    ramp = colormaps["Blues"]
    colours = [ramp(0.35 + 0.5 * index / max(count - 2, 1)) for index in range(count - 1)]
    return colours + [FINAL_COLOUR]


def _draw_distances(path: Path, summary: dict[str, Any],
                    epochs: list[dict[str, np.ndarray]]) -> Path:
    times = epochs[0]["time_s"]
    original = original_paths(summary, times)
    original_difference = original["left"] - original["right"]
    figure = Figure(figsize=(8.0, 8.0))
    axes = figure.subplots(3, 1, gridspec_kw={"height_ratios": [1.0, 1.0, 0.8]})
    colours = _epoch_colours(len(epochs))
    numbers = [int(record["epoch"]) for record in summary["epochs"][:len(epochs)]]
    finals = {}
    for row, (axis, label) in enumerate(((0, "forward (x)"), (2, "height (z)"))):
        ax = axes[row]
        ax.plot(times, original_difference[:, axis] * 100.0, ":", color=_ORIGINAL_COLOUR,
                linewidth=2.0, label="original, uncoupled DMPs")
        finals[label] = []
        for index, arrays in enumerate(epochs):
            difference = (arrays["left.measured_position_m"][:, axis]
                          - arrays["right.measured_position_m"][:, axis])
            finals[label].append(abs(float(difference[-1])))
            final = index == len(epochs) - 1
            ax.plot(arrays["time_s"], difference * 100.0, color=colours[index],
                    linewidth=2.0 if final else 1.2,
                    label=f"epoch {numbers[index]}" + (" (final)" if final else ""))
        ax.axhline(0.0, color="0.6", linewidth=0.8, linestyle="--")
        ax.set_ylabel(f"left - right, {label} (cm)")
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8, ncol=2)
    ax = axes[2]
    for (label, values), marker in zip(finals.items(), ("o", "s")):
        ax.semilogy(numbers, np.maximum(np.array(values), 1e-6) * 1000.0, marker=marker,
                    label=f"|{label}| at the end")
    ax.axhline(HEIGHT_DIFFERENCE_TARGET_M * 1000.0, color="0.4", linestyle="--", linewidth=0.8,
               label=f"target ({HEIGHT_DIFFERENCE_TARGET_M * 1000:.0f} mm)")
    ax.set_xticks(numbers)
    ax.set_xlabel("epoch")
    ax.set_ylabel("final difference (mm)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    figure.suptitle("Distance between the hands per epoch (measured tool positions; desired 0)")
    figure.tight_layout()
    return save_figure(figure, path)


def _draw_box_signals(path: Path, summary: dict[str, Any],
                      epochs: list[dict[str, np.ndarray]], object_name: str) -> Path:
    figure = Figure(figsize=(8.0, 7.0))
    axes = figure.subplots(3, 1, sharex=True)
    colours = _epoch_colours(len(epochs))
    for index, arrays in enumerate(epochs):
        metrics = lift_metrics(arrays, object_name)
        times = arrays["time_s"]
        left = arrays["left.measured_position_m"]
        right = arrays["right.measured_position_m"]
        relative = arrays[f"{object_name}.position_m"] - (left + right) / 2.0
        across = (right - left) / np.linalg.norm(right - left, axis=1)[:, None]
        squeeze = (-np.sum(arrays["left.wrist_force_n"] * across, axis=1)
                   + np.sum(arrays["right.wrist_force_n"] * across, axis=1)) / 2.0
        label = (f"epoch {summary['epochs'][index]['epoch']}"
                 + (" (dropped)" if metrics["object_dropped"] else ""))
        style = {"color": colours[index], "linewidth": 2.0 if index == len(epochs) - 1 else 1.2,
                 "label": label}
        axes[0].plot(times, tilt_deg(arrays[f"{object_name}.quaternion_wxyz"]), **style)
        axes[1].plot(times, np.linalg.norm(relative - relative[0], axis=1) * 1000.0, **style)
        axes[2].plot(times, squeeze, **style)
    axes[0].axhline(TILT_TARGET_DEG, color="0.4", linestyle="--", linewidth=0.8,
                    label=f"target at the end ({TILT_TARGET_DEG:g} deg)")
    axes[0].set_ylabel("box tilt from level (deg)")
    axes[1].set_ylabel("box slip vs. hands (mm)")
    axes[2].set_ylabel("squeeze force (N)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8, ncol=2)
    figure.suptitle(f"The {object_name} per epoch: tilt, slip relative to the hands, squeeze")
    figure.tight_layout()
    return save_figure(figure, path)


class _ArmKinematics:
    """Forward kinematics of the arms (controller plants rebuilt from the saved scenario)."""

    def __init__(self, scenario: Scenario):
        from coupled_dmp.station.world.station import make_controller_plant, tool_model_name

        self._plants = {}
        for arm in ARM_NAMES:
            plant = make_controller_plant(arm, scenario.arms[arm])
            instance = plant.GetModelInstanceByName(arm)
            frames = [plant.GetBodyByName(f"iiwa_link_{link}", instance).body_frame()
                      for link in range(8)]
            frames.append(plant.GetFrameByName(
                "tool_tip", plant.GetModelInstanceByName(tool_model_name(arm))))
            self._plants[arm] = (plant, plant.CreateDefaultContext(), frames)

    def chain(self, arm: str, q: np.ndarray) -> np.ndarray:
        """Origins of link 0 ... link 7 and the tool_tip (m, world), shape (9, 3)."""
        plant, context, frames = self._plants[arm]
        plant.SetPositions(context, q)
        return np.array([frame.CalcPoseInWorld(context).translation() for frame in frames])

    def tool_pose(self, arm: str, q: np.ndarray) -> Any:
        """X_WT of the tool_tip at joint positions ``q``."""
        plant, context, frames = self._plants[arm]
        plant.SetPositions(context, q)
        return frames[-1].CalcPoseInWorld(context)


def _cuboid_faces(centre: np.ndarray, rotation: np.ndarray, size: np.ndarray) -> list[np.ndarray]:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = centre + (signs * (np.asarray(size) / 2.0)) @ rotation.T
    quads = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))
    return [corners[list(quad)] for quad in quads]


def _uncoupled_goal_joints(kinematics: _ArmKinematics, scenario: Scenario, summary: dict[str, Any],
                           epochs: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray | None]:
    """Joint positions putting each tool at its original goal (IK); None where IK fails."""
    from coupled_dmp.station.world.kinematics import solve_arm_ik

    joints: dict[str, np.ndarray | None] = {}
    for arm in ARM_NAMES:
        q0 = np.asarray(summary["task"][arm]["initial_positions_rad"], dtype=float)
        goal_pose = kinematics.tool_pose(arm, q0)
        goal_pose.set_translation(np.asarray(summary["task"][arm]["goal_m"], dtype=float))
        seed = np.asarray(epochs[0][f"{arm}.joint_positions_rad"][-1], dtype=float)
        try:
            joints[arm] = solve_arm_ik(arm, scenario.arms[arm], goal_pose, q_nominal=seed,
                                        position_tolerance_m=1e-4, angle_tolerance_rad=1e-3,
                                        joint_margin_rad=0.0)
        except RuntimeError:
            joints[arm] = None
    return joints


def _draw_scene(ax: Any, kinematics: _ArmKinematics, scenario: Scenario, object_name: str,
                joints: dict[str, np.ndarray | None], box_pose: tuple[np.ndarray, np.ndarray]
                | None) -> None:
    table = scenario.table
    if table is not None:
        top = np.asarray(table.top_center.xyz_m, dtype=float)
        size = np.asarray(table.size_xyz_m, dtype=float)
        ax.add_collection3d(Poly3DCollection(
            _cuboid_faces(top - [0.0, 0.0, size[2] / 2.0], np.eye(3), size),
            facecolor=(0.6, 0.6, 0.6, 0.25), edgecolor=(0.4, 0.4, 0.4, 0.5), linewidth=0.5))
    pads = []
    for arm in ARM_NAMES:
        q = joints.get(arm)
        if q is None:
            continue
        chain = kinematics.chain(arm, q)
        ax.plot(chain[:, 0], chain[:, 1], chain[:, 2], "-o", color="tab:orange", markersize=2.5,
                linewidth=2.5)
        ax.plot(*chain[-1:].T, "s", color="tab:blue", markersize=5)
        pads.append(chain[-1])
    if len(pads) == 2:
        ax.plot(*np.array(pads).T, ":", color="0.3", linewidth=1.0)
    if box_pose is not None:
        position, quaternion = box_pose
        size = np.asarray(scenario.boxes[object_name].size_xyz_m, dtype=float)
        ax.add_collection3d(Poly3DCollection(
            _cuboid_faces(position, rotation_matrices(quaternion)[0], size),
            facecolor=(0.80, 0.62, 0.38, 0.85), edgecolor=(0.35, 0.25, 0.1, 1.0),
            linewidth=0.8))
    ax.set_xlim(-0.05, 0.9)
    ax.set_ylim(-0.5, 0.5)
    ax.set_zlim(0.85, 1.45)
    ax.set_xticks([0.0, 0.4, 0.8])
    ax.set_yticks([-0.4, 0.0, 0.4])
    ax.set_zticks([0.9, 1.1, 1.3])
    ax.set_box_aspect((0.95, 1.0, 0.6), zoom=1.1)
    # From in front of the arms (+x), a little to the left arm's side and above.
    ax.view_init(elev=VIEW_ELEVATION_DEG, azim=VIEW_AZIMUTH_DEG)
    ax.set_xlabel("x (m)", fontsize=7, labelpad=-6)
    ax.set_ylabel("y (m)", fontsize=7, labelpad=-6)
    ax.set_zlabel("z (m)", fontsize=7, labelpad=-6)
    ax.tick_params(labelsize=6, pad=-2)


def _draw_snapshots(path: Path, scenario: Scenario, summary: dict[str, Any],
                    epochs: list[dict[str, np.ndarray]], object_name: str) -> Path:
    kinematics = _ArmKinematics(scenario)
    panels = len(epochs) + 1
    columns = min(panels, 3)
    rows = math.ceil(panels / columns)
    figure = Figure(figsize=(3.6 * columns, 3.4 * rows))
    ax = figure.add_subplot(rows, columns, 1, projection="3d")
    _draw_scene(ax, kinematics, scenario, object_name,
                _uncoupled_goal_joints(kinematics, scenario, summary, epochs), None)
    ax.set_title("original goals, uncoupled\n(hands only, no box)", fontsize=9)
    for index, arrays in enumerate(epochs):
        record = summary["epochs"][index]
        ax = figure.add_subplot(rows, columns, index + 2, projection="3d")
        joints = {arm: arrays[f"{arm}.joint_positions_rad"][-1] for arm in ARM_NAMES}
        box_pose = (arrays[f"{object_name}.position_m"][-1],
                    arrays[f"{object_name}.quaternion_wxyz"][-1:])
        _draw_scene(ax, kinematics, scenario, object_name, joints, box_pose)
        metrics = lift_metrics(arrays, object_name)
        ax.set_title(
            f"end of epoch {record['epoch']}: tilt {metrics['final_object_tilt_deg']:.1f} deg\n"
            f"dz {metrics['final_height_difference_m'] * 1000:.1f} mm, "
            f"dx {metrics['final_forward_difference_m'] * 1000:.1f} mm"
            + (", DROPPED" if metrics["object_dropped"] else ""), fontsize=9)
    figure.suptitle("The arms (lines through their joints) and the box at the end of each epoch",
                    fontsize=10)
    figure.subplots_adjust(left=0.03, right=0.98, bottom=0.02, top=0.88, wspace=0.05,
                           hspace=0.15)
    return save_figure(figure, path)


def draw_figures(out_dir: Path, summary: dict[str, Any],
                 epochs: list[dict[str, np.ndarray]]) -> list[Path]:
    """Draw the lift figures of a result folder into ``out_dir`` (see the module docstring).

    Args:
        out_dir: where the PNGs go (the result folder).
        summary: the folder's ``summary.json``.
        epochs: the arrays of its epochs, in order.

    Returns:
        The paths written: ``<name>_distances.png``, ``<name>_snapshots.png``,
        ``<name>_box.png`` with ``<name>`` the scenario's name.

    Raises:
        ValueError: no epoch to draw.
    """
    if not epochs:
        raise ValueError(f"{out_dir} holds no completed epoch to draw")
    out = Path(out_dir)
    name = summary.get("scenario_name") or SCENARIO_NAME
    scenario = saved_scenario(summary)
    object_name = _object_name(scenario)
    return [
        _draw_distances(out / f"{name}_distances.png", summary, epochs),
        _draw_snapshots(out / f"{name}_snapshots.png", scenario, summary, epochs, object_name),
        _draw_box_signals(out / f"{name}_box.png", summary, epochs, object_name),
    ]
