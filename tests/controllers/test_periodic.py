"""Periodic DMPs (issue 26's core): the frequency estimate, learning and stepping, the
couplings of the discrete DMP acting on it, orientation and pose, the ILC per period, and the
gain check at tau = 1/Omega."""

import math

import numpy as np
import pytest
from scipy.signal import butter, filtfilt

from coupled_dmp.controllers.coupling import ForceCoupling, virtual_environment_force
from coupled_dmp.controllers.frequency import estimate_frequency
from coupled_dmp.controllers.orientation import (
    quaternion_exp,
    quaternion_multiply,
    rotation_vector_between,
)
from coupled_dmp.controllers.periodic import PeriodicDMP, VonMisesBasis
from coupled_dmp.controllers.periodic_ilc import PeriodicILCMemory
from coupled_dmp.controllers.periodic_pose import PeriodicOrientationDMP, PeriodicPoseDMP
from coupled_dmp.controllers.stability import check_periodic_gains, sampled_gain_limit

FREQUENCY_HZ = 0.5
OMEGA = 2 * math.pi * FREQUENCY_HZ
DT = 0.005


def wiping(t, centre=1.0):
    """A 1-DOF rhythm about ``centre`` (m): fundamental and second harmonic, with its exact
    velocity and acceleration, each (n, 1)."""
    w = OMEGA
    y = centre + 0.01 * np.sin(w * t) + 0.005 * np.sin(2 * w * t + 0.4)
    yd = 0.01 * w * np.cos(w * t) + 0.01 * w * np.cos(2 * w * t + 0.4)
    ydd = -0.01 * w**2 * np.sin(w * t) - 0.02 * w**2 * np.sin(2 * w * t + 0.4)
    return y[:, None], yd[:, None], ydd[:, None]


def two_dof(t):
    w = OMEGA
    y = np.stack([1.0 + 0.05 * np.sin(w * t) + 0.02 * np.cos(2 * w * t + 0.3),
                  0.2 + 0.1 * np.cos(w * t)], axis=1)
    yd = np.stack([0.05 * w * np.cos(w * t) - 0.04 * w * np.sin(2 * w * t + 0.3),
                   -0.1 * w * np.sin(w * t)], axis=1)
    ydd = np.stack([-0.05 * w**2 * np.sin(w * t) - 0.08 * w**2 * np.cos(2 * w * t + 0.3),
                    -0.1 * w**2 * np.cos(w * t)], axis=1)
    return y, yd, ydd


@pytest.fixture(scope="module")
def fitted():
    t = np.arange(0.0, 3 / FREQUENCY_HZ + 1e-9, 0.001)
    return PeriodicDMP(2, n_kernels=50).fit(t, *two_dof(t))


# ---------------------------------------------------------------------- frequency estimate
def synthetic(seed, frequency, periods, harmonics, noise, n_dofs=1, jitter=0.4,
              per_period=150, strong_second=False):
    """A noisy, unevenly sampled, multi-harmonic demonstration with a drift."""
    rng = np.random.default_rng(seed)
    n = int(periods * per_period)
    duration = periods / frequency
    step = duration / (n - 1)
    t = np.sort(np.clip(np.arange(n) * step + rng.uniform(-jitter, jitter, n) * step, 0.0,
                        duration))
    t = t + 1e-9 * np.arange(n)  # strictly increasing after the clip
    columns = []
    for dof in range(n_dofs):
        amplitudes = rng.uniform(0.2, 1.0, harmonics) / np.arange(1, harmonics + 1)
        amplitudes[0] = 1.0
        if strong_second and dof == 0:
            amplitudes[1] = 2.5
        phases = rng.uniform(0.0, 2 * np.pi, harmonics)
        signal = sum(a * np.sin(2 * np.pi * (k + 1) * frequency * t + p)
                     for k, (a, p) in enumerate(zip(amplitudes, phases)))
        rms = np.sqrt(np.mean(signal**2))
        columns.append(0.3 + signal + 0.1 * rms * t / duration
                       + rng.normal(0.0, noise * rms, n))
    return t, np.column_stack(columns)


