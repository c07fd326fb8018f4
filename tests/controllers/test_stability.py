"""Appendix, Eqs. (25)-(31): the coupled pair's poles, derived vs printed, Fig. 11, gain checks.

The derivation is checked against a simulation of two ``DMP`` objects (f = 0) coupled by the
virtual spring, in the loop written out here, not through the module under test.
"""

import numpy as np
import pytest

from coupled_dmp.controllers.dmp import DMP
from coupled_dmp.controllers.stability import (
    characteristic_coefficients,
    check_gains,
    eigenvalues,
    root_locus,
    sampled_gain_limit,
    sampled_loop_matrix,
    sampled_spectral_radius,
    system_matrix,
)

ALPHA_Z, BETA_Z = 48.0, 12.0


def simulate_pair(ck, c2, tau, dt, n_steps, scheme, y_start=(0.0, 0.0), goals=(0.1, -0.1)):
    """Two unforced DMPs joined by C12 = c k (d_d - e) = -C21 with d_d = 0; returns e = y1 - y2."""
    dmps = []
    for start, goal in zip(y_start, goals):
        dmp = DMP(1, alpha_z=ALPHA_Z, beta_z=BETA_Z, tau=tau)
        dmp.set_start(start)
        dmp.set_goal(goal)
        dmp.reset()
        dmps.append(dmp)
    first, second = dmps
    previous = None
    errors = [first.y[0] - second.y[0]]
    for _ in range(n_steps):
        coupling = -ck * (first.y[0] - second.y[0])
        if scheme == "acceleration":
            c_v, c_a = 0.0, coupling
        else:
            rate = 0.0 if previous is None else (coupling - previous) / dt
            c_v, c_a = coupling, c2 * rate
        previous = coupling
        first.step(dt, c_v, c_a)
        second.step(dt, -c_v, -c_a)
        errors.append(first.y[0] - second.y[0])
    return np.array(errors)


def step_response(poles, final, t):
    """Solution of e'' + a1 e' + a0 e = a0 * final with e(0) = e'(0) = 0."""
    first, second = poles
    if abs(first - second) < 1e-9:
        return final * (1.0 - (1.0 - first * t) * np.exp(first * t))
    shape = (second * np.exp(first * t) - first * np.exp(second * t)) / (second - first)
    return np.real(final * (1.0 - shape))


def test_derived_coefficients_by_hand_and_paper_formula_as_printed():
    tau, ck, c2 = 2.0, 30.0, 1.5
    a1, a0 = characteristic_coefficients(ALPHA_Z, BETA_Z, tau, ck, c2)
    assert a1 == pytest.approx((ALPHA_Z * tau + 2 * ck * (c2 + tau)) / tau**2)
    assert a0 == pytest.approx((ALPHA_Z * BETA_Z + 2 * ALPHA_Z * ck) / tau**2)
    p1, p0 = characteristic_coefficients(ALPHA_Z, BETA_Z, tau, ck, c2, formula="paper")
    assert p1 == pytest.approx(a1)
    assert p0 == pytest.approx((ALPHA_Z * BETA_Z * tau + 2 * ck) / tau**2)
    b1, b0 = characteristic_coefficients(ALPHA_Z, BETA_Z, tau, ck, c2, scheme="acceleration")
    assert (b1, b0) == pytest.approx((ALPHA_Z / tau, (ALPHA_Z * BETA_Z + 2 * ck) / tau**2))
    # Velocity only is the first scheme with c2 = 0; one DMP on a surface sees c k, not 2 c k.
    assert characteristic_coefficients(ALPHA_Z, BETA_Z, tau, ck, 99.0, scheme="velocity") == (
        pytest.approx(characteristic_coefficients(ALPHA_Z, BETA_Z, tau, ck, 0.0))
    )
    assert characteristic_coefficients(ALPHA_Z, BETA_Z, tau, ck, c2, coupled_pair=False) == (
        pytest.approx(characteristic_coefficients(ALPHA_Z, BETA_Z, tau, ck / 2, c2))
    )
    matrix = system_matrix(ALPHA_Z, BETA_Z, tau, ck, c2)
    np.testing.assert_allclose(matrix, [[-a1, 1.0], [-a0, 0.0]])
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(matrix)),
        np.sort_complex(eigenvalues(ALPHA_Z, BETA_Z, tau, ck, c2)),
    )


