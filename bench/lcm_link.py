"""The free-running LCM link against the in-process run: forces per epoch and the link's timing.

Run: ``python bench/lcm_link.py [--only NAME ...] [--json] [--port 7740]
[--max-missed-periods N] [--reset objects|station] [--driver per-arm|shared] [--keep DIR]``
(after ``pip install -e .``). For each case (``contact-short``, 3 epochs; ``bimanual-carry``,
7 epochs) it runs the epochs in-process
(``coupled_dmp.experiments.registry.run_experiment``: the harness with the scenario's analysis),
then against ``coupled-dmp sim-hardware`` (free-running, the default) in a subprocess on its own
UDP port on loopback, with ``run_lcm_epochs`` in this process, both sides on the channels of
``--driver`` (one driver per arm, or one shared by the carry's two arms:
``coupled_dmp.station.lcm.channels``), and prints per epoch:

- the sensor's peak force (``peak_force_N``) of both runs and their ratio (LCM / in-process;
  target: within 20 %);
- for the carry, its target figure, the true peak force along the bar
  (``true_peak_bar_force_N``; over LCM the "true" force is the wrist sensors', the only one a
  robot has), of both runs, and the carry's target verdict (``carry.evaluate``) of both;
- the link's timing from the LCM run's ``summary.json``: ``ticks``, ``skipped_ticks``,
  ``late_ticks``, ``latency_p99_ms``, ``latency_worst_ms``, ``compute_mean_ms``,
  ``compute_p99_ms``, ``compute_worst_ms``; and sim-hardware's real-time factor.

``--json`` prints one JSON document instead. ``--keep DIR`` keeps both runs' result folders
(``DIR/<name>-in-process``, ``DIR/<name>-lcm``) for ``coupled-dmp plot`` or a look at the
samples; by default they go to a temporary folder. The simulated robot keeps the wall clock's
pace, so the figures depend on the machine and on what else runs on it: say so with them.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from coupled_dmp.experiments.registry import analysis_for, run_experiment
from coupled_dmp.station.lcm.channels import DEFAULT_DRIVER, DRIVERS
from coupled_dmp.station.lcm.controller import MAX_MISSED_PERIODS, run_lcm_epochs
from coupled_dmp.station.scenario import load_scenario

#: The cases: scenario -> epochs.
CASES = {"contact-short": 3, "bimanual-carry": 7}
#: The ratio of the peak forces is within this of 1 (the target).
PEAK_RATIO_TOLERANCE = 0.2
TIMING = ("ticks", "skipped_ticks", "late_ticks", "latency_p99_ms", "latency_worst_ms",
          "compute_mean_ms", "compute_p99_ms", "compute_worst_ms")


def run_over_lcm(name: str, epochs: int, port: int, out: Path,
                 max_missed_periods: int, reset: str = "objects", driver: str = "per-arm"
                 ) -> tuple[list[dict[str, Any]], str]:
    """The LCM run's epoch records (with the analysis' figures) and
    sim-hardware's output, against a fresh sim-hardware (``--reset reset``, ``--driver
    driver``) on ``port``."""
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    scenario = load_scenario(name)
    sim = subprocess.Popen(
        [sys.executable, "-m", "coupled_dmp.experiments.cli", "sim-hardware", name,
         "--lcm-url", url, "--duration", "3600", "--reset", reset, "--driver", driver],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        records = run_lcm_epochs(scenario, epochs, out, url, scenario_name=name, quiet=True,
                                 max_missed_periods=max_missed_periods, driver=driver,
                                 analysis=analysis_for(scenario))
    finally:
        sim.terminate()
        sim_output, _ = sim.communicate(timeout=60)
    return records, sim_output


def _verdict(name: str, records: list[dict[str, Any]]) -> dict[str, Any] | None:
    analysis = analysis_for(load_scenario(name))
    if analysis is None or not hasattr(analysis, "evaluate"):
        return None
    verdicts = analysis.evaluate({"scenario_name": name, "epochs": records})
    if name not in verdicts:
        return None
    figure, description, met = verdicts[name]
    return {"figure": figure, "description": description, "met": met}


def compare(name: str, epochs: int, port: int, root: Path,
            max_missed_periods: int, reset: str = "objects", driver: str = "per-arm"
            ) -> dict[str, Any]:
    """The case ``name`` both ways (sim-hardware's ``--reset reset``, both sides' ``driver``),
    as one JSON-able document."""
    own = run_experiment(load_scenario(name), epochs, root / f"{name}-in-process", quiet=True,
                         replays="none", scenario_name=name)
    lcm, sim_output = run_over_lcm(name, epochs, port, root / f"{name}-lcm", max_missed_periods,
                                   reset, driver)
    rows = []
    for mine, remote in zip(own, lcm):
        row: dict[str, Any] = {
            "epoch": mine["epoch"],
            "peak_force_N": {"in_process": mine["peak_force_N"], "lcm": remote["peak_force_N"]},
        }
        row["peak_force_ratio"] = remote["peak_force_N"] / mine["peak_force_N"]
        row["peak_force_within_target"] = abs(row["peak_force_ratio"] - 1) <= (
            PEAK_RATIO_TOLERANCE)
        if "true_peak_bar_force_N" in mine:
            row["true_peak_bar_force_N"] = {"in_process": mine["true_peak_bar_force_N"],
                                            "lcm": remote.get("true_peak_bar_force_N")}
        row["timing"] = {key: remote[key] for key in TIMING}
        rows.append(row)
    factor = re.search(r"real-time factor ([0-9.]+)", sim_output)
    return {"scenario": name, "epochs": rows,
            "target": {"in_process": _verdict(name, own), "lcm": _verdict(name, lcm)},
            "sim_hardware_realtime_factor": float(factor.group(1)) if factor else None,
            "max_missed_periods": max_missed_periods, "reset": reset, "driver": driver}


def show(result: dict[str, Any]) -> None:
    """The case's lines, for people."""
    print(f"{result['scenario']} (sim-hardware --reset {result['reset']} --driver "
          f"{result['driver']}, real-time factor {result['sim_hardware_realtime_factor']})")
    for row in result["epochs"]:
        peaks = row["peak_force_N"]
        line = (f"  epoch {row['epoch']}: peak force {peaks['in_process']:.3f} N in-process, "
                f"{peaks['lcm']:.3f} N over LCM (ratio {row['peak_force_ratio']:.3f}, "
                f"{'within' if row['peak_force_within_target'] else 'NOT within'} 20 %)")
        if "true_peak_bar_force_N" in row:
            bar = row["true_peak_bar_force_N"]
            line += (f"; true peak bar force {bar['in_process']:.2f} N in-process, "
                     f"{bar['lcm']:.2f} N over LCM")
        timing = row["timing"]
        line += (f"; {timing['ticks']} ticks, {timing['skipped_ticks']} skipped, "
                 f"{timing['late_ticks']} late, latency p99 {timing['latency_p99_ms']:.2f} / "
                 f"worst {timing['latency_worst_ms']:.2f} ms, compute mean "
                 f"{timing['compute_mean_ms']:.2f} / p99 {timing['compute_p99_ms']:.2f} / "
                 f"worst {timing['compute_worst_ms']:.2f} ms")
        print(line, flush=True)
    for way, verdict in result["target"].items():
        if verdict is not None:
            print(f"  target ({way}): {'met' if verdict['met'] else 'not met'}, "
                  f"{verdict['description']}")


