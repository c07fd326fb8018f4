"""The paper's 1-DOF results, asserted from the numbers the experiments return (not the PNGs)."""

import json

import numpy as np
import pytest

from coupled_dmp.controllers.coupling import virtual_environment_force
from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.experiments import one_dof as experiments


def summary(result):
    return {key: value for key, value in result.items() if key != "series"}


@pytest.fixture(scope="module")
def fig1():
    return experiments.fig1(series=True)


@pytest.fixture(scope="module")
def fig2():
    return experiments.fig2(series=True)


@pytest.fixture(scope="module")
def ilc_contact():
    return experiments.ilc_contact()


@pytest.fixture(scope="module")
def ilc_desired_force():
    return experiments.ilc_desired_force()


@pytest.fixture(scope="module")
def cooperative():
    return experiments.cooperative()


def _rest_gap_m(gamma: float, beta_z: float = 12.0) -> float:
    """Where the Fig. 1 DMP comes to rest above its goal, the limit at 0.9 m: the attractor's
    velocity beta_z * gap balances the repulsion 1 / (gamma gap^3) of Eq. (8)."""
    return (beta_z * gamma) ** -0.25


def test_fig1_stops_short_of_the_limit(fig1):
    limit_m = 0.9  # the goal of the 1.3 -> 0.9 m descent, where the limit sits
    assert fig1["min_y_m"] > limit_m + 0.01
    assert fig1["final_y_m"] > limit_m + 0.01
    # It comes to rest where the repulsion balances the attractor: gap 30.21 mm for gamma =
    # 1e5 (measured 30.23 mm) and 16.99 mm for a ten times steeper limit (measured 17.01 mm).
    assert fig1["final_y_m"] - limit_m == pytest.approx(_rest_gap_m(1e5), rel=5e-3)
    steep = experiments.fig1(gamma=1e6)
    assert steep["final_y_m"] - limit_m == pytest.approx(_rest_gap_m(1e6), rel=5e-3)
    # Far from the limit the coupled motion is the uncoupled one (the first 2 s within 0.03 mm).
    series = fig1["series"]
    np.testing.assert_allclose(series["y"][:2000], series["y_uncoupled"][:2000], atol=1e-4)
    assert fig1["uncoupled_final_y_m"] == pytest.approx(0.9, abs=1e-4)
    assert fig1["series"]["y"].shape == fig1["series"]["t"].shape == (5001,)


def test_fig2_velocity_acceleration_damps_the_overshoot(fig2):
    velocity, both, acceleration = (fig2[s] for s in experiments.FIG2_SCHEMES)
    for name in experiments.FIG2_SCHEMES:
        scheme = fig2[name]
        assert set(scheme) == {"peak_force_N", "final_force_N", "overshoot_N", "max_penetration_m"}
        # The figures are those of the simulated force curve (the obstacle at 1.0 m, 1000 N/m).
        force, y = fig2["series"][name]["force"], fig2["series"][name]["y"]
        np.testing.assert_allclose(force, 1000.0 * np.clip(1.0 - y, 0.0, None), atol=1e-9)
        assert scheme["peak_force_N"] == pytest.approx(force.max())
        assert scheme["final_force_N"] == pytest.approx(force[-1])
    # Velocity level: the force peaks mid-run (measured at 4.47 s) and falls back 0.043 N.
    assert np.argmax(fig2["series"]["velocity"]["force"]) < 0.5 * fig2["series"]["t"].size
    assert velocity["overshoot_N"] > 0.02
    assert both["overshoot_N"] < 0.1 * velocity["overshoot_N"]
    assert acceleration["max_penetration_m"] > 10 * velocity["max_penetration_m"]
    assert acceleration["max_penetration_m"] > 10 * both["max_penetration_m"]
    # The settled forces are the fixed points: k d with d = 0.1 m * beta_z / (beta_z + c k) at the
    # velocity level and 0.1 m * alpha_z beta_z / (alpha_z beta_z + c k) at the acceleration level.
    assert velocity["final_force_N"] == pytest.approx(100.0 * 12 / (12 + 500), rel=2e-3)
    assert both["final_force_N"] == pytest.approx(100.0 * 12 / (12 + 500), rel=2e-3)
    assert acceleration["final_force_N"] == pytest.approx(100.0 * 576 / (576 + 500), rel=2e-3)


def test_fig2_settles_where_its_gain_puts_the_fixed_point():
    # Half the gain, c k = 250: the fixed points move to 4.580 N (velocity level, measured
    # 4.5804 N) and 69.73 N (acceleration level, measured 69.738 N), about twice and 1.3 times
    # the c = 0.5 forces.
    result = experiments.fig2(c=0.25)
    assert result["velocity"]["final_force_N"] == pytest.approx(100.0 * 12 / (12 + 250), rel=2e-3)
    assert result["velocity_acceleration"]["final_force_N"] == pytest.approx(
        100.0 * 12 / (12 + 250), rel=2e-3)
    assert result["acceleration"]["final_force_N"] == pytest.approx(
        100.0 * 576 / (576 + 250), rel=2e-3)


def test_fig2_refuses_gains_the_sampled_loop_cannot_take():
    with pytest.raises(ValueError, match="c must be >= 0"):
        experiments.fig2(c=-0.5)
    with pytest.raises(ValueError, match="too large for dt=0.005"):
        experiments.fig2(dt=0.005)


def test_fig11_root_locus():
    result = experiments.fig11()
    assert result["velocity_acceleration_max_imag"] == 0.0
    assert result["velocity_acceleration_max_imag_paper"] == 0.0
    assert result["acceleration_max_imag"] == pytest.approx(np.sqrt(8 * 10000.0) / 2)
    assert result["max_real"] < 0.0
    json.dumps(result, allow_nan=False)


