"""Throughput of ``coupled-dmp sweep`` with 2 workers against 1 on the same points, same run.

Run: ``python bench/sweep.py [--points 6] [--epochs 1] [--scenario contact-box]`` (after
``pip install -e .``), with nothing else running on the machine. Both sweeps run the same points
(``sensor.force_noise_std_n`` from 0 N in steps of 0.1 N) through the local process pool, each
into a fresh folder; the throughput is points per wall-clock second of the whole sweep, start-up
of the worker processes included. Target: 2 workers at least 1.8x the throughput of one.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from coupled_dmp.experiments import sweep

TARGET_RATIO = 1.8


def timed_sweep(scenario: str, points: int, epochs: int, workers: int, out: Path) -> float:
    """Wall time (s) of one sweep of ``points`` noise levels with ``workers`` processes."""
    values = ",".join(f"{0.1 * index:.1f}" for index in range(points))
    axes = [sweep.parse_axis(f"sensor.force_noise_std_n={values}")]
    started = time.perf_counter()
    rows = sweep.run_sweep(scenario, axes, epochs, out, workers=workers)
    elapsed = time.perf_counter() - started
    failed = [row["folder"] for row in rows if row["status"] != "complete"]
    if failed:
        raise RuntimeError(f"points did not complete: {failed}")
    return elapsed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="contact-box", help="the swept scenario")
    parser.add_argument("--points", type=int, default=6, help="points of the sweep")
    parser.add_argument("--epochs", type=int, default=1, help="epochs per point")
    arguments = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        one = timed_sweep(arguments.scenario, arguments.points, arguments.epochs, 1,
                          Path(folder) / "one")
        two = timed_sweep(arguments.scenario, arguments.points, arguments.epochs, 2,
                          Path(folder) / "two")
    ratio = one / two
    print(f"{arguments.scenario}, {arguments.points} points x {arguments.epochs} epoch(s)")
    print(f"1 worker : {one:6.1f} s, {arguments.points / one:.3f} points/s")
    print(f"2 workers: {two:6.1f} s, {arguments.points / two:.3f} points/s")
    verdict = "met" if ratio >= TARGET_RATIO else "NOT MET"
    print(f"throughput 2 workers / 1 worker: {ratio:.2f}x (target >= {TARGET_RATIO}x: {verdict})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
