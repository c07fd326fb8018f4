"""``coupled-dmp record``: an arm's measured tool pose over LCM as a demonstration CSV, recorded
from ``coupled-dmp sim-hardware`` (in another process, over UDP multicast on loopback) while the
arm follows a scripted joint path, and fitted back; its waits and failures against a stand-in
driver publishing from a thread of the test."""

from __future__ import annotations

import math
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from coupled_dmp.controllers.demonstration import (
    fit_demonstrations,
    load_demonstration,
    prepare_demonstration,
)
from coupled_dmp.controllers.orientation import PoseDMP
from coupled_dmp.experiments.cli import main
from coupled_dmp.station.lcm.recorder import RecordingError, record_demonstration
from coupled_dmp.station.lcm.robot import STATUS_PERIOD_S, arm_channels, command_bytes
from coupled_dmp.station.scenario import load_scenario
from coupled_dmp.station.world.station import make_controller_plant, tool_model_name

SCENARIO = "free-air"
#: The scripted path of the left arm: at rest for HOLD_S, a minimum-jerk joint move by
#: JOINT_MOVE_RAD over MOVE_S, then at rest; DURATION_S of it recorded.
HOLD_S = 0.3
MOVE_S = 2.0
DURATION_S = 3.0
JOINT_MOVE_RAD = np.array([0.4, -0.25, 0.3, 0.3, 0.35, -0.35, 0.5])


def _cli(*arguments: str) -> list[str]:
    return [sys.executable, "-m", "coupled_dmp.experiments.cli", *arguments]


def _q0(arm: str = "left") -> np.ndarray:
    return np.asarray(load_scenario(SCENARIO).arms[arm].initial_positions_rad, dtype=float)


def _path(q0: np.ndarray, s: float) -> np.ndarray:
    """The left arm's scripted joints (rad) ``s`` s after the first status, from ``q0``."""
    u = min(max((s - HOLD_S) / MOVE_S, 0.0), 1.0)
    return q0 + JOINT_MOVE_RAD * (10 * u**3 - 15 * u**4 + 6 * u**5)


