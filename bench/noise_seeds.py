"""Learning under wrist-sensor noise over ten noise seeds: the median and the worst.

Run: ``python bench/noise_seeds.py [--out results/noise_seeds] [--workers 2] [--only NAME ...]
[--noise 0.5 1.0] [--seeds 0 11 22 ...] [--set KEY=VALUE ...] [--resume]`` (after
``pip install -e .``); about 35 min with 2 workers on a 2-core machine for the default
``contact-box`` and ``contact-force``.

Each experiment of ``coupled_dmp.experiments.targets`` runs its paper epoch count once per noise
level (``sensor.force_noise_std_n``) and seed (``sensor.seed``; epoch n draws seed + n - 1, so the
default seeds 0, 11, ..., 99 share no epoch's noise), every point in one process pool
(``coupled_dmp.experiments.sweep.run_points``), each into ``OUT/<scenario>/noise_<N>/seed_<S>``.
Per experiment and noise level the script prints the target figure's median and worst over the
seeds and how many seeds met the target, as one Markdown table, and writes the rows to
``OUT/noise_seeds.json``. ``--set`` adds overrides to every point (e.g. to compare a learning
setting); a resumed run skips the points whose folders are complete.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from coupled_dmp.experiments import sweep
from coupled_dmp.experiments.targets import EPOCHS

DEFAULT_ONLY = ("contact-box", "contact-force")
DEFAULT_NOISE = ("0.5", "1.0")
DEFAULT_SEEDS = tuple(range(0, 100, 11))


def _overrides(pairs: list[str]) -> dict[str, str]:
    overrides = {}
    for pair in pairs:
        key, separator, value = pair.partition("=")
        if not separator or not key:
            raise SystemExit(f"--set takes KEY=VALUE, got {pair!r}")
        overrides[key] = value
    return overrides


def summarise(rows: list[dict]) -> dict:
    """The median, the worst (largest: lower is better for every target figure) and the count of
    seeds at target of one experiment's rows at one noise level."""
    values = [row["target_value"] for row in rows if row["target_value"] is not None]
    return {"seeds": len(rows), "complete": sum(row["status"] == "complete" for row in rows),
            "met": sum(bool(row["target_met"]) for row in rows),
            "median": statistics.median(values) if values else None,
            "worst": max(values) if values else None,
            "values": [row["target_value"] for row in rows]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/noise_seeds", help="folder of the results")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    parser.add_argument("--only", nargs="*", default=list(DEFAULT_ONLY), choices=sorted(EPOCHS),
                        help=f"these experiments (default: {' '.join(DEFAULT_ONLY)})")
    parser.add_argument("--noise", nargs="*", default=list(DEFAULT_NOISE),
                        help="force noise levels, N (default: 0.5 1.0)")
    parser.add_argument("--seeds", nargs="*", type=int, default=list(DEFAULT_SEEDS),
                        help="noise seeds (default: 0 11 22 ... 99)")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="overrides for every point (dotted keys)")
    parser.add_argument("--resume", action="store_true", help="keep complete points")
    arguments = parser.parse_args(argv)
    out = Path(arguments.out)
    if out.exists() and not arguments.resume and any(out.iterdir()):
        parser.error(f"--out {out} is not empty: pass --resume or choose another folder")
    extra = _overrides(arguments.set)
    tasks, labels = [], {}
    for scenario_name in arguments.only:
        for noise in arguments.noise:
            for seed in arguments.seeds:
                index = len(tasks) + 1
                overrides = {"sensor.force_noise_std_n": str(noise), "sensor.seed": str(seed),
                             **extra}
                folder = out / scenario_name / f"noise_{noise}" / f"seed_{seed}"
                tasks.append(sweep.PointTask(index, scenario_name, None, None, overrides,
                                             EPOCHS[scenario_name], str(folder)))
                labels[index] = (scenario_name, str(noise), seed)
    for task in tasks:  # every point's scenario, checked before anything runs
        sweep.load_point_scenario(task)
    started = time.perf_counter()
    rows = {}
    for row in sweep.run_points(tasks, arguments.workers, None):
        rows[row["point"]] = row
        scenario_name, noise, seed = labels[row["point"]]
        value = row["target_value"]
        shown = "-" if value is None else f"{value:.4g}"
        print(f"{scenario_name:30s} noise {noise:4s} seed {seed:3d} {shown} "
              f"({'met' if row['target_met'] else 'NOT met'}, {row['status']}) "
              f"[{row['wall_time_s']:.0f} s]", flush=True)
    elapsed = time.perf_counter() - started
    groups: dict[tuple[str, str], list[dict]] = {}
    for task in tasks:
        scenario_name, noise, _ = labels[task.index]
        groups.setdefault((scenario_name, noise), []).append(rows[task.index])
    lines = ["| experiment | noise (N) | median | worst | seeds at target |",
             "| --- | --- | --- | --- | --- |"]
    summary = []
    for (scenario_name, noise), group in groups.items():
        figures = summarise(group)
        summary.append({"scenario": scenario_name, "noise_n": float(noise), **figures})
        median = "-" if figures["median"] is None else f"{figures['median']:.4g}"
        worst = "-" if figures["worst"] is None else f"{figures['worst']:.4g}"
        lines.append(f"| {scenario_name} | {noise} | {median} | {worst} | "
                     f"{figures['met']} of {figures['seeds']} |")
    table = "\n".join(lines)
    print(f"\n{table}\n\n{len(tasks)} points in {elapsed / 60:.1f} min wall")
    out.mkdir(parents=True, exist_ok=True)
    (out / "noise_seeds.json").write_text(json.dumps(
        {"summary": summary, "overrides": extra, "table": table, "wall_time_s": elapsed,
         "rows": [rows[task.index] | {"scenario": labels[task.index][0],
                                      "noise_n": float(labels[task.index][1]),
                                      "seed": labels[task.index][2]} for task in tasks]},
        indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
