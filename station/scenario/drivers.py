"""Each arm's joint servo: Drake's simulated iiwa driver, set by the scenario's ``model_drivers``.

The station drives every arm with Drake's own ``SimIiwaDriver`` (``pydrake.manipulation``), built
from the arm's entry in ``Scenario.model_drivers``: an ``IiwaDriver`` config, the type Drake's
``examples/hardware_sim`` scenarios use (``model_drivers: {left: !IiwaDriver {...}}``). Inside the
driver, a ``StateInterpolatorWithDiscreteDerivative`` at ``lcm_status_period`` turns the position
command into a desired state, an ``InverseDynamicsController`` on the arm's controller plant
follows it with ``kp = desired_kp_gains`` (1/s^2), ``ki = 1`` (1/s^3) and ``kd = 2 sqrt(kp)``
(1/s) (measured: :func:`driver_gains` gives what the driver applies), and the joint torques are
limited to the iiwa 14's ratings (``IIWA14_TORQUE_LIMITS_NM``). Its ports carry the driver's names
(``position`` in; ``position_commanded``, ``position_measured``, ``velocity_estimated``,
``state_estimated``, ``torque_commanded``, ``torque_measured``, ``torque_external`` out), which
the station exports under the arm's name.

What the station supports of the config (:func:`check_driver` says so by field and value):

- ``control_mode``: "position_only" (the controllers command joint positions only).
- ``desired_kp_gains``: seven positive values, or unset for the driver's own
  (``DRIVER_DEFAULT_KP``, "from the FRI driver").
- ``lcm_status_period``: the driver's interpolator period (s). It must equal the plant's step:
  the servo then follows the station's smoothed command every plant step, which is what
  :mod:`coupled_dmp.station.loop.force_loop` (the gain check) models. Over LCM the station's status
  messages go out every 5 ms whatever this is (``coupled_dmp.station.lcm.robot``).
- ``lcm_bus``: the bus of ``Scenario.lcm_buses`` that ``coupled-dmp sim-hardware`` and
  ``coupled-dmp run --lcm-url`` use when no ``--lcm-url`` is given; every arm on one bus.
- ``ext_joint_filter_tau``: time constant (s) of the low-pass filter on ``torque_external``.
- ``hand_model_name``, ``arm_child_frame_name``, ``gripper_parent_frame_name``: left unset (or
  the hand set to the arm's tool, ``<arm>_tool``): the station welds the tool itself and builds
  the controller plant with it.
"""

import numpy as np
from pydrake.manipulation import IiwaDriver

from coupled_dmp.controllers.validation import require, require_one_of, require_positive
from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.scenario.schema import Scenario

#: The control modes the station's arms can be driven in.
DRIVER_CONTROL_MODES: tuple[str, ...] = ("position_only",)
#: ``SimIiwaDriver``'s proportional gains (1/s^2) when ``desired_kp_gains`` is unset.
DRIVER_DEFAULT_KP: tuple[float, ...] = (2000.0, 1500.0, 1500.0, 1500.0, 1500.0, 500.0, 500.0)
#: The joint torque limits ``SimIiwaDriver`` applies (N m), joint 1 first.
IIWA14_TORQUE_LIMITS_NM: tuple[float, ...] = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)
#: The bus name Drake's configs use when none is given.
DEFAULT_LCM_BUS = "default"
#: LCM's (and Drake's) default URL: UDP multicast, kept on the machine.
DRAKE_DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"


def position_driver(kp: float | list[float], interpolator_period_s: float) -> IiwaDriver:
    """An ``IiwaDriver`` config the station accepts: position only, ``kp`` (1/s^2; one value or
    seven), the interpolator every ``interpolator_period_s`` (s, the plant's step)."""
    gains = np.broadcast_to(np.asarray(kp, dtype=float), (NUM_ARM_JOINTS,)).copy()
    return IiwaDriver(control_mode="position_only", desired_kp_gains=gains,
                      lcm_status_period=float(interpolator_period_s))


def driver_gains(driver: IiwaDriver) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The joint servo's ``(kp, ki, kd)`` (1/s^2, 1/s^3, 1/s; seven values each) that
    ``SimIiwaDriver`` applies for ``driver``."""
    if driver.desired_kp_gains is None:
        kp = np.asarray(DRIVER_DEFAULT_KP, dtype=float)
    else:
        kp = np.asarray(driver.desired_kp_gains, dtype=float).reshape(-1)
    return kp, np.ones(kp.size), 2.0 * np.sqrt(kp)


def check_driver(path: str, driver: object, arm_name: str, plant_time_step_s: float,
                 lcm_buses: dict) -> None:
    """Raises ``ValueError`` naming ``path`` (``model_drivers.<arm>``), the field and its value if
    the station cannot drive ``arm_name`` with ``driver`` (see the module docstring)."""
    require(isinstance(driver, IiwaDriver), path, type(driver).__name__,
            "an !IiwaDriver (the station's arms are iiwas)")
    require_one_of(f"{path}.control_mode (the controllers command positions only)",
                   driver.control_mode, DRIVER_CONTROL_MODES)
    if driver.desired_kp_gains is not None:
        kp = np.asarray(driver.desired_kp_gains, dtype=float).reshape(-1)
        require(kp.size == NUM_ARM_JOINTS and bool(np.all(np.isfinite(kp)))
                and bool(np.all(kp > 0.0)), f"{path}.desired_kp_gains", kp.tolist(),
                f"{NUM_ARM_JOINTS} finite values > 0")
    period = driver.lcm_status_period
    require(bool(np.isfinite(period)) and abs(period - plant_time_step_s) <= 1e-12,
            f"{path}.lcm_status_period", period,
            f"plant_config.time_step ({plant_time_step_s} s: the driver's interpolator runs "
            "every plant step, as the gain check models)")
    require_positive(f"{path}.ext_joint_filter_tau (s)", driver.ext_joint_filter_tau)
    require_one_of(f"{path}.hand_model_name (the station welds the arm's tool itself)",
                   driver.hand_model_name, ("", f"{arm_name}_tool"))
    for name in ("arm_child_frame_name", "gripper_parent_frame_name"):
        require(getattr(driver, name) is None, f"{path}.{name}", getattr(driver, name),
                "left unset (the station welds the tool to iiwa_flange)")
    require_one_of(f"{path}.lcm_bus (a bus of lcm_buses, or the default)", driver.lcm_bus,
                   (DEFAULT_LCM_BUS, *sorted(lcm_buses)))


def scenario_lcm_url(scenario: Scenario) -> str:
    """The LCM URL of the bus the scenario's drivers name (``model_drivers.<arm>.lcm_bus``, a key
    of ``lcm_buses``; "default" without an entry is Drake's default URL), for
    ``coupled-dmp sim-hardware`` / ``run`` without ``--lcm-url``. Raises ``ValueError`` naming the
    field if the arms name different buses (the station serves every arm on one bus)."""
    buses = {arm_name: scenario.model_drivers[arm_name].lcm_bus for arm_name in scenario.arms}
    if len(set(buses.values())) != 1:
        raise ValueError("model_drivers.<arm>.lcm_bus must name one bus for every arm (the "
                         f"station serves all arms on one bus), got {buses}")
    bus = next(iter(buses.values()))
    if bus in scenario.lcm_buses:
        return scenario.lcm_buses[bus].lcm_url
    return DRAKE_DEFAULT_LCM_URL
