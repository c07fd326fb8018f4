"""The LCM link run as the real driver runs it: sim-hardware free-running, the controller's
start-up, its watchdogs and its timing figures, each against a robot in another process over
UDP multicast on loopback (``coupled-dmp sim-hardware``, or ``driver_emulator.py`` standing in
for ``drake-iiwa-driver``)."""

from __future__ import annotations

import gc
import json
import math
import queue
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from coupled_dmp.station.lcm import controller as lcm_controller
from coupled_dmp.station.lcm.controller import (
    RETURN_SPEED_RAD_S,
    ControllerTimingWarning,
    ControllerTooSlowError,
    run_lcm_epochs,
)
from coupled_dmp.station.lcm.robot import STATUS_PERIOD_S, arm_channels, command_bytes
from coupled_dmp.station.scenario import load_scenario

EMULATOR = Path(__file__).with_name("driver_emulator.py")
TIMING_FIELDS = ("latency_worst_ms", "latency_p99_ms", "compute_mean_ms", "compute_p99_ms",
                 "compute_worst_ms")
#: contact-short: 3 s of motion and 0.5 s of settling at 200 Hz, ticks 0..700.
TICKS = 701


def _cli(*arguments: str) -> list[str]:
    return [sys.executable, "-m", "coupled_dmp.experiments.cli", *arguments]