def test_ilc_contact_reduces_the_peak_force(ilc_contact):
    peaks = ilc_contact["peak_force_N"]
    assert peaks[0] > 1.5
    assert peaks[-1] <= 0.2 * peaks[0]
    noisy = ilc_contact["peak_force_noisy_N"]
    assert noisy[-1] <= 0.2 * noisy[0]
    # The force appears later with each epoch (paper, Sec. IV-A).
    onsets = ilc_contact["contact_onset_s"]
    assert all(later >= earlier for earlier, later in zip(onsets, onsets[1:]))
    assert onsets[-1] > onsets[0]
    # It learns to touch lightly, not to leave the box: the final force falls from 1.87 N to
    # 0.021 N (measured) with the tool still 0.02 mm into the box top at 1.08 m.
    final_forces, final_y = ilc_contact["final_force_N"], ilc_contact["final_y_m"]
    assert 0.0 < final_forces[-1] < 0.05 * final_forces[0]
    assert experiments.BOX_SURFACE_M - 1e-3 < final_y[-1] < experiments.BOX_SURFACE_M


def test_derivative_update_does_not_learn_a_light_contact(ilc_contact):
    # Eq. (23) as printed: the peaks first grow, and where they vanish the tool has been lifted
    # off the box, not brought to touch it lightly as the error update does.
    derivative = ilc_contact["peak_force_derivative_N"]
    assert max(derivative) > 2 * derivative[0]
    assert derivative[-1] == 0.0
    assert ilc_contact["final_y_derivative_m"][-1] > experiments.BOX_SURFACE_M + 0.01
    assert ilc_contact["final_y_m"][-1] < experiments.BOX_SURFACE_M
    assert 0.0 < ilc_contact["final_force_N"][-1] < 0.05


def test_ilc_desired_force_tracks_4_newton(ilc_desired_force):
    errors = ilc_desired_force["rms_error_N"]
    assert len(errors) == 9
    assert errors[-1] <= 0.5
    assert errors[0] > 3 * errors[-1]
    assert ilc_desired_force["final_force_N"][-1] == pytest.approx(4.0, abs=0.1)
    # F_d starts where the uncoupled motion reaches the box top: on the minimum-jerk path
    # 1.35 -> 1.0 m in 15 s, 10 s^3 - 15 s^4 + 6 s^5 = 0.27 / 0.35 at s = 0.65427, 9.814 s
    # (the fitted DMP's first 2 ms sample at or below it: 9.816 s, measured).
    roots = np.roots([6.0, -15.0, 10.0, 0.0, 0.0, -0.27 / 0.35])
    crossing = 15.0 * min(r.real for r in roots if abs(r.imag) < 1e-12 and 0 <= r.real <= 1)
    assert ilc_desired_force["contact_start_s"] == pytest.approx(crossing, abs=0.004)


def test_cooperative_error_falls_every_epoch_and_the_leader_does_not_move(cooperative):
    for case in ("lf_1_1", "lf_0_1"):
        errors = cooperative[case]["max_distance_error_m"]
        assert len(errors) == 5
        assert all(later < earlier for earlier, later in zip(errors, errors[1:]))
        assert errors[-1] < 0.1 * errors[0]
    assert cooperative["lf_0_1"]["leader_max_change_m"] == 0.0
    assert cooperative["lf_1_1"]["leader_max_change_m"] > 0.05


def test_results_are_json_documents(fig1, fig2, ilc_contact, ilc_desired_force, cooperative):
    for result in (fig1, fig2, ilc_contact, ilc_desired_force, cooperative):
        text = json.dumps(summary(result), allow_nan=False)
        assert json.loads(text) == json.loads(json.dumps(summary(result)))


def test_open_loop_stretch_equals_stepping_the_closed_loop():
    """The lean contact loop (rollout until first contact) against a plain step-by-step loop."""
    dt, n_steps = 0.01, 1500
    lean = ILCMemory(1)
    run = experiments._contact_epochs(lean, 2, dt, np.zeros(n_steps), noise_sigma=0.5, seed=4)
    plain = ILCMemory(1)
    dmp = experiments.fitted_dmp(*experiments.APPROACH)
    rng = np.random.default_rng(4)
    for epoch in range(2):
        noise = 0.5 * rng.standard_normal(n_steps)
        dmp.reset()
        for k in range(n_steps):
            force = virtual_environment_force(dmp.y[0], experiments.BOX_SURFACE_M, 1000.0)
            assert force == pytest.approx(run["force"][epoch, k], abs=1e-9)
            plain.record(dmp.x, force + noise[k], k * dt)
            dmp.step(dt, plain.coupling(force + noise[k], dmp.x))
        plain.update()
    np.testing.assert_allclose(plain.weights_, lean.weights_, atol=1e-9)


@pytest.mark.parametrize(
    "run, arguments, message",
    [
        (experiments.ilc_contact, dict(n_epochs=0), "n_epochs must be >= 1"),
        (experiments.ilc_contact, dict(q=1.5), "q must lie in"),
        (experiments.ilc_contact, dict(noise_sigma=-1.0), "noise_sigma must be >= 0"),
        (experiments.ilc_desired_force, dict(dt=0.0), "dt must be > 0"),
        (experiments.cooperative, dict(c=-0.5), "c must be >= 0"),
        (experiments.cooperative, dict(dt=0.2), "too large for dt=0.2"),
        (experiments.fig1, dict(dt=-1.0), "dt must be > 0"),
        (experiments.fig11, dict(n_points=1), "n_points must be >= 2"),
    ],
)
def test_bad_arguments_are_refused_before_running(run, arguments, message):
    with pytest.raises(ValueError, match=message):
        run(**arguments)
