"""How long a full pass of Python's garbage collector stalls an LCM controller process.

Run: ``python bench/gc_pause.py [--scenario bimanual-carry] [--repeats 5]
[--over-lcm EPOCHS [--without-pass] [--port 7830]]`` (after ``pip install -e .``). It imports
what ``coupled-dmp run --lcm-url`` imports, builds the scenario's controllers and loop as the LCM
controller does (``build_diagram``), and times, in milliseconds (the median and the largest of
``--repeats`` passes):

- a full collection (``gc.collect()``) over every object the process holds, the pause the
  collector makes by itself every so many allocations;
- the same pass after ``coupled_dmp.station.lcm.pauses.collect_at_rest`` (collect, then
  ``gc.freeze()``) with ``--new-objects`` container objects made since (20000 by default), the
  pass an epoch's ticks can meet since the controller calls it at every epoch's start.

It prints the number of objects the collector tracks and both timings, against the controller
period of the scenario. With ``--over-lcm EPOCHS`` it then runs that many epochs of the
scenario over LCM against ``coupled-dmp sim-hardware`` in a subprocess on ``--port``, and counts
the collector's passes of each generation inside each epoch's ticks (``gc.callbacks``) with the
longest full pass; ``--without-pass`` turns the controller's pass at rest off for that run, to
see what the ticks meet without it. Run it with nothing else on the cores.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from coupled_dmp.experiments import cli  # noqa: F401  (what the command line imports)
from coupled_dmp.station.lcm import controller as lcm_controller
from coupled_dmp.station.lcm.pauses import collect_at_rest
from coupled_dmp.station.loop.control_loop import build_diagram
from coupled_dmp.station.scenario import load_scenario


def _full_pass_ms(repeats: int) -> list[float]:
    """Wall times (ms) of ``repeats`` full collections."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        gc.collect()
        times.append((time.perf_counter() - started) * 1e3)
    return times


def passes_in_ticks(scenario_name: str, epochs: int, port: int, without_pass: bool
                    ) -> list[tuple[int, list[int], float]]:
    """Per LCM epoch: (epoch, passes of generations 0, 1 and 2 inside its ticks, the longest
    full pass in ms), against a fresh sim-hardware on ``port``."""
    passes: list[tuple[int, float]] = []
    started: list[float] = []
    in_ticks = [False]

    def noted(phase: str, info: dict) -> None:
        if phase == "start":
            started[:] = [time.perf_counter()]
        elif in_ticks[0] and started:
            passes.append((info["generation"], (time.perf_counter() - started[0]) * 1e3))

    remote = lcm_controller._RemoteLoop
    run_epoch, pass_at_rest = remote.run_epoch, lcm_controller.collect_at_rest
    rows = []

    def counted(self, epoch: int) -> None:
        passes.clear()
        in_ticks[0] = True
        try:
            run_epoch(self, epoch)
        finally:
            in_ticks[0] = False
            full = [ms for generation, ms in passes if generation == 2]
            rows.append((epoch, [sum(1 for g, _ in passes if g == generation)
                                 for generation in (0, 1, 2)], max(full, default=0.0)))

    url = f"udpm://239.255.76.67:{port}?ttl=0"
    sim = subprocess.Popen(
        [sys.executable, "-m", "coupled_dmp.experiments.cli", "sim-hardware", scenario_name,
         "--lcm-url", url, "--duration", "3600"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    gc.callbacks.append(noted)
    remote.run_epoch = counted
    if without_pass:
        lcm_controller.collect_at_rest = lambda: None
    try:
        out = Path(tempfile.mkdtemp()) / "run"
        lcm_controller.run_lcm_epochs(load_scenario(scenario_name), epochs, out, url,
                                      scenario_name=scenario_name, quiet=True)
    finally:
        remote.run_epoch, lcm_controller.collect_at_rest = run_epoch, pass_at_rest
        gc.callbacks.remove(noted)
        sim.terminate()
        sim.wait(timeout=60)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="bimanual-carry", help="scenario whose loop is built")
    parser.add_argument("--repeats", type=int, default=5, help="passes timed each way")
    parser.add_argument("--new-objects", type=int, default=20000,
                        help="container objects made after the freeze")
    parser.add_argument("--over-lcm", type=int, default=0, metavar="EPOCHS",
                        help="then count the passes in the ticks of this many LCM epochs")
    parser.add_argument("--without-pass", action="store_true",
                        help="with --over-lcm: the controller's pass at rest turned off")
    parser.add_argument("--port", type=int, default=7830, help="UDP port of the LCM run")
    arguments = parser.parse_args(argv)
    if arguments.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {arguments.repeats}")
    if arguments.new_objects < 0:
        parser.error(f"--new-objects must be >= 0, got {arguments.new_objects}")
    if arguments.over_lcm < 0:
        parser.error(f"--over-lcm must be >= 0, got {arguments.over_lcm}")
    scenario = load_scenario(arguments.scenario)
    diagram, parts = build_diagram(scenario, label=arguments.scenario)
    period_ms = 1e3 / float(scenario.controller_rate_hz)
    tracked = len(gc.get_objects())
    before = _full_pass_ms(arguments.repeats)
    collect_at_rest()
    frozen = gc.get_freeze_count()
    kept = [[index] for index in range(arguments.new_objects)]
    after = _full_pass_ms(arguments.repeats)
    gc.unfreeze()
    print(f"{arguments.scenario}: controller period {period_ms:g} ms; {tracked} objects tracked")
    print(f"full collection: median {statistics.median(before):.2f} ms, largest "
          f"{max(before):.2f} ms ({max(before) / period_ms:.1f} periods)")
    print(f"after collect_at_rest ({frozen} frozen, {len(kept)} new): median "
          f"{statistics.median(after):.2f} ms, largest {max(after):.2f} ms "
          f"({max(after) / period_ms:.2f} periods)")
    del diagram, parts, kept
    if arguments.over_lcm:
        rows = passes_in_ticks(arguments.scenario, arguments.over_lcm, arguments.port,
                               arguments.without_pass)
        print(f"over LCM, the pass at rest {'off' if arguments.without_pass else 'on'}: "
              "collector passes inside each epoch's ticks (generations 0 / 1 / 2)")
        for epoch, counts, longest in rows:
            print(f"  epoch {epoch}: {counts[0]} / {counts[1]} / {counts[2]}, longest full pass "
                  f"{longest:.2f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