def _sim(url: str, *options: str) -> subprocess.Popen:
    return subprocess.Popen(_cli("sim-hardware", "contact-short", "--lcm-url", url,
                                 "--duration", "120", *options),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _stop(process: subprocess.Popen) -> tuple[str, str]:
    if process.poll() is None:
        process.terminate()
    return process.communicate(timeout=30)


def _q0() -> np.ndarray:
    return np.asarray(load_scenario("contact-short").arms["left"].initial_positions_rad)


def test_free_running_sim_hardware_keeps_its_pace_and_uses_a_command_without_waiting():
    url = "udpm://239.255.76.67:7686?ttl=0"
    lcm = DrakeLcm(url)
    channel = arm_channels("left")
    statuses = []
    lcm.Subscribe(channel.status, lambda data: statuses.append(
        (time.monotonic(), lcmt_iiwa_status.decode(data))))
    sim = _sim(url)
    try:
        deadline = time.monotonic() + 60.0
        while not statuses and time.monotonic() < deadline and sim.poll() is None:
            lcm.HandleSubscriptions(50)
        assert statuses, f"no status from the sim process: {_stop(sim)}"

        def listen(seconds: float, command: np.ndarray | None = None) -> list:
            start = len(statuses)
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                if command is not None:
                    lcm.Publish(channel.command, command_bytes(command, 0))
                lcm.HandleSubscriptions(5)
            return statuses[start:]

        # No controller: the statuses keep coming, at about real time and never faster.
        alone = listen(1.0)
        wall = alone[-1][0] - alone[0][0]
        simulated = (alone[-1][1].utime - alone[0][1].utime) * 1e-6
        assert len(alone) >= 100, len(alone)
        assert 0.5 <= simulated / wall <= 1.05, (simulated, wall)
        # Commands stamped 0 (they answer no status), as from a controller that is late: the
        # sim uses the newest and does not wait for an answer (in lock-step it would wait
        # 0.25 s after each status).
        target = np.asarray(alone[-1][1].joint_position_measured) + [0, 0.05, 0, 0, 0, 0, 0]
        after = listen(1.0, target)
        assert len(after) >= 100, len(after)
        np.testing.assert_allclose(after[-1][1].joint_position_commanded, target, atol=1e-12)
    finally:
        out, _ = _stop(sim)
    assert "mode: free-running" in out
    assert "real-time factor" in out, out


class _Emulator:
    """``driver_emulator.py`` in its own process, started at once, publishing from :meth:`go`."""

    def __init__(self, url: str, record: Path, q_start: np.ndarray, *options: str) -> None:
        self.record = record
        self.process = subprocess.Popen(
            [sys.executable, str(EMULATOR), "--url", url, "--record", str(record),
             "--q-start=" + ",".join(f"{v:.17g}" for v in q_start), *options],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert self.process.stdout.readline().strip() == "ready", self.process.communicate()

    def go(self) -> None:
        self.process.stdin.write("go\n")
        self.process.stdin.flush()

    def finish(self) -> dict:
        if self.process.poll() is None:
            self.process.terminate()
        _, err = self.process.communicate(timeout=30)
        assert self.record.exists(), err
        return json.loads(self.record.read_text())


def _controller_waiting(arguments: list[str]) -> tuple[subprocess.Popen, queue.Queue]:
    """``coupled-dmp run`` with ``arguments``, returned once it says it waits for the robot; its
    stderr lines go on into the queue."""
    process = subprocess.Popen(_cli("run", "contact-short", *arguments),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue = queue.Queue()

    def read() -> None:
        for line in process.stderr:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline:
        line = lines.get(timeout=deadline - time.monotonic())
        assert line is not None, f"the controller ended early: {process.communicate()}"
        if line.startswith("waiting for the robot: IIWA_STATUS_LEFT"):
            return process, lines
    raise AssertionError("the controller never said it waits for the robot")


def _stderr(lines: queue.Queue) -> str:
    text = []
    while (line := lines.get(timeout=30)) is not None:
        text.append(line)
    return "".join(text)


def _record_commands(monkeypatch, emulator: _Emulator, on_epoch=None
                     ) -> tuple[list, list[int]]:
    """Every command the controller (run in this process) sends, as ``(time.monotonic(), utime,
    q)`` when it is made (the driver keeps only the newest of each of its periods), and how many
    were sent when each epoch began and ended; ``emulator`` starts when the controller begins to
    wait for it, so that the controller sees its first statuses. ``on_epoch()`` is called as
    each epoch begins."""
    sent, epoch_commands = [], []

    def recorded(q: np.ndarray, utime: int) -> bytes:
        sent.append((time.monotonic(), int(utime), np.array(q, dtype=float)))
        return command_bytes(q, utime)

    remote = lcm_controller._RemoteLoop
    connect, run_epoch = remote.connect, remote.run_epoch

    def connect_to_the_starting_driver(self) -> None:
        emulator.go()
        connect(self)

    def run_epoch_noting_its_commands(self, epoch: int) -> None:
        epoch_commands.append(len(sent))
        if on_epoch is not None:
            on_epoch()
        run_epoch(self, epoch)
        epoch_commands.append(len(sent))

    monkeypatch.setattr(lcm_controller, "command_bytes", recorded)
    monkeypatch.setattr(remote, "connect", connect_to_the_starting_driver)
    monkeypatch.setattr(remote, "run_epoch", run_epoch_noting_its_commands)
    return sent, epoch_commands


@pytest.mark.filterwarnings("ignore::coupled_dmp.station.lcm.controller.ControllerTimingWarning")
def test_start_up_waits_out_the_drivers_clock_and_moves_by_the_wall_clock(tmp_path,
                                                                         monkeypatch):
    url = "udpm://239.255.76.67:7687?ttl=0"
    q_start = _q0() + np.array([0.05, -0.05, 0.05, -0.05, 0.05, -0.05, 0.05])
    # The driver stamps -1 for its first 200 statuses, then host time; its clock steps 1 s
    # forward 0.3 s into the first move (as an NTP correction would).
    emulator = _Emulator(url, tmp_path / "record.json", q_start, "--unsynced", "200",
                         "--clock-step", "1.0", "--clock-step-after", "0.3")
    # The controller runs here, every command it sends recorded.
    # The garbage collector's pass at rest (collect_at_rest): when it runs, and what it froze.
    collect_at_rest, collections, frozen_in_epoch = lcm_controller.collect_at_rest, [], []

    def collect_at_rest_noted() -> None:
        collect_at_rest()
        collections.append((time.monotonic(), gc.get_freeze_count()))

    monkeypatch.setattr(lcm_controller, "collect_at_rest", collect_at_rest_noted)
    sent, epoch_commands = _record_commands(
        monkeypatch, emulator, lambda: frozen_in_epoch.append(gc.get_freeze_count()))
    out = tmp_path / "run"
    try:
        (epoch,) = run_lcm_epochs(load_scenario("contact-short"), 1, out, url, quiet=True,
                                  max_missed_periods=1000)
    finally:
        record = emulator.finish()
    # Nothing commanded before the driver's clock synced, nor within 0.25 s of its first status.
    assert sent[0][0] > record["first_synced"]
    assert sent[0][0] - record["first_status"] > 0.25
    assert all(utime > 1e15 for _, utime, _ in sent), "a command answered a -1 stamp"
    # The epoch's commands, one per answered tick, answer statuses in the order of their
    # stamps, over 3.5 s of the robot's clock: the last one answers the driver's first status
    # stamped 3.5 s or more after the first answered one (its first tick may come one status
    # late), as the statuses came. A loaded machine makes the emulator late, and a late status
    # is stamped late (34.5 ms past 3.5 s once), so the stamps' span alone does not say it.
    first, after = epoch_commands
    assert epoch["ticks"] == TICKS and after - first == TICKS - epoch["skipped_ticks"]
    stamps = [utime for _, utime, _ in sent[first:after]]
    assert np.all(np.diff(stamps) > 0)
    index = {stamp: i for i, stamp in enumerate(record["stamps"])}
    assert all(stamp in index for stamp in stamps), "a command answered no status sent"
    period_us, span_us = STATUS_PERIOD_S * 1e6, (TICKS - 1) * STATUS_PERIOD_S * 1e6
    assert stamps[-1] - stamps[0] >= span_us - 1.5 * period_us
    before_last = record["stamps"][index[stamps[-1]] - 1]
    assert before_last - stamps[0] < span_us - 0.5 * period_us
    # Every move (the first from 0.05 rad off, the return after the epoch, the holds): each
    # command within the joint-speed bound over one status period of the one before (0.1 % for
    # round-off), whatever the stamps did.
    for move in (sent[:first], sent[after:]):
        q = np.array([command for _, _, command in move])
        steps = np.abs(np.diff(q, axis=0)).max(axis=1) / STATUS_PERIOD_S
        assert steps.max() <= 1.001 * RETURN_SPEED_RAD_S, steps.max()
    np.testing.assert_array_equal(sent[0][2], q_start)
    # The first move ends at the scenario's start; the run ends there too.
    np.testing.assert_allclose(sent[first - 1][2], _q0(), atol=1e-12)
    np.testing.assert_allclose(sent[-1][2], _q0(), atol=1e-12)
    # The process's garbage was collected once, with the arm at rest: after the first move's
    # last command (the first at the scenario's start) and before the epoch's first command;
    # the epoch's ticks ran with the rest frozen out of the collector's passes (a full pass
    # over it took 60-80 ms, bench/gc_pause.py).
    ((collected_s, frozen),) = collections
    move_end = next(i for i, (_, _, q) in enumerate(sent) if np.array_equal(q, sent[first - 1][2]))
    assert sent[move_end][0] < collected_s < sent[first][0]
    # (Frozen objects that die leave the frozen set: it may shrink a little by then.)
    (frozen_at_ticks,) = frozen_in_epoch
    assert frozen > 10_000 and frozen_at_ticks > 0.99 * frozen


@pytest.mark.filterwarnings("ignore::coupled_dmp.station.lcm.controller.ControllerTimingWarning")
def test_a_pair_behind_one_driver_that_reports_each_robots_cycle_runs_by_the_wall_clock(
        tmp_path, monkeypatch):
    # One driver for both arms as kuka_driver --num_robots 2 runs them: a 14-joint status after
    # each robot's cycle, half a period apart, the second with robot 0's stamp again (two
    # statuses a period); -1 stamps first. The spring task, 1 s of motion.
    url = "udpm://239.255.76.67:7698?ttl=0"
    scenario = load_scenario("bimanual-spring-short", overrides_text=(
        "task: {settle_time_s: 0.1, arms: {left: {motion: {duration_s: 1.0}}, "
        "right: {motion: {duration_s: 1.0}}}}"))
    q0 = np.concatenate([scenario.arms[arm].initial_positions_rad for arm in ("left", "right")])
    # The two arms start off their (equal) initial joints by different amounts.
    q_start = q0 + np.repeat([0.05, -0.04], 7)
    emulator = _Emulator(url, tmp_path / "record.json", q_start, "--unsynced", "200",
                         "--arms", "left,right")
    sent, epoch_commands = _record_commands(monkeypatch, emulator)
    out = tmp_path / "run"
    try:
        (epoch,) = run_lcm_epochs(scenario, 1, out, url, quiet=True, max_missed_periods=1000,
                                  driver="shared")
    finally:
        record = emulator.finish()
    stamps = np.array(record["stamps"])
    assert 0.4 < np.mean(np.diff(stamps) == 0) < 0.6, "not two statuses a stamp"
    assert all(q.shape == (14,) for _, _, q in sent)
    assert sent[0][0] > record["first_synced"] and all(utime > 1e15 for _, utime, _ in sent)
    # The first command holds each arm where its own part of the status put it.
    np.testing.assert_array_equal(sent[0][2], q_start)
    # Every tick of the epoch ran, on the stamps: one command per answered tick (a status
    # repeating a stamp is not a tick), each answering a stamp the driver sent, none twice.
    # (Ticks the 200 Hz two-arm controller fell behind in beside the driver's process are
    # skipped, not answered: 12 of 221 in one run here.)
    first, after = epoch_commands
    assert epoch["ticks"] == 221
    epoch_stamps = [utime for _, utime, _ in sent[first:after]]
    assert after - first == 221 - epoch["skipped_ticks"]
    assert np.all(np.diff(epoch_stamps) > 0) and set(epoch_stamps) <= set(record["stamps"])
    # The first move (0.05 and 0.04 rad on every joint back to the start, 1 s at the least) answers
    # about two statuses a period but is timed by the wall clock: it takes its second, less
    # the moves' lead of two periods (and the millisecond at most between the move's clock
    # starting and its first command being sent), where counting statuses would take half of
    # it; and no command steps more than a period at the bound.
    arrived = next(i for i, (_, _, q) in enumerate(sent) if np.allclose(q, q0, atol=1e-12))
    assert sent[arrived][0] - sent[0][0] >= (
        lcm_controller.RETURN_MIN_S - 2 * STATUS_PERIOD_S - 1e-3)
    moves = np.array([q for _, _, q in sent[:first]])
    steps = np.abs(np.diff(moves, axis=0)).max(axis=1) / STATUS_PERIOD_S
    assert steps.max() <= 1.001 * RETURN_SPEED_RAD_S, steps.max()
    assert arrived > 1.6 * lcm_controller.RETURN_MIN_S / STATUS_PERIOD_S, arrived
    # Each arm took its own part of the commands: the pads' motions rise 12 and 4 cm, the
    # spring pulling them towards one height (9.5 and 6.5 cm measured).
    with np.load(out / "epoch_001.npz") as arrays:
        rises = {arm: arrays[f"{arm}.measured_position_m"][-1, 2]
                 - arrays[f"{arm}.measured_position_m"][0, 2] for arm in ("left", "right")}
    assert rises["left"] > rises["right"] + 0.02 and rises["right"] > 0.04, rises


def test_a_wrist_reading_on_its_own_clock_that_stops_holds_the_arm_and_stops(tmp_path):
    url = "udpm://239.255.76.67:7688?ttl=0"
    emulator = _Emulator(url, tmp_path / "record.json", _q0(), "--unsynced", "0",
                         "--wrench-stops-after", "0.3")
    out = tmp_path / "run"
    try:
        controller, lines = _controller_waiting(["--lcm-url", url, "--epochs", "2", "--out",
                                                 str(out)])
        emulator.go()
        controller.wait(timeout=120)
        err = _stderr(lines)
    finally:
        if controller.poll() is None:
            controller.kill()
        record = emulator.finish()
    assert controller.returncode == 1, err
    assert re.search("no wrist reading on WRIST_FT_LEFT for [0-9.]+ s", err), err
    assert "the arms hold their position" in err
    # The readings stopped during the first move: nothing saved; the last half second of
    # commands holds one position.
    assert not (out / "summary.json").exists()
    held = [command[2] for command in record["commands"]
            if command[0] > record["commands"][-1][0] - 0.4]
    assert len(held) > 40 and all(q == held[0] for q in held)


def test_a_wrist_reading_that_stops_holds_the_arm_stops_and_keeps_the_saved_epochs(tmp_path):
    url = "udpm://239.255.76.67:7689?ttl=0"
    out = tmp_path / "run"
    # The readings (on the robot's clock) stop 6 s of simulated time after the first command:
    # after epoch 1 (1.5 s of return and hold, 3.5 s of epoch), in epoch 2's return move.
    sim = _sim(url, "--wrench-stops-after", "6")
    try:
        controller = subprocess.run(
            _cli("run", "contact-short", "--lcm-url", url, "--epochs", "3", "--out", str(out),
                 "--quiet", "--max-missed-periods", "1000"),
            capture_output=True, text=True, timeout=180)
    finally:
        _stop(sim)
    assert controller.returncode == 1, controller.stderr
    assert re.search("no wrist reading on WRIST_FT_LEFT for [0-9.]+ s", controller.stderr), (
        controller.stderr)
    summary = json.loads((out / "summary.json").read_text())
    assert [record["epoch"] for record in summary["epochs"]] == [1]
    with np.load(out / "epoch_001.npz") as arrays:
        assert arrays["time_s"].size == summary["epochs"][0]["samples"] > 600
        assert np.all(np.isfinite(arrays["left.joint_command_rad"]))


def test_timing_figures_in_the_summary_and_a_controller_too_slow_stops(tmp_path, monkeypatch):
    url = "udpm://239.255.76.67:7692?ttl=0"
    lcm = DrakeLcm(url)
    commands = []
    lcm.Subscribe(arm_channels("left").command,
                  lambda data: commands.append(lcmt_iiwa_command.decode(data).joint_position))
    # Epoch 2's ticks each take 0.1 s more (20 periods): the run stops at the third one.
    remote = lcm_controller._RemoteLoop
    advance, start = remote._advance, remote.start_epoch

    def slow_advance(self, tick: int) -> None:
        advance(self, tick)
        if self.slow:
            time.sleep(0.1)

    def start_epoch(self, epoch: int, seed: int) -> None:
        start(self, epoch, seed)
        self.slow = epoch == 2

    monkeypatch.setattr(remote, "_advance", slow_advance)
    monkeypatch.setattr(remote, "start_epoch", start_epoch)
    out = tmp_path / "run"
    sim = _sim(url)
    try:
        with pytest.warns(ControllerTimingWarning, match="epoch 2: a controller tick took"):
            with pytest.raises(ControllerTooSlowError, match=(
                    "epoch 2: the controller missed .* periods of 5 ms in a row .* "
                    "max_missed_periods \\(--max-missed-periods\\) = 50")):
                run_lcm_epochs(load_scenario("contact-short"), 3, out, url, quiet=True,
                               lcm=lcm, max_missed_periods=50)
    finally:
        _stop(sim)
    lcm.HandleSubscriptions(0)
    # The arm held where it was for the last half second (100 statuses).
    assert len(commands) > 100 and all(q == commands[-1] for q in commands[-90:])
    # Epoch 1 is saved, with its timing (not judged: the machine is shared).
    summary = json.loads((out / "summary.json").read_text())
    (epoch,) = summary["epochs"]
    assert epoch["ticks"] == TICKS
    assert 0 <= epoch["skipped_ticks"] < TICKS and 0 <= epoch["late_ticks"] <= TICKS
    assert all(math.isfinite(epoch[key]) and epoch[key] >= 0.0 for key in TIMING_FIELDS)
    assert epoch["compute_mean_ms"] > 0.0
    assert epoch["compute_worst_ms"] >= epoch["compute_p99_ms"] >= 0.0
    assert epoch["latency_worst_ms"] >= epoch["latency_p99_ms"]
    # A tick's latency (status arrival -> command out) includes its computation.
    assert epoch["latency_worst_ms"] >= epoch["compute_worst_ms"]
    with np.load(out / "epoch_001.npz") as arrays:
        assert arrays["time_s"].size == epoch["samples"]


@pytest.mark.parametrize("value", [0, -3, 2.5, True])
def test_max_missed_periods_must_be_an_integer_of_at_least_one(tmp_path, value):
    with pytest.raises(ValueError, match=f"max_missed_periods must be an integer >= 1, got "
                                         f"{value!r}"):
        run_lcm_epochs(load_scenario("contact-short"), 1, tmp_path / "out", "memq://",
                       max_missed_periods=value)
    assert not (tmp_path / "out").exists()


@pytest.mark.filterwarnings("ignore::coupled_dmp.station.lcm.controller.ControllerTimingWarning")
def test_a_slower_controller_ramps_each_command_over_its_period(tmp_path, monkeypatch):
    # At 100 Hz against the driver's 200 Hz, each tick's command is spread over its two status
    # periods, as the in-process command filter spreads it: half the step answering the tick's
    # status, the rest the next status. Else the robot would take the whole step in one cycle
    # and hold it in the next.
    url = "udpm://239.255.76.67:7689?ttl=0"
    scenario = load_scenario(
        "contact-short",
        overrides_text="{controller_rate_hz: 100, task: {arms: {left: {coupling: {c: 0.003}}}}}")
    assert lcm_controller.ramp_steps(0.01) == 2 and lcm_controller.ramp_steps(0.005) == 1
    assert lcm_controller.ramp_steps(1.0 / 30.0) == 1
    emulator = _Emulator(url, tmp_path / "record.json", _q0(), "--unsynced", "0")
    sent, epoch_commands = _record_commands(monkeypatch, emulator)
    try:
        (epoch,) = run_lcm_epochs(scenario, 1, tmp_path / "run", url, quiet=True,
                                  max_missed_periods=1000)
    finally:
        record = emulator.finish()
    first, after = epoch_commands
    # Each command's tick, by the controller's own rule (the last tick due by its stamp, to
    # within half a status period; tick 0 answers the epoch's first status). A ramp's second step
    # answers a later status of its tick than the tick's own command before it. (Counting
    # statuses instead fails when a tick answers the status after its own on a loaded machine.)
    stamps = np.array([utime for _, utime, _ in sent[first:after]], dtype=np.int64)
    assert set(stamps.tolist()) <= set(record["stamps"]), "a command answered no status sent"
    commands = [q for _, _, q in sent[first:after]]
    period_us, half_us = 1e6 / scenario.controller_rate_hz, STATUS_PERIOD_S * 1e6 / 2
    ticks = np.floor((stamps - stamps[0] + half_us) / period_us)
    ramps = [i for i in range(1, len(stamps))
             if ticks[i] == ticks[i - 1] and stamps[i] > stamps[i - 1]]
    answered = epoch["ticks"] - epoch["skipped_ticks"]
    # Most ticks' ramps answered a status after the tick's: one whose tick computed for more
    # than a status period goes out just before the next tick instead, stamped as its tick
    # (measured: 308 of 351 answered a later status beside the other test worker). Without the
    # ramp no command would.
    assert len(ramps) >= 0.5 * answered, (len(ramps), answered)
    # Each ramp's second step repeats its first: q(tick) - q(before) = q(ramp) - q(tick).
    for i in (i for i in ramps if i >= 2):
        step = commands[i - 1] - commands[i - 2]
        np.testing.assert_allclose(commands[i] - commands[i - 1], step, rtol=0, atol=1e-12)
    # The arm moves: the steps are not all zero.
    assert np.abs(np.diff(np.array(commands), axis=0)).max() > 1e-5
