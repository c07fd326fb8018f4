"""The orientation DMP on unit quaternions and the pose DMP on one phase."""

import math

import numpy as np
import pytest

from coupled_dmp.controllers import DMP
from coupled_dmp.controllers.orientation import (
    OrientationDMP,
    PoseDMP,
    minimum_jerk_orientation,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
    rotation_vector_between,
)

DURATION_S = 5.0
TIMES = np.linspace(0.0, DURATION_S, 5001)
AXIS = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
START = quaternion_exp(np.array([0.1, -0.2, 0.3]))
GOAL = quaternion_multiply(quaternion_exp(AXIS * math.radians(70.0) / 2.0), START)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.linalg.norm(rotation_vector_between(a, b), axis=-1))


def test_log_and_exp_invert_each_other_and_take_the_short_way():
    rng = np.random.default_rng(0)
    vectors = rng.uniform(-1.5, 1.5, (100, 3))  # rotations of up to 2 |r| < pi
    vectors = vectors[np.linalg.norm(vectors, axis=1) < math.pi / 2]
    np.testing.assert_allclose(quaternion_log(quaternion_exp(vectors)), vectors, atol=1e-12)
    q = quaternion_exp(vectors)
    np.testing.assert_allclose(quaternion_log(-q), vectors, atol=1e-12)
    identity = quaternion_multiply(q, quaternion_conjugate(q))
    np.testing.assert_allclose(identity, np.tile([1.0, 0.0, 0.0, 0.0], (len(q), 1)), atol=1e-12)
    assert np.allclose(quaternion_exp(np.zeros(3)), [1.0, 0.0, 0.0, 0.0])


def test_the_minimum_jerk_rotation_turns_about_one_axis_with_its_angular_velocity():
    q, omega, omega_dot = minimum_jerk_orientation(START, GOAL, DURATION_S, TIMES)
    assert _angle_deg(q[-1], GOAL) < 1e-9 and _angle_deg(q[0], START) < 1e-9
    # Integrating omega by the exponential map reproduces the path.
    dt = TIMES[1] - TIMES[0]
    integrated = [START]
    for k in range(len(TIMES) - 1):
        mean = 0.5 * (omega[k] + omega[k + 1])
        integrated.append(quaternion_multiply(quaternion_exp(0.5 * dt * mean), integrated[-1]))
    assert _angle_deg(np.array(integrated), q).max() < 1e-4
    np.testing.assert_allclose(np.cross(omega, AXIS), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.gradient(omega, TIMES, axis=0)[1:-1], omega_dot[1:-1],
                               atol=2e-5)


@pytest.mark.parametrize("derivatives", ["given", "finite differences"])
def test_a_fit_reproduces_the_demonstration_and_reaches_the_goal(derivatives):
    q, omega, omega_dot = minimum_jerk_orientation(START, GOAL, DURATION_S, TIMES)
    dmp = OrientationDMP(n_kernels=30)
    if derivatives == "given":
        dmp.fit(TIMES, q, omega, omega_dot)
    else:
        dmp.fit(TIMES, q)
    assert dmp.tau == pytest.approx(DURATION_S)
    times, path = dmp.rollout(1e-3)
    assert times[-1] == pytest.approx(DURATION_S)
    rms = math.sqrt(np.mean(_angle_deg(path, q) ** 2))
    assert rms < 0.05  # measured 0.0082 deg (target 0.05 deg)
    assert _angle_deg(path[-1], GOAL) < 0.01  # measured 0.0019 deg
    np.testing.assert_allclose(np.linalg.norm(path, axis=1), 1.0, atol=1e-12)
    # After the motion the attractor holds the goal.
    _, held = dmp.rollout(1e-3, duration=2.0 * DURATION_S)
    assert _angle_deg(held[-1], GOAL) <= _angle_deg(path[-1], GOAL)  # measured 0.0010 deg