class _Kinematics:
    """The tool_tip's pose in world of ``arm`` (the left by default) on its controller plant,
    built here (not the recorder's)."""

    def __init__(self, arm: str = "left") -> None:
        self.plant = make_controller_plant(arm, load_scenario(SCENARIO).arms[arm])
        self.frame = self.plant.GetFrameByName("tool_tip", self.plant.GetModelInstanceByName(
            tool_model_name(arm)))
        self.context = self.plant.CreateDefaultContext()

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.plant.SetPositions(self.context, q)
        X = self.frame.CalcPoseInWorld(self.context)
        return X.translation().copy(), X.rotation().ToQuaternion().wxyz()


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation angles between unit quaternions (rows), in degrees."""
    dot = np.clip(np.abs(np.sum(a * b, axis=-1)), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(dot))


def _first_utime(path: Path) -> int:
    match = re.search(r"t \(s\) = \(utime - (\d+)\) \* 1e-6", path.read_text())
    assert match, path.read_text()[:500]
    return int(match.group(1))


def _lines(stream) -> queue.Queue:
    """The lines of ``stream`` as they come (None at its end)."""
    lines: queue.Queue = queue.Queue()

    def read() -> None:
        for line in stream:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=read, daemon=True).start()
    return lines


def _wait_for_line(lines: queue.Queue, start: str, timeout_s: float) -> list[str]:
    seen = []
    deadline = time.monotonic() + timeout_s
    while True:
        line = lines.get(timeout=max(0.01, deadline - time.monotonic()))
        assert line is not None, f"the process ended early: {''.join(seen)}"
        seen.append(line)
        if line.startswith(start):
            return seen


def test_records_the_measured_tool_pose_from_sim_hardware_and_fits_it_back(tmp_path):
    url = "udpm://239.255.76.67:7731?ttl=0"
    out = tmp_path / "demo.csv"
    lcm = DrakeLcm(url)
    left, right = arm_channels("left"), arm_channels("right")
    newest = []
    lcm.Subscribe(left.status, lambda data: newest.append(lcmt_iiwa_status.decode(data)))
    # The recorder listens first; then the robot starts.
    recorder = subprocess.Popen(_cli("record", "--lcm-url", url, "--arm", "left", "--duration",
                                     str(DURATION_S), "--out", str(out), "--status-timeout",
                                     "60"),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    recorder_err = _lines(recorder.stderr)
    sim = None
    statuses: dict[int, lcmt_iiwa_status] = {}
    try:
        _wait_for_line(recorder_err, "waiting for IIWA_STATUS_LEFT on " + url, 60.0)
        # Lock-step: the robot waits for the answer to each status, so the path it is given
        # is the same whatever the machine's load.
        sim = subprocess.Popen(_cli("sim-hardware", SCENARIO, "--lcm-url", url, "--duration",
                                    "60", "--lock-step"),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        q_left, q_right = _q0("left"), _q0("right")
        start_utime = None
        deadline = time.monotonic() + 60.0
        while recorder.poll() is None and time.monotonic() < deadline:
            lcm.HandleSubscriptions(5)
            for status in newest:
                statuses[status.utime] = status
                start_utime = status.utime if start_utime is None else start_utime
                q = _path(q_left, (status.utime - start_utime) * 1e-6)
                lcm.Publish(left.command, command_bytes(q, status.utime))
                lcm.Publish(right.command, command_bytes(q_right, status.utime))
            newest.clear()
        out_text, _ = recorder.communicate(timeout=30)
        err_text = "".join(iter(recorder_err.get, None))
    finally:
        if recorder.poll() is None:
            recorder.kill()
        if sim is not None:
            sim.terminate()
            sim.communicate(timeout=30)
    assert recorder.returncode == 0, err_text
    # sim-hardware's first status is stamped 0 (its time 0): skipped, without a word of a clock.
    assert "waiting for the robot's clock" not in err_text, err_text
    demo = load_demonstration(out)
    n = demo.t.size
    assert re.search(f"{n} samples over [0-9.]+ s", out_text), out_text
    # One sample per status for the duration (a few may be lost on a loaded machine: Drake's
    # LCM keeps the newest message only), on the 5 ms grid of the robot's clock, the last at
    # the duration.
    expected = round(DURATION_S / STATUS_PERIOD_S) + 1
    assert 0.95 * expected <= n <= expected, (n, expected)
    steps = np.diff(demo.t) / STATUS_PERIOD_S
    # (the stamps are whole microseconds of the simulated time)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-3)
    assert np.all(np.round(steps) >= 1)
    assert DURATION_S - 5 * STATUS_PERIOD_S <= demo.t[-1] <= DURATION_S + 1e-9
    missed = int(re.search(r"(\d+) status periods missed", out.read_text()).group(1))
    assert n + missed == round(demo.t[-1] / STATUS_PERIOD_S) + 1
    # Each row is the forward kinematics of the measured joints of the status of its time, to
    # the file's rounding; the quaternions' signs never flip between rows. (This process's own
    # listener keeps only the newest status between two handlings too: on a loaded machine it
    # can miss one the recorder got, as it missed the second status in a fresh-clone CI run,
    # 2026-12-25. The rows of the statuses it saw are checked, and it must have seen most.)
    first = _first_utime(out)
    kinematics = _Kinematics()
    utimes = first + np.round(demo.t * 1e6).astype(np.int64)
    seen = np.array([u in statuses for u in utimes])
    assert seen.mean() >= 0.95, seen.mean()
    measured = np.array([statuses[u].joint_position_measured for u in utimes[seen]])
    commanded = np.array([_path(q_left, (u - start_utime) * 1e-6) for u in utimes])
    poses = [kinematics(q) for q in measured]
    np.testing.assert_allclose(demo.position[seen], [p for p, _ in poses], rtol=0.0, atol=2e-9)
    np.testing.assert_allclose(_angle_deg(demo.orientation[seen],
                                          np.array([q for _, q in poses])), 0.0, atol=1e-5)
    assert np.all(np.sum(demo.orientation[1:] * demo.orientation[:-1], axis=1) > 0.0)
    canonical = np.array([q for _, q in poses])
    assert np.any(np.sum(canonical[1:] * canonical[:-1], axis=1) < 0.0), (
        "the path should cross w = 0, where Drake's canonical quaternion flips sign")
    # The arm followed the scripted path (the servo's tracking error) and the tool moved and
    # turned.
    path_poses = [kinematics(q) for q in commanded]
    tracking_m = np.linalg.norm(demo.position - [p for p, _ in path_poses], axis=1)
    tracking_deg = _angle_deg(demo.orientation, np.array([q for _, q in path_poses]))
    assert tracking_m.max() < 0.02 and tracking_deg.max() < 3.0, (tracking_m.max(),
                                                                   tracking_deg.max())
    turned = _angle_deg(demo.orientation[0], demo.orientation[-1])
    extent = np.ptp(demo.position, axis=0).max()
    assert extent > 0.1 and turned > 20.0, (extent, turned)
    # Fitted back: the DMP's motion reproduces the recording within 1 % of its extent (RMS)
    # and 0.5 degrees (everywhere).
    prepared = prepare_demonstration(demo, STATUS_PERIOD_S, smoothing_s=0.05)
    dmp = fit_demonstrations([prepared], n_kernels=40)
    assert isinstance(dmp, PoseDMP)
    dmp.reset()
    rollout = [(dmp.position.y.copy(), dmp.orientation.q)]
    dt = float(prepared.t[1] - prepared.t[0])
    for _ in range(prepared.t.size - 1):
        rollout.append(dmp.step(dt))
    rolled_p = np.array([p for p, _ in rollout])
    rolled_q = np.array([q for _, q in rollout])
    # The recording on the same grid, unsmoothed (positions linear, orientations slerped).
    reference = prepare_demonstration(demo, STATUS_PERIOD_S, smoothing_s=0.0)
    rms_m = math.sqrt(np.mean(np.sum((rolled_p - reference.position) ** 2, axis=1)))
    angle = _angle_deg(rolled_q, reference.orientation)
    print(f"recorded {n} samples; fit RMS {rms_m * 1e3:.3f} mm of extent {extent * 1e3:.1f} mm "
          f"({rms_m / extent * 100:.3f} %), orientation RMS "
          f"{math.sqrt(np.mean(angle**2)):.3f} deg, worst {angle.max():.3f} deg; tracking "
          f"worst {tracking_m.max() * 1e3:.2f} mm, {tracking_deg.max():.3f} deg")
    assert rms_m < 0.01 * extent, (rms_m, extent)
    assert angle.max() < 0.5, angle.max()


# ------------------------------------------------------------------------------------------------
# Waits and failures, against a stand-in driver in a thread of the test.


class _Driver(threading.Thread):
    """Publishes ``IIWA_STATUS_LEFT`` (or ``channel``) every 5 ms from :meth:`go` on:
    ``unsynced`` statuses stamped -1 (as drake-iiwa-driver before its clock syncs), then
    ``synced`` stamped from ``FIRST_UTIME`` on, each sent twice when ``repeat`` (the same stamp
    again 1 ms later), with joints turning slowly; then nothing. ``num_joints`` joints per
    status: the left arm's first, then zeros, or with ``pair`` a second arm's turning the other
    way (one driver for both, joints 8-14)."""

    FIRST_UTIME = 1_700_000_000_000_000  # host time in us, as the real driver's

    def __init__(self, url: str, unsynced: int = 0, synced: int = 400, repeat: bool = False,
                 num_joints: int = 7, channel: str = arm_channels("left").status,
                 pair: bool = False) -> None:
        super().__init__(daemon=True)
        self.lcm = DrakeLcm(url)
        self.unsynced, self.synced, self.repeat = unsynced, synced, repeat
        self.num_joints, self.channel, self.pair = num_joints, channel, pair
        self.started = threading.Event()
        self.finished = threading.Event()
        self.sent: dict[int, list[float]] = {}
        self.q0 = _q0()

    def go(self) -> bool:
        """Start publishing (once); False, so that it serves as ``should_stop``."""
        if not self.started.is_set():
            self.started.set()
            self.start()
        return False

    def joints(self, k: int) -> list[float]:
        turn = 0.2 * math.sin(k * STATUS_PERIOD_S) * np.ones(7)
        if self.pair:
            return list(self.q0 + turn) + list(_q0("right") - turn)
        q = self.q0 + turn
        return list(q[:self.num_joints]) + [0.0] * max(0, self.num_joints - 7)

    def run(self) -> None:
        status = lcmt_iiwa_status()
        status.num_joints = self.num_joints
        for k in range(self.unsynced + self.synced):
            synced = k >= self.unsynced
            status.utime = (self.FIRST_UTIME + (k - self.unsynced) * 5000) if synced else -1
            q = self.joints(k)
            status.joint_position_measured = q
            for name in ("joint_position_commanded", "joint_position_ipo",
                         "joint_velocity_estimated", "joint_torque_measured",
                         "joint_torque_commanded", "joint_torque_external"):
                setattr(status, name, [0.0] * self.num_joints)
            self.lcm.Publish(self.channel, status.encode())
            if synced:
                self.sent[status.utime] = q
            if self.repeat and synced:
                time.sleep(0.001)
                self.lcm.Publish(self.channel, status.encode())
                time.sleep(0.004)
            else:
                time.sleep(0.005)
        self.finished.set()


def _record(url: str, out: Path, stand_in: _Driver | None, duration_s: float = 1.0,
            arm: str = "left", **options) -> object:
    """``record_demonstration`` of ``arm``; the ``stand_in`` driver starts once the recorder
    listens (its first poll of ``should_stop``). A guard stops it after 20 s (a wait that never
    ends would otherwise hang the test)."""
    guard = time.monotonic() + 20.0

    def should_stop() -> bool:
        if stand_in is not None:
            stand_in.go()
        return time.monotonic() > guard

    return record_demonstration(load_scenario(SCENARIO), arm, url, duration_s, out,
                                scenario_name=SCENARIO, should_stop=should_stop, **options)


def test_waits_out_unsynced_stamps_and_skips_repeated_ones(tmp_path, capsys):
    url = "udpm://239.255.76.67:7732?ttl=0"
    out = tmp_path / "demo.csv"
    out.write_text("an older recording\n")
    driver = _Driver(url, unsynced=100, synced=300, repeat=True)
    summary = _record(url, out, driver, overwrite=True)
    err = capsys.readouterr().err
    # Said once; nothing of the -1 stamps recorded: t = 0 is the first synced status.
    assert err.count("IIWA_STATUS_LEFT stamped utime = -1 (<= 0): waiting for the robot's "
                     "clock to sync") == 1, err
    assert summary.waited_for_clock and summary.first_utime == _Driver.FIRST_UTIME
    assert summary.skipped_statuses > 0
    demo = load_demonstration(out)
    assert demo.t.size == summary.samples >= 0.9 * 201 and demo.t[-1] <= 1.0 + 1e-9
    assert _first_utime(out) == _Driver.FIRST_UTIME
    utimes = _Driver.FIRST_UTIME + np.round(demo.t * 1e6).astype(np.int64)
    kinematics = _Kinematics()
    expected = np.array([kinematics(np.array(driver.sent[u]))[0] for u in utimes])
    np.testing.assert_allclose(demo.position, expected, rtol=0.0, atol=2e-9)
    text = out.read_text()
    assert text.startswith(f"# coupled-dmp record: arm left, scenario {SCENARIO}, {url}, ")
    assert "joint_position_measured of IIWA_STATUS_LEFT" in text


def test_no_status_is_an_error_naming_the_channel_and_url_and_writes_nothing(tmp_path, capsys):
    url = "udpm://239.255.76.67:7733?ttl=0"
    out = tmp_path / "demo.csv"
    started = time.monotonic()
    code = main(["record", "--lcm-url", url, "--arm", "left", "--duration", "1", "--out",
                 str(out), "--status-timeout", "0.5"])
    waited = time.monotonic() - started
    err = capsys.readouterr().err
    assert code == 1
    assert 0.5 <= waited < 3.0, waited
    assert err.endswith(f"coupled-dmp record: error: no status on IIWA_STATUS_LEFT on {url} "
                        "within 0.5 s: is the robot's driver (or coupled-dmp sim-hardware) "
                        "running on that bus, with that arm? nothing written\n"), err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_lost_link_and_a_status_of_the_wrong_joint_count_write_nothing(tmp_path):
    url = "udpm://239.255.76.67:7734?ttl=0"
    out = tmp_path / "demo.csv"
    with pytest.raises(RecordingError, match="the link to the robot is lost: no new status on "
                       f"IIWA_STATUS_LEFT on {re.escape(url)} for 0.[0-9]+ s, at t = 0.[0-9]+ s"):
        _record(url, out, _Driver(url, synced=60), quiet=True)
    with pytest.raises(RecordingError, match="num_joints = 14 \\(14 measured joint positions\\), "
                       "expected 7 for one iiwa"):
        _record(url, out, _Driver(url, num_joints=14), quiet=True)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("arm, part, port", [("left", slice(0, 7), 7743),
                                             ("right", slice(7, 14), 7744)])
def test_behind_one_driver_each_arm_is_recorded_from_its_own_joints(tmp_path, arm, part, port):
    # One status of both arms on IIWA_STATUS (kuka_driver --num_robots 2), the two arms turning
    # opposite ways: each arm's poses are those of its own seven joints.
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    out = tmp_path / "demo.csv"
    driver = _Driver(url, synced=300, num_joints=14, channel="IIWA_STATUS", pair=True)
    summary = _record(url, out, driver, arm=arm, driver="shared", quiet=True)
    demo = load_demonstration(out)
    assert demo.t.size == summary.samples >= 0.9 * 201
    utimes = _Driver.FIRST_UTIME + np.round(demo.t * 1e6).astype(np.int64)
    kinematics = _Kinematics(arm)
    expected = np.array([kinematics(np.array(driver.sent[u])[part])[0] for u in utimes])
    np.testing.assert_allclose(demo.position, expected, rtol=0.0, atol=2e-9)
    assert "joint_position_measured of IIWA_STATUS on" in out.read_text()
    # One arm's 7 joints on that channel: refused, nothing written.
    with pytest.raises(RecordingError, match="num_joints = 7 \\(7 measured joint positions\\), "
                       "expected 14 for the 2 arms behind one driver \\(--driver shared\\)"):
        _record(url, tmp_path / "other.csv", _Driver(url, channel="IIWA_STATUS"), arm=arm,
                driver="shared", quiet=True)
    assert not (tmp_path / "other.csv").exists()


@pytest.mark.parametrize("number, port", [(signal.SIGINT, 7735), (signal.SIGTERM, 7737)])
def test_an_interrupt_writes_what_was_recorded(tmp_path, number, port):
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    out = tmp_path / "demo.csv"
    driver = _Driver(url, synced=2000)
    recorder = subprocess.Popen(_cli("record", "--lcm-url", url, "--arm", "left", "--duration",
                                     "30", "--out", str(out)),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = _lines(recorder.stderr)
    try:
        _wait_for_line(lines, f"waiting for IIWA_STATUS_LEFT on {url}", 60.0)
        driver.go()
        _wait_for_line(lines, "recording IIWA_STATUS_LEFT for 30 s", 10.0)
        time.sleep(0.5)
        recorder.send_signal(number)
        out_text, _ = recorder.communicate(timeout=30)
    finally:
        if recorder.poll() is None:
            recorder.kill()
    assert recorder.returncode == 0
    assert "; interrupted" in out_text
    demo = load_demonstration(out)
    assert 0.2 < demo.t[-1] < 5.0
    assert re.search(r"# interrupted at t = [0-9.]+ s of the 30 s asked", out.read_text())
    if number != signal.SIGINT:
        return
    # Interrupted before a status: nothing to write.
    with pytest.raises(RecordingError, match="interrupted after 0 statuses"):
        record_demonstration(load_scenario(SCENARIO), "left", url, 1.0, tmp_path / "none.csv",
                             should_stop=lambda: True, quiet=True)
    assert not (tmp_path / "none.csv").exists()


@pytest.mark.parametrize("arguments, message", [
    (["--arm", "middle"], "--arm 'middle' is not an arm of scenario 'free-air' (its arms: left, "
                          "right)"),
    (["--duration", "0"], "--duration must be a number > 0 (s), got 0.0"),
    (["--duration", "-2"], "--duration must be a number > 0 (s), got -2.0"),
    (["--duration", "nan"], "--duration must be a number > 0 (s), got nan"),
    (["--duration", "0.01"], "--duration must be at least 0.015 s (4 statuses), got 0.01"),
    (["--status-timeout", "0"], "--status-timeout must be a number > 0 (s), got 0.0"),
    (["--lcm-url", "tcp://robot"], "--lcm-url must start with one of"),
    (["--out", "{tmp}/missing/demo.csv"], "--out '{tmp}/missing/demo.csv': its folder "
                                          "'{tmp}/missing' does not exist"),
    (["--out", "{tmp}/demo.npz"], "--out must name a .csv file (the demonstration CSV), got "
                                  "'{tmp}/demo.npz'"),
    (["--out", "{tmp}/old.csv"], "--out '{tmp}/old.csv' already exists (pass --force to "
                                 "replace it)"),
    (["--scenario", "nowhere"], "unknown scenario 'nowhere'"),
])
def test_bad_options_exit_two_with_one_line_naming_them(tmp_path, capsys, arguments, message):
    (tmp_path / "old.csv").write_text("kept\n")
    given = {"--lcm-url": "udpm://239.255.76.67:7736?ttl=0", "--arm": "left", "--duration": "1",
             "--out": str(tmp_path / "demo.csv")}
    given.update(dict(zip(arguments[::2], arguments[1::2])))
    argv = ["record"] + [str(part).replace("{tmp}", str(tmp_path))
                         for pair in given.items() for part in pair]
    started = time.monotonic()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("coupled-dmp record: error: "), err
    assert message.replace("{tmp}", str(tmp_path)) in err, err
    assert len(err.splitlines()) == 1, err
    # Refused before listening (no status timeout waited out), nothing written.
    assert time.monotonic() - started < 5.0
    assert sorted(path.name for path in tmp_path.iterdir()) == ["old.csv"]
    assert (tmp_path / "old.csv").read_text() == "kept\n"


def test_record_is_listed_in_the_help(capsys):
    assert main(["--help"]) == 0
    assert "record" in capsys.readouterr().out
    assert main(["record", "--help"]) == 0
    assert "must match the robot's mounting" in capsys.readouterr().out
