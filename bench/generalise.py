"""Learned once, carried to new tasks: epochs to target without a skill and with it (issue 25).

Run: ``python bench/generalise.py [--experiments contact-box contact-force bimanual-lift
bimanual-carry] [--out DIR] [--workers 2]`` (after ``pip install -e .``; on 2 cores about 14 min
for the contact experiments, 4 min for the lift, 19 min for the carry). For each
experiment it sweeps a grid of the task's parameter (``coupled-dmp sweep``, the experiment's own
epoch count at every point), builds a skill from the sweep (``coupled-dmp generalise``), and at
query points between the sweep's points (none of them a sweep point) runs the experiment's epochs
from an empty memory and from the skill's prediction. Per query it prints the judged figure per
epoch (``coupled_dmp.experiments.targets.long_learning_figure``: the true peak contact force for
``contact-box``, the contact phase's true RMS force error for ``contact-force``, the larger final
hand difference for ``bimanual-lift``, the true peak bar force for ``bimanual-carry``), epoch
1's with and without the skill, the epochs to target of each, and whether the run from the skill
stays at or below the run from an empty memory (within ``STAY_ALLOWED_RISE``) at every later epoch.
It writes ``generalise.json`` and ``generalise.png`` into ``--out`` (default a new folder under
``results/``).

Targets (issue 25): ``contact-box`` over the box top's height (four heights over +-3 cm): epoch 1
with the skill at most 25 % of the true peak force of epoch 1 without it; ``contact-force`` over
F_d (2-8 N): the contact phase's true RMS error below 0.5 N in epoch 1; ``bimanual-lift`` over
the box's mass (0.5-2 kg): the final height (and depth) difference of the hands below 1 cm and
the box's final tilt below 2 deg in epoch 1; ``bimanual-carry`` over the leader's ball position
(+-3 cm in x and z, a 3 x 3 grid): the true peak bar force of epoch 1 with the skill at most 25 %
of epoch 1's without it, and no collision (obstacle clearance above 0) in any epoch of either run.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from coupled_dmp.experiments import skills, sweep
from coupled_dmp.experiments.targets import EPOCHS, STAY_ALLOWED_RISE, long_learning_figure


@dataclass(frozen=True)
class Study:
    """One experiment's sweep and queries."""

    scenario: str
    key: str
    # YAML texts of the swept values and of the queries.
    grid: tuple[str, ...]
    queries: tuple[str, ...]
    # The query's number (or a text naming its numbers), for the tables.
    labels: tuple[float | str, ...]
    # The target on epoch 1 with the skill: ("ratio", r) for at most r times epoch 1 without,
    # ("below", v) for below v.
    target: tuple[str, float]
    unit: str
    # A second figure of the epoch record judged on epoch 1 with the skill: (key, upper bound).
    also: tuple[str, float] | None = None
    # A figure of the epoch record that must stay above a bound in every epoch of both runs:
    # (key, lower bound), e.g. the carry's obstacle clearance above 0 (no collision).
    every_epoch: tuple[str, float] | None = None


def _box(z: float) -> str:
    return f"[0.6, 0.4, {z:g}]"


def _force(f: float) -> str:
    return f"[[0.0, 0.0, 0.0], [0.0, 0.0, {f:g}]]"


def _ball(x: float, z: float) -> str:
    return f"[{x:g}, 0.45, {z:g}]"


STUDIES = {
    # The box's centre 0.98 m (top 1.08 m) +-3 cm; queries 1 cm from the nearest sweep point.
    "contact-box": Study("contact-box", "boxes.box.pose.xyz_m",
                         tuple(_box(z) for z in (0.95, 0.97, 0.99, 1.01)),
                         tuple(_box(z) for z in (0.96, 1.00)), (0.96, 1.00),
                         ("ratio", 0.25), "N"),
    # F_d from 9.814 s on, 2-8 N; queries 1 N from the nearest sweep point.
    "contact-force": Study("contact-force", "task.arms.left.coupling.desired_force.values_n",
                           tuple(_force(f) for f in (2.0, 4.0, 6.0, 8.0)),
                           tuple(_force(f) for f in (3.0, 7.0)), (3.0, 7.0),
                           ("below", 0.5), "N"),
    # The free box's mass, 0.5-2 kg; queries 0.25 kg from the nearest sweep point.
    "bimanual-lift": Study("bimanual-lift", "boxes.box.mass_kg",
                           ("0.5", "1.0", "1.5", "2.0"), ("0.75", "1.75"), (0.75, 1.75),
                           ("below", 0.01), "m", also=("final_object_tilt_deg", 2.0)),
    # The leader's ball at (0.7, 0.45, 1.0) m +-3 cm in x and z, a 3 x 3 grid; queries half
    # way between sweep points in both.
    "bimanual-carry": Study("bimanual-carry", "obstacles.ball.position_m",
                            tuple(_ball(x, z) for x in (0.67, 0.70, 0.73)
                                  for z in (0.97, 1.00, 1.03)),
                            (_ball(0.685, 0.985), _ball(0.715, 1.015)), ("x 0.685 z 0.985",
                                                                         "x 0.715 z 1.015"),
                            ("ratio", 0.25), "N",
                            every_epoch=("min_obstacle_clearance_m", 0.0)),
}


