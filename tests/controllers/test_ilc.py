"""Current-iteration ILC, Eqs. (22)-(24): the update laws, the encoding, persistence, bad input."""

import numpy as np
import pytest

from coupled_dmp.controllers.basis import PhaseBasis
from coupled_dmp.controllers.coupling import virtual_environment_force
from coupled_dmp.controllers.dmp import DMP, minimum_jerk
from coupled_dmp.controllers.ilc import ILCMemory


def phase_samples(n, alpha_x=2.0):
    return np.exp(-alpha_x * np.linspace(0.0, 1.0, n))


@pytest.mark.parametrize(
    "arguments, message",
    [
        (dict(q=0.0), "q must lie in \\(0, 1\\], got 0.0"),
        (dict(q=1.01), "q must lie in \\(0, 1\\], got 1.01"),
        (dict(q=-0.5), "q must lie in"),
        (dict(l=0.0), "l must be > 0, got 0.0"),
        (dict(l=-1.0), "l must be > 0"),
        (dict(c=0.0), "c must be > 0, got 0.0"),
        (dict(c=-0.5), "c must be > 0"),
        (dict(update="integral"), "update must be one of"),
        (dict(ridge=-1.0), "ridge must be >= 0"),
        (dict(n_kernels=1), "n_kernels must be >= 2"),
        (dict(n_dofs=0), "n_dofs must be >= 1"),
        (dict(q_filter_hz=-1.0), "q_filter_hz must be >= 0, got -1.0"),
        (dict(q_filter_hz=float("nan")), "q_filter_hz must be"),
        (dict(lead_samples=0), "lead_samples must be >= 1, got 0"),
        (dict(lead_samples=2.0), "lead_samples must be an integer"),
        (dict(lead_samples=3, update="derivative"), "lead_samples applies to update='error'"),
    ],
)
def test_bad_parameters_name_the_argument(arguments, message):
    settings = dict(n_dofs=1) | arguments
    with pytest.raises(ValueError, match=message):
        ILCMemory(**settings)


def test_q_of_one_is_allowed():
    assert ILCMemory(1, q=1.0).q == 1.0


def test_coupling_is_feedback_plus_learned_term():
    memory = ILCMemory(2, c=0.5)
    np.testing.assert_allclose(memory.coupling([2.0, -4.0], 0.7), [1.0, -2.0])
    memory.weights_[:] = [[0.1], [-0.2]]
    np.testing.assert_allclose(memory.coupling([2.0, -4.0], 0.7), [1.1, -2.2])
    np.testing.assert_allclose(memory.learned(np.array([0.9, 0.2])), [[0.1, -0.2]] * 2)
    assert memory.coupling(0.0, 0.5).shape == (2,)


def test_error_update_learns_a_sustained_force_that_holds_to_the_end():
    memory = ILCMemory(1, q=0.9, l=2.0, c=0.5)
    x = phase_samples(3000)
    errors = np.full(3000, 4.0)
    weights = memory.update(x, errors)
    expected = 0.9 * 2.0 * 0.5 * 4.0
    # A constant is representable on the unscaled (partition-of-unity) basis, at the end too and
    # beyond it, where the phase keeps decaying.
    for phase in (1.0, 0.5, x[-1], 1e-3, 0.0):
        assert memory.learned(phase)[0] == pytest.approx(expected, rel=1e-4)
    np.testing.assert_allclose(weights, memory.weights_)
    assert not memory.basis.multiply_by_phase
    # A phase-scaled basis (as for f(x)) could not hold it past the end.
    scaled = PhaseBasis(memory.n_kernels, memory.alpha_x, multiply_by_phase=True)
    held = scaled.evaluate(scaled.fit(x, np.full((3000, 1), expected), ridge=1e-6), 1e-3)
    assert abs(held[0]) < 0.1 * expected


