import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from frugalrl.core.distributions import (
    boltzmann_log_probs,
    boltzmann_probs,
    boltzmann_sample,
    gaussian_log_prob,
    softmax_expectation,
    squash_log_std,
    tanh_gaussian_log_prob,
    tanh_gaussian_log_prob_of_action,
    tanh_gaussian_mode,
    tanh_gaussian_sample,
    tanh_log_det_jacobian,
)


def test_gaussian_log_prob_matches_scipy():
    x = np.array([[0.3, -1.2], [2.0, 0.1]], np.float32)
    mean = np.array([0.1, -1.0], np.float32)
    log_std = np.array([-0.5, 0.4], np.float32)
    expected = stats.norm.logpdf(x, mean, np.exp(log_std)).sum(-1)
    np.testing.assert_allclose(gaussian_log_prob(x, mean, log_std), expected, rtol=1e-5)


def test_tanh_gaussian_density_matches_numerical_change_of_variables():
    # The density of a = tanh(u), u ~ N(mu, sigma), is dF/da with F(a) = Phi((atanh a - mu)/sigma);
    # differentiate the CDF numerically (central differences) and compare.
    mu, sigma = 0.4, 0.7
    a = np.linspace(-0.97, 0.97, 41)
    h = 1e-5
    cdf = lambda x: stats.norm.cdf((np.arctanh(x) - mu) / sigma)
    numeric = (cdf(a + h) - cdf(a - h)) / (2 * h)
    u = jnp.asarray(np.arctanh(a)[:, None], jnp.float32)
    ours = np.exp(np.asarray(tanh_gaussian_log_prob(u, mu, np.log(sigma)), np.float64))
    np.testing.assert_allclose(ours, numeric, rtol=2e-3)


def test_tanh_gaussian_density_integrates_to_one_and_sums_over_dims():
    mu, log_std = jnp.array([-0.8, 1.1]), jnp.array([0.3, -0.6])
    a = np.linspace(-1 + 1e-7, 1 - 1e-7, 200_001)
    for d in range(2):
        lp = tanh_gaussian_log_prob_of_action(jnp.asarray(a[:, None]), mu[d], log_std[d], eps=0)
        assert np.trapezoid(np.exp(np.asarray(lp, np.float64)), a) == pytest.approx(1.0, abs=2e-3)
    # a 2-D density is the product of the per-dimension densities
    u = jnp.array([[0.2, -0.4], [1.5, 3.0]])
    joint = tanh_gaussian_log_prob(u, mu, log_std)
    per_dim = sum(tanh_gaussian_log_prob(u[:, d : d + 1], mu[d], log_std[d]) for d in range(2))
    np.testing.assert_allclose(joint, per_dim, rtol=1e-5)


def test_tanh_log_det_is_stable_and_exact():
    u = jnp.array([[-3.0, 0.0, 0.5, 2.0]])
    expected = np.log(1 - np.tanh(np.asarray(u, np.float64)) ** 2).sum(-1)
    np.testing.assert_allclose(tanh_log_det_jacobian(u), expected, rtol=1e-5)
    big = tanh_log_det_jacobian(jnp.array([[40.0, -40.0]]))
    assert np.isfinite(big).all()
    # log(1 - tanh(u)^2) ~ log 4 - 2|u| for large |u|
    np.testing.assert_allclose(big, 2 * (np.log(4) - 80.0), rtol=1e-5)


def test_sample_is_keyed_bounded_and_consistent_with_log_prob():
    mean = jnp.zeros((1000, 3))
    log_std = jnp.full((1000, 3), -1.0)
    a1, lp1 = tanh_gaussian_sample(jax.random.key(0), mean, log_std)
    a2, lp2 = tanh_gaussian_sample(jax.random.key(0), mean, log_std)
    a3, _ = tanh_gaussian_sample(jax.random.key(1), mean, log_std)
    assert a1.shape == (1000, 3) and lp1.shape == (1000,)
    np.testing.assert_array_equal(a1, a2)
    assert not np.allclose(a1, a3)
    assert np.all(np.abs(a1) < 1)
    np.testing.assert_allclose(
        lp1, tanh_gaussian_log_prob_of_action(a1, mean, log_std), rtol=1e-3, atol=1e-3
    )
    # pre-squash std exp(-1): sample std of atanh(a) close to it
    assert np.std(np.arctanh(np.asarray(a1))) == pytest.approx(np.exp(-1), rel=0.05)
    np.testing.assert_allclose(tanh_gaussian_mode(jnp.array([0.5])), np.tanh([0.5]), rtol=1e-6)


def test_squash_log_std_bounds():
    raw = jnp.array([-100.0, 0.0, 100.0])
    np.testing.assert_allclose(squash_log_std(raw, -5, 2, "tanh"), [-5, -1.5, 2], atol=1e-5)
    np.testing.assert_allclose(squash_log_std(raw, -20, 2, "clip"), [-20, 0, 2])
    with pytest.raises(ValueError, match="mode"):
        squash_log_std(raw, -5, 2, "bogus")


def test_boltzmann_matches_numpy():
    q = np.array([[1.0, 2.0, 0.5], [0.0, 0.0, 0.0]], np.float32)
    tau = 0.5
    z = np.exp(q / tau - (q / tau).max(-1, keepdims=True))
    p = z / z.sum(-1, keepdims=True)
    np.testing.assert_allclose(boltzmann_probs(q, tau), p, rtol=1e-5)
    np.testing.assert_allclose(boltzmann_log_probs(q, tau), np.log(p), rtol=1e-5)
    q_eval = np.array([[3.0, -1.0, 2.0], [1.0, 2.0, 3.0]], np.float32)
    np.testing.assert_allclose(softmax_expectation(q, q_eval, tau), (p * q_eval).sum(-1), rtol=1e-5)
    # as tau -> 0 the soft backup is the Double-DQN value q_eval[argmax q_select]
    assert float(softmax_expectation(q[0], q_eval[0], 1e-4)) == pytest.approx(-1.0, abs=1e-4)


def test_boltzmann_sample_frequencies():
    q = jnp.broadcast_to(jnp.array([0.0, 0.1, 0.3]), (20_000, 3))
    idx = np.asarray(boltzmann_sample(jax.random.key(3), q, 0.2))
    assert idx.dtype == np.int32 and idx.shape == (20_000,)
    freq = np.bincount(idx, minlength=3) / idx.size
    np.testing.assert_allclose(freq, boltzmann_probs(q[0], 0.2), atol=0.015)
