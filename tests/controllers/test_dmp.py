"""The DMP core: fitting accuracy, closed-loop step vs open-loop rollout, scaling, bad input."""

import numpy as np
import pytest

from coupled_dmp.controllers.dmp import DMP, minimum_jerk

DT = 0.001
DURATION = 15.0
START, GOAL = 1.35, 1.0


@pytest.fixture(scope="module")
def demo():
    t = np.arange(0.0, DURATION + DT / 2, DT)
    y, yd, ydd = minimum_jerk(START, GOAL, DURATION, t)
    return t, y, yd, ydd


@pytest.fixture(scope="module")
def fitted(demo):
    return DMP(1, n_kernels=50).fit(*demo)


def step_run(dmp, n_steps, dt=DT, velocity_coupling=None, acceleration_coupling=None):
    dmp.reset()
    samples = []
    for k in range(n_steps):
        c_v = None if velocity_coupling is None else velocity_coupling[k]
        c_a = None if acceleration_coupling is None else acceleration_coupling[k]
        samples.append(np.concatenate(dmp.step(dt, c_v, c_a)))
    return np.array(samples)


def test_fit_reproduces_minimum_jerk_demo_and_reaches_goal(fitted, demo):
    t, y, _, _ = demo
    rollout = fitted.rollout(DT)
    assert fitted.tau == pytest.approx(DURATION)
    assert rollout.t[-1] == pytest.approx(DURATION)
    rms = np.sqrt(np.mean((rollout.y - y[1:]) ** 2))
    assert rms < 0.5e-3
    assert abs(rollout.y[-1, 0] - GOAL) < 0.5e-3
    settled = fitted.rollout(DT, duration=2 * DURATION)
    assert abs(settled.y[-1, 0] - GOAL) < 0.5e-3
    assert abs(settled.yd[-1, 0]) < 1e-4


def test_fit_with_finite_difference_derivatives(demo):
    t, y, _, _ = demo
    dmp = DMP(1, n_kernels=50).fit(t, y[:, 0])
    rms = np.sqrt(np.mean((dmp.rollout(DT).y - y[1:]) ** 2))
    assert rms < 0.5e-3


