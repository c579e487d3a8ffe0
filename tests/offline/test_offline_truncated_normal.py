"""Truncated normal on [-1, 1]: samples, exact log-density, reparameterised gradients."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate, stats

from frugalrl.offline import truncnorm_log_prob, truncnorm_mean, truncnorm_sample, truncnorm_var

CASES = [(0.0, 1.0), (0.5, 0.3), (-0.9, 0.05), (0.95, 0.0067), (0.2, 3.0)]


@pytest.mark.parametrize(("mu", "sigma"), CASES)
def test_samples_in_bounds_and_match_moments(mu, sigma):
    x = truncnorm_sample(jax.random.PRNGKey(0), jnp.array([mu]), jnp.array([sigma]), shape=(40000,))
    x = np.asarray(x)[:, 0]
    assert x.min() >= -1.0 and x.max() <= 1.0
    a, b = (-1 - mu) / sigma, (1 - mu) / sigma
    ref = stats.truncnorm(a, b, loc=mu, scale=sigma)
    np.testing.assert_allclose(float(truncnorm_mean(mu, sigma)), ref.mean(), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(float(truncnorm_var(mu, sigma)), ref.var(), rtol=1e-3, atol=1e-7)
    se = np.sqrt(ref.var() / x.size)
    assert abs(x.mean() - ref.mean()) < 5 * se + 1e-6
    assert abs(x.var() - ref.var()) < 0.05 * ref.var() + 1e-8


@pytest.mark.parametrize(("mu", "sigma"), CASES)
def test_log_density_matches_scipy_and_integrates_to_one(mu, sigma):
    grid = np.linspace(-1, 1, 401)
    lp = np.asarray(truncnorm_log_prob(jnp.asarray(grid[:, None], jnp.float32), mu, sigma))
    ref = stats.truncnorm((-1 - mu) / sigma, (1 - mu) / sigma, loc=mu, scale=sigma).logpdf(grid)
    ok = ref > -50  # far in a tail float32 and float64 legitimately differ in absolute terms
    np.testing.assert_allclose(lp[ok], ref[ok], rtol=2e-4, atol=2e-3)

    fine = np.linspace(-1, 1, 400_001)
    dens = np.exp(np.asarray(truncnorm_log_prob(jnp.asarray(fine[:, None]), mu, sigma), np.float64))
    assert integrate.trapezoid(dens, fine) == pytest.approx(1.0, abs=1e-3)


def test_log_density_outside_the_box_and_summed_over_dims():
    lp = truncnorm_log_prob(jnp.array([[0.1, 1.5]]), jnp.zeros(2), jnp.ones(2))
    assert np.isneginf(np.asarray(lp)).all()
    x = jnp.array([[0.1, -0.4]])
    both = truncnorm_log_prob(x, jnp.array([0.2, 0.3]), jnp.array([0.5, 0.7]))
    one = truncnorm_log_prob(x[:, :1], 0.2, 0.5) + truncnorm_log_prob(x[:, 1:], 0.3, 0.7)
    np.testing.assert_allclose(both, one, rtol=1e-6)


def test_reparameterised_gradients_match_finite_differences():
    key = jax.random.PRNGKey(3)

    def f(params):
        mu, log_sigma = params
        x = truncnorm_sample(key, mu, jnp.exp(log_sigma), shape=(64,))
        return jnp.mean(jnp.sin(3.0 * x) + x**2)

    p = (jnp.array([0.3, -0.6]), jnp.array([-1.0, -0.3]))
    g = jax.grad(f)(p)
    f64 = jax.jit(f)
    eps = 1e-3
    for i in range(2):
        for j in range(2):
            up = [np.array(v) for v in p]
            dn = [np.array(v) for v in p]
            up[i][j] += eps
            dn[i][j] -= eps
            fd = (f64(tuple(map(jnp.asarray, up))) - f64(tuple(map(jnp.asarray, dn)))) / (2 * eps)
            np.testing.assert_allclose(g[i][j], fd, rtol=2e-2, atol=2e-3)


def test_log_prob_gradient_matches_finite_differences():
    def f(mu, sigma):
        return truncnorm_log_prob(jnp.array([0.7]), mu, sigma)

    g = jax.grad(f, argnums=(0, 1))(0.2, 0.4)
    eps = 1e-3
    fd_mu = (f(0.2 + eps, 0.4) - f(0.2 - eps, 0.4)) / (2 * eps)
    fd_s = (f(0.2, 0.4 + eps) - f(0.2, 0.4 - eps)) / (2 * eps)
    np.testing.assert_allclose(g, (fd_mu, fd_s), rtol=1e-2)


def test_sampling_is_deterministic_in_the_key():
    a = truncnorm_sample(jax.random.PRNGKey(1), jnp.zeros(3), jnp.ones(3), shape=(5,))
    b = truncnorm_sample(jax.random.PRNGKey(1), jnp.zeros(3), jnp.ones(3), shape=(5,))
    c = truncnorm_sample(jax.random.PRNGKey(2), jnp.zeros(3), jnp.ones(3), shape=(5,))
    assert a.shape == (5, 3)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