def test_a_velocity_coupling_turns_the_dmp_and_the_attractor_pulls_it_back():
    q, omega, omega_dot = minimum_jerk_orientation(START, START, DURATION_S, TIMES)
    dmp = OrientationDMP(n_kernels=20).fit(TIMES, q, omega, omega_dot)  # stay at the start
    dmp.reset()
    push = np.array([0.0, 0.0, 0.05])  # rad, about world z
    for _ in range(10000):
        dmp.step(1e-3, velocity_coupling=push)
    # At rest eta + C_v = 0 and alpha_z (beta_z theta - eta) = 0: the DMP has turned by
    # C_v / beta_z about the coupled axis, away from its goal.
    turned = rotation_vector_between(START, dmp.q)
    np.testing.assert_allclose(turned, push / dmp.beta_z, rtol=1e-6, atol=1e-12)
    for _ in range(20000):
        dmp.step(1e-3)
    assert _angle_deg(dmp.q, START) < 1e-6


def test_an_acceleration_coupling_acts_through_eta():
    q, omega, omega_dot = minimum_jerk_orientation(START, START, DURATION_S, TIMES)
    dmp = OrientationDMP(n_kernels=20).fit(TIMES, q, omega, omega_dot)
    dmp.reset()
    dmp.step(1e-3)
    uncoupled = dmp.eta
    dmp.reset()
    dmp.step(1e-3, acceleration_coupling=[1.0, 0.0, 0.0])
    change = dmp.eta - uncoupled
    # Exactly the linear response of tau eta' = -alpha_z eta + C_a over one step.
    rate = dmp.alpha_z * 1e-3 / dmp.tau
    np.testing.assert_allclose(change, [(1.0 - math.exp(-rate)) / dmp.alpha_z, 0.0, 0.0],
                               rtol=1e-12, atol=1e-15)


def test_the_pose_dmp_runs_both_dmps_on_one_phase():
    q, _, _ = minimum_jerk_orientation(START, GOAL, DURATION_S, TIMES)
    p = np.stack([np.linspace(0.0, 0.3, TIMES.size), np.zeros(TIMES.size),
                  np.linspace(1.2, 1.0, TIMES.size)], axis=1)
    pose = PoseDMP(n_kernels=30).fit(TIMES, p, q)
    alone = DMP(3, n_kernels=30).fit(TIMES, p)
    pose.reset()
    alone.reset()
    for _ in range(1000):
        position, orientation = pose.step(1e-3)
        alone.step(1e-3)
        assert pose.orientation.x == pose.x  # exact: the same phase update on the same numbers
    # Exact: the pose DMP's position part is the same DMP code fitted to the same data.
    np.testing.assert_array_equal(position, alone.y)
    assert pose.x == pytest.approx(math.exp(-2.0 * 1.0 / DURATION_S))
    assert np.linalg.norm(orientation) == pytest.approx(1.0)


@pytest.mark.parametrize("call, message", [
    (lambda d: d.fit(TIMES, np.tile([1.0, 0.0, 0.0, 0.0], (TIMES.size - 1, 1))),
     r"q must have shape \(5001, 4\), got \(5000, 4\)"),
    (lambda d: d.fit(TIMES, np.tile([2.0, 0.0, 0.0, 0.0], (TIMES.size, 1))),
     r"q must be unit quaternions .*norm 2\.0"),
    (lambda d: d.fit(TIMES[::-1], np.tile([1.0, 0.0, 0.0, 0.0], (TIMES.size, 1))),
     r"t must be strictly increasing"),
    (lambda d: d.reset([1.0, 0.0, 0.0]), r"q0 must have a last axis of 4"),
    (lambda d: d.step(0.0), r"dt must be .*> 0, got 0"),
    (lambda d: d.step(1e-3, velocity_coupling=[0.0, 1.0]),
     r"velocity_coupling must be a scalar or have shape \(3,\), got shape \(2,\)"),
    (lambda d: d.step(1e-3, acceleration_coupling=[0.0, math.nan, 0.0]),
     r"acceleration_coupling must be finite"),
])
def test_bad_input_is_refused_naming_the_field(call, message):
    with pytest.raises(ValueError, match=message):
        call(OrientationDMP())


def test_bad_gains_are_refused_naming_them():
    with pytest.raises(ValueError, match=r"alpha_z must be .*> 0, got -1"):
        OrientationDMP(alpha_z=-1.0)
    with pytest.raises(ValueError, match=r"n_kernels must be >= 2, got 1"):
        OrientationDMP(n_kernels=1)
    with pytest.raises(ValueError, match=r"velocity_coupling must have shape \(6,\)"):
        PoseDMP().step(1e-3, velocity_coupling=np.zeros(3))