@pytest.mark.parametrize(
    "seed, frequency, periods, harmonics, n_dofs, strong_second",
    [
        (1, 0.5, 2.0, 3, 1, False),
        (2, 1.7, 2.3, 4, 2, False),
        (3, 0.25, 3.6, 2, 3, False),
        (4, 2.9, 5.0, 4, 1, False),
        (5, 0.8, 2.5, 3, 1, True),   # the second harmonic 2.5x the fundamental
        (6, 1.2, 4.2, 3, 2, True),
    ],
)
def test_frequency_within_one_percent_on_noisy_uneven_multi_harmonic_demos(
        seed, frequency, periods, harmonics, n_dofs, strong_second):
    t, y = synthetic(seed, frequency, periods, harmonics, noise=0.05, n_dofs=n_dofs,
                     strong_second=strong_second)
    assert np.ptp(np.diff(t)) > 0.5 * np.mean(np.diff(t))  # uneven indeed
    estimate = estimate_frequency(t, y if n_dofs > 1 else y[:, 0])
    # The target is 1 %; bench/periodic_frequency.py measures a worst case of 0.11 %.
    assert abs(estimate - frequency) / frequency < 0.01, estimate


def test_a_dof_that_only_carries_noise_is_left_out_of_the_estimate():
    # A pose demonstration whose orientation stays put: one DOF moves, three carry noise.
    t, y = synthetic(7, 0.9, 2.2, 3, noise=0.05, n_dofs=1)
    still = np.random.default_rng(8).normal(0.0, 1e-4, (t.size, 3))
    estimate = estimate_frequency(t, np.hstack([y, still]))
    assert abs(estimate - 0.9) / 0.9 < 0.01, estimate
    with pytest.raises(ValueError, match="y is not periodic"):
        estimate_frequency(t, still)


def test_frequency_of_a_clean_signal_is_exact_to_a_millionth():
    t = np.linspace(0.0, 5.3, 800)
    y = np.sin(2 * np.pi * 0.7 * t) + 0.3 * np.cos(2 * np.pi * 2.1 * t)
    assert estimate_frequency(t, y) == pytest.approx(0.7, rel=1e-6)


@pytest.mark.parametrize(
    "signal, message",
    [
        (lambda t: np.sin(2 * np.pi * 0.3 * t), "at least 1.5 are needed"),  # 1.2 periods
        (lambda t: np.full(t.size, 3.0), "y must oscillate, got a constant"),
        (lambda t: 1.0 + 2.0 * t, "y must oscillate"),
        (lambda t: np.random.default_rng(0).normal(size=t.size),
         "y is not periodic: a harmonic series at its best frequency"),
        (lambda t: (t > 2.0).astype(float), "y is not periodic: shifted by its period"),
        (lambda t: np.exp(-t), "at least 1.5 are needed"),
    ],
    ids=["too-short", "constant", "ramp", "noise", "step", "decay"],
)
def test_frequency_estimate_refuses_short_constant_and_non_periodic_input(signal, message):
    t = np.linspace(0.0, 4.0, 800)
    with pytest.raises(ValueError, match=message):
        estimate_frequency(t, signal(t))


def test_frequency_estimate_bad_arrays_name_the_argument():
    t = np.linspace(0.0, 4.0, 100)
    with pytest.raises(ValueError, match="t must hold at least 8 samples"):
        estimate_frequency(t[:5], np.zeros(5))
    with pytest.raises(ValueError, match=r"y must have shape \(100, any\)"):
        estimate_frequency(t, np.zeros(99))
    with pytest.raises(ValueError, match="t must be strictly increasing"):
        estimate_frequency(t[::-1], np.sin(t))
    with pytest.raises(ValueError, match="max_harmonics must be >= 1"):
        estimate_frequency(t, np.sin(t), max_harmonics=0)


# ---------------------------------------------------------------------- learning and stepping
def test_fit_reproduces_the_demo_for_many_periods_with_the_frequency_estimated(fitted):
    assert fitted.frequency_hz == pytest.approx(FREQUENCY_HZ, rel=1e-6)
    assert fitted.tau == pytest.approx(1.0 / OMEGA, rel=1e-6)
    np.testing.assert_allclose(fitted.anchor, [1.0, 0.2], atol=1e-9)
    rollout = fitted.rollout(0.001, duration=10 / FREQUENCY_HZ)
    demo = two_dof(rollout.t)[0]
    assert np.sqrt(np.mean((rollout.y - demo) ** 2)) < 2e-6  # m, over 10 periods
    # From finite differences of the positions only, one period of samples.
    t = np.arange(0.0, 1 / FREQUENCY_HZ + 1e-9, 0.001)
    plain = PeriodicDMP(2).fit(t, two_dof(t)[0], frequency_hz=FREQUENCY_HZ)
    rollout = plain.rollout(0.001, duration=5 / FREQUENCY_HZ)
    assert np.sqrt(np.mean((rollout.y - two_dof(rollout.t)[0]) ** 2)) < 2e-5


