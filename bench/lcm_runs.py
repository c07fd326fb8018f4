"""Two-process runs over LCM against the in-process run: the peak force per epoch of each.

Run: ``python bench/lcm_runs.py [--scenario contact-short] [--runs 3] [--epochs 3]
[--port 7700]`` (after ``pip install -e .``). Each run starts a fresh ``coupled-dmp sim-hardware
--lock-step`` process on its own UDP port (``--port``, ``--port`` + 1, ...) on loopback and runs
``run_lcm_epochs`` against it in this process; then the in-process harness runs the same epochs.
Prints the sensor's peak force per epoch of every run and its ratio to the in-process run's. In
lock-step the sim waits for each answer, so the runs do not depend on the processes' timing;
``bench/lcm_link.py`` measures the free-running link, as a robot runs it.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from coupled_dmp.station.lcm.controller import run_lcm_epochs
from coupled_dmp.station.runs.harness import run_epochs
from coupled_dmp.station.scenario import load_scenario


def lcm_peaks(scenario_name: str, epochs: int, port: int, out: Path) -> list[float]:
    """The peak force (N) per epoch of one run against a fresh lock-step sim-hardware on
    ``port``."""
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    sim = subprocess.Popen(
        [sys.executable, "-m", "coupled_dmp.experiments.cli", "sim-hardware", scenario_name,
         "--lcm-url", url, "--duration", "600", "--lock-step"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        records = run_lcm_epochs(load_scenario(scenario_name), epochs, out, url,
                                 scenario_name=scenario_name, quiet=True)
    finally:
        sim.terminate()
        sim.wait(timeout=30)
    return [float(record["peak_force_N"]) for record in records]


def main() -> None:
    """Runs and prints."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="contact-short")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--port", type=int, default=7700)
    arguments = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        own = [float(record["peak_force_N"]) for record in run_epochs(
            load_scenario(arguments.scenario), arguments.epochs, root / "in_process",
            quiet=True, replays="none")]
        print("in-process peak force (N):", " ".join(f"{value:.3f}" for value in own))
        for run in range(arguments.runs):
            peaks = lcm_peaks(arguments.scenario, arguments.epochs, arguments.port + run,
                              root / f"lcm_{run + 1}")
            ratios = " ".join(f"{value / reference:.3f}" for value, reference in zip(peaks, own))
            print(f"LCM run {run + 1} peak force (N):",
                  " ".join(f"{value:.3f}" for value in peaks), f"(/ in-process: {ratios})",
                  flush=True)


if __name__ == "__main__":
    main()
