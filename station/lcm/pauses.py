"""Keeping Python's garbage collector out of a real-time loop's periods (the LCM controller's
ticks, the simulated robot's status periods)."""

from __future__ import annotations

import gc


def collect_at_rest() -> None:
    """Collect the process's garbage now, at a moment when a pause costs nothing (the arms at
    rest), and freeze what is left out of the garbage collector's later passes (``gc.freeze``),
    so that a full collection during the periods that follow scans only what they made.

    A full pass over an LCM process's objects (Drake's bindings, the plans, the imported
    modules: about 130 thousand) took 68-80 ms on the 2-core machine (``python
    bench/gc_pause.py``), 8 periods of the carry's 100 Hz and 14 of ``contact-short``'s 200 Hz;
    the collector starts one by itself every so many allocations, and every period allocates.
    Frozen, a full pass scans only what was made since: about 1 ms. Called at every epoch's
    start, so each epoch's garbage is collected at the next rest and the frozen set does not
    grow with the run."""
    gc.unfreeze()
    gc.collect()
    gc.freeze()
