"""Wrist force/torque sensors: the reaction force of the flange-tool weld, tared and noisy.

Each arm's tool is welded to ``iiwa_flange`` by a weld joint; the plant's reaction-force port gives
the spatial force ``F_CJc_Jc`` that the arm applies to the tool at the weld's child frame ``Jc``,
expressed in ``Jc``. In quasi-static conditions the environment's wrench on the tool is minus that
force minus the tool's weight, which is what a tared wrist sensor reads. :class:`WristSensors`
computes it at the tool's ``tool_tip`` frame ``T``, adds a constant bias and Gaussian noise in the
tool frame (where a real sensor has them) and rotates the result back to world.

Output per arm, ``<arm>.wrench`` (12): ``[torque_W (N m), force_W (N), torque_T (N m), force_T
(N)]``, the wrench the environment applies to the tool about ``tool_tip``, expressed in world W
and in the tool frame T. Inertial forces of the tool when it accelerates are read too, as on a real
sensor. ``<arm>.tool_pose`` (abstract ``RigidTransform``) is ``X_WT``.

Timing: with ``sample_rate_hz = 0`` the wrench is computed when it is evaluated (no per-step cost
when nobody reads it); the noise sample is indexed by the plant step ``round(t / time_step)``.
With a rate ``r > 0`` a periodic discrete update samples it at t = k / r and holds it. After
``simulator.AdvanceTo(t)`` the output holds the sample taken at the last multiple of ``1 / r``
strictly before t: Drake's simulator performs the events due at t itself when it next advances.
Before the plant's first step its reaction forces are all zeros; the sensor then reads zero (plus
bias and noise) rather than minus the tool's weight.

Noise: sample ``k`` of arm ``i`` is a pure function of ``(seed, i, k)`` (numpy's default
generator seeded by ``[seed, i, k // 4096]``, blocks cached), so the same seed gives the same
readings in any run, any context, in any order of evaluation. The seed is a numeric parameter of
the context (``set_seed``), so a harness can draw fresh noise per epoch without rebuilding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.systems.framework import BasicVector, Context, DiscreteStateIndex, LeafSystem

_NOISE_BLOCK = 4096


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors: ``np.cross`` without its axis handling (~1 us instead of ~15)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@dataclass(frozen=True)
class WristSensorSpec:
    """Constants of one arm's sensor, all in the tool body frame B (m, kg, N, N m).

    Attributes:
        arm_name: prefix of the ports ("left"/"right").
        joint_index: index of the flange-tool weld in the plant's reaction-force vector.
        body_index: index of the tool body in the plant's body-pose vector.
        X_BJc: pose of the weld's child frame Jc in B.
        X_BT: pose of ``tool_tip`` T in B.
        p_BoBcm_B: tool centre of mass in B (m).
        mass_kg: tool mass (kg).
    """

    arm_name: str
    joint_index: int
    body_index: int
    X_BJc: RigidTransform
    X_BT: RigidTransform
    p_BoBcm_B: np.ndarray
    mass_kg: float


class WristSensors(LeafSystem):
    """Tared, biased, noisy, sampled wrist wrenches and tool poses of all arms (one system).

    Input ports: ``reaction_forces`` (the plant's ``std::vector<SpatialForce>``) and
    ``body_poses`` (the plant's ``std::vector<RigidTransform>``). Output ports per arm:
    ``<arm>.wrench`` (12) and ``<arm>.tool_pose`` (``RigidTransform``). See the module docstring.
    """

    def __init__(
        self,
        specs: list[WristSensorSpec],
        gravity_W: np.ndarray,
        plant_time_step: float,
        force_noise_std_n: float = 0.0,
        torque_noise_std_nm: float = 0.0,
        force_bias_n: np.ndarray | list[float] = (0.0, 0.0, 0.0),
        torque_bias_nm: np.ndarray | list[float] = (0.0, 0.0, 0.0),
        sample_rate_hz: float = 0.0,
        seed: int = 0,
    ) -> None:
        super().__init__()
        self._specs = list(specs)
        gravity_W = np.asarray(gravity_W, dtype=float)
        # Per arm, expressed in B: weight f_g (in W), lever arms from Jc to the COM and to T.
        self._weights_W = [spec.mass_kg * gravity_W for spec in self._specs]
        self._p_JcBcm_B = [spec.p_BoBcm_B - spec.X_BJc.translation() for spec in self._specs]
        self._p_JcT_B = [spec.X_BT.translation() - spec.X_BJc.translation() for spec in self._specs]
        self._R_BJc = [spec.X_BJc.rotation().matrix() for spec in self._specs]
        self._R_BT = [spec.X_BT.rotation().matrix() for spec in self._specs]
        self._bias = np.concatenate([np.asarray(torque_bias_nm, float),
                                     np.asarray(force_bias_n, float)])
        self._noise_std = np.array([torque_noise_std_nm] * 3 + [force_noise_std_n] * 3, float)
        self._has_noise = bool(np.any(self._noise_std > 0.0))
        self._noise_blocks: dict[tuple[int, int, int], np.ndarray] = {}
        self._plant_time_step = float(plant_time_step)
        self._sample_period = 1.0 / sample_rate_hz if sample_rate_hz > 0.0 else 0.0

        self._reaction_port = self.DeclareAbstractInputPort(
            "reaction_forces", Value[list[SpatialForce]]([]))
        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", Value[list[RigidTransform]]([]))
        self._seed_index = self.DeclareNumericParameter(BasicVector([float(seed)]))
        inputs = {self.input_port_ticket(self._reaction_port.get_index()),
                  self.input_port_ticket(self._poses_port.get_index())}

        if self._sample_period > 0.0:
            for spec in self._specs:
                self.DeclareDiscreteState(12)
            self.DeclarePeriodicDiscreteUpdateEvent(self._sample_period, 0.0, self._sample)
            for index, spec in enumerate(self._specs):
                self.DeclareStateOutputPort(f"{spec.arm_name}.wrench", DiscreteStateIndex(index))
        else:
            prerequisites = inputs | {self.time_ticket(), self.all_parameters_ticket()}
            for index, spec in enumerate(self._specs):
                self.DeclareVectorOutputPort(
                    f"{spec.arm_name}.wrench", 12,
                    lambda context, output, i=index: output.SetFromVector(
                        self._measure(context, i, self._sample_index(context))),
                    prerequisites_of_calc=prerequisites)
        poses_ticket = {self.input_port_ticket(self._poses_port.get_index())}
        for index, spec in enumerate(self._specs):
            self.DeclareAbstractOutputPort(
                f"{spec.arm_name}.tool_pose", lambda: AbstractValue.Make(RigidTransform()),
                lambda context, output, i=index: output.set_value(self._tool_pose(context, i)),
                prerequisites_of_calc=poses_ticket)

    # --------------------------------------------------------------------------------------------

    def set_seed(self, context: Context, seed: int) -> None:
        """Sets the noise seed in this system's ``context`` (its own, not the root's)."""
        context.get_mutable_numeric_parameter(self._seed_index).SetAtIndex(0, float(seed))

    def true_wrench(self, context: Context, arm_index: int) -> np.ndarray:
        """Noise- and bias-free wrench [torque_W, force_W, torque_T, force_T] now (N m, N)."""
        torque_W, force_W, R_WT = self._environment_wrench(context, arm_index)
        return np.concatenate([torque_W, force_W, R_WT.T @ torque_W, R_WT.T @ force_W])

    # --------------------------------------------------------------------------------------------

    def _sample_index(self, context: Context) -> int:
        period = self._sample_period or self._plant_time_step
        return int(round(context.get_time() / period))

    def _tool_pose(self, context: Context, arm_index: int) -> RigidTransform:
        X_WB = self._poses_port.Eval(context)[self._specs[arm_index].body_index]
        return X_WB @ self._specs[arm_index].X_BT

    def _environment_wrench(
        self, context: Context, arm_index: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(torque about T in W, force in W, R_WT) of the environment's wrench on the tool."""
        spec = self._specs[arm_index]
        R_WB = self._poses_port.Eval(context)[spec.body_index].rotation().matrix()
        R_WT = R_WB @ self._R_BT[arm_index]
        # F_CJc_Jc: the arm's wrench on the tool at Jc, expressed in Jc. It is all zeros until
        # the plant has taken its first step (sampled output ports): report zero then.
        coeffs = self._reaction_port.Eval(context)[spec.joint_index].get_coeffs()
        if not coeffs.any():
            return np.zeros(3), np.zeros(3), R_WT
        R_WJc = R_WB @ self._R_BJc[arm_index]
        # Minus (the arm's wrench + the tool's weight, both about Jc) is, quasi-statically, the
        # environment's wrench on the tool about Jc.
        weight_W = self._weights_W[arm_index]
        force_W = -(R_WJc @ coeffs[3:] + weight_W)
        torque_Jc_W = -(R_WJc @ coeffs[:3]
                        + _cross(R_WB @ self._p_JcBcm_B[arm_index], weight_W))
        torque_T_W = torque_Jc_W - _cross(R_WB @ self._p_JcT_B[arm_index], force_W)
        return torque_T_W, force_W, R_WT

    def _noise(self, context: Context, arm_index: int, sample_index: int) -> np.ndarray:
        seed = int(context.get_numeric_parameter(self._seed_index).GetAtIndex(0))
        block, row = divmod(sample_index, _NOISE_BLOCK)
        key = (seed, arm_index, block)
        table = self._noise_blocks.get(key)
        if table is None:
            if len(self._noise_blocks) > 8 * len(self._specs):
                self._noise_blocks.clear()
            generator = np.random.default_rng([seed, arm_index, block])
            table = generator.standard_normal((_NOISE_BLOCK, 6))
            self._noise_blocks[key] = table
        return table[row] * self._noise_std

    def _measure(self, context: Context, arm_index: int, sample_index: int) -> np.ndarray:
        torque_W, force_W, R_WT = self._environment_wrench(context, arm_index)
        reading_T = np.concatenate([R_WT.T @ torque_W, R_WT.T @ force_W]) + self._bias
        if self._has_noise:
            reading_T += self._noise(context, arm_index, sample_index)
        return np.concatenate([R_WT @ reading_T[:3], R_WT @ reading_T[3:], reading_T])

    def _sample(self, context: Context, discrete_state) -> None:
        sample_index = self._sample_index(context)
        for index in range(len(self._specs)):
            discrete_state.get_mutable_vector(index).SetFromVector(
                self._measure(context, index, sample_index))