def _label(value: float | str) -> str:
    return value if isinstance(value, str) else f"{value:g}"


def _override(key: str, value: str) -> str:
    text = value
    for part in reversed(key.split(".")):
        text = f"{{{part}: {text}}}"
    return text


def _run_query(job: tuple[str, str, int, str, str | None, tuple[str | None, str | None]]
               ) -> tuple[list[float], list[float | None], list[float | None]]:
    """One query run (in a worker): the judged figure of every epoch, and the ``also`` and
    ``every_epoch`` keys' (None where the study has no such key)."""
    from coupled_dmp.experiments.registry import analysis_for
    from coupled_dmp.station.runs.epochs import resolved_scenario
    from coupled_dmp.station.runs.harness import run_epochs
    from coupled_dmp.station.runs.results import read_summary
    from coupled_dmp.station.scenario import load_scenario

    name, overrides, epochs, folder, skill_path, (also, every) = job
    scenario = load_scenario(name, overrides_text=overrides)
    weights = record = None
    if skill_path is not None:
        with warnings.catch_warnings():
            warnings.simplefilter("error", skills.ExtrapolationWarning)
            weights, record = skills.skill_start(skills.load_skill(skill_path),
                                                 resolved_scenario(scenario), name)
        record["file"] = skill_path
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run_epochs(scenario, epochs, folder, quiet=True, scenario_name=name,
                   analysis=analysis_for(scenario), start_weights=weights, start_record=record)
    summary = read_summary(folder)
    return ([long_learning_figure(summary, entry, name) for entry in summary["epochs"]],
            [None if also is None else float(entry[also]) for entry in summary["epochs"]],
            [None if every is None else float(entry[every]) for entry in summary["epochs"]])


def _epochs_to(values: list[float], threshold: float) -> int | None:
    for epoch, value in enumerate(values, start=1):
        if value <= threshold:
            return epoch
    return None


def study(item: Study, out: Path, workers: int) -> dict[str, Any]:
    """Sweep, generalise and query one experiment; its JSON-able results."""
    epochs = EPOCHS[item.scenario]
    started = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rows = sweep.run_sweep(item.scenario, [sweep.SweepAxis(item.key, item.grid)], epochs,
                               out / f"{item.scenario}-sweep", workers=workers)
    incomplete = [row["folder"] for row in rows if row["status"] != "complete"]
    if incomplete:
        raise RuntimeError(f"{item.scenario}: sweep points did not complete: {incomplete}")
    skill = skills.build_skill(out / f"{item.scenario}-sweep")
    skill_path = skills.save_skill(skill, out / f"{item.scenario}.skill.json")
    sweep_s = time.perf_counter() - started
    jobs = []
    for index, value in enumerate(item.queries):
        text = _override(item.key, value)
        for mode, path in (("without", None), ("with", str(skill_path))):
            jobs.append((item.scenario, text, epochs,
                         str(out / f"{item.scenario}-query{index + 1}-{mode}"), path,
                         (None if item.also is None else item.also[0],
                          None if item.every_epoch is None else item.every_epoch[0])))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        outcomes = list(pool.map(_run_query, jobs))
    queries = []
    for index, label in enumerate(item.labels):
        ((without, also_without, every_without),
         (with_skill, also_with, every_with)) = outcomes[2 * index: 2 * index + 2]
        kind, bound = item.target
        threshold = bound * without[0] if kind == "ratio" else bound
        met = (with_skill[0] <= threshold) if kind == "ratio" else (with_skill[0] < threshold)
        if item.also is not None:
            met = met and also_with[0] < item.also[1]
        every_met = None
        if item.every_epoch is not None:
            every_met = all(value > item.every_epoch[1] for value in every_with + every_without)
            met = met and every_met
        stays = all(w <= (1.0 + STAY_ALLOWED_RISE) * e for w, e in zip(with_skill, without))
        queries.append({"query": label, "without": without, "with": with_skill,
                        "also_without": also_without, "also_with": also_with,
                        "every_without": every_without, "every_with": every_with,
                        "every_epoch_met": every_met,
                        "threshold": threshold, "epoch1_met": bool(met),
                        "epochs_to_target_without": _epochs_to(without, threshold),
                        "epochs_to_target_with": _epochs_to(with_skill, threshold),
                        "not_worse_after": bool(stays)})
    return {"scenario": item.scenario, "key": item.key, "grid": list(item.grid),
            "epochs": epochs, "leave_one_out": skill["leave_one_out"], "sweep_s": sweep_s,
            "unit": item.unit,
            "target": list(item.target), "also": item.also, "every_epoch": item.every_epoch,
            "queries": queries,
            "wall_s": time.perf_counter() - started}


