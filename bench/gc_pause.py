"""How long a full pass of Python's garbage collector stalls an LCM controller process.

Run: ``python bench/gc_pause.py [--scenario bimanual-carry] [--repeats 5]`` (after
``pip install -e .``). It imports what ``coupled-dmp run --lcm-url`` imports, builds the
scenario's controllers and loop as the LCM controller does (``build_diagram``), and times, in
milliseconds (the median and the largest of ``--repeats`` passes):

- a full collection (``gc.collect()``) over every object the process holds, the pause the
  collector makes by itself every so many allocations;
- the same pass after ``coupled_dmp.station.lcm.controller.collect_at_rest`` (collect, then
  ``gc.freeze()``), with as many new container objects as an epoch's ticks leave alive
  (``--new-objects``), the pass an epoch's ticks can meet since the controller calls it at every
  epoch's start.

It prints the number of objects the collector tracks and both timings, against the controller
period of the scenario. Run it with nothing else on the cores.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time

from coupled_dmp.experiments import cli  # noqa: F401  (what the command line imports)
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="bimanual-carry", help="scenario whose loop is built")
    parser.add_argument("--repeats", type=int, default=5, help="passes timed each way")
    parser.add_argument("--new-objects", type=int, default=20000,
                        help="container objects made after the freeze")
    arguments = parser.parse_args(argv)
    if arguments.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {arguments.repeats}")
    if arguments.new_objects < 0:
        parser.error(f"--new-objects must be >= 0, got {arguments.new_objects}")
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
    del diagram, parts
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
