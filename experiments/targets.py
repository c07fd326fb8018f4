"""The paper's five station experiments (Section IV): their scenarios and epoch counts.

Each analysis module judges its own targets (``evaluate``) on the epoch given here; the command
line, ``bench/experiments.py`` and the tests read the counts from this table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class PaperExperiment:
    """One experiment of the paper run on the station."""

    # The named scenario (``coupled_dmp/station/scenario/scenarios.yaml``).
    scenario: str
    # Epochs, as in the paper; the targets are judged on this epoch.
    epochs: int
    # Where the paper reports it.
    section: str


PAPER_EXPERIMENTS: tuple[PaperExperiment, ...] = (
    PaperExperiment("contact-box", 10, "Sec. IV-A, Fig. 3"),
    PaperExperiment("contact-force", 9, "Sec. IV-A, Fig. 5"),
    PaperExperiment("bimanual-lift", 5, "Sec. IV-B, Figs. 6-7"),
    PaperExperiment("bimanual-carry", 7, "Sec. IV-C, Fig. 8"),
    PaperExperiment("bimanual-carry-two-obstacles", 7, "Sec. IV-C, Fig. 10"),
)

#: Experiments beyond the paper, run the same way.
EXTENDED_EXPERIMENTS: tuple[PaperExperiment, ...] = (
    PaperExperiment("bimanual-carry-two-obstacles-torque", 7,
                    "beyond Sec. IV-C: the grips' yaw coupled to the measured torque"),
    PaperExperiment("contact-box-stiff", 10,
                    "beyond Sec. IV-A: Fig. 3 on the stiff box, with the arm-aware gain check's c"),
    PaperExperiment("draw-demonstration", 9,
                    "beyond Sec. IV-A: a stroke drawn on the table with F_d = 3 N"),
    PaperExperiment("wipe-table", 1,
                    "beyond Sec. IV-A: a circle wiped on the table with F_d = 5 N, "
                    "30 periods of a rhythmic DMP learned period by period in one epoch"),
    PaperExperiment("wipe-slope", 1,
                    "beyond Sec. IV-A: wipe-table on the board tilted 5 deg, which "
                    "the demonstration does not know"),
    PaperExperiment("wipe-bimanual", 1,
                    "beyond Secs. IV-A and IV-B: both pads wipe one board with F_d = 5 N, the "
                    "right following the left in the board's plane through a virtual spring"),
)

#: Scenario name -> epochs of its experiment.
EPOCHS: dict[str, int] = {experiment.scenario: experiment.epochs
                          for experiment in PAPER_EXPERIMENTS + EXTENDED_EXPERIMENTS}


#: Learning that stays learned: no epoch after the best of the first ``STAY_FIRST`` epochs may
#: be more than ``STAY_ALLOWED_RISE`` above that best (``bench/long_learning.py``).
STAY_FIRST = 10
STAY_ALLOWED_RISE = 0.25


def stays_learned(values: list[float]) -> dict[str, Any]:
    """The criterion above for per-epoch ``values`` (lower is better): ``best`` of the first
    ``STAY_FIRST`` and its ``best_epoch`` (from 1), the ``worst_after`` it and its
    ``worst_epoch``, their ``ratio`` and whether it is ``met``."""
    head = list(values[:STAY_FIRST])
    best = min(head)
    best_epoch = head.index(best) + 1
    later = list(values[best_epoch:])
    worst = max(later) if later else best
    worst_epoch = (later.index(worst) + best_epoch + 1) if later else best_epoch
    ratio = worst / best if best > 0.0 else float("inf")
    return {"best": best, "best_epoch": best_epoch, "worst_after": worst,
            "worst_epoch": worst_epoch, "ratio": ratio, "met": ratio <= 1.0 + STAY_ALLOWED_RISE}


def long_learning_figure(summary: dict[str, Any], record: dict[str, Any],
                         scenario_name: str = "scenario") -> float:
    """The figure of one epoch ``record`` of a run's ``summary`` (``summary.json``) that the
    scenario's target is judged on, lower being better: the true peak contact force (F_d = 0)
    or the contact phase's true RMS force error (a desired force) for the contact experiments
    (N), the true normal force's RMS error over the stroke for the drawing (N), the largest
    period's true normal-force RMS error from the fifth period for the wiping (N), the larger
    final hand difference for the lift (m), the true peak bar force for the
    carries (N), the spring's largest distance error (m), else the true peak force (N).
    Raises ``ValueError`` naming the scenario when the record has none of them."""
    from coupled_dmp.station.runs.results import saved_scenario  # Drake: not at the CLI's start

    scenario = saved_scenario(summary)
    if "contact_true_rms_force_error_N" in record:
        coupling = next(iter(scenario.task.arms.values())).coupling
        values = coupling.desired_force.values_n
        if any(abs(float(v)) > 0.0 for row in values for v in row):
            return float(record["contact_true_rms_force_error_N"])
        return float(record["contact_true_peak_force_N"])
    if "drawing_true_rms_force_error_N" in record:
        return float(record["drawing_true_rms_force_error_N"])
    if record.get("wiping_max_rms_force_error_from_N") is not None:
        return float(record["wiping_max_rms_force_error_from_N"])
    if "final_height_difference_m" in record:
        return max(abs(float(record["final_height_difference_m"])),
                   abs(float(record["final_forward_difference_m"])))
    for key in ("true_peak_bar_force_N", "max_distance_error_m", "true_peak_force_N"):
        if key in record:
            return float(record[key])
    analysis = scenario.task.analysis
    raise ValueError(f"{scenario_name}: no figure to judge in the epoch record (analysis "
                     f"{analysis!r}, keys {sorted(record)[:8]} ...)")