def main() -> None:
    """Runs and prints."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=sorted(CASES), default=None,
                        help="run only these cases")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.add_argument("--port", type=int, default=7740,
                        help="UDP port of the first case (the next ones count up)")
    parser.add_argument("--max-missed-periods", type=int, default=MAX_MISSED_PERIODS)
    parser.add_argument("--reset", choices=("objects", "station"), default="objects",
                        help="sim-hardware's --reset: what its reset message before each epoch "
                        "puts back (default: the free objects, as on a real robot)")
    parser.add_argument("--driver", choices=DRIVERS, default=DEFAULT_DRIVER,
                        help="both sides' channels: one driver per arm (default) or one shared "
                        "by the arms (kuka_driver --num_robots 2; one 14-joint command)")
    parser.add_argument("--keep", type=Path, default=None, metavar="DIR",
                        help="keep the result folders in DIR (which must not hold them yet)")
    arguments = parser.parse_args()
    names = arguments.only or list(CASES)
    if arguments.keep is not None:
        taken = [arguments.keep / f"{name}-{way}" for name in names
                 for way in ("in-process", "lcm") if (arguments.keep / f"{name}-{way}").exists()]
        if taken:
            parser.error(f"--keep {arguments.keep}: already holds {taken[0]}")
    results = []
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch) if arguments.keep is None else arguments.keep
        for offset, name in enumerate(names):
            result = compare(name, CASES[name], arguments.port + offset, folder,
                             arguments.max_missed_periods, arguments.reset,
                             arguments.driver)
            results.append(result)
            if not arguments.json:
                show(result)
    if arguments.json:
        print(json.dumps(results, allow_nan=False))


if __name__ == "__main__":
    main()