def test_step_matches_rollout_to_round_off_and_the_phase_wraps(fitted):
    rng = np.random.default_rng(0)
    n_steps = 3000  # 1.5 periods at 1 ms
    c_v = rng.normal(0.0, 0.01, (n_steps, 2))
    c_a = rng.normal(0.0, 0.1, (n_steps, 2))
    for velocity, acceleration in ((None, None), (c_v, c_a)):
        rollout = fitted.rollout(0.001, n_steps * 0.001, velocity, acceleration)
        fitted.reset()
        stepped = np.array([np.concatenate(fitted.step(
            0.001, None if velocity is None else velocity[k],
            None if acceleration is None else acceleration[k])) for k in range(n_steps)])
        np.testing.assert_allclose(stepped[:, :2], rollout.y, rtol=0, atol=1e-11)
        np.testing.assert_allclose(stepped[:, 2:4], rollout.yd, rtol=0, atol=1e-10)
        np.testing.assert_allclose(stepped[:, 4:], rollout.ydd, rtol=0, atol=1e-8)
    assert fitted.periods == 1
    expected_phase = 3.0 * fitted.frequency - 2 * math.pi  # 3 s at the estimated Omega
    assert fitted.phase == pytest.approx(expected_phase, abs=1e-9)
    assert rollout.x[-1] == pytest.approx(expected_phase, abs=1e-9)
    assert 0.0 <= rollout.x.min() and rollout.x.max() < 2 * math.pi


def test_amplitude_anchor_and_frequency_scale_shift_and_speed_the_cycle_exactly(fitted):
    base = fitted.rollout(0.002, duration=4.0)
    anchor, y0, yd0 = fitted.anchor.copy(), fitted.y0.copy(), fitted.yd0.copy()
    try:
        fitted.amplitude = 2.0
        fitted.reset(anchor + 2.0 * (y0 - anchor), 2.0 * yd0)
        doubled = fitted.rollout(0.002, duration=4.0)
        np.testing.assert_allclose(doubled.y - anchor, 2.0 * (base.y - anchor), atol=1e-12)
        stepped = [fitted.step(0.002)[0] for _ in range(200)]  # step scales as rollout does
        np.testing.assert_allclose(stepped, doubled.y[:200], atol=1e-12)
        fitted.amplitude = 1.0
        fitted.set_anchor(anchor + [0.1, -0.3])
        fitted.reset(y0 + [0.1, -0.3], yd0)
        shifted = fitted.rollout(0.002, duration=4.0)
        np.testing.assert_allclose(shifted.y, base.y + [0.1, -0.3], atol=1e-12)
        fitted.set_anchor(anchor)
        # Twice the frequency: the same path in half the time (the exact hold depends on dt/tau).
        fitted.frequency = 2.0 * OMEGA
        fitted.reset(y0, 2.0 * yd0)
        faster = fitted.rollout(0.001, duration=2.0)
        np.testing.assert_allclose(faster.y, base.y, atol=1e-12)
        np.testing.assert_allclose(faster.yd, 2.0 * base.yd, atol=1e-7)  # of up to 0.4 m/s
    finally:
        fitted.amplitude = 1.0
        fitted.frequency = OMEGA
        fitted.set_anchor(anchor)
        fitted.reset(y0, yd0)


def test_fit_several_lines_up_demonstrations_that_start_anywhere_in_the_cycle(fitted):
    first = np.arange(0.0, 2 / FREQUENCY_HZ + 1e-9, 0.001)
    later = np.arange(0.7, 0.7 + 2.6 / FREQUENCY_HZ, 0.0013)  # another phase, rate and length
    several = PeriodicDMP(2).fit_several([(first, *two_dof(first)), (later, *two_dof(later))])
    assert several.frequency_hz == pytest.approx(FREQUENCY_HZ, rel=1e-6)
    # The second one is put on the phase 0.7 s * OMEGA: one forcing term for both.
    phases = np.linspace(0.0, 2 * math.pi, 100)
    np.testing.assert_allclose(several.forcing(phases), fitted.forcing(phases),
                               atol=1e-5 * np.max(np.abs(fitted.forcing(phases))))
    rollout = several.rollout(0.001, duration=5 / FREQUENCY_HZ)
    assert np.sqrt(np.mean((rollout.y - two_dof(rollout.t)[0]) ** 2)) < 2e-6  # m


