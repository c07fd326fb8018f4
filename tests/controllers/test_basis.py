"""The phase basis of Eqs. (3)-(4): kernel layout, normalisation, least-squares fit."""

import numpy as np
import pytest

from coupled_dmp.controllers.basis import PhaseBasis


def test_kernel_layout():
    basis = PhaseBasis(n_kernels=5, alpha_x=2.0)
    np.testing.assert_allclose(basis.centers, np.exp(-2.0 * np.arange(5) / 4))
    gaps = np.diff(basis.centers)
    np.testing.assert_allclose(basis.widths[:-1], 1.0 / gaps**2)
    assert basis.widths[-1] == basis.widths[-2]  # exact: the last width is a copy
    # Centres spread evenly in time over one tau: t_i = -ln(c_i) / alpha_x.
    np.testing.assert_allclose(np.diff(-np.log(basis.centers) / 2.0), 0.25)


def test_features_are_normalised():
    x = np.linspace(0.05, 1.0, 40)
    plain = PhaseBasis(20, multiply_by_phase=False).features(x)
    scaled = PhaseBasis(20, multiply_by_phase=True).features(x)
    assert plain.shape == (40, 20)
    np.testing.assert_allclose(plain.sum(axis=1), 1.0)
    np.testing.assert_allclose(scaled.sum(axis=1), x)
    assert np.all(plain >= 0.0)


def test_features_keep_input_shape():
    basis = PhaseBasis(7)
    assert basis.features(0.5).shape == (7,)
    assert basis.features(np.full((3, 4), 0.5)).shape == (3, 4, 7)
    weights = np.ones((2, 7))
    assert basis.evaluate(weights, 0.5).shape == (2,)
    assert basis.evaluate(weights, np.full((3, 4), 0.5)).shape == (3, 4, 2)


@pytest.mark.parametrize("multiply_by_phase", [False, True])
def test_evaluate_at_one_phase_value_is_the_batch_result(multiply_by_phase):
    # A controller evaluates one float per sample on a shorter path; it must give the batch
    # result to round-off (a different order of operations than the matrix product's).
    rng = np.random.default_rng(5)
    basis = PhaseBasis(30, multiply_by_phase=multiply_by_phase)
    weights = rng.normal(size=(3, 30))
    phases = np.concatenate([rng.uniform(0.0, 1.0, 500), [0.0, 1e-9, 1.0, 5.0, 50.0]])
    for x in phases:
        batch = basis.features(np.asarray(x)) @ weights.T
        np.testing.assert_allclose(basis.evaluate(weights, float(x)), batch, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(basis.evaluate(weights, x), batch,  # x an np.float64
                                   rtol=1e-12, atol=1e-15)


def test_features_stay_finite_far_from_the_centres():
    basis = PhaseBasis(200, alpha_x=8.0, multiply_by_phase=False)
    features = basis.features(np.array([-50.0, 0.0, 50.0]))
    assert np.all(np.isfinite(features))
    np.testing.assert_allclose(features.sum(axis=1), 1.0)
    # Exact: the other kernels underflow to 0, so the nearest one is normalised by itself (a / a).
    assert features[0, -1] == 1.0  # nearest kernel is the last (smallest) centre
    assert features[2, 0] == 1.0


def test_fit_recovers_weights_of_an_encoded_signal():
    rng = np.random.default_rng(3)
    basis = PhaseBasis(25)
    weights = rng.normal(size=(2, 25))
    x = np.exp(-2.0 * np.linspace(0.0, 1.0, 2000))
    recovered = basis.fit(x, basis.evaluate(weights, x))
    np.testing.assert_allclose(recovered, weights, atol=1e-6)


def test_ridge_keeps_unexcited_kernels_at_zero():
    basis = PhaseBasis(10, multiply_by_phase=False)
    x = np.linspace(0.8, 1.0, 200)  # only the first few kernels are excited
    targets = np.ones((200, 1))
    weights = basis.fit(x, targets, ridge=1e-6)
    assert abs(weights[0, -1]) < 1e-3
    np.testing.assert_allclose(basis.evaluate(weights, x), targets, atol=1e-3)


@pytest.mark.parametrize("n_kernels", [1, 0, 3.0])
def test_bad_kernel_count_raises(n_kernels):
    with pytest.raises(ValueError, match=r"^n_kernels must"):
        PhaseBasis(n_kernels)


@pytest.mark.parametrize("alpha_x", [0.0, -2.0, np.nan])
def test_bad_alpha_x_raises(alpha_x):
    with pytest.raises(ValueError, match=r"^alpha_x must"):
        PhaseBasis(10, alpha_x=alpha_x)
