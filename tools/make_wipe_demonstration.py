"""Generate the wiping demonstration of issue 26: a circle drawn by hand, three periods.

Run: ``python tools/make_wipe_demonstration.py`` (writes
``station/scenario/demonstrations/wipe_circle.csv``; ``--out PATH`` elsewhere). Seeded: the
same file every time. The right arm's circle of ``wipe-bimanual``, drawn by another hand, is
``python tools/make_wipe_demonstration.py --seed 27 --radius-m 0.055 --out
station/scenario/demonstrations/wipe_circle_right.csv``.

The samples (100 Hz, 6 s, header t,x,y,z; m, in the frame of the circle's centre, z up): a
circle of 0.065 m radius (0.13 m across) at 0.5 Hz, counter-clockwise seen from above, starting
at +x, with a hand's variation: the radius drifting by up to ~2 mm, the speed along it by up to
~4 %, a height wobble of up to ~1 mm and 0.1 mm of white noise on every axis. The scenario
uses it relative to its first sample (put at the pad's start, 1 cm above the board).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from coupled_dmp.controllers.demonstration import write_demonstration_csv

RADIUS_M = 0.065
FREQUENCY_HZ = 0.5
PERIODS = 3
RATE_HZ = 100.0
SEED = 26
DEFAULT_OUT = (Path(__file__).resolve().parents[1] / "station" / "scenario" / "demonstrations"
               / "wipe_circle.csv")


def wipe_circle(seed: int = SEED, radius_m: float = RADIUS_M) -> tuple[np.ndarray, np.ndarray]:
    """Times (s), shape (n,), and positions (m), shape (n, 3), of the hand-drawn circle of
    mean radius ``radius_m`` (m)."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(PERIODS / FREQUENCY_HZ * RATE_HZ) + 1) / RATE_HZ
    omega = 2.0 * math.pi * FREQUENCY_HZ
    slow = rng.uniform(0.15, 0.35, size=3)  # Hz: the hand's slow variations
    offsets = rng.uniform(0.0, 2.0 * math.pi, size=3)
    angle = omega * t + 0.04 * np.sin(2.0 * math.pi * slow[0] * t + offsets[0])
    angle -= angle[0]
    radius = radius_m + 0.002 * np.sin(2.0 * math.pi * slow[1] * t + offsets[1])
    height = 0.001 * np.sin(2.0 * math.pi * slow[2] * t + offsets[2]) * np.cos(angle)
    position = np.column_stack([radius * np.cos(angle), radius * np.sin(angle), height])
    position += 1e-4 * rng.standard_normal(position.shape)
    return t, position


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--seed", type=int, default=SEED, help="the hand's variation")
    parser.add_argument("--radius-m", type=float, default=RADIUS_M, help="mean radius (m)")
    args = parser.parse_args()
    if not args.radius_m > 0.0:
        parser.error(f"--radius-m must be > 0 (m), got {args.radius_m}")
    t, position = wipe_circle(args.seed, args.radius_m)
    path = write_demonstration_csv(
        args.out, t, position,
        comment=(f"issue 26 wiping demonstration (tools/make_wipe_demonstration.py, seed "
                 f"{args.seed}): a hand-drawn circle, radius {args.radius_m:g} m, "
                 f"{FREQUENCY_HZ} Hz, {PERIODS} periods; m, frame of the circle's centre"))
    print(f"wrote {path} ({t.size} samples)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