def test_bad_arguments_name_themselves():
    for arguments, message in (
        (dict(n_dofs=0), "n_dofs must be >= 1"),
        (dict(n_dofs=1, n_kernels=1), "n_kernels must be >= 2"),
        (dict(n_dofs=1, kernel_width=-1.0), "kernel_width must be > 0, got -1.0"),
        (dict(n_dofs=1, frequency=0.0), "frequency must be > 0, got 0.0"),
        (dict(n_dofs=1, alpha_z=-2.0), "alpha_z must be > 0"),
    ):
        with pytest.raises(ValueError, match=message):
            PeriodicDMP(**arguments)
    dmp = PeriodicDMP(1)
    t = np.linspace(0.0, 1.5, 300)
    with pytest.raises(ValueError, match=r"t must span at least one period \(2 s at 0.5 Hz\)"):
        dmp.fit(t, np.sin(OMEGA * t), frequency_hz=0.5)
    with pytest.raises(ValueError, match="frequency_hz must be > 0"):
        dmp.fit(t, np.sin(OMEGA * t), frequency_hz=-1.0)
    with pytest.raises(ValueError, match=r"y must have shape \(300, 1\)"):
        dmp.fit(t, np.zeros((300, 2)))
    with pytest.raises(ValueError, match=r"demonstrations\[1\].t must span at least one"):
        dmp.fit_several([(np.linspace(0, 4, 100), np.zeros(100), None, None),
                         (t, np.zeros(300), None, None)], frequency_hz=0.5)
    with pytest.raises(ValueError, match="fit_several needs at least one demonstration"):
        dmp.fit_several([])
    with pytest.raises(ValueError, match="amplitude must be > 0"):
        dmp.amplitude = 0.0
    with pytest.raises(ValueError, match="dt must be > 0"):
        dmp.step(0.0)
    with pytest.raises(ValueError, match=r"velocity_coupling must have shape \(1,\)"):
        dmp.step(0.01, np.zeros(2))
    y_before = dmp.y.copy()
    with pytest.raises(ValueError, match="acceleration_coupling must be finite"):
        dmp.step(0.01, None, np.inf)
    np.testing.assert_array_equal(dmp.y, y_before)  # nothing changed
    assert dmp.t == 0.0


# ---------------------------------------------------------------------- couplings
@pytest.fixture(scope="module")
def wiper():
    """A 1-DOF periodic DMP learned from one period of the wiping rhythm about 1.0 m."""
    t = np.arange(0.0, 1 / FREQUENCY_HZ + 1e-9, DT)
    return PeriodicDMP(1, n_kernels=30).fit(t, *wiping(t), frequency_hz=FREQUENCY_HZ)


@pytest.mark.parametrize("level, c2, factor", [
    ("velocity", 0.0, lambda ck, dmp: 1.0 + ck / dmp.beta_z),
    ("velocity_acceleration", 0.3, lambda ck, dmp: 1.0 + ck / dmp.beta_z),
    ("acceleration", 0.0, lambda ck, dmp: 1.0 + ck / (dmp.alpha_z * dmp.beta_z)),
])
def test_force_coupling_drives_a_periodic_dmp_on_a_surface_as_a_discrete_one(
        wiper, level, c2, factor):
    # The rhythm about 1.0 m against a surface at 1.02 m (always in contact), k = 1000 N/m,
    # F_d = 5 N. ForceCoupling gets the force error; the loop settles to a periodic steady state
    # whose mean error is the uncoupled one divided by the discrete DMP's static loop factor
    # (1 + c k / beta_z when C enters tau y', 1 + c k / (alpha_z beta_z) when it enters tau z').
    surface, k, desired, c = 1.02, 1000.0, 5.0, 0.02
    check_periodic_gains(wiper.alpha_z, wiper.beta_z, wiper.frequency, c, k, c2, dt=DT,
                         scheme=level, coupled_pair=False)
    coupling = ForceCoupling(c, c2=c2, level=level)
    steps = int(round(wiper.period / DT))
    wiper.reset()
    errors, positions = [], []
    for _ in range(12 * steps):
        error = virtual_environment_force(wiper.y[0], surface, k) - desired
        wiper.step(DT, *coupling(error, DT))
        errors.append(error)
        positions.append(wiper.y[0])
    errors = np.array(errors).reshape(12, steps)
    assert max(positions) < surface  # in contact throughout: the spring is linear here
    assert np.max(np.abs(errors[-1] - errors[-2])) < 1e-6  # periodic: converged
    uncoupled = k * (surface - wiper.anchor[0]) - desired  # 15 N
    assert np.mean(errors[-1]) == pytest.approx(uncoupled / factor(c * k, wiper), rel=0.01)
    wiper.reset()


