"""The scenario: what a run is made of, as typed configuration (Drake's ``yaml_load_typed``).

- :mod:`~coupled_dmp.station.scenario.schema`: the dataclasses (:class:`Scenario` and its parts)
  and the named values they accept; units and frames are stated there.
- :mod:`~coupled_dmp.station.scenario.loading`: :func:`load_scenario`, :func:`apply_overrides`,
  :func:`scenario_names`, the key and type check of raw YAML against the schema, and the
  reading of deprecated keys (:class:`ScenarioKeyDeprecationWarning`).
- :mod:`~coupled_dmp.station.scenario.checks`: :func:`validate_scenario`, every value checked
  once, where the scenario is loaded.
- :mod:`~coupled_dmp.station.scenario.drivers`: each arm's ``IiwaDriver`` config.

The named scenarios ship in ``scenarios.yaml`` beside these modules.
"""

from coupled_dmp.station.scenario.checks import validate_scenario
from coupled_dmp.station.scenario.loading import (
    MalformedYAMLError,
    ScenarioKeyDeprecationWarning,
    apply_overrides,
    check_yaml_against_schema,
    load_scenario,
    scenario_names,
)
from coupled_dmp.station.scenario.schema import (
    ARM_NAMES,
    LCM_SCHEMES,
    SCENARIOS_FILE,
    ArmConfig,
    ArmTaskConfig,
    DemonstrationConfig,
    GoalScheduleConfig,
    MotionConfig,
    Pose,
    Scenario,
)

__all__ = [
    "ARM_NAMES",
    "LCM_SCHEMES",
    "SCENARIOS_FILE",
    "ArmConfig",
    "ArmTaskConfig",
    "DemonstrationConfig",
    "GoalScheduleConfig",
    "MalformedYAMLError",
    "MotionConfig",
    "Pose",
    "Scenario",
    "ScenarioKeyDeprecationWarning",
    "apply_overrides",
    "check_yaml_against_schema",
    "load_scenario",
    "scenario_names",
    "validate_scenario",
]
