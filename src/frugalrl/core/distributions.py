"""Policy distributions: the tanh-squashed diagonal Gaussian and Boltzmann (softmax) policies,
and the uniform warm-up action.

Tanh-Gaussian (Haarnoja et al. 2018, "Soft Actor-Critic", App. C): ``u ~ N(mean, diag(std^2))``
and ``a = tanh(u)`` so actions lie in ``(-1, 1)^d``. By the change of variables (eq. 21)

    log pi(a | s) = log N(u; mean, std) - sum_i log(1 - tanh(u_i)^2),

where ``log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u))`` is used for numerical
stability (exact for every ``u``, no clipping).

Boltzmann policy over a finite set of candidate actions with values ``q``:
``pi(a) = exp(q_a / tau) / sum_b exp(q_b / tau)`` (thesis eq. 3.11, with the integral
approximated over candidates).
"""

from __future__ import annotations

import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.types import EnvSpec

_LOG_2PI = math.log(2.0 * math.pi)
_LOG_2 = math.log(2.0)


def gaussian_log_prob(x: jax.Array, mean: jax.Array, log_std: jax.Array) -> jax.Array:
    """Log-density of a diagonal Gaussian, summed over the last axis.

    ``log N(x; mu, sigma) = -sum_i [ (x_i - mu_i)^2 / (2 sigma_i^2) + log sigma_i + log(2 pi)/2 ]``.

    Args:
      x: points, shape ``(..., d)``.
      mean: means, broadcastable to ``x``.
      log_std: log standard deviations, broadcastable to ``x``.

    Returns:
      Array of shape ``(...)``.
    """
    z = (x - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * _LOG_2PI, axis=-1)


def tanh_log_det_jacobian(u: jax.Array) -> jax.Array:
    """``sum_i log(d tanh(u_i) / du_i) = sum_i log(1 - tanh(u_i)^2)``, stably.

    Uses ``log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u))`` (SAC App. C, eq. 21).

    Args:
      u: pre-squash values, shape ``(..., d)``.

    Returns:
      Array of shape ``(...)``.
    """
    return jnp.sum(2.0 * (_LOG_2 - u - jax.nn.softplus(-2.0 * u)), axis=-1)


def tanh_gaussian_log_prob(u: jax.Array, mean: jax.Array, log_std: jax.Array) -> jax.Array:
    """Exact log-probability of ``a = tanh(u)`` under the tanh-squashed Gaussian.

    ``log pi(a) = log N(u; mean, std) - sum_i log(1 - tanh(u_i)^2)`` (SAC eq. 21). Takes the
    pre-squash ``u`` so no ``atanh`` of a saturated action is ever needed.

    Args:
      u: pre-squash samples ``(..., d)``.
      mean: Gaussian means ``(..., d)``.
      log_std: Gaussian log standard deviations ``(..., d)``.

    Returns:
      ``(...)`` log-densities of ``tanh(u)`` with respect to Lebesgue measure on ``(-1,1)^d``.
    """
    return gaussian_log_prob(u, mean, log_std) - tanh_log_det_jacobian(u)


def tanh_gaussian_log_prob_of_action(
    action: jax.Array, mean: jax.Array, log_std: jax.Array, eps: float = 1e-6
) -> jax.Array:
    """Log-probability of a given squashed action ``a`` (via ``u = atanh(a)``).

    Same formula as :func:`tanh_gaussian_log_prob`; ``a`` is clipped to
    ``[-1 + eps, 1 - eps]`` first because ``atanh(+-1)`` is infinite.

    Args:
      action: actions in ``[-1, 1]``, shape ``(..., d)``.
      mean: Gaussian means.
      log_std: Gaussian log standard deviations.
      eps: clipping margin at the bounds.

    Returns:
      ``(...)`` log-densities.
    """
    u = jnp.arctanh(jnp.clip(action, -1.0 + eps, 1.0 - eps))
    return tanh_gaussian_log_prob(u, mean, log_std)