def test_step_matches_rollout(fitted):
    rng = np.random.default_rng(0)
    n_steps = 3000
    c_v = rng.normal(0.0, 0.01, (n_steps, 1))
    c_a = rng.normal(0.0, 0.1, (n_steps, 1))
    for velocity, acceleration in ((None, None), (c_v, c_a)):
        rollout = fitted.rollout(DT, n_steps * DT, velocity, acceleration)
        stepped = step_run(fitted, n_steps, DT, velocity, acceleration)
        np.testing.assert_allclose(stepped[:, 0], rollout.y[:, 0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(stepped[:, 1], rollout.yd[:, 0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(stepped[:, 2], rollout.ydd[:, 0], rtol=0, atol=1e-9)
    assert fitted.x == pytest.approx(rollout.x[-1], rel=1e-12)
    assert fitted.t == pytest.approx(rollout.t[-1], rel=1e-12)


def test_step_is_exact_on_the_linear_part():
    # Without forcing term the exact ZOH step follows the continuous spring-damper exactly.
    dmp = DMP(1, n_kernels=5, tau=2.0)
    dmp.set_goal(1.0)
    dmp.reset(0.0)
    omega = dmp.alpha_z / 2.0 / dmp.tau  # critically damped: double pole at -alpha_z / (2 tau)
    for _ in range(500):
        y, _, _ = dmp.step(0.004)
    expected = 1.0 - (1.0 + omega * dmp.t) * np.exp(-omega * dmp.t)
    assert y[0] == pytest.approx(expected, abs=1e-12)


def test_multi_dof_shares_one_phase_and_matches_single_dof_fits(demo):
    t = demo[0]
    starts, goals = np.array([1.35, 0.2, -0.3]), np.array([1.0, 0.5, -0.1])
    y, yd, ydd = minimum_jerk(starts, goals, DURATION, t)
    joint = DMP(3, n_kernels=50).fit(t, y, yd, ydd)
    rollout = joint.rollout(DT)
    for dof in range(3):
        single = DMP(1, n_kernels=50).fit(t, y[:, dof], yd[:, dof], ydd[:, dof])
        np.testing.assert_allclose(single.rollout(DT).y[:, 0], rollout.y[:, dof], atol=1e-12)
    joint.reset()
    for _ in range(100):
        joint.step(DT)
    assert np.ndim(joint.x) == 0
    assert joint.x == pytest.approx(np.exp(-joint.alpha_x * 100 * DT / DURATION), rel=1e-12)


def test_goal_and_start_changes_between_runs(demo):
    dmp = DMP(1, n_kernels=50).fit(*demo)
    dmp.set_goal(0.8)
    dmp.set_start(1.5)
    rollout = dmp.rollout(DT, duration=2 * DURATION)
    assert rollout.y[0, 0] == pytest.approx(1.5, abs=1e-4)
    assert rollout.y[-1, 0] == pytest.approx(0.8, abs=1e-3)
    dmp.reset()
    np.testing.assert_array_equal(dmp.y, [1.5])  # exact: reset copies the start
    dmp.reset(y0=1.2, yd0=0.1)
    np.testing.assert_array_equal(dmp.y, [1.2])
    np.testing.assert_allclose(dmp.z, [0.1 * DURATION])


def test_goal_change_during_run(fitted):
    dmp = DMP(1, n_kernels=50)
    dmp.weights_, dmp.y0, dmp.goal, dmp.tau = fitted.weights_, fitted.y0, fitted.goal, fitted.tau
    dmp.reset()
    for k in range(int(2 * DURATION / DT)):
        if k == int(5.0 / DT):
            dmp.set_goal(0.9)
        y, yd, _ = dmp.step(DT)
    assert y[0] == pytest.approx(0.9, abs=1e-3)
    assert abs(yd[0]) < 1e-3


def test_doubling_tau_doubles_duration_on_the_same_path(demo):
    dmp = DMP(1, n_kernels=50).fit(*demo)
    original = dmp.rollout(DT)
    dmp.tau = 2 * DURATION
    slow = dmp.rollout(DT)
    assert slow.t[-1] == pytest.approx(2 * DURATION)
    # Sample 2k + 1 of the slow run is at time 2 t_k.
    np.testing.assert_allclose(slow.y[1::2], original.y, atol=1e-8)
    np.testing.assert_allclose(2 * slow.yd[1::2], original.yd, atol=1e-8)


def test_tau_change_during_run_keeps_phase_continuous_and_reaches_goal(fitted):
    dmp = DMP(1, n_kernels=50)
    dmp.weights_, dmp.y0, dmp.goal = fitted.weights_, fitted.y0, fitted.goal
    dmp.tau = DURATION
    dmp.reset()
    for _ in range(int(5.0 / DT)):
        dmp.step(DT)
    phase_before = dmp.x
    dmp.tau = 2 * DURATION
    dmp.step(DT)
    assert dmp.x == pytest.approx(phase_before * np.exp(-dmp.alpha_x * DT / (2 * DURATION)))
    for _ in range(int(40.0 / DT)):
        y, _, _ = dmp.step(DT)
    assert y[0] == pytest.approx(GOAL, abs=0.5e-3)


def test_returned_state_is_a_copy(fitted):
    fitted.reset()
    y, _, _ = fitted.step(DT)
    y[0] = 123.0
    assert fitted.y[0] != 123.0


@pytest.mark.parametrize(
    "y, name",
    [
        (lambda y: np.where(np.arange(y.size)[:, None] == 7, np.nan, y), "y"),
        (lambda y: np.where(np.arange(y.size)[:, None] == 7, np.inf, y), "y"),
        (lambda y: np.hstack([y, y]), "y"),
        (lambda y: y[:-1], "y"),
    ],
)
def test_bad_demonstration_raises(demo, y, name):
    t, positions, _, _ = demo
    with pytest.raises(ValueError, match=rf"^{name} must"):
        DMP(1).fit(t, y(positions))


def test_bad_derivatives_raise(demo):
    t, y, yd, ydd = demo
    with pytest.raises(ValueError, match=r"^yd must"):
        DMP(1).fit(t, y, yd[:-1], ydd)
    bad = ydd.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match=r"^ydd must be finite"):
        DMP(1).fit(t, y, yd, bad)


def test_non_increasing_times_raise(demo):
    t, y, _, _ = demo
    repeated = t.copy()
    repeated[10] = repeated[9]
    with pytest.raises(ValueError, match=r"^t must be strictly increasing.*t\[9\]"):
        DMP(1).fit(repeated, y)
    with pytest.raises(ValueError, match=r"^t must be strictly increasing"):
        DMP(1).fit(t[::-1], y)
    with pytest.raises(ValueError, match=r"^t must hold at least 3"):
        DMP(1).fit(t[:2], y[:2])
    with pytest.raises(ValueError, match=r"^t must have shape"):
        DMP(1).fit(t[:, None], y)


@pytest.mark.parametrize("tau", [0.0, -1.0, np.nan, np.inf])
def test_bad_tau_raises(tau):
    with pytest.raises(ValueError, match=r"^tau must"):
        DMP(1, tau=tau)
    dmp = DMP(1)
    with pytest.raises(ValueError, match=r"^tau must"):
        dmp.tau = tau


@pytest.mark.parametrize("n_kernels", [1, 0, -3, 2.5, True])
def test_too_few_kernels_raise(n_kernels):
    with pytest.raises(ValueError, match=r"^n_kernels must"):
        DMP(1, n_kernels=n_kernels)


def test_bad_constructor_arguments_raise():
    with pytest.raises(ValueError, match=r"^n_dofs must"):
        DMP(0)
    with pytest.raises(ValueError, match=r"^alpha_z must"):
        DMP(1, alpha_z=-1.0)
    with pytest.raises(ValueError, match=r"^alpha_x must"):
        DMP(1, alpha_x=0.0)


def test_bad_step_arguments_raise(fitted):
    dmp = DMP(2, n_kernels=10)
    for dt in (0.0, -DT, np.nan):
        with pytest.raises(ValueError, match=r"^dt must"):
            dmp.step(dt)
    with pytest.raises(ValueError, match=r"^velocity_coupling must have shape \(2,?\)"):
        dmp.step(DT, velocity_coupling=np.zeros(3))
    with pytest.raises(ValueError, match=r"^acceleration_coupling must have shape \(2,?\)"):
        dmp.step(DT, acceleration_coupling=np.zeros((2, 1)))
    with pytest.raises(ValueError, match=r"^velocity_coupling must be finite"):
        dmp.step(DT, velocity_coupling=[0.0, np.nan])
    with pytest.raises(ValueError, match=r"^acceleration_coupling must be finite"):
        dmp.step(DT, acceleration_coupling=np.inf)
    with pytest.raises(ValueError, match=r"^velocity_coupling must be numeric"):
        dmp.step(DT, velocity_coupling="a")
    # Nothing ran: the state is untouched by the rejected calls.
    assert dmp.t == 0.0 and dmp.x == 1.0


def test_bad_goal_and_start_raise():
    dmp = DMP(2)
    with pytest.raises(ValueError, match=r"^goal must have shape \(2,?\)"):
        dmp.set_goal([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"^y0 must be finite"):
        dmp.set_start([np.nan, 0.0])
    with pytest.raises(ValueError, match=r"^yd0 must have shape"):
        dmp.reset(yd0=[0.0])


def test_bad_rollout_arguments_raise(fitted):
    with pytest.raises(ValueError, match=r"^duration must"):
        fitted.rollout(DT, duration=DT)
    with pytest.raises(ValueError, match=r"^dt must"):
        fitted.rollout(-DT)
    with pytest.raises(ValueError, match=r"^velocity_coupling must"):
        fitted.rollout(DT, duration=1.0, velocity_coupling=np.zeros((999, 1)))
    with pytest.raises(ValueError, match=r"^acceleration_coupling must be finite"):
        fitted.rollout(DT, duration=1.0, acceleration_coupling=np.full((1000, 1), np.nan))


def test_minimum_jerk_profile():
    t = np.linspace(0.0, 2.0, 5)
    y, yd, ydd = minimum_jerk([0.0, 1.0], [1.0, 0.0], 2.0, t)
    np.testing.assert_allclose(y[[0, 2, 4]], [[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])
    np.testing.assert_allclose(yd[[0, 4]], 0.0, atol=1e-15)
    np.testing.assert_allclose(ydd[[0, 2, 4]], 0.0, atol=1e-15)
    assert yd[2, 0] == pytest.approx(1.875 / 2.0)


def test_forcing_matches_the_phase_basis_everywhere():
    # DMP evaluates its kernels itself (floored exponents, no subnormals); same values as
    # PhaseBasis, also far outside the centres where every kernel underflows.
    rng = np.random.default_rng(1)
    for n_kernels, alpha_x in ((50, 2.0), (200, 8.0)):
        dmp = DMP(2, n_kernels=n_kernels, alpha_x=alpha_x)
        dmp.weights_ = rng.normal(size=(2, n_kernels))
        x = np.concatenate([np.linspace(-0.5, 1.5, 401), np.geomspace(1e-12, 1.0, 200)])
        expected = dmp.basis.evaluate(dmp.weights_, x)
        np.testing.assert_allclose(dmp.forcing(x), expected, rtol=0, atol=1e-12)
        for value in x[::37]:
            np.testing.assert_allclose(dmp._forcing_at(float(value)), dmp.forcing(value),
                                       rtol=0, atol=1e-12)
        assert dmp.forcing(np.full((3, 4), 0.5)).shape == (3, 4, 2)


def test_fit_agrees_with_lstsq_and_handles_rank_deficient_demos(demo):
    t, y, yd, ydd = demo
    dmp = DMP(1, n_kernels=50).fit(t, y, yd, ydd)
    x = np.exp(-dmp.alpha_x * t / DURATION)
    targets = DURATION**2 * ydd + dmp.alpha_z * DURATION * yd - dmp.alpha_z * dmp.beta_z * (
        GOAL - y
    )
    reference = dmp.basis.fit(x, targets)  # lstsq on the design
    scale = np.abs(reference).max()
    np.testing.assert_allclose(dmp.weights_, reference, rtol=0, atol=1e-9 * scale)
    # Six samples cannot pin 50 weights: the normal equations are singular, lstsq takes over.
    coarse = slice(None, None, len(t) // 5)
    sparse = DMP(1, n_kernels=50).fit(t[coarse], y[coarse], yd[coarse], ydd[coarse])
    assert np.all(np.isfinite(sparse.weights_))
    x = np.exp(-sparse.alpha_x * (t[coarse] - t[0]) / sparse.tau)
    target = sparse.tau**2 * ydd[coarse] + sparse.alpha_z * sparse.tau * yd[coarse] - (
        sparse.alpha_z * sparse.beta_z * (y[coarse][-1] - y[coarse])
    )
    np.testing.assert_allclose(sparse.forcing(x), target, atol=1e-6 * np.abs(target).max())


def test_step_follows_changes_of_gains_and_dt(fitted):
    dmp = DMP(1, n_kernels=50)
    dmp.weights_, dmp.y0, dmp.goal, dmp.tau = fitted.weights_, fitted.y0, fitted.goal, fitted.tau
    reference = DMP(1, n_kernels=50, alpha_z=24.0)
    reference.weights_, reference.y0, reference.goal = dmp.weights_, dmp.y0, dmp.goal
    reference.tau = dmp.tau
    dmp.reset()
    dmp.step(DT)  # caches the step map of alpha_z = 48
    dmp.alpha_z, dmp.beta_z = 24.0, 6.0
    dmp.reset()
    reference.reset()
    for dt in [DT] * 50 + [2 * DT] * 50 + [DT] * 10:
        expected = reference.step(dt)
        # Exact: both step with the step map the same code makes from the same gains and dt.
        np.testing.assert_array_equal(dmp.step(dt)[0], expected[0])
    # A numpy float dt gives the same step as the Python float (the same double).
    np.testing.assert_array_equal(dmp.step(np.float64(DT))[0], reference.step(DT)[0])


def test_advance_on_floats_is_step_to_round_off():
    # A 3-DOF fit, stepped with couplings by ``step`` and by ``advance`` from the same states:
    # the same products on floats, so the same states to round-off; ``advance`` leaves the
    # DMP's own state alone.
    times = np.linspace(0.0, 2.0, 201)
    path = np.column_stack([np.ravel(minimum_jerk(start, goal, 2.0, times)[0]) for start, goal in
                            ((0.1, 0.4), (-0.2, 0.3), (1.0, 0.7))])
    dmp = DMP(3, n_kernels=25).fit(times, path)
    rng = np.random.default_rng(3)
    dmp.reset()
    y, z, x = dmp.y.tolist(), dmp.z.tolist(), dmp.x
    for _ in range(300):
        c_v, c_a = rng.normal(0.0, 0.01, 3), rng.normal(0.0, 0.5, 3)
        before = (dmp.y.copy(), dmp.z.copy(), dmp.x)
        y, z, x, yd = dmp.advance(0.005, y, z, x, c_v.tolist(), c_a.tolist())
        np.testing.assert_array_equal(dmp.y, before[0])
        position, velocity, _ = dmp.step(0.005, c_v, c_a)
        scale = max(1.0, float(np.max(np.abs(dmp.z))))
        np.testing.assert_allclose(y, position, rtol=0, atol=1e-12)
        np.testing.assert_allclose(z, dmp.z, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(yd, velocity, rtol=0, atol=1e-12 * scale)
        assert x == dmp.x  # the same product
        y, z = dmp.y.tolist(), dmp.z.tolist()  # both go on from the same state
    with pytest.raises(ValueError, match="acceleration_coupling must be finite"):
        dmp.advance(0.005, y, z, x, [0.0] * 3, [0.0, float("nan"), 0.0])
