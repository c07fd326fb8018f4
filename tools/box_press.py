"""A quasi-static press of the pad into the soft box, to measure the box's effective stiffness.

The left arm of the ``press-box`` scenario starts with its pad ``start_gap_m`` above the box's top
face (pad pointing down) and is commanded, by a linear ramp in joint space between two IK
solutions, to ``commanded_depth_m`` below that face over ``ramp_s``. The arm's own compliance
(5.5e3 N/m vertically at this pose, with kp = 400; ``tools/arm_stiffness.py``) is eight times
softer than the box, so the pad sinks in slowly, about 1.3 mm/s, while the force rises to ~80 N:
inertial forces stay negligible.

Effective stiffness: the slope of the wrist force (vertical component of ``left.wrench``, the
environment's force on the pad, N) against the pad's penetration (m) below the box's top face at
rest, fitted by least squares over the samples whose force lies in ``fit_range_n``. It is the
stiffness that a force-coupled DMP sees (the paper's k), and it includes every compliance in
series below the pad: the box's top contact under the rigid pad face and its bottom contact on
the table (the table is rigid). ``python tools/measure_box_stiffness.py`` prints the numbers
given in ``docs/station_layout.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from coupled_dmp.controllers.wrench import FORCE_W_Z
from coupled_dmp.station.scenario import Scenario, apply_overrides, load_scenario
from coupled_dmp.station.world.kinematics import R_WT_DOWN, solve_arm_ik
from coupled_dmp.station.world.station import (
    contact_force_on_body,
    make_station_parts,
    set_initial_state,
)


@dataclass(frozen=True)
class PressRecord:
    """Samples of a press, every ``sample_period_s``. Forces in N (world z, up positive), lengths m.

    Attributes:
        time_s: sample times.
        penetration_m: depth of the pad's face below the box's top face at rest (negative: gap).
        wrist_force_n: vertical force the environment applies to the pad, from the wrist sensor.
        contact_force_n: the same from the plant's contact results (sum over the tool's contacts).
        true_force_n: the same from the station's ``<arm>.true_force`` (Newton on the tool).
        box_top_rest_m: height of the box's top face at rest, before contact.
    """

    time_s: np.ndarray
    penetration_m: np.ndarray
    wrist_force_n: np.ndarray
    contact_force_n: np.ndarray
    true_force_n: np.ndarray
    box_top_rest_m: float


def press_box(
    scenario: Scenario | None = None,
    box_name: str = "box",
    arm_name: str = "left",
    start_gap_m: float = 0.0,
    commanded_depth_m: float = 0.012,
    ramp_s: float = 1.5,
    hold_s: float = 0.2,
    sample_period_s: float = 0.005,
) -> PressRecord:
    """Runs the press (``ramp_s + hold_s`` simulated seconds) and returns its samples."""
    scenario = scenario if scenario is not None else load_scenario("press-box")
    box = scenario.boxes[box_name]
    box_top_m = box.pose.xyz_m[2] + box.size_xyz_m[2] / 2.0
    x, y = box.pose.xyz_m[0], box.pose.xyz_m[1]
    arm = scenario.arms[arm_name]
    q_start = solve_arm_ik(arm_name, arm,
                            RigidTransform(R_WT_DOWN, [x, y, box_top_m + start_gap_m]))
    q_end = solve_arm_ik(arm_name, arm, RigidTransform(
        R_WT_DOWN, [x, y, box_top_m - commanded_depth_m]), q_nominal=q_start)
    q_text = "[" + ", ".join(repr(float(v)) for v in q_start) + "]"
    # The sensor reads the environment's wrench alone here (the tool's weight not in it), to
    # compare with the contact results.
    scenario = apply_overrides(
        scenario, f"{{arms: {{{arm_name}: {{initial_positions_rad: {q_text}}}}}, "
        "sensor: {reads_tool_weight: false}}", "press")

    parts = make_station_parts(scenario)
    builder = DiagramBuilder()
    station = builder.AddSystem(parts.diagram)
    ramp = PiecewisePolynomial.FirstOrderHold(
        [0.0, hold_s, hold_s + ramp_s], np.column_stack([q_start, q_start, q_end]))
    source = builder.AddSystem(TrajectorySource(ramp))
    builder.Connect(source.get_output_port(), station.GetInputPort(f"{arm_name}.position"))
    for other_name in scenario.arms:
        if other_name != arm_name:
            builder.ExportInput(station.GetInputPort(f"{other_name}.position"),
                                f"{other_name}.position")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    for other_name, other in scenario.arms.items():
        if other_name != arm_name:
            diagram.GetInputPort(f"{other_name}.position").FixValue(
                context, other.initial_positions_rad)
    set_initial_state(diagram, context, scenario)
    simulator.Initialize()

    station_context = station.GetMyContextFromRoot(context)
    plant = parts.plant
    inspector = parts.scene_graph.model_inspector()
    tool_body = parts.arms[arm_name].tool_body
    box_body = plant.GetBodyByName("body", plant.GetModelInstanceByName(box_name))
    wrench_port = station.GetOutputPort(f"{arm_name}.wrench")
    pose_port = station.GetOutputPort(f"{arm_name}.tool_pose")
    results_port = station.GetOutputPort("contact_results")
    plant_context = plant.GetMyContextFromRoot(context)

    # The box's top face at rest: measured just before the pad arrives (the box has settled).
    simulator.AdvanceTo(hold_s)
    X_WBox = plant.EvalBodyPoseInWorld(plant_context, box_body)
    box_top_rest_m = float(X_WBox.translation()[2] + box.size_xyz_m[2] / 2.0)

    true_port = station.GetOutputPort(f"{arm_name}.true_force")
    times, depths, wrist, contact, true = [], [], [], [], []
    n_samples = int(round(ramp_s / sample_period_s))
    for k in range(1, n_samples + 1):
        simulator.AdvanceTo(hold_s + k * sample_period_s)
        times.append(context.get_time())
        depths.append(box_top_rest_m - pose_port.Eval(station_context).translation()[2])
        wrist.append(wrench_port.Eval(station_context)[FORCE_W_Z])
        contact.append(contact_force_on_body(
            plant, inspector, results_port.Eval(station_context), tool_body)[2])
        true.append(true_port.Eval(station_context)[2])
    return PressRecord(np.array(times), np.array(depths), np.array(wrist), np.array(contact),
                       np.array(true), box_top_rest_m)


def fit_stiffness(record: PressRecord, fit_range_n: tuple[float, float] = (5.0, 35.0)
                  ) -> tuple[float, float]:
    """(stiffness N/m, penetration at zero force m) of a line fitted to wrist force vs depth."""
    low, high = fit_range_n
    mask = (record.wrist_force_n >= low) & (record.wrist_force_n <= high)
    if mask.sum() < 5:
        raise ValueError(f"only {int(mask.sum())} samples with force in {fit_range_n} N")
    slope, intercept = np.polyfit(record.penetration_m[mask], record.wrist_force_n[mask], 1)
    return float(slope), float(-intercept / slope)