def test_error_update_uses_the_next_sample_and_q_forgets():
    memory = ILCMemory(1, n_kernels=10, q=0.8, l=1.0, c=0.5, ridge=0.0)
    x = phase_samples(12)
    errors = np.linspace(0.0, 11.0, 12) ** 2
    memory.update(x, errors)
    basis = PhaseBasis(10, 2.0, multiply_by_phase=False)
    shifted = np.append(errors[1:], errors[-1])
    np.testing.assert_allclose(memory.weights_, basis.fit(x, 0.8 * 0.5 * shifted[:, None]))
    assert not np.allclose(memory.weights_, basis.fit(x, 0.8 * 0.5 * errors[:, None]))
    # A second epoch with zero error only forgets: F_c,i = Q F_c,i-1.
    before = memory.learned(x)
    memory.update(x, np.zeros(12))
    np.testing.assert_allclose(memory.learned(x), 0.8 * before, atol=1e-9)


def test_a_lead_learns_from_the_error_that_many_samples_later():
    memory = ILCMemory(1, n_kernels=10, q=0.9, l=1.0, c=0.5, ridge=0.0, lead_samples=4)
    x = phase_samples(12)
    errors = np.linspace(0.0, 11.0, 12) ** 2
    memory.update(x, errors)
    basis = PhaseBasis(10, 2.0, multiply_by_phase=False)
    shifted = np.append(errors[4:], [errors[-1]] * 4)
    np.testing.assert_allclose(memory.weights_, basis.fit(x, 0.9 * 0.5 * shifted[:, None]))
    restored = ILCMemory.from_arrays(memory.to_arrays())
    assert restored.lead_samples == 4
    old = memory.to_arrays()
    del old["lead_samples"]
    assert ILCMemory.from_arrays(old).lead_samples == 1


def test_a_lead_longer_than_the_epoch_takes_the_last_error():
    memory = ILCMemory(1, n_kernels=3, q=1.0, c=1.0, ridge=0.0, lead_samples=50)
    x = phase_samples(5)
    memory.update(x, np.array([1.0, 2.0, 3.0, 4.0, 7.0]))
    np.testing.assert_allclose(memory.learned(x)[:, 0], 7.0, atol=1e-9)


def _delayed_contact_epochs(lead_samples: int, delay_samples: int, epochs: int) -> np.ndarray:
    """RMS force error (N) of each epoch of a 1-DOF loop whose force answers the coupling
    ``delay_samples`` samples late, as the arm's force answers it through the command path and
    the servo: e_k = d_k - g C_{k - delay}, C_k = c e_k + F_c(x_k), F_c learned by ILCMemory
    with ``lead_samples``. d: a smoothed 4 N step at 1.5 s plus a 0.8 Hz ripple (N); g (N/m)."""
    n, dt, c, gain = 400, 0.01, 0.02, 10.0
    t = np.arange(n) * dt
    x = np.exp(-2.0 * t / (n * dt))
    disturbance = 4.0 / (1.0 + np.exp(-(t - 1.5) / 0.05)) + 0.5 * np.sin(2 * np.pi * 0.8 * t)
    memory = ILCMemory(1, n_kernels=80, q=1.0, l=5.0, c=c, ridge=1e-6,
                       lead_samples=lead_samples)
    rms = []
    for _ in range(epochs):
        learned = memory.learned(x)[:, 0]
        coupling, error = np.zeros(n), np.zeros(n)
        for k in range(n):
            late = coupling[k - delay_samples] if k >= delay_samples else 0.0
            error[k] = disturbance[k] - gain * late
            coupling[k] = c * error[k] + learned[k]
        rms.append(np.sqrt(np.mean(error**2)))
        memory.update(x, error[:, None])
    return np.array(rms)


def test_a_lead_equal_to_the_loop_delay_converges_where_the_next_sample_does_not():
    # The loop's answer comes 5 samples late; learning from the next sample's error (lead 1)
    # first falls, then grows epoch after epoch; with the lead at the delay it settles low.
    delay, epochs = 5, 20
    matched = _delayed_contact_epochs(delay, delay, epochs)
    next_sample = _delayed_contact_epochs(1, delay, epochs)
    assert matched[-1] < 0.01 * matched[0]
    assert np.all(np.diff(matched) <= 1e-9)  # falls in every epoch
    assert next_sample[-1] > matched[0]  # lead 1 ends worse than no learning at all
    assert next_sample[-1] > 1e3 * matched[-1]


