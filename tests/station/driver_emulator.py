"""A stand-in for ``drake-iiwa-driver`` and a wrist sensor's driver, for the LCM tests.

Run as a script (its own process, as the real drivers are): ``python driver_emulator.py --url
URL --q-start Q1,...,Q7 --record FILE [options]``. It imports what it needs, prints ``ready``,
waits for a line ``go`` on stdin, and then, every ``PERIOD_S`` of the wall clock until it gets
SIGTERM, as the real driver does:

- handles the commands as they come (``IIWA_COMMAND_<ARM>``; it pumps LCM between its periods,
  so that it records every one): at each period the arm's measured position becomes the newest
  command (a perfect servo: the tests look at what is commanded, not at the arm); until the
  first command it stays at ``--q-start``;
- publishes ``IIWA_STATUS_<ARM>``, stamped ``utime = -1`` for the first ``--unsynced`` statuses
  (the driver's clock filter not yet synced), then with the host time ``time.time()`` in us,
  stepped forward by ``--clock-step`` s (an NTP correction) ``--clock-step-after`` s after the
  first command;
- publishes ``WRIST_FT_<ARM>`` (a zero wrench), stamped on a clock of its own
  (``time.monotonic()`` in us, far from the host time), until ``--wrench-stops-after`` s after the
  first command.

With ``--arms left,right`` it stands for one driver of both arms, as ``kuka_driver --num_robots
2`` runs them (read in its kuka_driver.cc): one command of 14 joints on ``IIWA_COMMAND``, arm i
at joints 7 i to 7 i + 6, ``--q-start`` of 14 joints. Its robots' cycles are half a period
apart: at robot i's, that arm's measured joints become its part of the newest command, and a
status of 14 joints goes out on ``IIWA_STATUS``, stamped with robot 0's clock (updated only at
robot 0's cycle), so two statuses a period with the same stamp; each arm's wrist reading goes
out once a period.

On SIGTERM it writes ``--record`` (JSON): every command received as ``[wall_s, utime, q]``
(``wall_s``: ``time.monotonic()`` when handled), the wall times of the first status, of the first
one stamped > 0 and of every reset message, the number of statuses sent, and the stamps of
those stamped > 0 in the order sent (``stamps``: the robot's clock, which runs late with the
emulator when the machine is loaded, as a late robot's does).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import time

#: The real driver's status period (s).
PERIOD_S = 0.005


def main() -> None:
    # A real driver runs on a real-time core; on a shared test machine the emulator asks for a
    # higher priority than the test workers (when allowed), so that its clock slips less.
    try:
        os.nice(-10)
    except OSError:
        pass
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", required=True)
    parser.add_argument("--arm", default="left")
    parser.add_argument("--arms", default=None,
                        help="comma-separated arms behind one driver (its --num_robots)")
    parser.add_argument("--q-start", required=True, help="comma-separated joints (rad)")
    parser.add_argument("--record", required=True)
    parser.add_argument("--unsynced", type=int, default=200)
    parser.add_argument("--clock-step", type=float, default=0.0)
    parser.add_argument("--clock-step-after", type=float, default=None)
    parser.add_argument("--wrench-stops-after", type=float, default=None)
    arguments = parser.parse_args()

    from drake import lcmt_force_torque, lcmt_iiwa_command, lcmt_iiwa_status
    from pydrake.lcm import DrakeLcm

    arms = arguments.arms.split(",") if arguments.arms else [arguments.arm]
    shared = arguments.arms is not None
    joints = 7 * len(arms)
    command_channel = "IIWA_COMMAND" if shared else f"IIWA_COMMAND_{arms[0].upper()}"
    status_channel = "IIWA_STATUS" if shared else f"IIWA_STATUS_{arms[0].upper()}"
    # The robots' cycles within a period: one per arm, evenly apart.
    cycles = len(arms) if shared else 1
    q = [float(v) for v in arguments.q_start.split(",")]
    assert len(q) == joints, f"--q-start has {len(q)} joints, the arms {joints}"
    lcm = DrakeLcm(arguments.url)
    commands: list[list] = []
    resets: list[float] = []

    def on_command(data: bytes) -> None:
        message = lcmt_iiwa_command.decode(data)
        commands.append([time.monotonic(), int(message.utime), list(message.joint_position)])

    lcm.Subscribe(command_channel, on_command)
    lcm.Subscribe("COUPLED_DMP_RESET", lambda data: resets.append(time.monotonic()))
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda signum, frame: stop.set())
    print("ready", flush=True)
    if sys.stdin.readline().strip() != "go":
        return

    status = lcmt_iiwa_status()
    status.num_joints = joints
    status.utime = -1
    wrench = lcmt_force_torque()
    sent, first_status, first_synced = 0, None, None
    stamps = []
    deadline = time.monotonic()
    cycle = 0
    while not stop.is_set():
        lcm.HandleSubscriptions(0)
        now = time.monotonic()
        since_command = now - commands[0][0] if commands else None
        robot = cycle % cycles
        if commands:
            # This robot's cycle: its joints become its part of the newest command.
            part = slice(7 * robot, 7 * robot + 7) if shared else slice(0, joints)
            q[part] = commands[-1][2][part]
        if robot == 0:
            if sent < arguments.unsynced:
                status.utime = -1
            else:
                host = time.time()
                if (arguments.clock_step_after is not None and since_command is not None
                        and since_command >= arguments.clock_step_after):
                    host += arguments.clock_step
                status.utime = int(host * 1e6)
                if first_synced is None:
                    first_synced = now
        if status.utime > 0:
            stamps.append(status.utime)
        for name in ("joint_position_measured", "joint_position_commanded", "joint_position_ipo"):
            setattr(status, name, list(q))
        for name in ("joint_velocity_estimated", "joint_torque_measured",
                     "joint_torque_commanded", "joint_torque_external"):
            setattr(status, name, [0.0] * joints)
        lcm.Publish(status_channel, status.encode())
        sent += 1
        if first_status is None:
            first_status = now
        if robot == 0 and (arguments.wrench_stops_after is None or since_command is None
                           or since_command < arguments.wrench_stops_after):
            wrench.timestamp = int(time.monotonic() * 1e6)
            for arm in arms:
                lcm.Publish(f"WRIST_FT_{arm.upper()}", wrench.encode())
        cycle += 1
        deadline += PERIOD_S / cycles
        if deadline < time.monotonic():
            deadline = time.monotonic()  # late: go on from now, as a robot's clock does
        # Until the next period, every command as it comes (DrakeLcm keeps only the newest of
        # a channel between two calls: pumping all the time, none is missed).
        while (pause := deadline - time.monotonic()) > 0.0:
            lcm.HandleSubscriptions(max(1, int(pause * 1000)))
    lcm.HandleSubscriptions(0)
    with open(arguments.record, "w") as file:
        json.dump({"commands": commands, "resets": resets, "first_status": first_status,
                   "first_synced": first_synced, "statuses": sent, "stamps": stamps}, file)


if __name__ == "__main__":
    main()