def test_two_periodic_dmps_joined_by_a_virtual_spring_settle_at_the_predicted_distance(wiper):
    # Eqs. (14)-(21) written out: F12 = k (d_d - (y1 - y2)), C = c F12, DMP 1 gets +C and DMP 2
    # -C. The two share one rhythm (same weights and phase), so their difference settles to a
    # constant: d = ((g1 - g2) + 2 c k d_d / beta_z) / (1 + 2 c k / beta_z).
    k, c, desired_distance = 500.0, 0.02, 0.1
    check_periodic_gains(wiper.alpha_z, wiper.beta_z, wiper.frequency, c, k, 0.0, dt=DT,
                         scheme="velocity")
    other = PeriodicDMP(1, n_kernels=30, frequency=wiper.frequency)
    other.weights_ = wiper.weights_.copy()
    other.set_anchor(wiper.anchor - 0.2)
    other.reset(wiper.y0 - 0.2, wiper.yd0)
    wiper.reset()
    distances = []
    for _ in range(int(round(8 * wiper.period / DT))):
        coupling = c * k * (desired_distance - (wiper.y - other.y))
        wiper.step(DT, coupling)
        other.step(DT, -coupling)
        distances.append(wiper.y[0] - other.y[0])
    gain = 2 * c * k / wiper.beta_z
    expected = (0.2 + gain * desired_distance) / (1.0 + gain)
    assert distances[-1] == pytest.approx(expected, abs=1e-9)
    assert np.ptp(distances[-400:]) < 1e-9  # the rhythms cancel in the difference
    assert wiper.phase == other.phase
    wiper.reset()


# ---------------------------------------------------------------------- stability
def simulate_periodic_pair(dmp, c, k, periods, c2=0.0):
    """Two copies of ``dmp`` 2 cm apart joined by a virtual spring of rest length 0 (velocity
    level, plus c2 dC/dt when c2 > 0): the largest |distance| (m) of each period."""
    other = PeriodicDMP(1, n_kernels=dmp.n_kernels, frequency=dmp.frequency)
    other.weights_ = dmp.weights_.copy()
    other.set_anchor(dmp.anchor)
    other.reset(dmp.y0 - 0.02, dmp.yd0)
    dmp.reset()
    steps = int(round(dmp.period / DT))
    peaks, previous = [], None
    for _ in range(periods):
        peak = 0.0
        for _ in range(steps):
            coupling = c * k * (other.y - dmp.y)
            rate = 0.0 if previous is None else c2 * (coupling - previous) / DT
            previous = coupling
            dmp.step(DT, coupling, rate)
            other.step(DT, -coupling, -rate)
            peak = max(peak, abs(dmp.y[0] - other.y[0]))
            if not math.isfinite(peak) or peak > 1e6:
                return np.array(peaks + [math.inf])
        peaks.append(peak)
    dmp.reset()
    return np.array(peaks)


def test_gains_the_check_accepts_stay_bounded_over_50_periods_and_refused_ones_blow_up(wiper):
    k = 1000.0
    tau = 1.0 / wiper.frequency
    limit = sampled_gain_limit(wiper.alpha_z, wiper.beta_z, tau, 0.0, DT, "velocity")
    # The velocity loop gain 2 c k dt Omega < 2 of the pair: c k < 1 / (dt Omega) = 63.7.
    assert limit == pytest.approx(1.0 / (DT * wiper.frequency), rel=0.05)
    accepted, refused = 0.9 * limit / k, 1.05 * limit / k
    result = check_periodic_gains(wiper.alpha_z, wiper.beta_z, wiper.frequency, accepted, k,
                                  0.0, dt=DT, scheme="velocity")
    assert result.spectral_radius < 1.0
    bounded = simulate_periodic_pair(wiper, accepted, k, 50)
    assert bounded.size == 50 and np.all(np.isfinite(bounded))
    assert np.max(bounded[-10:]) < 0.02  # never beyond the 2 cm it started from
    with pytest.raises(ValueError, match=r"periodic DMP at frequency = 3.14\d* rad/s \(tau = "
                                         r"1/frequency = 0.3183 s\): c=.* too large for "
                                         r"dt=0.005"):
        check_periodic_gains(wiper.alpha_z, wiper.beta_z, wiper.frequency, refused, k, 0.0,
                             dt=DT, scheme="velocity")
    blown = simulate_periodic_pair(wiper, refused, k, 50)
    assert blown[-1] == math.inf  # grows past 1e6 m within the 50 periods
    # With the derivative term too, at gains the check accepts.
    check_periodic_gains(wiper.alpha_z, wiper.beta_z, wiper.frequency, 0.01, k, 0.05, dt=DT)
    damped = simulate_periodic_pair(wiper, 0.01, k, 50, c2=0.05)
    assert np.all(np.isfinite(damped)) and np.max(damped[-10:]) < 1e-3