# ---------------------------------------------------------------------- torque coupling and ILC
#: A torsional stop about world z, 10 deg from the start: past it the environment applies
#: tau_z = -k_rot (theta_z - 10 deg) (N m) to the tool, turning it back.
STOP_RAD = math.radians(10.0)


def _turning_dmp(duration_s: float) -> OrientationDMP:
    """A DMP demonstrated turning 20 deg about world z from START in ``duration_s``."""
    goal = quaternion_multiply(quaternion_exp(np.array([0.0, 0.0, math.radians(20.0) / 2.0])),
                               START)
    times = np.linspace(0.0, duration_s, int(round(duration_s * 1000)) + 1)
    q, omega, omega_dot = minimum_jerk_orientation(START, goal, duration_s, times)
    return OrientationDMP(n_kernels=30).fit(times, q, omega, omega_dot)


def _stop_torque(q: np.ndarray, k_rot: float) -> float:
    angle = rotation_vector_between(START, q)[2]
    return -k_rot * (angle - STOP_RAD) if angle > STOP_RAD else 0.0


@pytest.mark.parametrize("fraction, settles", [(0.8, True), (1.2, False)])
def test_the_rotational_loop_is_stable_where_check_rotational_gains_says(fraction, settles):
    from coupled_dmp.controllers.stability import check_rotational_gains

    dt, k_rot = 0.01, 50.0
    limit = check_rotational_gains(48.0, 12.0, 1.0, 1e-3, k_rot, dt=dt).ck_limit
    c_rot = fraction * limit / k_rot
    if not settles:
        with pytest.raises(ValueError, match=r"rotational loop, c_rot = .* rad/\(N m\) with "
                           r"k_rot = 50\.0 N m/rad .*sampled loop is unstable"):
            check_rotational_gains(48.0, 12.0, 1.0, c_rot, k_rot, dt=dt)
    dmp = _turning_dmp(1.0)
    angles = []
    for _ in range(300):
        torque = _stop_torque(dmp.q, k_rot)
        dmp.step(dt, velocity_coupling=[0.0, 0.0, c_rot * torque])
        angles.append(math.degrees(rotation_vector_between(START, dmp.q)[2]))
    swing = np.ptp(angles[-50:])
    # Measured: 5e-6 deg at 0.8 of the limit, 1.6 deg at 1.2 of it.
    assert (swing < 1e-3) if settles else (swing > 0.5), swing


def test_ilc_learns_a_torque_coupling_away_over_the_phase():
    from coupled_dmp.controllers.ilc import ILCMemory

    dt, k_rot, c_rot, duration_s = 0.005, 20.0, 0.5, 5.0
    dmp = _turning_dmp(duration_s)
    memory = ILCMemory(1, n_kernels=30, c=c_rot)
    peaks = []
    for _ in range(5):
        dmp.reset()
        memory.start_epoch()
        peak = 0.0
        for _ in range(int(round(1.2 * duration_s / dt))):
            torque = _stop_torque(dmp.q, k_rot)  # e = tau - tau_d with tau_d = 0
            coupling = memory.coupling(torque, dmp.x)[0]
            memory.record(dmp.x, torque)
            dmp.step(dt, velocity_coupling=[0.0, 0.0, coupling])
            peak = max(peak, abs(torque))
        memory.update()
        peaks.append(peak)
    # Measured: 1.918, 1.064, 0.599, 0.346, 0.207 N m.
    assert all(later < earlier for earlier, later in zip(peaks, peaks[1:])), peaks
    assert peaks[0] > 1.5 and peaks[-1] < 0.25 * peaks[0], peaks


def test_check_rotational_gains_names_its_gains():
    from coupled_dmp.controllers.stability import check_rotational_gains

    with pytest.raises(ValueError, match=r"c_rot must be >= 0, got -0\.1"):
        check_rotational_gains(48.0, 12.0, 1.0, -0.1, 10.0)
    with pytest.raises(ValueError, match=r"k_rot must be >= 0, got -5"):
        check_rotational_gains(48.0, 12.0, 1.0, 0.1, -5.0)
