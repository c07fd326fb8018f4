"""Which LCM channels carry each arm's commands, statuses and wrist readings.

Two layouts of ``drake-iiwa-driver`` (``DRIVERS``), the same on the robot's side
(``coupled-dmp sim-hardware --driver``) and the controller's (``coupled-dmp run --driver``):

- ``"per-arm"`` (the default): one driver per arm, each with its own channels,
  ``IIWA_COMMAND_<ARM>`` and ``IIWA_STATUS_<ARM>`` (``<ARM>``: the arm's name in upper case),
  7 joints a message. The two arms' commands are separate messages: one can act a robot cycle
  after the other's when the controller process is held up between the two.
- ``"shared"``: one driver for every arm of the scenario, as ``kuka_driver --num_robots N`` runs
  them: one ``lcmt_iiwa_command`` on ``IIWA_COMMAND`` and one ``lcmt_iiwa_status`` on
  ``IIWA_STATUS`` (the driver's default channels) of 7 N joints, the scenario's i-th arm (in the
  order of ``arms:``) at joints 7 i to 7 i + 6 (the driver's robot i, its i-th FRI port). Both
  arms' commands then come in one message and act together.

Each arm's wrist sensor has its own driver and channel in both: ``WRIST_FT_<ARM>``
(``lcmt_force_torque``).
"""

from __future__ import annotations

from dataclasses import dataclass

#: Joints of one iiwa.
NUM_JOINTS = 7
#: The drivers' layouts (see the module docstring).
DRIVERS = ("per-arm", "shared")
#: The layout when none is given.
DEFAULT_DRIVER = "per-arm"
#: Channel of the reset message (``coupled_dmp.station.lcm.robot``).
RESET_CHANNEL = "COUPLED_DMP_RESET"
#: The shared driver's channels (``kuka_driver``'s defaults).
SHARED_COMMAND_CHANNEL = "IIWA_COMMAND"
SHARED_STATUS_CHANNEL = "IIWA_STATUS"


@dataclass(frozen=True)
class ArmChannels:
    """The LCM channels of one arm."""

    command: str
    status: str
    wrench: str


def arm_channels(arm_name: str) -> ArmChannels:
    """The per-arm channels of arm ``arm_name`` (``"per-arm"`` in the module docstring)."""
    suffix = arm_name.upper()
    return ArmChannels(f"IIWA_COMMAND_{suffix}", f"IIWA_STATUS_{suffix}", f"WRIST_FT_{suffix}")


def check_driver(value: object, name: str = "driver") -> str:
    """``value`` if it is one of ``DRIVERS``, else ``ValueError`` naming ``name`` and it."""
    if value not in DRIVERS:
        raise ValueError(f"{name} must be one of {', '.join(DRIVERS)}, got {value!r}")
    return value


@dataclass(frozen=True)
class DriverLayout:
    """The channels of the arms ``arms`` (in the scenario's order) behind ``driver`` drivers."""

    arms: tuple[str, ...]
    driver: str = DEFAULT_DRIVER

    def __post_init__(self) -> None:
        check_driver(self.driver)

    @property
    def shared(self) -> bool:
        return self.driver == "shared"

    def command_channel(self, arm: str) -> str:
        return SHARED_COMMAND_CHANNEL if self.shared else arm_channels(arm).command

    def status_channel(self, arm: str) -> str:
        return SHARED_STATUS_CHANNEL if self.shared else arm_channels(arm).status

    def wrench_channel(self, arm: str) -> str:
        return arm_channels(arm).wrench

    def status_channels(self, arms: list[str] | tuple[str, ...] | None = None) -> list[str]:
        """The status channels of ``arms`` (default all), each once."""
        names = [self.status_channel(arm) for arm in (self.arms if arms is None else arms)]
        return list(dict.fromkeys(names))

    @property
    def joints(self) -> int:
        """Joints in one command or status message."""
        return NUM_JOINTS * len(self.arms) if self.shared else NUM_JOINTS

    def joint_slice(self, arm: str) -> slice:
        """Where arm ``arm``'s joints are in its messages."""
        offset = NUM_JOINTS * self.arms.index(arm) if self.shared else 0
        return slice(offset, offset + NUM_JOINTS)

    def describe(self) -> str:
        """One line for people: the layout and its channels."""
        if self.shared:
            order = ", ".join(f"{arm} at joints {self.joint_slice(arm).start + 1}-"
                              f"{self.joint_slice(arm).stop}" for arm in self.arms)
            return (f"one driver for the arms (kuka_driver --num_robots {len(self.arms)}): "
                    f"{SHARED_COMMAND_CHANNEL} / {SHARED_STATUS_CHANNEL} of {self.joints} "
                    f"joints, {order}")
        return "one driver per arm: IIWA_COMMAND_<ARM> / IIWA_STATUS_<ARM> of 7 joints"