def test_the_periodic_gain_check_names_the_gain_and_the_frequency():
    with pytest.raises(ValueError, match=r"frequency = 6.28.*c must be >= 0, got -0.1"):
        check_periodic_gains(48.0, 12.0, 2 * math.pi, -0.1, 1000.0, 0.0)
    with pytest.raises(ValueError, match="frequency must be > 0, got 0.0"):
        check_periodic_gains(48.0, 12.0, 0.0, 0.1, 1000.0, 0.0)
    # A faster rhythm tolerates proportionally less gain: here 2 c k dt Omega = 2.5 > 2.
    check_periodic_gains(48.0, 12.0, 2 * math.pi, 0.1, 1000.0, 0.0, dt=0.001, scheme="velocity")
    with pytest.raises(ValueError, match="k=1000.0.*too large"):
        check_periodic_gains(48.0, 12.0, 4 * math.pi, 0.1, 1000.0, 0.0, dt=0.001,
                             scheme="velocity")


# ---------------------------------------------------------------------- orientation and pose
def rhythmic_rotation(t):
    w = OMEGA
    return np.stack([0.3 * np.sin(w * t), 0.2 * np.sin(2 * w * t + 0.5),
                     0.1 * np.cos(w * t)], axis=1)


ANCHOR_Q = quaternion_exp(np.array([0.2, -0.1, 0.4]))


def test_periodic_orientation_dmp_reproduces_a_rhythmic_rotation_about_its_anchor():
    t = np.arange(0.0, 2.5 / FREQUENCY_HZ, 0.002)
    q = quaternion_multiply(quaternion_exp(0.5 * rhythmic_rotation(t)), ANCHOR_Q)
    dmp = PeriodicOrientationDMP(n_kernels=50).fit(t, q)
    assert dmp.frequency == pytest.approx(OMEGA, rel=1e-4)
    assert np.linalg.norm(rotation_vector_between(dmp.anchor, ANCHOR_Q)) < 1e-6
    times, rolled = dmp.rollout(0.002, duration=3.1 / FREQUENCY_HZ)
    expected = quaternion_multiply(quaternion_exp(0.5 * rhythmic_rotation(times)), ANCHOR_Q)
    angles = np.linalg.norm(rotation_vector_between(rolled, expected), axis=1)
    assert np.max(angles) < 2e-3  # rad, over three periods
    assert dmp.periods == 3
    with pytest.raises(ValueError, match=r"q must have shape \(\d+, 4\)"):
        dmp.fit(t, q[:-1])
    with pytest.raises(ValueError, match=r"the frequency of q .*: y must oscillate"):
        dmp.fit(t, np.tile(ANCHOR_Q, (t.size, 1)))
    with pytest.raises(ValueError, match=r"velocity_coupling must be a scalar or have shape"):
        dmp.step(0.01, np.zeros(2))