def test_derivative_update_is_eq_23_taken_literally():
    memory = ILCMemory(1, q=0.99, l=1.0, c=0.5, update="derivative")
    times = np.linspace(0.0, 5.0, 2000)
    x = np.exp(-2.0 * times / 5.0)
    with pytest.raises(ValueError, match="times must be given"):
        memory.update(x, np.ones(2000))
    # A sustained force has no derivative: nothing is learned.
    memory.update(x, np.full(2000, 3.0), times)
    assert np.max(np.abs(memory.weights_)) < 1e-9
    # A ramp of 2 N/s is learned as Q L c 2 (in m/s, the unit mismatch of Eq. 23).
    memory.update(x, 2.0 * times, times)
    assert memory.learned(0.5)[0] == pytest.approx(0.99 * 0.5 * 2.0, rel=1e-4)


def test_record_then_update_equals_update_with_arrays_and_history_is_kept():
    rng = np.random.default_rng(3)
    x = phase_samples(500)
    errors = rng.normal(size=(500, 2)) + [1.0, -2.0]
    recorded = ILCMemory(2)
    for phase, error in zip(x, errors):
        recorded.record(phase, error)
    direct = ILCMemory(2)
    np.testing.assert_allclose(recorded.update(), direct.update(x, errors))
    assert recorded.n_epochs == 1
    assert len(recorded.history_) == 2
    # Exact: the history holds the initial zeros and a copy of the weights.
    np.testing.assert_array_equal(recorded.history_[0], np.zeros((2, 30)))
    np.testing.assert_array_equal(recorded.history_[1], recorded.weights_)
    # Samples are consumed by update.
    with pytest.raises(ValueError, match="x_samples must hold at least 2 samples"):
        recorded.update()


def test_refit_filters_sensor_noise():
    rng = np.random.default_rng(11)
    memory = ILCMemory(1, c=0.5)
    x = phase_samples(15000)
    memory.update(x, rng.normal(0.0, 0.5, 15000))
    # The per-sample input c * e has a standard deviation of 0.25 m and peaks near 1 m; the
    # encoded term keeps a few hundredths.
    assert np.max(np.abs(memory.learned(x))) < 0.05


def test_to_arrays_round_trip_through_npz(tmp_path):
    memory = ILCMemory(2, n_kernels=12, q=0.95, l=0.8, c=0.3, update="derivative", ridge=1e-5)
    times = np.linspace(0.0, 1.0, 200)
    memory.update(phase_samples(200), np.stack([times, -times], axis=1), times)
    path = tmp_path / "memory.npz"
    np.savez(path, **memory.to_arrays())
    with np.load(path) as stored:
        restored = ILCMemory.from_arrays(dict(stored))
    assert (restored.n_dofs, restored.n_kernels, restored.update_rule) == (2, 12, "derivative")
    # Exact: saved and loaded values.
    assert (restored.q, restored.l, restored.c, restored.ridge) == (0.95, 0.8, 0.3, 1e-5)
    np.testing.assert_array_equal(restored.weights_, memory.weights_)
    assert len(restored.history_) == 2
    np.testing.assert_array_equal(restored.history_[1], memory.history_[1])
    arrays = memory.to_arrays()
    del arrays["weights"]
    with pytest.raises(ValueError, match="arrays is missing \\['weights'\\]"):
        ILCMemory.from_arrays(arrays)
    arrays = memory.to_arrays() | {"weights": np.zeros((3, 12))}
    with pytest.raises(ValueError, match="weights must have shape \\(2, 12\\)"):
        ILCMemory.from_arrays(arrays)


def test_bad_samples_name_the_argument():
    memory = ILCMemory(2)
    x = phase_samples(10)
    with pytest.raises(ValueError, match="error_samples must have shape \\(10, 2\\)"):
        memory.update(x, np.zeros((10, 3)))
    with pytest.raises(ValueError, match="x_samples must be finite"):
        memory.update(np.append(x[:-1], np.nan), np.zeros((10, 2)))
    with pytest.raises(ValueError, match="x_samples must be >= 0"):
        memory.update(-x, np.zeros((10, 2)))
    with pytest.raises(ValueError, match="given together"):
        memory.update(x)
    with pytest.raises(ValueError, match="times must be strictly increasing"):
        memory.update(x, np.zeros((10, 2)), np.zeros(10))
    with pytest.raises(ValueError, match="error must have shape \\(2\\)"):
        memory.coupling([1.0, 2.0, 3.0], 0.5)
    with pytest.raises(ValueError, match="x must be >= 0"):
        memory.coupling([1.0, 2.0], -0.1)
    with pytest.raises(ValueError, match="error must be finite"):
        memory.record(0.5, [np.inf, 0.0])
    memory.record(0.5, [0.0, 0.0])
    with pytest.raises(ValueError,
                       match="t must be given for every sample of an epoch or for none"):
        memory.record(0.4, [0.0, 0.0], t=0.1)
    memory.start_epoch()
    assert memory.n_epochs == 0