def test_simulated_pair_follows_the_derived_poles_not_the_printed_ones():
    tau, ck, c2, dt = 1.0, 20.0, 1.0, 2e-4
    n_steps = 2500
    errors = simulate_pair(ck, c2, tau, dt, n_steps, "velocity_acceleration")
    t = dt * np.arange(n_steps + 1)
    derived = eigenvalues(ALPHA_Z, BETA_Z, tau, ck, c2)
    printed = eigenvalues(ALPHA_Z, BETA_Z, tau, ck, c2, formula="paper")
    np.testing.assert_allclose(derived, [-104.0, -24.0])
    np.testing.assert_allclose(printed, [-123.0, -5.0], atol=0.2)
    # Fixed point of the derived ODE: alpha_z beta_z (g1 - g2) / (alpha_z (beta_z + 2 c k)).
    final = BETA_Z * 0.2 / (BETA_Z + 2 * ck)
    assert errors[-1] == pytest.approx(final, rel=1e-4)
    deviation = np.max(np.abs(errors - step_response(derived, final, t)))
    assert deviation < 5e-3 * final
    assert np.max(np.abs(errors - step_response(printed, final, t))) > 100 * deviation
    # The slow decay rate read off the simulation is the derived slow pole.
    window = (t > 0.1) & (t < 0.3)
    slope = np.polyfit(t[window], np.log(np.abs(errors[window] - final)), 1)[0]
    assert slope == pytest.approx(-24.0, rel=0.02)


def test_simulated_acceleration_only_pair_oscillates_at_the_derived_frequency():
    tau, ck, dt = 1.0, 200.0, 2e-4
    n_steps = 2500
    errors = simulate_pair(ck, 0.0, tau, dt, n_steps, "acceleration")
    t = dt * np.arange(n_steps + 1)
    poles = eigenvalues(ALPHA_Z, BETA_Z, tau, ck, 0.0, scheme="acceleration")
    np.testing.assert_allclose(poles, [-24.0 - 20.0j, -24.0 + 20.0j])
    assert abs(poles[0].imag) == pytest.approx(np.sqrt(8 * ck) / (2 * tau))
    final = ALPHA_Z * BETA_Z * 0.2 / (ALPHA_Z * BETA_Z + 2 * ck)
    deviation = np.max(np.abs(errors - step_response(poles, final, t)))
    assert deviation < 1e-2 * final
    # The error overshoots its final value: underdamped.
    assert errors.max() > 1.015 * final  # exp(-pi * 24 / 20) = 2.3 % overshoot


def test_fig11_root_locus():
    ck = np.linspace(0.0, 10000.0, 2001)
    for formula in ("derived", "paper"):
        locus = root_locus(ALPHA_Z, BETA_Z, 1.0, 1.0, ck, formula=formula)
        assert locus.max_imag("velocity_acceleration") == 0.0
        assert locus.is_stable()
        if formula == "derived":
            # c2 = tau pins the slow pole at -alpha_z / (2 tau); the fast one is that - 4 c k / tau.
            np.testing.assert_allclose(locus.velocity_acceleration[:, 1].real, -24.0)
            np.testing.assert_allclose(locus.velocity_acceleration[:, 0].real, -24.0 - 4 * ck)
        else:
            assert locus.velocity_acceleration[-1, 1].real == pytest.approx(-0.514, abs=1e-3)
    imaginary = np.max(np.abs(locus.acceleration.imag), axis=1)
    assert imaginary[0] == 0.0
    assert np.all(np.diff(imaginary) > 0.0)
    assert locus.max_imag("acceleration") == pytest.approx(np.sqrt(8 * 10000.0) / 2)
    assert np.all(locus.acceleration[1:].real == pytest.approx(-ALPHA_Z / 2))


def test_paper_formula_only_for_the_printed_case():
    with pytest.raises(ValueError, match="formula='paper'"):
        characteristic_coefficients(ALPHA_Z, BETA_Z, 1.0, 1.0, 1.0, "acceleration", "paper")
    with pytest.raises(ValueError, match="scheme"):
        characteristic_coefficients(ALPHA_Z, BETA_Z, 1.0, 1.0, 1.0, "jerk")
    with pytest.raises(ValueError, match="formula"):
        root_locus(ALPHA_Z, BETA_Z, 1.0, 1.0, [0.0, 1.0], formula="printed")
    with pytest.raises(ValueError, match="ck_values"):
        root_locus(ALPHA_Z, BETA_Z, 1.0, 1.0, [0.0, np.nan])


@pytest.mark.parametrize(
    "gains, name",
    [
        (dict(c=-0.5, k=1000.0, c2=1.0), "c must be >= 0"),
        (dict(c=0.5, k=-1000.0, c2=1.0), "k must be >= 0"),
        (dict(c=0.5, k=1000.0, c2=-1.0), "c2 must be >= 0"),
        (dict(c="0.5", k=1000.0, c2=1.0), "c must be a real number"),
    ],
)
def test_check_gains_refuses_wrong_signs(gains, name):
    with pytest.raises(ValueError, match=name):
        check_gains(ALPHA_Z, BETA_Z, 1.0, **gains)