def test_periodic_pose_dmp_steps_position_and_orientation_on_one_phase():
    t = np.arange(0.0, 2.5 / FREQUENCY_HZ, 0.002)
    p = np.hstack([two_dof(t)[0], 0.5 + 0.02 * np.sin(OMEGA * t)[:, None]])
    q = quaternion_multiply(quaternion_exp(0.5 * rhythmic_rotation(t)), ANCHOR_Q)
    pose = PeriodicPoseDMP(n_kernels=50).fit(t, p, q)
    assert pose.frequency == pytest.approx(OMEGA, rel=1e-4)
    assert pose.orientation.frequency == pose.frequency
    position = pose.position.rollout(0.002, duration=2.0)
    pose.reset()
    for _ in range(1000):
        y, orientation = pose.step(0.002)
        assert pose.orientation.phase == pose.position.phase
    np.testing.assert_allclose(y, position.y[-1], atol=1e-12)
    _, alone = pose.orientation.rollout(0.002, duration=2.0)
    np.testing.assert_allclose(orientation, alone[-1], atol=1e-12)
    with pytest.raises(ValueError, match=r"velocity_coupling must have shape \(6,\)"):
        pose.step(0.002, np.zeros(3))
    # An orientation at rest: the frequency comes from the positions.
    still = PeriodicPoseDMP().fit(t, p, np.tile(ANCHOR_Q, (t.size, 1)))
    assert still.frequency == pytest.approx(OMEGA, rel=1e-4)
    with pytest.raises(ValueError, match=r"the frequency of p and q .*: y must oscillate"):
        PeriodicPoseDMP().fit(t, np.ones((t.size, 3)), np.tile(ANCHOR_Q, (t.size, 1)))


# ---------------------------------------------------------------------- ILC per period
def learn_on_a_surface(dmp, memory, periods, noise=0.0, learn=True, seed=0):
    """The wiping rhythm about 1.0 m against a surface at 1.005 m (k = 1000 N/m; the tool
    leaves it in part of the cycle), F_d = 5 N: C = c e + F_c(phi) at the velocity level, F_c
    updated at the end of every period. Returns the RMS force error (N) of each period."""
    rng = np.random.default_rng(seed)
    dmp.reset()
    rms, errors = [], []
    while dmp.periods < periods:
        force = virtual_environment_force(dmp.y[0], 1.005, 1000.0)
        measured = force + noise * rng.standard_normal() - 5.0
        memory.record(dmp.phase, measured, dmp.t)
        before = dmp.periods
        dmp.step(DT, memory.coupling(measured, dmp.phase))
        errors.append(force - 5.0)
        if dmp.periods > before:
            if learn:
                memory.update()
            else:
                memory.start_period()
            rms.append(math.sqrt(np.mean(np.square(errors))))
            errors = []
    dmp.reset()
    return np.array(rms)


def test_the_ilc_per_period_learns_the_force_error_down_and_does_not_drift(wiper):
    check_periodic_gains(wiper.alpha_z, wiper.beta_z, wiper.frequency, 0.02, 1000.0, 0.0,
                         dt=DT, scheme="velocity", coupled_pair=False)
    memory = PeriodicILCMemory(1, n_kernels=30, q=1.0, c=0.02, q_filter_hz=2.0)
    rms = learn_on_a_surface(wiper, memory, 50, noise=0.5)
    assert memory.n_updates == 50
    assert rms[0] > 2.5  # N: the feedback alone
    assert rms[9] < 0.15 * rms[0]  # measured 0.079
    best_ten = np.mean(np.sort(rms)[:10])
    assert np.mean(rms[-10:]) < 1.25 * best_ten  # measured 1.04
    # Feedback alone stays where it started.
    alone = learn_on_a_surface(wiper, PeriodicILCMemory(1, n_kernels=30, c=0.02), 10,
                               learn=False)
    assert alone[-1] > 0.9 * alone[0]


def test_the_update_is_p_type_with_a_circular_lead_and_q():
    memory = PeriodicILCMemory(1, n_kernels=8, q=0.9, l=2.0, c=0.5, ridge=0.0, lead_samples=3)
    phases = np.linspace(0.0, 2 * math.pi, 40, endpoint=False)
    errors = np.cos(phases) + 0.3 * np.sin(3 * phases) + 0.5
    memory.update(phases, errors)
    basis = VonMisesBasis(8)
    # The last three samples learn from the first three of the same period.
    expected = basis.fit(phases, 0.9 * 2.0 * 0.5 * np.roll(errors, -3)[:, None])
    np.testing.assert_allclose(memory.weights_, expected, atol=1e-12)
    before = memory.learned(phases)
    memory.update(phases, np.zeros(40))
    np.testing.assert_allclose(memory.learned(phases), 0.9 * before, atol=1e-12)
    assert memory.n_updates == 2 and len(memory.history_) == 3
    np.testing.assert_allclose(memory.coupling(2.0, 0.3), 1.0 + memory.learned(0.3))