def run_contact_epochs(memory, n_epochs, dt=0.005, duration=4.0, surface=1.08, noise=0.0):
    """A short Fig. 3 look-alike: min-jerk 1.35 m -> 1.0 m against a 1000 N/m surface."""
    t = np.arange(0.0, duration + dt / 2, dt)
    dmp = DMP(1, n_kernels=30, tau=duration).fit(t, *minimum_jerk(1.35, 1.0, duration, t))
    rng = np.random.default_rng(0)
    peaks = []
    for _ in range(n_epochs):
        dmp.reset()
        forces = []
        for k in range(t.size - 1):
            force = virtual_environment_force(dmp.y[0], surface, 1000.0)
            measured = force + noise * rng.standard_normal()
            memory.record(dmp.x, measured, k * dt)
            dmp.step(dt, memory.coupling(measured, dmp.x))
            forces.append(force)
        memory.update()
        peaks.append(max(forces))
    return peaks


def test_error_update_drives_the_contact_force_down():
    peaks = run_contact_epochs(ILCMemory(1), 6)
    assert peaks[0] > 1.5
    assert peaks[-1] < 0.2 * peaks[0]
    assert all(later < earlier for earlier, later in zip(peaks[:3], peaks[1:4]))


def test_q_filter_keeps_a_constant_and_stops_a_one_sample_spike():
    times = np.arange(0.0, 4.0, 0.005)
    x = phase_samples(times.size)
    constant = np.full(times.size, 2.0)
    plain, filtered = ILCMemory(1, q=1.0, c=0.5), ILCMemory(1, q=1.0, c=0.5, q_filter_hz=1.0)
    plain.update(x, constant)
    filtered.update(x, constant, times)
    # Unit gain at 0 Hz: a sustained force is learned as without the filter (c e = 1 m).
    np.testing.assert_allclose(filtered.learned(x), plain.learned(x), atol=1e-6)
    # (1e-6 relative ridge in the fit: 1.3e-6 m short of 1 m)
    np.testing.assert_allclose(filtered.learned(x)[:, 0], 1.0, atol=1e-5)
    spike = np.zeros(times.size)
    spike[400] = 40.0  # one 5 ms touch: c e = 20 m for one sample
    plain, filtered = ILCMemory(1, q=1.0, c=0.5), ILCMemory(1, q=1.0, c=0.5, q_filter_hz=1.0)
    plain.update(x, spike)
    filtered.update(x, spike, times)
    plain_peak = np.max(np.abs(plain.learned(x)))
    filtered_peak = np.max(np.abs(filtered.learned(x)))
    # A 1 Hz filter spreads one 5 ms sample over about half a second: about a hundredth of its
    # 20 m is left (0.22 m), where the kernel fit alone keeps 0.60 m.
    assert filtered_peak < 0.02 * 20.0
    assert filtered_peak < 0.5 * plain_peak
    # The filter changes the timing, not the sum: the mean learned term over the epoch stays.
    np.testing.assert_allclose(np.mean(filtered.learned(x)), np.mean(plain.learned(x)),
                               rtol=0.15)


def test_q_filter_errors_name_the_setting():
    times = np.arange(0.0, 1.0, 0.01)
    x = phase_samples(times.size)
    errors = np.ones(times.size)
    with pytest.raises(ValueError, match="times must be given when q_filter_hz > 0"):
        ILCMemory(1, q_filter_hz=2.0).update(x, errors)
    with pytest.raises(ValueError, match="q_filter_hz must be below half the sampling rate, "
                                         "50 Hz, got 60 Hz"):
        ILCMemory(1, q_filter_hz=60.0).update(x, errors, times)
    with pytest.raises(ValueError, match="a Q filter needs more than 9 samples"):
        ILCMemory(1, q_filter_hz=2.0).update(x[:5], errors[:5], times[:5])


