"""One driver for both arms (``kuka_driver --num_robots 2``): one 14-joint command and status on
``IIWA_COMMAND`` / ``IIWA_STATUS``, on the robot's side and the controller's."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from drake import lcmt_force_torque, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from coupled_dmp.experiments.cli import main
from coupled_dmp.station.lcm import controller as lcm_controller
from coupled_dmp.station.lcm.channels import DriverLayout
from coupled_dmp.station.lcm.controller import driver_layout, run_lcm_epochs
from coupled_dmp.station.lcm.robot import (
    arm_channels,
    build_lcm_station,
    command_bytes,
    run_sim_hardware,
)
from coupled_dmp.station.runs.harness import run_epochs
from coupled_dmp.station.runs.results import read_results
from coupled_dmp.station.scenario import load_scenario

SPRING = "bimanual-spring-short"
#: The spring task shortened to 1 s of motion and 0.1 s of settling (200 Hz, 221 ticks).
SHORT = ("task: {settle_time_s: 0.1, arms: {left: {motion: {duration_s: 1.0}}, "
         "right: {motion: {duration_s: 1.0}}}}")


def _q0(scenario, arm: str) -> np.ndarray:
    return np.asarray(scenario.arms[arm].initial_positions_rad, dtype=float)


def test_the_layout_puts_the_scenarios_first_arm_at_joints_1_to_7():
    shared = DriverLayout(("left", "right"), "shared")
    assert (shared.command_channel("right"), shared.status_channel("left")) == (
        "IIWA_COMMAND", "IIWA_STATUS")
    assert shared.joints == 14
    assert (shared.joint_slice("left"), shared.joint_slice("right")) == (slice(0, 7),
                                                                         slice(7, 14))
    assert shared.status_channels() == ["IIWA_STATUS"]
    assert shared.wrench_channel("right") == "WRIST_FT_RIGHT"
    per_arm = DriverLayout(("left", "right"))
    assert per_arm.status_channels() == ["IIWA_STATUS_LEFT", "IIWA_STATUS_RIGHT"]
    assert per_arm.joint_slice("right") == slice(0, 7) and per_arm.joints == 7
    with pytest.raises(ValueError, match="driver must be one of per-arm, shared, got 'both'"):
        DriverLayout(("left",), "both")


def test_a_shared_driver_takes_one_command_for_both_arms_and_sends_one_status():
    scenario = load_scenario(SPRING)
    lcm = DrakeLcm("memq://")
    robot = build_lcm_station(scenario, lcm, driver="shared")
    heard: dict[str, list] = {"IIWA_STATUS": [], "IIWA_STATUS_LEFT": [],
                              "IIWA_STATUS_RIGHT": []}
    for channel, messages in heard.items():
        lcm.Subscribe(channel, lambda data, messages=messages: messages.append(
            lcmt_iiwa_status.decode(data)))
    wrenches = {arm: [] for arm in scenario.arms}
    for arm, messages in wrenches.items():
        lcm.Subscribe(arm_channels(arm).wrench, lambda data, messages=messages: messages.append(
            lcmt_force_torque.decode(data)))
    simulator = Simulator(robot.diagram)
    context = simulator.get_mutable_context()
    robot.set_initial_state(context)
    simulator.Initialize()
    simulator.AdvanceTo(0.1)
    lcm.HandleSubscriptions(0)
    statuses = heard["IIWA_STATUS"]
    start = np.concatenate([_q0(scenario, "left"), _q0(scenario, "right")])
    assert statuses and statuses[-1].num_joints == 14
    # Before any command both arms hold where they started, each in its own half.
    np.testing.assert_allclose(statuses[-1].joint_position_measured, start, atol=1e-3)
    assert not heard["IIWA_STATUS_LEFT"] and not heard["IIWA_STATUS_RIGHT"]
    assert all(len(messages) == len(statuses) for messages in wrenches.values())

    # Different moves for the two arms in one message: each arm takes its own half.
    left = _q0(scenario, "left") + [0.1, 0, 0, 0, 0, 0, 0]
    right = _q0(scenario, "right") + [0, 0, 0, -0.05, 0, 0, 0]
    lcm.Publish("IIWA_COMMAND", command_bytes(np.concatenate([left, right]), 100_000))
    simulator.AdvanceTo(2.0)
    lcm.HandleSubscriptions(0)
    last = statuses[-1]
    np.testing.assert_allclose(last.joint_position_commanded, np.concatenate([left, right]),
                               atol=1e-12)
    plant = robot.station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    for arm, target in (("left", left), ("right", right)):
        measured = plant.GetPositions(plant_context, robot.station.arms[arm].model_instance)
        np.testing.assert_allclose(measured, target, atol=2e-3)
    np.testing.assert_allclose(last.joint_position_measured,
                               np.concatenate([left, right]), atol=2e-3)


def test_bad_drivers_and_a_task_without_every_arm_are_refused_naming_them(tmp_path):
    scenario = load_scenario(SPRING)
    with pytest.raises(ValueError, match="driver must be one of per-arm, shared, got 'one'"):
        run_sim_hardware(scenario, "memq://", driver="one")
    with pytest.raises(ValueError, match="driver must be one of per-arm, shared, got 'one'"):
        run_lcm_epochs(scenario, 1, tmp_path / "a", "memq://", driver="one")
    # The shared driver's one command carries every arm: an arm without a task cannot be left
    # out of it.
    scenario.task.arms.pop("right")
    with pytest.raises(ValueError, match="arms right have no task"):
        driver_layout(scenario, "shared")
    assert driver_layout(scenario, "per-arm").arms == ("left", "right")
    assert not (tmp_path / "a").exists()


def test_sim_hardware_prints_each_arms_joints_in_the_shared_message(capsys):
    code = main(["sim-hardware", SPRING, "--lcm-url", "memq://", "--duration", "0.02",
                 "--realtime-rate", "0", "--driver", "shared"])
    assert code == 0
    out = capsys.readouterr().out
    assert "driver: one driver for the arms (kuka_driver --num_robots 2)" in out
    assert "left: command IIWA_COMMAND, status IIWA_STATUS (joints 1-7)" in out
    assert "right: command IIWA_COMMAND, status IIWA_STATUS (joints 8-14)" in out


class _RiseAnalysis:
    """An experiment's analysis standing in for the registry's: each pad's rise (m) in the
    epoch, from its saved arrays; a slow one (a second, as the carry's clearances can take),
    longer than the link's watchdog allows without a status."""

    def epoch_metrics(self, scenario, arrays: dict[str, np.ndarray]) -> dict[str, float]:
        time.sleep(2 * lcm_controller.LINK_TIMEOUT_S)
        return {f"{arm}_rise_m": float(arrays[f"{arm}.measured_position_m"][-1, 2]
                                       - arrays[f"{arm}.measured_position_m"][0, 2])
                for arm in scenario.task.arms}

    def headline(self, record: dict) -> dict[str, str]:
        return {"left rise": f"{record['left_rise_m']:.3f} m"}


def test_a_bimanual_run_over_one_shared_driver_follows_the_in_process_run(tmp_path):
    # In lock-step the robot acts on each answer from the first plant step after its status,
    # as the in-process loop does: epoch 1 over the shared driver's messages is the in-process
    # epoch, both arms each on its own half of every command and status.
    url = "udpm://239.255.76.67:7697?ttl=0"
    sim = subprocess.Popen(
        [sys.executable, "-m", "coupled_dmp.experiments.cli", "sim-hardware", SPRING,
         "--scenario-text", SHORT, "--lcm-url", url, "--duration", "120", "--lock-step",
         "--driver", "shared"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # In lock-step a late answer changes nothing: the controller is not to stop because
        # the other test worker slowed it.
        (remote,) = run_lcm_epochs(load_scenario(SPRING, overrides_text=SHORT), 1,
                                   tmp_path / "lcm", url, quiet=True, driver="shared",
                                   max_missed_periods=100_000, analysis=_RiseAnalysis())
    finally:
        sim.terminate()
        out, err = sim.communicate(timeout=30)
    assert "driver: one driver for the arms" in out, (out, err)
    (own,) = run_epochs(load_scenario(SPRING, overrides_text=SHORT), 1, tmp_path / "own",
                        quiet=True)
    summary, (lcm_arrays,) = read_results(tmp_path / "lcm")
    _, (own_arrays,) = read_results(tmp_path / "own")
    assert summary["task"]["left"]["driver"] == "shared"
    # The analysis' figures are in the epoch's record and its summary, as in-process.
    for arm in ("left", "right"):
        rise = lcm_arrays[f"{arm}.measured_position_m"][-1, 2] - (
            lcm_arrays[f"{arm}.measured_position_m"][0, 2])
        assert remote[f"{arm}_rise_m"] == summary["epochs"][0][f"{arm}_rise_m"] == float(rise)
    for arm in ("left", "right"):
        # Each arm's own move (12 cm up for the left pad, 4 cm for the right) and the spring's
        # coupling, which each arm computes from both arms' measured positions.
        # The same to round-off (0.0 measured on 2026-12-25): the lock-step robot applies
        # every command from the plant step the in-process loop applies it from.
        for key in (f"{arm}.measured_position_m", f"{arm}.velocity_coupling_m"):
            assert lcm_arrays[key].shape == own_arrays[key].shape
            gap = np.max(np.abs(lcm_arrays[key] - own_arrays[key]))
            assert gap < 1e-9, (key, gap)
        rise = own_arrays[f"{arm}.measured_position_m"][-1, 2] - (
            own_arrays[f"{arm}.measured_position_m"][0, 2])
        assert rise > 0.03, (arm, rise)
