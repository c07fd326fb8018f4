"""The controllers and the ILC against the simulated robot in another process, over UDP
multicast on loopback (``coupled-dmp sim-hardware`` and ``coupled-dmp run --lcm-url``)."""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from coupled_dmp.station.lcm.controller import LinkLostError, run_lcm_epochs
from coupled_dmp.station.lcm.robot import arm_channels
from coupled_dmp.station.runs.harness import run_epochs
from coupled_dmp.station.scenario import load_scenario

#: ``--max-missed-periods`` of the lock-step runs: there the sim waits for every answer, so a late
#: one changes nothing, and the controller is not to stop because the other test worker slowed
#: it (a periodic run did so in a fresh-clone CI run, 2026-12-25: "latest latency 12.7 ms,
#: computation 8.3 ms").
MISSED_PERIODS_OK = "100000"
#: The peak wrist force (N) of each epoch of contact-short over LCM, in lock-step, with the tare
#: before each epoch (its 0.5 s hold at the start) and the sim's sensor offset, as measured in
#: three fresh two-process runs (80.47445187501334, 80.47445187501346, 80.47445187503483;
#: 56.09882036152608, 56.09882247467, 56.098820361934976; a third epoch 32.41985526640592,
#: 32.419856666102234, 32.41985526694912 N, which the test no longer runs).
LCM_PEAKS_N = (80.474451875, 56.098820362)


#: The offset of the simulated robot's wrist sensor in the two-process test (tool frame).
SENSOR_OFFSET = "{sensor: {force_bias_n: [1.0, -1.5, 2.0], torque_bias_nm: [0.05, 0.1, -0.02]}}"


def _cli(*arguments: str) -> list[str]:
    return [sys.executable, "-m", "coupled_dmp.experiments.cli", *arguments]


