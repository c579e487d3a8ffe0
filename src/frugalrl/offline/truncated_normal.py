"""The diagonal normal truncated to a box (default ``[-1, 1]``), the one-step policy class.

Thesis App. 7.C: policies "output a truncated normal distribution with diagonal
covariance where we can get reparameterized samples by sampling from a uniform
distribution and computing the differentiable inverse CDF [Burkhardt 2014]".

With standardised bounds ``a = (low - mu) / sigma``, ``b = (high - mu) / sigma`` and
``Z = Phi(b) - Phi(a)``:

- sample: ``u ~ U(0, 1)``, ``x = mu + sigma * Phi^{-1}(Phi(a) + u Z)`` (differentiable in
  ``mu`` and ``sigma``);
- log-density: ``log phi((x - mu) / sigma) - log sigma - log Z`` on ``[low, high]``,
  ``-inf`` outside;
- mean ``mu + sigma (phi(a) - phi(b)) / Z``; variance
  ``sigma^2 [1 + (a phi(a) - b phi(b)) / Z - ((phi(a) - phi(b)) / Z)^2]``.

When both bounds lie in the upper tail (``a > 0``) the computation is done on the mirror
image ``[-b, -a]``, where the CDF values are small and keep their relative precision, so
``log Z`` and the inverse CDF stay accurate for ``|mu| < 1`` and ``sigma`` down to
``exp(-5)`` (the range the policies use).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from jax.scipy.special import log_ndtr, ndtr, ndtri

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


def _std_bounds(mean: jax.Array, std: jax.Array, low: float, high: float):
    a = (low - mean) / std
    b = (high - mean) / std
    return a, b


def _log_z(a: jax.Array, b: jax.Array) -> jax.Array:
    """``log(Phi(b) - Phi(a))`` for ``a < b``, computed on the side with small CDFs."""
    flip = a > 0
    lo = jnp.where(flip, -b, a)
    hi = jnp.where(flip, -a, b)
    log_hi = log_ndtr(hi)
    log_lo = log_ndtr(lo)
    diff = jnp.minimum(log_lo - log_hi, -1e-30)
    return log_hi + jnp.log(-jnp.expm1(diff))


def truncnorm_log_prob(
    x: jax.Array, mean: jax.Array, std: jax.Array, low: float = -1.0, high: float = 1.0
) -> jax.Array:
    """Exact log-density of the diagonal truncated normal, summed over the last axis.

    Args:
      x: points, shape ``(..., d)``.
      mean: location ``mu`` (the untruncated mean), broadcastable to ``x``.
      std: scale ``sigma > 0``, broadcastable to ``x``.
      low: lower bound of every coordinate.
      high: upper bound of every coordinate.

    Returns:
      ``log p(x)`` of shape ``(...)``; ``-inf`` where a coordinate is outside the box.
    """
    a, b = _std_bounds(mean, std, low, high)
    z = (x - mean) / std
    per_dim = -0.5 * z**2 - _HALF_LOG_2PI - jnp.log(std) - _log_z(a, b)
    inside = (x >= low) & (x <= high)
    per_dim = jnp.where(inside, per_dim, -jnp.inf)
    return jnp.sum(per_dim, axis=-1)


def truncnorm_sample(
    key: jax.Array,
    mean: jax.Array,
    std: jax.Array,
    low: float = -1.0,
    high: float = 1.0,
    shape: tuple[int, ...] = (),
) -> jax.Array:
    """Reparameterised sample through the inverse CDF (App. 7.C).

    Args:
      key: PRNG key.
      mean: location ``mu``, shape ``(..., d)``.
      std: scale ``sigma > 0``, broadcastable to ``mean``.
      low: lower bound.
      high: upper bound.
      shape: extra leading sample dimensions, e.g. ``(10,)`` for 10 samples per state.

    Returns:
      Samples of shape ``shape + broadcast(mean, std).shape`` in ``[low, high]``,
      differentiable with respect to ``mean`` and ``std``.
    """
    mean, std = jnp.broadcast_arrays(mean, std)
    u = jax.random.uniform(key, shape + mean.shape, dtype=mean.dtype)
    a, b = _std_bounds(mean, std, low, high)
    flip = a > 0
    lo = jnp.where(flip, -b, a)
    hi = jnp.where(flip, -a, b)
    cdf_lo = ndtr(lo)
    cdf_hi = ndtr(hi)
    p = cdf_lo + u * (cdf_hi - cdf_lo)
    tiny = jnp.finfo(mean.dtype).tiny
    p = jnp.clip(p, tiny, 1.0 - jnp.finfo(mean.dtype).epsneg)
    z = ndtri(p)
    z = jnp.where(flip, -z, z)
    return jnp.clip(mean + std * z, low, high)


def truncnorm_mean(
    mean: jax.Array, std: jax.Array, low: float = -1.0, high: float = 1.0
) -> jax.Array:
    """Analytic mean ``mu + sigma (phi(a) - phi(b)) / Z`` of the truncated normal.

    Args:
      mean: location ``mu``.
      std: scale ``sigma``.
      low: lower bound.
      high: upper bound.

    Returns:
      The mean, same shape as ``broadcast(mean, std)``, inside ``[low, high]``.
    """
    a, b = _std_bounds(mean, std, low, high)
    log_z = _log_z(a, b)
    # phi(t) / Z computed in log space to avoid 0/0 deep in a tail
    ra = jnp.exp(-0.5 * a**2 - _HALF_LOG_2PI - log_z)
    rb = jnp.exp(-0.5 * b**2 - _HALF_LOG_2PI - log_z)
    return jnp.clip(mean + std * (ra - rb), low, high)


def truncnorm_var(
    mean: jax.Array, std: jax.Array, low: float = -1.0, high: float = 1.0
) -> jax.Array:
    """Analytic variance ``sigma^2 [1 + (a phi(a) - b phi(b))/Z - ((phi(a) - phi(b))/Z)^2]``.

    Args:
      mean: location ``mu``.
      std: scale ``sigma``.
      low: lower bound.
      high: upper bound.

    Returns:
      The per-coordinate variance.
    """
    a, b = _std_bounds(mean, std, low, high)
    log_z = _log_z(a, b)
    ra = jnp.exp(-0.5 * a**2 - _HALF_LOG_2PI - log_z)
    rb = jnp.exp(-0.5 * b**2 - _HALF_LOG_2PI - log_z)
    return std**2 * (1.0 + a * ra - b * rb - (ra - rb) ** 2)
