"""The paper's five station experiments (Section IV): their scenarios and epoch counts.

Each analysis module judges its own targets (``evaluate``) on the epoch given here; the command
line, ``bench/experiments.py`` and the tests read the counts from this table.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperExperiment:
    """One experiment of the paper run on the station."""

    # The named scenario (``coupled_dmp/station/scenarios.yaml``).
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
)

#: Scenario name -> epochs of its experiment.
EPOCHS: dict[str, int] = {experiment.scenario: experiment.epochs
                          for experiment in PAPER_EXPERIMENTS + EXTENDED_EXPERIMENTS}
