"""Keeping Python's garbage collector out of a real-time loop's periods (the LCM controller's
ticks, the simulated robot's status periods)."""

from __future__ import annotations

import gc


def collect_at_rest() -> None:
    """Collect the process's garbage now, at a moment when a pause costs nothing (the arms at
    rest), and freeze what is left out of the garbage collector's later passes (``gc.freeze``),
    so that a full collection during the periods that follow scans only what they made.

    A full pass over an LCM process's objects (Drake's bindings, the plans, the imported
    modules: about 130 thousand) took 60-80 ms on the 2-core machine (``python
    bench/gc_pause.py``), 8 periods of the carry's 100 Hz and 14 of ``contact-short``'s 200 Hz;
    frozen, a full pass scans only what was made since: about 1 ms. The collector starts a full
    pass by itself once enough new objects outlive its younger passes. The controller's ticks
    leave few: over seven epochs of ``bimanual-carry`` without this call, no full pass fell in
    the ticks (docs/performance.md). So this bounds the pause should one come (a longer run, an
    analysis that keeps what it reads), at the cost of one pass at each epoch's start; the
    frozen set is renewed there and does not grow with the run."""
    gc.unfreeze()
    gc.collect()
    gc.freeze()
