"""The in-process run: a scenario's task on the simulated station, epoch after epoch.

:func:`run_epochs` plans the task and builds the control loop once (``build_diagram``), then
runs the epochs through the shared runner (``coupled_dmp.station.runs.epochs``): per epoch it
resets the loop to the scenario's initial state with the memories learned so far, simulates
the whole motion with a Drake ``Simulator`` (checking every ``CHECK_INTERVAL_S`` for a blow-up,
:class:`BlowUpError`), and the runner updates every ILC memory and saves the epoch into the
result folder (``coupled_dmp.station.runs.results``). A run killed mid-epoch loses only that
epoch; ``resume=True`` continues after the last complete one.

Noise: epoch ``n`` (1-based) seeds the wrist sensors with ``sensor.seed + n - 1``, so an
interrupted and resumed run gives the same memories as an uninterrupted one.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from coupled_dmp.station.loop.control_loop import LoopParts, build_diagram
from coupled_dmp.station.loop.task import ArmPlan, plan_task, with_demonstrations
from coupled_dmp.station.runs import epochs as runner
from coupled_dmp.station.runs.epochs import (
    REPLAY_CHOICES,
    BlowUpError,
    EpochAnalysis,
    EpochCheck,
    ExistingResultsError,
    RunOptions,
    epoch_record,
    headline,
    scenario_differences,
)
from coupled_dmp.station.scenario import Scenario

#: Simulated time between two blow-up checks (s).
CHECK_INTERVAL_S = 0.1


def _simulate_epoch(simulator: Simulator, parts: LoopParts, epoch: int) -> None:
    """Advance one reset epoch to its end, checking for blow-ups every ``CHECK_INTERVAL_S``."""
    context = simulator.get_mutable_context()
    end = parts.epoch_duration_s
    check = EpochCheck(parts.arms, parts.scenario.task.safety, epoch, parts.station.plant)
    t = 0.0
    while t < end:
        t = min(t + CHECK_INTERVAL_S, end)
        try:
            simulator.AdvanceTo(t)
        except Exception as error:  # Drake's or a controller's; the epoch cannot go on.
            raise BlowUpError(f"epoch {epoch}: the simulation failed at t = "
                              f"{context.get_time():.3f} s: {error}") from error
        check(context)


class _StationLoop:
    """The in-process :class:`~coupled_dmp.station.runs.epochs.EpochLoop`: a ``Simulator``
    over the station and the controllers in one Diagram; its clock is simulated time."""

    def __init__(self, scenario: Scenario, plans: dict[str, ArmPlan], diagram: Any,
                 parts: LoopParts) -> None:
        self.scenario, self.plans, self.parts = scenario, plans, parts
        self.simulator = Simulator(diagram)
        ApplySimulatorConfig(scenario.simulator_config, self.simulator)
        self.context = self.simulator.get_mutable_context()
        self.arms = parts.arms

    def task_summary(self) -> dict[str, dict[str, Any]]:
        summary = {arm: {"start_m": plan.start_m.tolist(), "goal_m": plan.goal_m.tolist(),
                         "orientation_rpy_deg": np.rad2deg(
                             RollPitchYaw(plan.orientation).vector()).tolist(),
                         "initial_positions_rad": plan.q0.tolist(),
                         "controller_rate_hz": self.parts.rate_hz,
                         "epoch_duration_s": self.parts.epoch_duration_s}
                   for arm, plan in self.plans.items()}
        return with_demonstrations(summary, self.plans)

    def sensor_seed(self, epoch: int) -> int:
        return int(self.scenario.sensor.seed) + epoch - 1

    def start_epoch(self, epoch: int, sensor_seed: int) -> None:
        self.parts.start_epoch(self.context, sensor_seed=sensor_seed)
        self.simulator.Initialize()

    def run_epoch(self, epoch: int) -> None:
        _simulate_epoch(self.simulator, self.parts, epoch)

    def read_object_logs(self) -> dict[str, dict[str, np.ndarray]]:
        return self.parts.read_object_logs(self.context)

    def finish(self) -> None:
        pass


def run_epochs(
    scenario: Scenario,
    epochs: int,
    out_dir: str | os.PathLike[str],
    meshcat: Meshcat | None = None,
    resume: bool = False,
    quiet: bool = False,
    scenario_name: str | None = None,
    analysis: EpochAnalysis | None = None,
    replays: str = "ends",
    start_weights: dict[str, np.ndarray] | None = None,
    start_record: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Run ``scenario``'s task until ``epochs`` epochs are complete; save after each one.

    Args:
        scenario: a validated scenario with a task (``Scenario.task.arms``), as
            ``load_scenario`` returns it; not modified.
        epochs: total number of epochs (>= 1), counting those a resumed run already has.
        out_dir: the result folder (created if needed), see ``coupled_dmp.station.runs.results``.
        meshcat: live view; with it, offline HTML replays of the epochs ``replays`` names.
        resume: continue the run saved in ``out_dir``; without it, a folder that holds results
            is refused (:class:`ExistingResultsError`).
        quiet: no progress bar.
        scenario_name: the scenario's name, saved in the summary and used in messages.
        analysis: the experiment's per-epoch metrics (merged into each record) and headline
            (shown on the progress bar); None: the generic force figures only.
        replays: ``"all"``, ``"ends"`` (the first and the last epoch) or ``"none"``.
        start_weights, start_record: the ILC memories' weights for epoch 1 (a skill's, per
            memory name; a run with no epoch yet) and what the summary saves of them
            (``RunOptions``).

    Returns:
        The records of all completed epochs (those of the saved run first), as in
        ``summary.json``.

    Raises:
        ValueError: bad ``epochs``, ``out_dir`` or ``replays``, a task whose gains or path are
            refused, a resume that does not match, or a saved file that cannot be read
            (``results.CorruptResultError``); all before anything is simulated or written.
        results.FolderInUseError: another run holds ``out_dir``'s lock.
        BlowUpError: an epoch left the safety limits or its simulation failed; the files of the
            completed epochs stay as they were.
    """
    options = RunOptions(epochs=epochs, out_dir=out_dir, resume=resume, quiet=quiet,
                         scenario_name=scenario_name, analysis=analysis, replays=replays,
                         meshcat=meshcat, start_weights=start_weights,
                         start_record=start_record)

    def make_loop() -> _StationLoop:
        plans = plan_task(scenario, options.label)
        diagram, parts = build_diagram(scenario, meshcat, options.label, plans)
        return _StationLoop(scenario, plans, diagram, parts)

    return runner.run(scenario, options, make_loop)


__all__ = [
    "BlowUpError",
    "EpochAnalysis",
    "ExistingResultsError",
    "REPLAY_CHOICES",
    "RunOptions",
    "epoch_record",
    "headline",
    "run_epochs",
    "scenario_differences",
]
