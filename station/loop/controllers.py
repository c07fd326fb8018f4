"""An arm's controller in the form the scenario asks for: :func:`build_controller`.

Two forms compute the same controller (docs/control_loop.md, "Two forms of the same
controller"): :class:`~coupled_dmp.station.loop.fused_controller.FusedArmController`, the whole
sample in one system, and :class:`~coupled_dmp.station.loop.arm_controller.ArmController`, a
Diagram of one system per part. ``Scenario.controller_form`` chooses ("auto": the fused form
wherever it runs the arm's task).
"""

from __future__ import annotations

from coupled_dmp.station.loop.arm_controller import ArmController, hold_offset
from coupled_dmp.station.loop.fused_controller import FusedArmController, uses_fused_form
from coupled_dmp.station.loop.task import ArmPlan
from coupled_dmp.station.scenario import Scenario


def build_controller(scenario: Scenario, plan: ArmPlan, other_plan: ArmPlan | None = None,
                     hold_offset_s: float | None = None) -> ArmController | FusedArmController:
    """The controller of ``plan``'s arm (``plan_task(scenario)[arm]``), with ``other_plan`` the
    other arm's when the coupling is the virtual spring, its inputs sampled ``hold_offset_s``
    (s; default one plant step before each tick) after each tick: a
    :class:`FusedArmController` (the whole sample in one system) where
    ``scenario.controller_form`` asks for it or, "auto", where it runs the task; else an
    :class:`ArmController` (the Diagram of systems). Both have the same ports and methods and
    compute the same numbers."""
    if hold_offset_s is None:
        period = 1.0 / float(scenario.controller_rate_hz)
        hold_offset_s = hold_offset(period, float(scenario.plant_config.time_step))
    if uses_fused_form(scenario, plan):
        return FusedArmController(scenario, plan, other_plan, float(hold_offset_s))
    return ArmController(scenario, plan, other_plan, float(hold_offset_s))