#: On the figure's log axis, a figure below this fraction of its panel's largest is drawn on a
#: floor at that fraction (a contact epoch that does not touch at all has a peak of ~1e-15 N).
FLOOR_FRACTION = 1e-3


def draw(results: list[dict[str, Any]], path: Path) -> Path:
    """One panel per experiment: the judged figure per epoch of each query, from an empty memory
    and from the skill, on a log axis (figures below ``FLOOR_FRACTION`` of the panel's largest
    on that floor), the target's threshold dotted."""
    figure = Figure(figsize=(6.0 * len(results), 4.5), layout="constrained")
    axes_list = np.atleast_1d(figure.subplots(1, len(results)))
    for axes, result in zip(axes_list, results):
        largest = max(max(max(query["without"]), max(query["with"]))
                      for query in result["queries"])
        floor = FLOOR_FRACTION * largest
        floored = False
        for query in result["queries"]:
            epochs = np.arange(1, len(query["without"]) + 1)
            without, with_skill = (np.maximum(np.asarray(query[key], dtype=float), floor)
                                   for key in ("without", "with"))
            floored |= bool(min(min(query["without"]), min(query["with"])) < floor)
            line = axes.plot(epochs, without, "o--",
                             label=f"query {_label(query['query'])}, empty memory")[0]
            axes.plot(epochs, with_skill, "s-", color=line.get_color(),
                      label=f"query {_label(query['query'])}, from the skill")
            axes.axhline(query["threshold"], color=line.get_color(), ls=":", lw=1.0)
        if floored:
            axes.axhline(floor, color="0.5", lw=0.8)
            axes.annotate(f"below {floor:.2g} {result['unit']} (e.g. no touch)", (1.0, floor),
                          xytext=(2, 3), textcoords="offset points", fontsize=7, color="0.4")
        axes.set(xlabel="epoch", ylabel=f"judged figure ({result['unit']})", yscale="log",
                 title=f"{result['scenario']} over {result['key'].split('.')[-1]}")
        if floored:
            axes.set_ylim(bottom=0.5 * floor)
        axes.legend(fontsize=7)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiments", nargs="+", default=list(STUDIES), choices=list(STUDIES))
    parser.add_argument("--out", type=Path, default=None,
                        help="a new folder for the results (default results/generalise-<time>)")
    parser.add_argument("--workers", type=int, default=2)
    arguments = parser.parse_args(argv)
    out = arguments.out or Path("results") / time.strftime("generalise-%Y%m%d-%H%M%S")
    if out.exists() and any(out.iterdir()):
        parser.error(f"--out {str(out)!r} is not empty: give a new folder")
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for name in arguments.experiments:
        result = study(STUDIES[name], out, arguments.workers)
        results.append(result)
        kind, bound = result["target"]
        print(f"{name}: sweep of {len(result['grid'])} points x {result['epochs']} epochs "
              f"({result['sweep_s']:.0f} s), then {len(result['queries'])} queries "
              f"({result['wall_s'] - result['sweep_s']:.0f} s)")
        for row in result["leave_one_out"]:
            if row["memories"] is not None:
                print(f"  leave-one-out at {row['point']}: " + "; ".join(
                    f"{name} {entry['error_m'] * 1e3:.3g} mm of {entry['term_m'] * 1e3:.3g} mm "
                    "RMS" for name, entry in row["memories"].items()))
        for query in result["queries"]:
            target = (f"<= {bound:g} x epoch 1 without = {query['threshold']:.3f}"
                      if kind == "ratio" else f"< {bound:g}")
            print(f"  query {_label(query['query'])}: epoch 1 without {query['without'][0]:.4g}, "
                  f"with {query['with'][0]:.4g} (target {target}: "
                  f"{'met' if query['epoch1_met'] else 'NOT MET'}); epochs to target "
                  f"without {query['epochs_to_target_without']}, with "
                  f"{query['epochs_to_target_with']}; from the skill never above "
                  f"{1 + STAY_ALLOWED_RISE:g} x the empty memory's at the same epoch: "
                  f"{'yes' if query['not_worse_after'] else 'NO'}")
            print("    without: " + ", ".join(f"{value:.4g}" for value in query["without"]))
            print("    with:    " + ", ".join(f"{value:.4g}" for value in query["with"]))
            if result.get("every_epoch") is not None:
                key, limit = result["every_epoch"]
                print(f"    {key} (above {limit:g} in every epoch of both runs: "
                      f"{'met' if query['every_epoch_met'] else 'NOT MET'}): without "
                      + ", ".join(f"{value:.4g}" for value in query["every_without"])
                      + "; with " + ", ".join(f"{value:.4g}" for value in query["every_with"]))
            if result["also"] is not None:
                key, limit = result["also"]
                print(f"    {key} (epoch 1 with the skill below {limit:g}): without "
                      + ", ".join(f"{value:.3g}" for value in query["also_without"])
                      + "; with " + ", ".join(f"{value:.3g}" for value in query["also_with"]))
    (out / "generalise.json").write_text(json.dumps(results, indent=1))
    print(f"figure: {draw(results, out / 'generalise.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
