"""The force loop of one arm in contact, with the arm in it: a linear model sampled as it runs.

``coupled_dmp.controllers.stability.check_gains`` (the paper's Appendix) assumes that the tool
follows the DMP exactly and that the spring it presses is the only dynamics. On the station the
DMP's coupling passes through the differential IK (one controller sample late), the moving average
of the joint command and the station's interpolator (one plant step) to the joint servo (the
inverse-dynamics controller, ``q'' = kp e + kd e' + ki int e`` per joint), and the tool then meets
the environment, a spring with the contact model's damping. :class:`ForceLoop` is that chain
along one world axis, linearised at a contact posture:

- the arm: joint-space dynamics of the controller plant at ``q`` (mass matrix ``M``), the servo's
  gains, and the environment's force ``-(k p + b p') n`` on the tool, ``p`` the tool's travel along
  the unit axis ``n`` (m) and ``b = relaxation_time k`` (SAP's linear dissipation, the time summed
  over the two geometries; for Hunt-Crossley's, ``b = d F`` about a press of force ``F``, i.e. a
  relaxation time ``d F / k``); the desired joint motion for a commanded tool travel ``u`` along
  ``n`` is ``u J^+ [0; n]`` (orientation held, as the IK holds it);
- the command path at the plant step ``h``: the IK's output for the DMP's sample ``n`` reaches the
  moving average from the next plant step on, the average spans one controller period, the
  interpolator adds one plant step and a backward-difference velocity;
- the controller at the period ``T``: the force read just before each sample (the hold), the
  coupling ``C = c F`` at its level, the DMP's linear part stepped exactly with ``C`` held.

The loop is linear and periodic in ``T``; :meth:`ForceLoop.period_matrix` is its map over one
period and :meth:`ForceLoop.poles` its eigenvalues as continuous-time poles. :func:`check_arm_gains`
refuses gains whose loop is unstable or whose oscillatory poles are damped less than
``MIN_DAMPING_RATIO``. :meth:`ForceLoop.simulate` runs the same loop with Coulomb friction on the
tool's travel (``docs/contact_oscillation.md``: the relay that made the soft box's force ring).
Units: m, s, N, rad; frames: world.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable
from scipy.linalg import expm

from coupled_dmp.controllers.dmp import zoh_matrices
from coupled_dmp.controllers.stability import SCHEMES
from coupled_dmp.controllers.validation import require_finite, require_positive

#: Oscillatory closed-loop poles must have at least this damping ratio (unitless).
MIN_DAMPING_RATIO = 0.1
#: Poles slower than this (rad/s) are the DMP's own attractor, not the force loop's ringing.
SLOW_POLE_RAD_S = 1.0
#: The contact model's relaxation time summed over pad and object (s; 0.02 s each, objects.py and
#: models/tools/*.sdf): SAP's dissipation is this times the contact stiffness.
CONTACT_RELAXATION_TIME_S = 0.04
#: Hunt-Crossley dissipation of the tools and objects (s/m; 5 s/m on every geometry, so also their
#: combination), used by the "similar", "lagged" and "tamsi" approximations: pressed with a force
#: F the contact's damping is this times F, nothing at the touch.
CONTACT_HUNT_CROSSLEY_DISSIPATION_S_PER_M = 5.0


@dataclass(frozen=True)
class ArmAxis:
    """The arm at a posture, seen along one world axis.

    Attributes:
        mass_matrix: M(q) of the controller plant (n x n, kg m^2).
        axis_jacobian: ``n^T J_v`` of the tool tip (n,), m/rad.
        ik_direction: joint motion per metre of commanded tool travel along the axis with the
            orientation held, ``J^+ [0; n]`` (n,), rad/m.
        kp, ki, kd: the joint servo's gains (n,), 1/s^2, 1/s^3, 1/s.
        axis: the world axis (unit 3-vector).
        tool_mass: mass beyond the wrist sensor (kg), whose inertia the sensor reads.
    """

    mass_matrix: np.ndarray
    axis_jacobian: np.ndarray
    ik_direction: np.ndarray
    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    axis: np.ndarray
    tool_mass: float = 0.0

    @property
    def stiffness_n_per_m(self) -> float:
        """The servo's static stiffness at the tool along the axis, ``1 / (j (kp M)^-1 j^T)``
        (N/m; the integral term, which adds to it over seconds, left out)."""
        j = self.axis_jacobian
        return float(1.0 / (j @ np.linalg.solve(np.diag(self.kp) @ self.mass_matrix, j)))


def arm_axis(plant: MultibodyPlant, tool_frame: Frame, q: np.ndarray, axis: np.ndarray,
             kp: np.ndarray, ki: np.ndarray, kd: np.ndarray) -> ArmAxis:
    """The :class:`ArmAxis` of ``plant`` (an arm's controller plant) at joint positions ``q``
    (rad) along the world ``axis`` (normalised here), for a servo with gains ``kp, ki, kd``; the
    tool mass is that of ``tool_frame``'s body."""
    axis = np.asarray(axis, dtype=float)
    norm = float(np.linalg.norm(axis))
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f"axis must be a finite non-zero 3-vector, got {axis.tolist()!r}")
    axis = axis / norm
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.asarray(q, dtype=float))
    spatial = plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, tool_frame, np.zeros(3), plant.world_frame(),
        plant.world_frame())
    wanted = np.concatenate([np.zeros(3), axis])
    gains = [np.broadcast_to(np.asarray(g, dtype=float), (plant.num_velocities(),)).copy()
             for g in (kp, ki, kd)]
    return ArmAxis(mass_matrix=plant.CalcMassMatrix(context),
                   axis_jacobian=axis @ spatial[3:], ik_direction=np.linalg.pinv(spatial) @ wanted,
                   kp=gains[0], ki=gains[1], kd=gains[2], axis=axis,
                   tool_mass=float(tool_frame.body().default_mass()))


