"""Wrist force/torque sensors: the reaction force of the flange-tool weld, with the tool's weight,
an offset and noise, as a real sensor reads it.

Each arm's tool is welded to ``iiwa_flange`` by a weld joint; the plant's reaction-force port gives
the spatial force ``F_CJc_Jc`` that the arm applies to the tool at the weld's child frame ``Jc``,
expressed in ``Jc``. Minus that force is what a raw wrist sensor reads: in quasi-static conditions
the environment's wrench on the tool plus the tool's own weight. :class:`WristSensors` computes it
at the tool's ``tool_tip`` frame ``T`` (with ``reads_tool_weight`` false, less the tool's weight:
the environment's wrench alone, as from a sensor whose driver compensates its tool), adds a
constant bias (the sensor's offset, which a tare takes out) and Gaussian noise in the tool frame
(where a real sensor has them) and rotates the result back to world.

Output per arm, ``<arm>.wrench`` (12): ``[torque_W (N m), force_W (N), torque_T (N m), force_T
(N)]``, that reading about ``tool_tip``, expressed in world W and in the tool frame T. Inertial
forces of the tool when it accelerates are read too, as on a real sensor.
:func:`tool_weight_wrench` gives the weight's part at a tool orientation, which the controllers
take out (``coupled_dmp.station.loop.arm_controller``). ``<arm>.tool_pose`` (abstract
``RigidTransform``) is ``X_WT``.

``<arm>.true_force`` (3, N, world) is the physical force everything but the arm applies to the
tool, from the plant alone: Newton on the tool body, ``F = m (a_Bcm - g) - F_arm``, with the
weld's reaction ``F_arm`` (the arm's force on the tool) and the centre of mass's acceleration
from the plant's body accelerations and velocities. It is the sum of the contact forces on the
tool (contact results) and of the force of a held object through its weld joint or constraint;
it carries no noise, bias or sampling, and not the tool's inertia that the sensor reads. It needs
the inputs ``body_spatial_accelerations`` and ``body_spatial_velocities`` (the plant's), which
nothing else reads.

Timing: with ``sample_rate_hz = 0`` the wrench is computed when it is evaluated (no per-step cost
when nobody reads it); the noise sample is indexed by the plant step ``floor(t / time_step)``.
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

import math
from dataclasses import dataclass
from operator import add, mul

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialAcceleration, SpatialForce, SpatialVelocity
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiscreteStateIndex,
    LeafSystem,
)

_NOISE_BLOCK = 4096


def _skew(p: np.ndarray) -> np.ndarray:
    """The matrix [p]x with [p]x v = p x v."""
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def _wrench_maps(spec: WristSensorSpec) -> tuple[np.ndarray, np.ndarray]:
    """Constant maps (6x6, 6x3) from the weld's reaction coefficients ``[tau, f]`` (F_CJc_Jc, in
    Jc) and the tool's weight f_g in B to the environment's wrench on the tool ``[torque about
    T, force]``, both expressed in T.

    Quasi-statically the environment's wrench is minus (the arm's wrench + the weight), both
    about Jc: in B, ``force = -(R_BJc f + f_g)`` and, about T,
    ``torque = -(R_BJc tau + p_JcBcm x f_g) - p_JcT x force``.
    """
    R_BJc = spec.X_BJc.rotation().matrix()
    R_TB = spec.X_BT.rotation().matrix().T
    p_JcBcm_B = np.asarray(spec.p_BoBcm_B, float) - spec.X_BJc.translation()
    p_JcT_B = spec.X_BT.translation() - spec.X_BJc.translation()
    reaction_map = np.zeros((6, 6))
    reaction_map[:3, :3] = -R_TB @ R_BJc
    reaction_map[:3, 3:] = R_TB @ _skew(p_JcT_B) @ R_BJc
    reaction_map[3:, 3:] = -R_TB @ R_BJc
    weight_map = np.vstack([R_TB @ (_skew(p_JcT_B) - _skew(p_JcBcm_B)), -R_TB])
    return reaction_map, weight_map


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
        reads_tool_weight: bool = False,
    ) -> None:
        super().__init__()
        self._reads_tool_weight = bool(reads_tool_weight)
        self._specs = list(specs)
        gravity_W = np.asarray(gravity_W, dtype=float)
        # Per arm: the tool's weight f_g (in W), R_BT, and the constant maps from the weld's
        # reaction coefficients and the weight in B to the environment's wrench in T (see
        # ``_wrench_maps``), so that a reading costs a handful of small products.
        self._weights_W = [spec.mass_kg * gravity_W for spec in self._specs]
        self._R_BT = [spec.X_BT.rotation().matrix() for spec in self._specs]
        self._maps = [_wrench_maps(spec) for spec in self._specs]
        # The same constants as Python floats for ``_world_and_tool`` (rows of the maps and
        # of R_BT), which keeps numpy's per-call cost off a reading (docs/performance.md).
        self._float_constants = [
            (reaction_map.tolist(), weight_map.tolist(), weight_W.tolist(), R_BT.tolist())
            for (reaction_map, weight_map), weight_W, R_BT in zip(
                self._maps, self._weights_W, self._R_BT)
        ]
        # For ``true_force``: R_BJc's rows, the centre of mass in B and the mass, as floats.
        self._true_force_constants = [
            (spec.X_BJc.rotation().matrix().tolist(),
             np.asarray(spec.p_BoBcm_B, dtype=float).tolist(), float(spec.mass_kg))
            for spec in self._specs
        ]
        self._bias = np.concatenate([np.asarray(torque_bias_nm, float),
                                     np.asarray(force_bias_n, float)])
        self._noise_std = np.array([torque_noise_std_nm] * 3 + [force_noise_std_n] * 3, float)
        self._bias_values = self._bias.tolist()
        self._has_noise = bool(np.any(self._noise_std > 0.0))
        self._noise_blocks: dict[tuple[int, int, int], np.ndarray] = {}
        self._plant_time_step = float(plant_time_step)
        self._sample_period = 1.0 / sample_rate_hz if sample_rate_hz > 0.0 else 0.0

        self._reaction_port = self.DeclareAbstractInputPort(
            "reaction_forces", Value[list[SpatialForce]]([]))
        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", Value[list[RigidTransform]]([]))
        self._accelerations_port = self.DeclareAbstractInputPort(
            "body_spatial_accelerations", Value[list[SpatialAcceleration]]([]))
        self._velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities", Value[list[SpatialVelocity]]([]))
        self._seed_index = self.DeclareNumericParameter(BasicVector([float(seed)]))
        inputs = {self.input_port_ticket(self._reaction_port.get_index()),
                  self.input_port_ticket(self._poses_port.get_index())}

        if self._sample_period > 0.0:
            for _ in self._specs:
                self.DeclareDiscreteState(12)
            self.DeclarePeriodicDiscreteUpdateEvent(self._sample_period, 0.0, self._sample)
            for index, spec in enumerate(self._specs):
                self.DeclareStateOutputPort(f"{spec.arm_name}.wrench", DiscreteStateIndex(index))
        else:
            self._declare_per_arm("wrench", 12, self._measure,
                                  inputs | {self.time_ticket(), self.all_parameters_ticket()})
        self._declare_per_arm("true_force", 3, self.true_force, inputs | {
            self.input_port_ticket(self._accelerations_port.get_index()),
            self.input_port_ticket(self._velocities_port.get_index())})
        poses_ticket = {self.input_port_ticket(self._poses_port.get_index())}
        for index, spec in enumerate(self._specs):
            self.DeclareAbstractOutputPort(
                f"{spec.arm_name}.tool_pose", lambda: AbstractValue.Make(RigidTransform()),
                lambda context, output, i=index: output.set_value(self._tool_pose(context, i)),
                prerequisites_of_calc=poses_ticket)

    def _declare_per_arm(self, suffix: str, size: int, calc, prerequisites: set) -> None:
        """One vector output port ``<arm>.<suffix>`` per arm, computed by ``calc(context, i)``."""
        for index, spec in enumerate(self._specs):
            self.DeclareVectorOutputPort(
                f"{spec.arm_name}.{suffix}", size,
                lambda context, output, i=index: output.SetFromVector(calc(context, i)),
                prerequisites_of_calc=prerequisites)

    # --------------------------------------------------------------------------------------------

    @property
    def has_noise(self) -> bool:
        """Whether the readings draw noise (a force or torque standard deviation above 0), so
        that they depend on the seed."""
        return self._has_noise

    def set_seed(self, context: Context, seed: int) -> None:
        """Sets the noise seed in this system's ``context`` (its own, not the root's)."""
        context.get_mutable_numeric_parameter(self._seed_index).SetAtIndex(0, float(seed))

    def true_force(self, context: Context, arm_index: int) -> list[float]:
        """The physical force (N, world, 3 floats) on the tool from everything but the arm, now
        (see the module docstring); zero before the plant's first step, as the wrench."""
        spec = self._specs[arm_index]
        coeffs = self._reaction_port.Eval(context)[spec.joint_index].get_coeffs().tolist()
        if not any(coeffs):
            return [0.0, 0.0, 0.0]
        R_WB = self._poses_port.Eval(context)[spec.body_index].rotation().matrix().tolist()
        R_BJc, p_BoBcm_B, mass = self._true_force_constants[arm_index]
        # The arm's force on the tool, F_CJc_Jc's force turned to B, then to W (R_WJc = R_WB
        # R_BJc); the centre of mass's offset from Bo in W. On floats: np.cross and 3x3
        # products cost tens of microseconds a call, and this runs every controller sample.
        force_arm_B = [sum(map(mul, row, coeffs[3:])) for row in R_BJc]
        force_arm_W = [sum(map(mul, row, force_arm_B)) for row in R_WB]
        p_BoBcm_W = [sum(map(mul, row, p_BoBcm_B)) for row in R_WB]
        acceleration = self._accelerations_port.Eval(context)[spec.body_index]
        omega = self._velocities_port.Eval(context)[spec.body_index].rotational().tolist()
        # a_Bcm = a_Bo + alpha x p + omega x (omega x p).
        alpha_cross_p = _cross(acceleration.rotational().tolist(), p_BoBcm_W)
        centripetal = _cross(omega, _cross(omega, p_BoBcm_W))
        weight = self._float_constants[arm_index][2]
        return [mass * (a + b + c) - w - f for a, b, c, w, f in zip(
            acceleration.translational().tolist(), alpha_cross_p, centripetal, weight,
            force_arm_W)]

    def true_wrench(self, context: Context, arm_index: int) -> np.ndarray:
        """Noise- and bias-free wrench [torque_W, force_W, torque_T, force_T] of the environment
        alone (the tool's weight never in it) now (N m, N)."""
        return np.array(self._world_and_tool(context, arm_index, bias=None))

    # --------------------------------------------------------------------------------------------

    def _sample_index(self, context: Context) -> int:
        """The index of the reading: of the sensor's sample, or (unsampled) of the plant step
        whose state is read, also between steps (the loop's holds read just before a
        controller sample)."""
        period = self._sample_period or self._plant_time_step
        return int(math.floor(context.get_time() / period + 1e-6))

    def _tool_pose(self, context: Context, arm_index: int) -> RigidTransform:
        X_WB = self._poses_port.Eval(context)[self._specs[arm_index].body_index]
        return X_WB @ self._specs[arm_index].X_BT

    def _world_and_tool(self, context: Context, arm_index: int, bias: list[float] | None,
                        noise: list[float] | None = None, with_weight: bool = False
                        ) -> list[float]:
        """[torque_W, force_W, torque_T, force_T] of the environment's wrench on the tool (with
        the tool's weight when ``with_weight``: minus the arm's wrench; plus ``bias`` and
        ``noise``, both in T, when given), as 12 floats."""
        spec = self._specs[arm_index]
        R_WB = self._poses_port.Eval(context)[spec.body_index].rotation().matrix().tolist()
        # F_CJc_Jc: the arm's wrench on the tool at Jc, expressed in Jc. It is all zeros until
        # the plant has taken its first step (sampled output ports): report zero then.
        coeffs = self._reaction_port.Eval(context)[spec.joint_index].get_coeffs().tolist()
        reaction_map, weight_map, weight_W, R_BT = self._float_constants[arm_index]
        if any(coeffs):
            # [torque about T, force] in T (``_wrench_maps``).
            reading = [sum(map(mul, reaction_row, coeffs)) for reaction_row in reaction_map]
            if not with_weight:
                # The environment's wrench alone: the tool weight's part, from the weight in B
                # (R_WB^T f_g), taken out.
                weight_B = [sum(map(mul, column, weight_W)) for column in zip(*R_WB)]
                reading = [value + sum(map(mul, weight_row, weight_B))
                           for value, weight_row in zip(reading, weight_map)]
        else:
            reading = [0.0] * 6
        if bias is not None:
            reading = list(map(add, reading, bias))
        if noise is not None:
            reading = list(map(add, reading, noise))
        # To world: R_WT = R_WB R_BT applied to the torque and to the force.
        world = []
        for part in (reading[:3], reading[3:]):
            in_B = [sum(map(mul, row, part)) for row in R_BT]
            world += [sum(map(mul, row, in_B)) for row in R_WB]
        return world + reading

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

    def _measure(self, context: Context, arm_index: int,
                 sample_index: int | None = None) -> list[float]:
        noise = None
        if self._has_noise:
            if sample_index is None:
                sample_index = self._sample_index(context)
            noise = self._noise(context, arm_index, sample_index).tolist()
        return self._world_and_tool(context, arm_index, self._bias_values, noise,
                                    self._reads_tool_weight)

    def _sample(self, context: Context, discrete_state) -> None:
        sample_index = self._sample_index(context)
        for index in range(len(self._specs)):
            discrete_state.get_mutable_vector(index).SetFromVector(
                self._measure(context, index, sample_index))


def _cross(a: list[float], b: list[float]) -> list[float]:
    """The cross product a x b of two 3-vectors given as lists of floats."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def tool_weight_wrench(mass_kg: float, p_TC_T: np.ndarray, R_WT: np.ndarray,
                       gravity_W: np.ndarray) -> np.ndarray:
    """The wrench of a tool's own weight ``[torque about T (N m), force (N)]``, expressed in the
    tool frame T, at the tool's orientation ``R_WT`` (3x3): the weight ``mass_kg * gravity_W``
    (N, world) at the centre of mass ``p_TC_T`` (m, from T, in T). A raw wrist sensor's reading
    is the environment's wrench on the tool plus this."""
    force_T = np.asarray(R_WT, dtype=float).T @ (float(mass_kg) * np.asarray(gravity_W, float))
    # The controller reads it at every sample: the cross product on floats (np.cross on
    # 3-vectors costs tens of microseconds a call; the same products and differences).
    torque_T = _cross(np.asarray(p_TC_T, dtype=float).tolist(), force_T.tolist())
    return np.concatenate([torque_T, force_T])