def test_wrong_signed_c_is_unstable():
    # What check_gains guards against: with c < 0 the pair's poles cross into the right half.
    poles = eigenvalues(ALPHA_Z, BETA_Z, 1.0, -0.5 * 1000.0, 1.0)
    assert np.max(poles.real) > 0.0
    errors = simulate_pair(-0.5 * 1000.0, 1.0, 1.0, 1e-4, 300, "velocity_acceleration")
    assert np.abs(errors[-1]) > 1e3


def test_check_gains_passes_and_reports():
    result = check_gains(ALPHA_Z, BETA_Z, 5.0, 0.5, 1000.0, 30.0, dt=0.001, coupled_pair=False)
    assert np.all(result.eigenvalues.real < 0.0)
    assert result.loop_gain == pytest.approx(0.5 * 1000.0 * 0.001 / 5.0)
    assert result.derivative_loop_gain == pytest.approx(result.loop_gain * 30.0 / 5.0)
    assert result.spectral_radius < 1.0
    assert result.ck_limit > 500.0
    assert check_gains(ALPHA_Z, BETA_Z, 5.0, 0.5, 1000.0, 30.0).spectral_radius is None


def test_sampled_matrix_reproduces_the_dmp_loop_to_round_off():
    tau, ck, c2, dt = 1.0, 50.0, 0.5, 0.002
    errors = simulate_pair(ck, c2, tau, dt, 200, "velocity_acceleration",
                           y_start=(0.01, -0.01), goals=(0.0, 0.0))
    matrix = sampled_loop_matrix(ALPHA_Z, BETA_Z, tau, ck, c2, dt)
    state = np.array([0.02, 0.0, 0.02])
    predicted = [state[0]]
    for _ in range(200):
        state = matrix @ state
        predicted.append(state[0])
    np.testing.assert_allclose(errors, predicted, atol=1e-12)


@pytest.mark.parametrize(
    "tau, c2, scheme, approximate, n_steps",
    [
        (1.0, 0.0, "velocity", 1.0 / 0.001, 300),  # 2 c k dt / tau < 2
        # 2 c k c2 dt / tau^2 < 2
        (5.0, 30.0, "velocity_acceleration", 5.0**2 / (0.001 * 30.0), 1500),
        (1.0, 0.0, "acceleration", ALPHA_Z * 1.0 / 0.001, 4000),  # 2 c k dt / tau < 2 alpha_z
    ],
)
def test_sampled_bound_matches_the_closed_form_and_a_simulation(
    tau, c2, scheme, approximate, n_steps
):
    dt = 0.001
    limit = sampled_gain_limit(ALPHA_Z, BETA_Z, tau, c2, dt, scheme)
    assert limit == pytest.approx(approximate, rel=0.02)
    assert sampled_spectral_radius(ALPHA_Z, BETA_Z, tau, 0.97 * limit, c2, dt, scheme) < 1.0
    assert sampled_spectral_radius(ALPHA_Z, BETA_Z, tau, 1.03 * limit, c2, dt, scheme) > 1.0
    start = dict(y_start=(0.01, -0.01), goals=(0.0, 0.0))
    below = simulate_pair(0.97 * limit, c2, tau, dt, n_steps, scheme, **start)
    above = simulate_pair(1.03 * limit, c2, tau, dt, n_steps, scheme, **start)
    assert np.max(np.abs(below[-100:])) < np.abs(below[0])
    assert np.max(np.abs(above[-100:])) > 10 * np.abs(above[0])
    # check_gains agrees, names the gain and the bound.
    k = 1000.0
    check_gains(ALPHA_Z, BETA_Z, tau, 0.97 * limit / k, k, c2, dt=dt, scheme=scheme)
    with pytest.raises(ValueError, match=r"c=.* too large for dt=0.001.*must stay below"):
        check_gains(ALPHA_Z, BETA_Z, tau, 1.03 * limit / k, k, c2, dt=dt, scheme=scheme)


def test_one_dmp_on_a_surface_tolerates_twice_the_pair_gain():
    pair = sampled_gain_limit(ALPHA_Z, BETA_Z, 1.0, 0.0, 0.001, "velocity")
    single = sampled_gain_limit(ALPHA_Z, BETA_Z, 1.0, 0.0, 0.001, "velocity", coupled_pair=False)
    assert single == pytest.approx(2 * pair, rel=1e-6)


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="tau must be > 0"):
        check_gains(ALPHA_Z, BETA_Z, 0.0, 0.5, 1000.0, 1.0)
    with pytest.raises(ValueError, match="dt must be > 0"):
        check_gains(ALPHA_Z, BETA_Z, 1.0, 0.5, 1000.0, 1.0, dt=-0.001)
    with pytest.raises(ValueError, match="alpha_z must be > 0"):
        sampled_loop_matrix(-1.0, BETA_Z, 1.0, 1.0, 1.0, 0.001)
    with pytest.raises(ValueError, match="ck must be finite"):
        eigenvalues(ALPHA_Z, BETA_Z, 1.0, np.inf, 1.0)