class ForceLoop:
    """The sampled force loop of one arm along one axis (see the module docstring).

    Args:
        arm: the arm at its contact posture.
        environment_stiffness: k of what the tool presses (N/m, > 0), alone (not in series with
            the arm: the arm is in the model).
        alpha_z, beta_z: the DMP's gains; tau: its temporal scaling (s).
        controller_period: T (s); plant_step: h (s); T is taken as a whole number of steps.
        level: one of ``coupled_dmp.controllers.stability.SCHEMES``; c2: its derivative gain (s).
        relaxation_time: the contact's dissipation time (s), ``b = relaxation_time k``.
        sensed: ``"wrench"``: the force read is the wrist sensor's, which adds the tool's inertia
            ``tool_mass p''`` (the plant's last step); ``"true"``: the environment's alone.
        reading_delay: 0, or 1: the coupling uses the force read one controller sample earlier
            (a controller that reads a robot's messages up to a period old at its tick; the LCM
            path of ``coupled_dmp.station.lcm.controller`` answers each status instead, 0).
    """

    def __init__(self, arm: ArmAxis, environment_stiffness: float, alpha_z: float,
                 beta_z: float, tau: float, controller_period: float, plant_step: float,
                 level: str = "velocity", c2: float = 0.0,
                 relaxation_time: float = CONTACT_RELAXATION_TIME_S, sensed: str = "wrench",
                 reading_delay: int = 0):
        self.arm = arm
        if reading_delay not in (0, 1) or isinstance(reading_delay, bool):
            raise ValueError(f"reading_delay must be 0 or 1 (samples), got {reading_delay!r}")
        self.reading_delay = reading_delay
        self.stiffness = require_positive("environment_stiffness", environment_stiffness)
        self.tau = require_positive("tau", tau)
        period = require_positive("controller_period", controller_period)
        self.plant_step = require_positive("plant_step", plant_step)
        self.steps = max(1, round(period / self.plant_step))
        self.period = self.steps * self.plant_step
        if level not in SCHEMES:
            raise ValueError(f"level must be one of {list(SCHEMES)}, got {level!r}")
        self.level = level
        self.c2 = require_finite("c2", c2) if level == "velocity_acceleration" else 0.0
        self.damping = require_finite("relaxation_time", relaxation_time) * self.stiffness
        if sensed not in ("wrench", "true"):
            raise ValueError(f"sensed must be 'wrench' or 'true', got {sensed!r}")
        self.read_mass = arm.tool_mass if sensed == "wrench" else 0.0
        self.dmp_a, self.dmp_b = zoh_matrices(require_positive("alpha_z", alpha_z),
                                              require_positive("beta_z", beta_z), self.tau,
                                              self.period)
        self._plant_a, self._plant_b = self._plant_matrices()
        n = arm.mass_matrix.shape[0]
        # State layout: plant [dq, dv, integral] (3n); DMP [Y, Z] along the axis, away from the
        # environment; previous coupling C_{n-1}; the IK output (commanded travel into the
        # environment) seen by the filter; the filter's last T/h - 1 inputs; the
        # interpolator's stored command and the one before; the travel rate before the last step;
        # with a reading delay, the force read at the sample before.
        self._n = n
        self._slices = {}
        start = 0
        for name, size in (("plant", 3 * n), ("dmp", 2), ("c_prev", 1), ("ik", 1),
                           ("delay", self.steps - 1), ("interp", 2), ("rate_prev", 1),
                           ("reading", reading_delay)):
            self._slices[name] = slice(start, start + size)
            start += size
        self.size = start

    # ------------------------------------------------------------------ pieces
    def _plant_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """ZOH over one plant step of ``[dq, dv, s]`` with inputs ``[u, u']`` (m, m/s)."""
        arm = self.arm
        n = arm.mass_matrix.shape[0]
        m_inv = np.linalg.inv(arm.mass_matrix)
        j = arm.axis_jacobian
        contact = m_inv @ np.outer(j, j)
        kp, ki, kd = np.diag(arm.kp), np.diag(arm.ki), np.diag(arm.kd)
        a = np.zeros((3 * n, 3 * n))
        b = np.zeros((3 * n, 2))
        a[:n, n:2 * n] = np.eye(n)
        a[n:2 * n, :n] = -kp - self.stiffness * contact
        a[n:2 * n, n:2 * n] = -kd - self.damping * contact
        a[n:2 * n, 2 * n:] = ki
        a[2 * n:, :n] = -np.eye(n)
        b[n:2 * n, 0] = kp @ arm.ik_direction
        b[n:2 * n, 1] = kd @ arm.ik_direction
        b[2 * n:, 0] = arm.ik_direction
        augmented = np.zeros((3 * n + 2, 3 * n + 2))
        augmented[:3 * n, :3 * n] = a
        augmented[:3 * n, 3 * n:] = b
        exponential = expm(augmented * self.plant_step)
        return exponential[:3 * n, :3 * n], exponential[:3 * n, 3 * n:]

    def travel(self, states: np.ndarray) -> np.ndarray:
        """The tool's travel p into the environment (m) of each column of ``states``."""
        return self.arm.axis_jacobian @ states[self._slices["plant"]][:self._n]

    def travel_rate(self, states: np.ndarray) -> np.ndarray:
        """The tool's speed p' into the environment (m/s) of each column of ``states``."""
        n = self._n
        return self.arm.axis_jacobian @ states[self._slices["plant"]][n:2 * n]

    def force(self, states: np.ndarray) -> np.ndarray:
        """The force read: the environment's push on the tool, ``k p + b p'`` (N), plus the
        tool's inertia over the last plant step with ``sensed="wrench"``, of each column."""
        rate = self.travel_rate(states)
        inertia = self.read_mass * (rate - states[self._slices["rate_prev"]][0]) / self.plant_step
        return self.stiffness * self.travel(states) + self.damping * rate + inertia

    def _controller_sample(self, states: np.ndarray, c: float, force: np.ndarray) -> np.ndarray:
        """The updates at a controller sample, in place: the DMP steps with C = c F held.
        Returns the IK's new output (the DMP's value before its step), which the filter sees
        from the next plant step on."""
        s = self._slices
        coupling = c * force
        dmp = states[s["dmp"]]
        u_y = np.zeros_like(coupling)
        u_z = np.zeros_like(coupling)
        if self.level == "acceleration":
            u_z = coupling
        else:
            u_y = coupling
            if self.level == "velocity_acceleration":
                u_z = self.c2 * (coupling - states[s["c_prev"]][0]) / self.period
        new_ik = -dmp[0].copy()
        states[s["dmp"]] = self.dmp_a @ dmp + np.outer(self.dmp_b[:, 0], u_y) + np.outer(
            self.dmp_b[:, 1], u_z)
        states[s["c_prev"]] = coupling
        return new_ik

    def _plant_step(self, states: np.ndarray, new_ik: np.ndarray | None = None) -> None:
        """One plant step, in place: filter (whose input is the IK output before this
        sample's update), interpolator, arm; then the IK output becomes ``new_ik`` if given."""
        s = self._slices
        ik = states[s["ik"]][0]
        interp = states[s["interp"]]
        command, previous = interp[0].copy(), interp[1].copy()
        if self.steps > 1:
            delay = states[s["delay"]]
            filtered = (delay.sum(axis=0) + ik) / self.steps
            states[s["delay"]] = np.vstack([delay[1:], ik[None, :]])
        else:
            filtered = ik
        states[s["rate_prev"]] = self.travel_rate(states)
        plant = states[s["plant"]]
        inputs = np.vstack([command, (command - previous) / self.plant_step])
        states[s["plant"]] = self._plant_a @ plant + self._plant_b @ inputs
        states[s["interp"]] = np.vstack([filtered, command])
        if new_ik is not None:
            states[s["ik"]] = new_ik

    def advance(self, states: np.ndarray, c: float, friction: float = 0.0) -> np.ndarray:
        """One controller period from a sample to the next, of each column of ``states``.

        With ``friction`` (N) > 0 the tool also meets Coulomb friction along its travel,
        ``-friction sign(p')``, in the force it reads and feels (nonlinear: one column only).
        Returns the force read at the sample (N), one per column.
        """
        force = self.force(states)
        if friction > 0.0:
            force = force + friction * np.sign(self.travel_rate(states))
        used = force
        if self.reading_delay:
            used = states[self._slices["reading"]][0].copy()
            states[self._slices["reading"]] = force
        new_ik = self._controller_sample(states, c, used)
        for step in range(self.steps):
            if friction > 0.0:
                self._apply_friction(states, friction)
            self._plant_step(states, new_ik if step == 0 else None)
        return force

    def _apply_friction(self, states: np.ndarray, friction: float) -> None:
        """Coulomb friction over one plant step as a joint-velocity change (impulse h F)."""
        s = self._slices
        n = self._n
        plant = states[s["plant"]]
        j = self.arm.axis_jacobian
        sign = np.sign(j @ plant[n:2 * n])
        impulse = -friction * sign * self.plant_step
        plant[n:2 * n] += np.outer(np.linalg.solve(self.arm.mass_matrix, j), impulse)

    # ------------------------------------------------------------------ analysis
    def period_matrix(self, c: float) -> np.ndarray:
        """The loop's linear map over one controller period (size x size), at gain c (m/N)."""
        states = np.eye(self.size)
        self.advance(states, float(c))
        return states

    def _eigenvalues(self, c: float) -> np.ndarray:
        return np.linalg.eigvals(self.period_matrix(c))

    def _poles_of(self, eigenvalues: np.ndarray) -> np.ndarray:
        eigenvalues = eigenvalues[np.abs(eigenvalues) > 1e-9]
        return np.log(eigenvalues.astype(complex)) / self.period

    @staticmethod
    def _least_damping_of(poles: np.ndarray) -> tuple[float, float]:
        ringing = poles[(np.abs(poles.imag) > 1e-6) & (np.abs(poles) > SLOW_POLE_RAD_S)]
        if ringing.size == 0:
            return 1.0, 0.0
        zeta = -ringing.real / np.abs(ringing)
        worst = int(np.argmin(zeta))
        return float(zeta[worst]), float(abs(ringing[worst].imag) / (2.0 * np.pi))

    def poles(self, c: float) -> np.ndarray:
        """Continuous-time equivalents ``log(lambda) / T`` (1/s) of the period map's
        eigenvalues, complex; eigenvalues at 0 (pure delays) are left out."""
        return self._poles_of(self._eigenvalues(c))

    def spectral_radius(self, c: float) -> float:
        """Largest |eigenvalue| of the period map; the loop is stable iff it is below 1."""
        return float(np.max(np.abs(self._eigenvalues(c))))

    def least_damping(self, c: float) -> tuple[float, float]:
        """``(zeta, frequency_hz)`` of the least damped oscillatory pole faster than
        ``SLOW_POLE_RAD_S``: damping ratio -Re(s)/|s| (negative when unstable) and its
        frequency Im(s)/2 pi; ``(1.0, 0.0)`` if there is none."""
        return self._least_damping_of(self.poles(c))

    def assess(self, c: float) -> tuple[float, float, float]:
        """``(spectral radius, zeta, frequency_hz)`` at gain c, from one eigen-decomposition:
        :meth:`spectral_radius` and :meth:`least_damping` together."""
        eigenvalues = self._eigenvalues(c)
        zeta, frequency = self._least_damping_of(self._poles_of(eigenvalues))
        return float(np.max(np.abs(eigenvalues))), zeta, frequency

    def acceptable(self, c: float, min_damping: float = MIN_DAMPING_RATIO) -> bool:
        """Stable, with every oscillatory pole damped at least ``min_damping``."""
        radius, zeta, _ = self.assess(c)
        return radius < 1.0 and zeta >= min_damping

    def largest_gain(self, min_damping: float = MIN_DAMPING_RATIO, c_max: float = 1e3) -> float:
        """The largest c (m/N) that :meth:`acceptable` accepts, by bisection from 0 (``inf`` if
        it accepts ``c_max``); assumes, as holds for these loops, that a larger gain only makes
        the loop worse."""
        if self.acceptable(c_max, min_damping):
            return float("inf")
        low, high = 0.0, 1e-6
        while self.acceptable(high, min_damping):
            low, high = high, high * 2.0
        for _ in range(50):
            middle = 0.5 * (low + high)
            if self.acceptable(middle, min_damping):
                low = middle
            else:
                high = middle
            if high - low <= 1e-4 * high:
                break
        return low

    def simulate(self, c: float, duration: float, friction: float = 0.0,
                 kick: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
        """Run the loop from rest with the DMP ``kick`` m away from the environment; returns
        the sample times (s) and the force read at each (N, about the equilibrium)."""
        states = np.zeros((self.size, 1))
        states[self._slices["dmp"].start] = kick
        samples = max(1, round(duration / self.period))
        forces = np.empty(samples)
        for index in range(samples):
            forces[index] = self.advance(states, float(c), friction)[0]
        return np.arange(samples) * self.period, forces


# ---------------------------------------------------------------------- the check
#: Radius of the pad's contact face (m, models/tools/pad.sdf).
PAD_FACE_RADIUS_M = 0.04
#: The pad's friction coefficient (models/tools/pad.sdf, dynamic).
PAD_FRICTION = 1.0
#: A predicted ripple of the force (standard deviation, N) above this is warned about.
RIPPLE_WARNING_N = 0.05


class ContactRippleWarning(UserWarning):
    """A task whose contact force is predicted to ring (friction on the walls of the pad's dent
    in a compliant box, see ``docs/contact_oscillation.md``)."""


@dataclass(frozen=True)
class ArmGainCheck:
    """Outcome of a passed :func:`check_arm_gains` along one axis.

    Attributes:
        axis: the world axis (unit 3-vector).
        c: the gain checked (m/N).
        arm_stiffness_n_per_m: the servo's static stiffness at the tool along the axis (N/m).
        damping_ratio: of the least damped oscillatory pole.
        ringing_hz: its frequency (Hz).
        c_limit: the largest c the check accepts (m/N).
        c_stable: the largest c with a stable loop (m/N).
    """

    axis: np.ndarray
    c: float
    arm_stiffness_n_per_m: float
    damping_ratio: float
    ringing_hz: float
    c_limit: float
    c_stable: float


def check_arm_gains(loop: ForceLoop, c: float, axis_name: str = "the axis",
                    min_damping: float = MIN_DAMPING_RATIO) -> ArmGainCheck:
    """Refuse a force gain ``c`` (m/N) whose loop ``loop`` is unstable or rings with a damping
    ratio below ``min_damping``; ``axis_name`` names the axis in the message.

    Raises:
        ValueError: naming c, the damping ratio and frequency it gives, the bound and the
            largest c the check accepts.
    """
    c = require_finite("c", c)
    radius, zeta, frequency = loop.assess(c)
    limit = loop.largest_gain(min_damping)
    stable = loop.largest_gain(0.0)
    arm_stiffness = loop.arm.stiffness_n_per_m
    if radius >= 1.0 or zeta < min_damping:
        state = (f"unstable (spectral radius {radius:.3f} over one period)" if radius >= 1.0
                 else f"badly underdamped (damping ratio {zeta:.3f} < {min_damping:g})")
        raise ValueError(
            f"c = {c!r} m/N is too large along {axis_name}: with the arm in the loop (servo "
            f"stiffness {arm_stiffness:.4g} N/m at the tool, the command path's delays, the "
            f"sensor reading the tool's {loop.arm.tool_mass:.3g} kg) against k = "
            f"{loop.stiffness:.4g} N/m at {1.0 / loop.period:g} Hz the force loop is {state}, "
            f"ringing at {frequency:.1f} Hz; it needs a damping ratio >= {min_damping:g}, "
            f"which holds up to c = {limit:.4g} m/N (stable up to {stable:.4g} m/N)")
    return ArmGainCheck(axis=loop.arm.axis.copy(), c=c,
                        arm_stiffness_n_per_m=arm_stiffness, damping_ratio=zeta,
                        ringing_hz=frequency, c_limit=limit, c_stable=stable)


def dent_wall_friction(force: float, stiffness: float, modulus_pa: float, half_depth_m: float,
                       box_friction: float, pad_radius_m: float = PAD_FACE_RADIUS_M,
                       pad_friction: float = PAD_FRICTION) -> float:
    """Coulomb friction (N) along the pressing direction on the rim of a pad pressed with
    ``force`` (N) into a compliant box of ``stiffness`` (N/m).

    The hydroelastic box is a pressure field fixed to the box, ``p = (E / H) s`` at depth ``s``
    (``modulus_pa`` E, ``half_depth_m`` H): its surface does not move with the pad, so the pad
    sunk ``d = force / stiffness`` slides along the walls of its own dent, of area
    ``2 pi R d`` at a mean pressure ``(E / H) d / 2``, with Drake's combined friction
    ``2 mu1 mu2 / (mu1 + mu2)``: ``mu (E / H) pi R d^2``.
    """
    if box_friction <= 0.0 or force <= 0.0:
        return 0.0
    mu = 2.0 * box_friction * pad_friction / (box_friction + pad_friction)
    depth = force / require_positive("stiffness", stiffness)
    return float(mu * modulus_pa / half_depth_m * np.pi * pad_radius_m * depth**2)


def ripple(signal: np.ndarray, sample_period: float) -> tuple[float, float]:
    """``(std, frequency_hz)`` of ``signal`` sampled every ``sample_period`` s: its standard
    deviation about its mean and its strongest frequency above 0 (0 for fewer than 4 samples)."""
    values = np.asarray(signal, dtype=float)
    values = values - values.mean()
    if values.size < 4:
        return float(values.std()), 0.0
    spectrum = np.abs(np.fft.rfft(values))
    frequencies = np.fft.rfftfreq(values.size, sample_period)
    return float(values.std()), float(frequencies[1 + int(np.argmax(spectrum[1:]))])


def predicted_ripple(loop: ForceLoop, c: float, friction: float,
                     duration: float = 4.0) -> tuple[float, float]:
    """``(std, frequency_hz)`` of the force read once the loop with Coulomb friction
    ``friction`` (N) along the travel has settled into its cycle (the last half of
    ``duration`` s); ``(0, 0)`` without friction."""
    if friction <= 0.0:
        return 0.0, 0.0
    times, forces = loop.simulate(c, duration, friction)
    return ripple(forces[times >= duration / 2.0], loop.period)