def tanh_gaussian_reparam(
    mean: jax.Array, log_std: jax.Array, noise: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """Reparameterised ``a = tanh(mean + std * noise)`` and its exact log-prob (SAC eqs. 11, 21).

    Args:
      mean: ``(..., d)`` Gaussian means.
      log_std: ``(..., d)`` Gaussian log standard deviations.
      noise: ``(..., d)`` standard normal draws ``eps``.

    Returns:
      ``(action, log_prob)`` with shapes ``(..., d)`` and ``(...)``.
    """
    u = mean + jnp.exp(log_std) * noise
    return jnp.tanh(u), tanh_gaussian_log_prob(u, mean, log_std)


def tanh_gaussian_sample(
    key: jax.Array, mean: jax.Array, log_std: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """Reparameterised sample ``a = tanh(mean + std * eps)``, ``eps ~ N(0, I)``, and its log-prob.

    The reparameterisation trick (SAC eq. 11, ``a = f_phi(eps; s)``) makes ``a`` and
    ``log pi(a|s)`` differentiable in ``mean`` and ``log_std``. ``eps`` is
    ``jax.random.normal(key, mean.shape)``.

    Args:
      key: PRNG key.
      mean: ``(..., d)`` Gaussian means.
      log_std: ``(..., d)`` Gaussian log standard deviations.

    Returns:
      ``(action, log_prob)`` with shapes ``(..., d)`` and ``(...)``.
    """
    eps = jax.random.normal(key, jnp.shape(mean), jnp.result_type(mean))
    return tanh_gaussian_reparam(mean, log_std, eps)


def tanh_gaussian_mode(mean: jax.Array) -> jax.Array:
    """Deterministic (evaluation) action ``tanh(mean)`` of a tanh-Gaussian policy.

    Args:
      mean: Gaussian means.

    Returns:
      ``tanh(mean)``, in ``(-1, 1)``.
    """
    return jnp.tanh(mean)


def squash_log_std(raw: jax.Array, low: float, high: float, mode: str = "tanh") -> jax.Array:
    """Bound a network's raw log-std output to ``[low, high]``.

    ``mode="tanh"``: ``low + (high - low) (tanh(raw) + 1) / 2`` (Yarats & Kostrikov's
    pytorch_sac, the SAC used by the thesis); ``mode="clip"``: ``clip(raw, low, high)``
    (Stable-Baselines3, jaxrl).

    Args:
      raw: unbounded values.
      low: smallest log-std.
      high: largest log-std.
      mode: ``"tanh"`` or ``"clip"``.

    Returns:
      Log standard deviations in ``[low, high]``.
    """
    if mode == "tanh":
        return low + 0.5 * (high - low) * (jnp.tanh(raw) + 1.0)
    if mode == "clip":
        return jnp.clip(raw, low, high)
    raise ValueError(f"mode: must be 'tanh' or 'clip', got {mode!r}")


def boltzmann_log_probs(q: jax.Array, temperature: float | jax.Array, axis: int = -1) -> jax.Array:
    """Log-probabilities of the Boltzmann policy ``pi(a) ∝ exp(q_a / tau)`` (thesis eq. 3.11).

    Args:
      q: values of the candidate actions along ``axis``.
      temperature: ``tau > 0``; smaller is greedier.
      axis: candidate axis.

    Returns:
      ``log_softmax(q / tau)`` along ``axis``, same shape as ``q``.
    """
    return jax.nn.log_softmax(q / temperature, axis=axis)


def boltzmann_probs(q: jax.Array, temperature: float | jax.Array, axis: int = -1) -> jax.Array:
    """Probabilities ``softmax(q / tau)`` of the Boltzmann policy (thesis eq. 3.11).

    Args:
      q: values of the candidate actions along ``axis``.
      temperature: ``tau > 0``.
      axis: candidate axis.

    Returns:
      Probabilities summing to 1 along ``axis``.
    """
    return jax.nn.softmax(q / temperature, axis=axis)


def boltzmann_sample(key: jax.Array, q: jax.Array, temperature: float | jax.Array) -> jax.Array:
    """Draw a candidate index from ``softmax(q / tau)`` over the last axis (thesis eq. 3.11).

    Args:
      key: PRNG key.
      q: ``(..., n)`` values of ``n`` candidate actions.
      temperature: ``tau > 0``.

    Returns:
      ``(...)`` int32 indices in ``[0, n)``.
    """
    return jax.random.categorical(key, q / temperature, axis=-1).astype(jnp.int32)


def softmax_expectation(
    q_select: jax.Array, q_eval: jax.Array, temperature: float | jax.Array, axis: int = -1
) -> jax.Array:
    """``sum_a softmax(q_select / tau)_a * q_eval_a``: the soft (Double-DQN) backup.

    With ``q_select`` from the online network and ``q_eval`` from the target network this is
    the soft-DoubleDQN bootstrap value (thesis App. 3.C, eq. 3.12): the max of Hasselt et al.
    (2016) replaced by an expectation under the Boltzmann policy. As ``tau -> 0`` it tends
    to ``q_eval[argmax q_select]``, the Double-DQN value.

    Args:
      q_select: values choosing the weights, shape ``(..., n)``.
      q_eval: values being averaged, same shape.
      temperature: ``tau > 0``.
      axis: candidate axis.

    Returns:
      Array with ``axis`` reduced.
    """
    weights = boltzmann_probs(q_select, temperature, axis=axis)
    return jnp.sum(weights * q_eval, axis=axis)


def uniform_action(spec: EnvSpec, key: Any) -> np.ndarray:
    """One uniformly random action: an index in ``[0, num_actions)`` or a point of
    ``[-1, 1]^action_dim`` (the agents' normalised box), as a numpy array.

    The warm-up action of every online loop (the agents' ``warmup_steps``). ``key``: a
    JAX key, or its raw ``uint32`` data (the training loop's precomputed key table).
    """
    if spec.discrete:
        return np.asarray(jax.random.randint(key, (), 0, int(spec.num_actions or 0)), np.int64)
    shape = (int(spec.action_dim or 0),)
    return np.asarray(jax.random.uniform(key, shape, minval=-1.0, maxval=1.0))