def test_the_q_filter_is_zero_phase_and_circular_over_the_period():
    n, dt = 400, 0.005
    times = np.arange(n) * dt
    phases = 2 * math.pi * np.arange(n) / n
    slow = 1.0 + np.sin(phases - 0.4)  # the first harmonic, 0.5 Hz
    fast = 0.5 * np.sin(40 * phases)  # 20 Hz
    memory = PeriodicILCMemory(1, q=1.0, c=1.0, ridge=0.0, q_filter_hz=2.0)
    filtered = memory._q_filtered((slow + fast)[:, None], times)[:, 0]
    # As filtfilt over many repetitions of the period, away from their ends: no edge transient.
    numerator, denominator = butter(2, 2.0 / (0.5 / dt))
    tiled = filtfilt(numerator, denominator, np.tile(slow + fast, 5))[2 * n:3 * n]
    np.testing.assert_allclose(filtered, tiled, atol=1e-9)
    # Zero phase: the 0.5 Hz harmonic keeps its timing (and nearly all of its size); 20 Hz goes.
    np.testing.assert_allclose(filtered, slow, atol=0.01)
    with pytest.raises(ValueError, match="times must be given when q_filter_hz > 0"):
        memory.update(phases, slow)
    with pytest.raises(ValueError, match="q_filter_hz must be below half the sampling rate"):
        PeriodicILCMemory(1, q_filter_hz=150.0).update(phases, slow, times)


def test_an_epoch_of_whole_periods_updates_as_one_period():
    phases = np.tile(2 * math.pi * np.arange(200) / 200, 3)
    times = np.arange(600) * 0.01
    errors = np.cos(phases)[:, None] * [1.0, -2.0] + [0.5, 0.0]
    settings = dict(n_dofs=2, n_kernels=20, q=0.95, c=0.1, q_filter_hz=3.0, lead_samples=2)
    per_epoch, per_period = PeriodicILCMemory(**settings), PeriodicILCMemory(**settings)
    per_epoch.update(phases, errors, times)
    per_period.update(phases[:200], errors[:200], times[:200])
    np.testing.assert_allclose(per_epoch.weights_, per_period.weights_, atol=1e-10)


def test_the_memory_survives_a_round_trip_through_npz(tmp_path):
    memory = PeriodicILCMemory(2, n_kernels=12, kernel_width=20.0, q=0.95, l=0.8, c=0.3,
                               ridge=1e-5, q_filter_hz=1.5, lead_samples=3)
    phases = 2 * math.pi * np.arange(100) / 100
    memory.update(phases, np.stack([np.sin(phases), np.cos(phases)], axis=1),
                  np.arange(100) * 0.01)
    path = tmp_path / "memory.npz"
    np.savez(path, **memory.to_arrays())
    with np.load(path) as stored:
        restored = PeriodicILCMemory.from_arrays(dict(stored))
    # Exact: saved and loaded values.
    assert (restored.q, restored.l, restored.c, restored.ridge, restored.q_filter_hz,
            restored.lead_samples, restored.basis.width) == (0.95, 0.8, 0.3, 1e-5, 1.5, 3, 20.0)
    np.testing.assert_array_equal(restored.weights_, memory.weights_)
    np.testing.assert_array_equal(restored.learned(phases), memory.learned(phases))
    assert restored.n_updates == 1
    arrays = memory.to_arrays()
    del arrays["weights"]
    with pytest.raises(ValueError, match=r"arrays is missing \['weights'\]"):
        PeriodicILCMemory.from_arrays(arrays)


def test_ilc_bad_input_names_the_argument():
    for arguments, message in (
        (dict(q=0.0), r"q must lie in \(0, 1\], got 0.0"),
        (dict(l=-1.0), "l must be > 0"),
        (dict(c=0.0), "c must be > 0"),
        (dict(lead_samples=0), "lead_samples must be >= 1"),
        (dict(q_filter_hz=-1.0), "q_filter_hz must be >= 0"),
        (dict(ridge=-1.0), "ridge must be >= 0"),
    ):
        with pytest.raises(ValueError, match=message):
            PeriodicILCMemory(1, **arguments)
    memory = PeriodicILCMemory(2)
    with pytest.raises(ValueError, match="phases and errors must be given together"):
        memory.update(np.zeros(5))
    with pytest.raises(ValueError, match=r"errors must have shape \(5, 2\)"):
        memory.update(np.zeros(5), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="phases must hold at least 2 samples"):
        memory.update()
    with pytest.raises(ValueError, match="phi must be finite"):
        memory.coupling([0.0, 0.0], math.nan)
    memory.record(0.1, [0.0, 0.0])
    with pytest.raises(ValueError, match="t must be given for every sample of a period"):
        memory.record(0.2, [0.0, 0.0], t=0.1)