def _sim(url: str, duration_s: float = 120.0, *options: str) -> subprocess.Popen:
    return subprocess.Popen(_cli("sim-hardware", "contact-short", "--lcm-url", url,
                                 "--duration", str(duration_s), *options),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _stop(process: subprocess.Popen) -> tuple[str, str]:
    if process.poll() is None:
        process.terminate()
    return process.communicate(timeout=30)


def test_two_processes_learn_as_the_in_process_run(tmp_path):
    url = "udpm://239.255.76.67:7683?ttl=0"
    # In lock-step the sim waits for each answer: the run does not depend on the two
    # processes' timing (free-running, the default, it would: a robot does not wait). The sim's
    # sensor has an offset the controller does not know of; its tare finds it.
    sim = _sim(url, 120.0, "--lock-step", "--scenario-text", SENSOR_OFFSET)
    try:
        controller = subprocess.run(
            # Late answers change nothing in lock-step; a controller slowed by the other test
            # worker is not stopped for them (MISSED_PERIODS_OK).
            _cli("run", "contact-short", "--lcm-url", url, "--epochs", str(len(LCM_PEAKS_N)),
                 "--out", str(tmp_path / "lcm"), "--quiet", "--max-missed-periods",
                 MISSED_PERIODS_OK),
            capture_output=True, text=True, timeout=240)
    finally:
        sim_out = _stop(sim)
    assert controller.returncode == 0, (controller.stderr, sim_out)
    over_lcm = json.loads((tmp_path / "lcm" / "summary.json").read_text())["epochs"]
    in_process = run_epochs(load_scenario("contact-short"), len(LCM_PEAKS_N),
                            tmp_path / "in_process", quiet=True, replays="none")
    for record in over_lcm:
        offset = record["wrist_offset"]["left"]
        np.testing.assert_allclose(offset["force_T_n"], [1.0, -1.5, 2.0], atol=1e-3)
        np.testing.assert_allclose(offset["torque_T_nm"], [0.05, 0.1, -0.02], atol=1e-3)
    lcm_peaks = [record["peak_force_N"] for record in over_lcm]
    own_peaks = [record["peak_force_N"] for record in in_process]
    # Epoch 1 starts from the same state as in-process (the sim's initial one) and runs the same
    # loop, in lock-step with the robot: its peak is the in-process one at round-off (measured
    # 80.47445187621 N over LCM, 80.47445187498 N in-process: 1.5e-11 apart).
    assert lcm_peaks[0] == pytest.approx(own_peaks[0], rel=1e-9), (lcm_peaks, own_peaks)
    # Epoch 2 starts after the return move, from a state a little different from the
    # in-process reset: measured 56.099 N against 55.930 N in-process (+0.3 %; epoch 3, no
    # longer run, 32.420 against 34.801 N, -6.8 %), so within 10 % of in-process. The run over
    # LCM is not the same bit for bit each time, but nearly: three fresh runs spread by 5e-12,
    # 1e-8 and 8e-8 of the peak in epochs 1, 2 and 3 (2026-12-24, with the tare: 3e-13, 4e-8 and
    # 4e-8). The peaks are held to those runs at 1e-6, ten times that spread: a change in the
    # loop over LCM (its clock, the return move, the commands it answers) shows here.
    for epoch, (lcm_peak, own_peak) in enumerate(zip(lcm_peaks, own_peaks), start=1):
        assert lcm_peak == pytest.approx(own_peak, rel=0.1), (epoch, lcm_peaks, own_peaks)
    assert lcm_peaks == pytest.approx(LCM_PEAKS_N, rel=1e-6), lcm_peaks
    # Learning: the peak falls, to under 75 % of epoch 1's in epoch 2 (measured 70 %).
    assert lcm_peaks[1] < 0.75 * lcm_peaks[0], lcm_peaks
    for epoch in range(1, len(LCM_PEAKS_N) + 1):
        with np.load(tmp_path / "lcm" / f"epoch_{epoch:03d}.npz") as arrays:
            # The IK started from the measured joints (the return move's end), not the scenario's.
            assert np.all(np.isfinite(arrays["left.joint_command_rad"]))


def test_a_dropped_link_stops_the_controller_and_keeps_the_saved_epochs(tmp_path):
    url = "udpm://239.255.76.67:7684?ttl=0"
    out = tmp_path / "run"
    # In lock-step and with MISSED_PERIODS_OK, so that only the dropped link stops the run: a
    # controller slowed by the other test worker can miss its periods first and stop on those
    # (it did once in a fresh-clone CI run, 2026-12-24: "latest latency 13.3 ms, computation
    # 7.8 ms").
    sim = _sim(url, 120.0, "--lock-step")
    controller = subprocess.Popen(
        _cli("run", "contact-short", "--lcm-url", url, "--epochs", "6", "--out", str(out),
             "--quiet", "--max-missed-periods", MISSED_PERIODS_OK),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120.0
        while not (out / "epoch_001.npz").exists() and time.monotonic() < deadline:
            assert controller.poll() is None, controller.communicate()
            time.sleep(0.1)
        assert (out / "epoch_001.npz").exists()
        sim.kill()
        _, err = controller.communicate(timeout=60)
    finally:
        _stop(sim)
        if controller.poll() is None:
            controller.kill()
    assert controller.returncode == 1
    assert "the link to the robot is lost: no IIWA_STATUS_LEFT for" in err
    summary = json.loads((out / "summary.json").read_text())
    assert 1 <= len(summary["epochs"]) < 6
    for record in summary["epochs"]:
        with np.load(out / f"epoch_{record['epoch']:03d}.npz") as arrays:
            assert arrays["time_s"].size > 600


def test_no_robot_on_the_bus_is_a_clear_error_before_anything_is_written(tmp_path,
                                                                        monkeypatch):
    from coupled_dmp.station.lcm import controller as lcm_controller

    monkeypatch.setattr(lcm_controller, "FIRST_STATUS_TIMEOUT_S", 0.5)
    with pytest.raises(LinkLostError, match="no status on IIWA_STATUS_LEFT within 0.5 s on "
                                            "memq://: is `coupled-dmp sim-hardware`"):
        run_lcm_epochs(load_scenario("contact-short"), 2, tmp_path / "out", "memq://")
    assert not (tmp_path / "out").exists()


@contextlib.contextmanager
def _status_only_robot(url: str, q: np.ndarray, channel: str = arm_channels("left").status):
    """A robot on ``url`` that sends a status of the joints ``q`` (rad; the left arm's by
    default) on ``channel`` every 5 ms and no wrist reading, until the block ends."""
    status = lcmt_iiwa_status()
    status.num_joints = len(q)
    for name in ("joint_position_measured", "joint_position_commanded",
                 "joint_position_ipo", "joint_velocity_estimated", "joint_torque_measured",
                 "joint_torque_commanded", "joint_torque_external"):
        setattr(status, name, [float(v) for v in (q if "position" in name else np.zeros(len(q)))])
    robot = DrakeLcm(url)
    stop = threading.Event()

    def publish() -> None:
        while not stop.is_set():
            status.utime = int(time.monotonic() * 1e6)
            robot.Publish(channel, status.encode())
            time.sleep(0.005)

    thread = threading.Thread(target=publish)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def test_a_controller_on_the_other_layout_than_the_robot_says_so(tmp_path, monkeypatch):
    # Two arms behind one shared driver (coupled_dmp.station.lcm.channels).
    from coupled_dmp.station.lcm import controller as lcm_controller

    scenario = load_scenario("bimanual-spring-short")
    monkeypatch.setattr(lcm_controller, "FIRST_STATUS_TIMEOUT_S", 0.5)
    with pytest.raises(LinkLostError, match="no status on IIWA_STATUS within 0.5 s on memq://: "
                                            ".* with the same --driver \\(one driver for the "
                                            "arms \\(kuka_driver --num_robots 2\\)"):
        run_lcm_epochs(scenario, 1, tmp_path / "a", "memq://", driver="shared")
    # One arm's 7 joints on IIWA_STATUS where the shared layout of two arms has 14.
    url = "udpm://239.255.76.67:7696?ttl=0"
    lcm = DrakeLcm(url)
    commands = []
    lcm.Subscribe("IIWA_COMMAND", commands.append)
    q0 = np.asarray(scenario.arms["left"].initial_positions_rad)
    with _status_only_robot(url, q0, "IIWA_STATUS"):
        with pytest.raises(ValueError, match="a status on IIWA_STATUS of 7 joints, where the "
                                             "driver layout 'shared' has 14 .*nothing was "
                                             "commanded"):
            run_lcm_epochs(scenario, 1, tmp_path / "b", url, lcm=lcm, driver="shared")
    lcm.HandleSubscriptions(0)
    assert commands == []
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_the_gain_start_pose_and_wrist_reading_checks_refuse_before_commanding(tmp_path):
    # The task's own checks come first: a gain the check with the arm refuses.
    with pytest.raises(ValueError, match="c = 0.04 m/N is too large along z"):
        run_lcm_epochs(load_scenario("contact-short", overrides_text="task: {arms: {left: "
                                     "{coupling: {c: 0.04}}}}"), 2, tmp_path / "a", "memq://")
    url = "udpm://239.255.76.67:7685?ttl=0"
    lcm = DrakeLcm(url)
    commands = []
    lcm.Subscribe(arm_channels("left").command, commands.append)
    q0 = np.asarray(load_scenario("contact-short").arms["left"].initial_positions_rad)
    # A robot that reports a pose far from the scenario's: the run refuses, sends no command.
    with _status_only_robot(url, q0 + [0, 0, 0, 0.3, 0, 0, 0]):
        with pytest.raises(ValueError, match="left arm: measured joint 4 is 0.300 rad from the "
                                             "scenario's initial position"):
            run_lcm_epochs(load_scenario("contact-short"), 2, tmp_path / "b", url, lcm=lcm)
    # At the right pose but with no wrist sensor publishing: refused too, before any command.
    with _status_only_robot(url, q0):
        with pytest.raises(LinkLostError, match="no wrist reading on WRIST_FT_LEFT within 0.5 s "
                                                "of the first status"):
            run_lcm_epochs(load_scenario("contact-short"), 2, tmp_path / "c", url, lcm=lcm)
    lcm.HandleSubscriptions(0)
    assert commands == []
    assert not Path(tmp_path / "b").exists()
    assert not Path(tmp_path / "c").exists()