def test_q_filter_survives_a_round_trip_and_old_saves_have_none():
    times = np.arange(0.0, 2.0, 0.01)
    memory = ILCMemory(1, q=1.0, q_filter_hz=1.5)
    memory.update(phase_samples(times.size), np.sin(times), times)
    restored = ILCMemory.from_arrays(memory.to_arrays())
    assert restored.q_filter_hz == 1.5  # exact here and below: saved and loaded values
    np.testing.assert_array_equal(restored.weights_, memory.weights_)
    old = memory.to_arrays()
    del old["q_filter_hz"]
    assert ILCMemory.from_arrays(old).q_filter_hz == 0.0


def test_q_filter_with_q_one_drives_the_contact_force_down():
    peaks = run_contact_epochs(ILCMemory(1, q=1.0, q_filter_hz=1.0), 6)
    assert peaks[0] > 1.5
    assert peaks[-1] < 0.2 * peaks[0]
    assert all(later < earlier for earlier, later in zip(peaks, peaks[1:]))


# ---------------------------------------------------------------------- the noise gain
def _noisy_epochs(noise_gain: bool, repeating: np.ndarray, noise_std: float, epochs: int,
                  seed: int = 3) -> ILCMemory:
    """``epochs`` updates of a memory from errors ``repeating + noise`` (open loop: the error
    does not answer the learned term, as in free air), the memory told the noise's std."""
    rng = np.random.default_rng(seed)
    n = repeating.size
    memory = ILCMemory(1, n_kernels=30, c=0.5, noise_gain=noise_gain)
    memory.set_noise_std(noise_std)
    x, times = phase_samples(n), np.arange(n) * 0.005
    for _ in range(epochs):
        memory.update(x, repeating + rng.normal(0.0, noise_std, n), times)
    return memory


def test_the_noise_gain_does_not_take_in_noise_the_plant_does_not_answer():
    # Pure noise on an error that the learned term does not change (free air): with Q = 0.99
    # and L = 1 the memory integrates it over epochs; the noise gain leaves a fraction (measured
    # 0.39 of the RMS: 0.033 against 0.086 m).
    n = 3200
    x = phase_samples(n)
    plain = _noisy_epochs(False, np.zeros(n), 0.5, 10)
    gained = _noisy_epochs(True, np.zeros(n), 0.5, 10)
    plain_rms = np.sqrt(np.mean(plain.learned(x) ** 2))
    gained_rms = np.sqrt(np.mean(gained.learned(x) ** 2))
    assert gained_rms < 0.5 * plain_rms, (gained_rms, plain_rms)


def test_the_noise_gain_learns_an_error_well_above_the_noise_as_without_it():
    n = 3200
    x = phase_samples(n)
    repeating = np.where(np.arange(n) > n // 2, 3.0, 0.0)  # a sustained 3 N contact force
    plain = _noisy_epochs(False, repeating, 0.5, 1)
    gained = _noisy_epochs(True, repeating, 0.5, 1)
    in_contact = np.arange(n) > n // 2 + 200
    np.testing.assert_allclose(gained.learned(x)[in_contact], plain.learned(x)[in_contact],
                               rtol=0.05)


def test_without_a_noise_the_noise_gain_changes_nothing():
    n = 800
    x, times = phase_samples(n), np.arange(n) * 0.005
    errors = np.sin(np.linspace(0.0, 6.0, n))
    memories = [ILCMemory(1, noise_gain=gain) for gain in (False, True)]
    for memory in memories:
        memory.update(x, errors, times)
    np.testing.assert_array_equal(memories[0].weights_, memories[1].weights_)
    with pytest.raises(ValueError, match=r"noise_std must be >= 0, got \[-0.1\]"):
        memories[1].set_noise_std(-0.1)
    with pytest.raises(ValueError, match="noise_gain must be True or False, got 1"):
        ILCMemory(1, noise_gain=1)
    noisy = ILCMemory(1, noise_gain=True)
    noisy.set_noise_std(0.5)
    with pytest.raises(ValueError, match="times must be given for the noise gain"):
        noisy.update(x, errors)
