"""SAC losses (Haarnoja et al. 2018b, "Soft Actor-Critic Algorithms and Applications").

Pure functions returning ``(loss, info)``; every target is wrapped in ``stop_gradient``.
Equation numbers refer to that paper:

* critic (eq. 5, with the twin-critic minimum of Fujimoto et al. 2018):
  ``J_Q = sum_j E[(Q_j(s,a) - y)^2]``,
  ``y = r + gamma (1 - terminated) (min_j Qbar_j(s',a') - alpha log pi(a'|s'))``, ``a' ~ pi(.|s')``;
* actor (eq. 7 / 9): ``J_pi = E_s E_eps[alpha log pi(a~|s) - min_j Q_j(s, a~)]``,
  ``a~ = f(eps; s)``;
* temperature (eq. 18): ``J(alpha) = E[-alpha (log pi(a~|s) + Hbar)]``, ``Hbar = -|A|`` by default.

The bootstrap mask is ``1 - terminated`` only: a time-limit truncation still bootstraps.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from frugalrl.agents.common import Info, critic_values
from frugalrl.agents.sac.config import SACConfig
from frugalrl.core.distributions import squash_log_std, tanh_gaussian_reparam
from frugalrl.core.networks import MLPParams, mlp_apply
from frugalrl.core.types import Transition, bootstrap_mask


def policy_outputs(
    actor: MLPParams, obs: jax.Array, config: SACConfig
) -> tuple[jax.Array, jax.Array]:
    """Gaussian parameters ``(mean, log_std)`` of the pre-tanh policy at ``obs``.

    The actor MLP outputs ``2 |A|`` numbers: the mean, then the raw log-std bounded to
    ``[log_std_min, log_std_max]`` by :func:`~frugalrl.core.distributions.squash_log_std`.

    Args:
      actor: policy MLP parameters.
      obs: observations ``(..., obs_dim)``.
      config: SAC configuration (log-std bounds and activation).

    Returns:
      ``(mean, log_std)``, each ``(..., action_dim)``.
    """
    out = mlp_apply(actor, obs, config.activation)
    mean, raw = jnp.split(out, 2, axis=-1)
    return mean, squash_log_std(raw, config.log_std_min, config.log_std_max, config.log_std_mode)


def sample_policy(
    actor: MLPParams, obs: jax.Array, noise: jax.Array, config: SACConfig
) -> tuple[jax.Array, jax.Array]:
    """Reparameterised ``a = tanh(mean + std * noise)`` and its exact log-prob (eqs. 11, 21).

    Args:
      actor: policy MLP parameters.
      obs: observations ``(..., obs_dim)``.
      noise: standard normal draws ``eps``, ``(..., action_dim)``.
      config: SAC configuration.

    Returns:
      ``(action (..., action_dim), log_prob (...))``.
    """
    mean, log_std = policy_outputs(actor, obs, config)
    return tanh_gaussian_reparam(mean, log_std, noise)


def soft_td_target(
    reward: jax.Array,
    terminated: jax.Array,
    next_q: jax.Array,
    next_log_prob: jax.Array,
    alpha: jax.Array | float,
    gamma: float,
) -> jax.Array:
    """Soft Bellman target ``y = r + gamma (1 - d) (min_j Qbar_j(s',a') - alpha log pi(a'|s'))``.

    Eq. 3/5 of Haarnoja et al. (2018b) with the twin-critic minimum.

    Args:
      reward: ``(B,)`` rewards.
      terminated: ``(B,)`` terminal flags (truncation is not termination).
      next_q: ``(n, B)`` target-critic values at ``(s', a')``.
      next_log_prob: ``(B,)`` ``log pi(a'|s')``.
      alpha: temperature.
      gamma: discount.

    Returns:
      ``(B,)`` targets (not yet stop-gradiented).
    """
    soft_value = jnp.min(next_q, axis=0) - alpha * next_log_prob
    return reward + gamma * bootstrap_mask(terminated) * soft_value


def critic_target(
    target_critic: MLPParams,
    actor: MLPParams,
    alpha: jax.Array,
    batch: Transition,
    noise: jax.Array,
    config: SACConfig,
) -> jax.Array:
    """Stop-gradiented soft target ``y`` of a batch.

    ``y = r + gamma (1 - terminated) (min_j Qbar_j(s',a') - alpha log pi(a'|s'))`` (eq. 3/5);
    ``a' = tanh(mean(s') + std(s') * noise) ~ pi(.|s')``.

    Args:
      target_critic: stacked target critic parameters.
      actor: policy parameters.
      alpha: temperature.
      batch: ``(B,)`` transitions.
      noise: ``(B, |A|)`` standard normal draws for ``a'``.
      config: SAC configuration.

    Returns:
      ``(B,)`` targets.
    """
    next_action, next_log_prob = sample_policy(actor, batch.next_obs, noise, config)
    next_q = critic_values(target_critic, batch.next_obs, next_action, config.activation)
    target = soft_td_target(
        batch.reward, batch.terminated, next_q, next_log_prob, alpha, config.gamma
    )
    return jax.lax.stop_gradient(target)


def critic_loss(
    critic: MLPParams,
    target_critic: MLPParams,
    actor: MLPParams,
    alpha: jax.Array,
    batch: Transition,
    noise: jax.Array,
    config: SACConfig,
) -> tuple[jax.Array, Info]:
    """Twin soft-Q loss ``J_Q = sum_j mean_B (Q_j(s,a) - y)^2`` (eq. 5).

    ``y`` is :func:`critic_target` (``a' ~ pi(.|s')`` from ``noise``).

    Args:
      critic: stacked twin critic parameters (differentiated).
      target_critic: stacked target critic parameters.
      actor: policy parameters.
      alpha: temperature.
      batch: ``(B,)`` transitions.
      noise: ``(B, |A|)`` standard normal draws for ``a'``.
      config: SAC configuration.

    Returns:
      ``(loss, info)`` with info ``critic_loss`` and ``q_mean``.
    """
    target = critic_target(target_critic, actor, alpha, batch, noise, config)
    q = critic_values(critic, batch.obs, batch.action, config.activation)
    loss = jnp.sum(jnp.mean((q - target[None]) ** 2, axis=-1))
    return loss, {"critic_loss": loss, "q_mean": jnp.mean(q), "target_mean": jnp.mean(target)}


def actor_loss(
    actor: MLPParams,
    critic: MLPParams,
    alpha: jax.Array,
    obs: jax.Array,
    noise: jax.Array,
    config: SACConfig,
) -> tuple[jax.Array, Info]:
    """Policy loss ``J_pi = mean_B [alpha log pi(a~|s) - min_j Q_j(s, a~)]`` (eq. 7 / 9).

    ``a~`` is the reparameterised sample of :func:`sample_policy` with ``noise``; critics and
    ``alpha`` are held fixed (``stop_gradient``).

    Args:
      actor: policy parameters (differentiated).
      critic: stacked twin critic parameters.
      alpha: temperature.
      obs: ``(B, obs_dim)`` states from the replay buffer.
      noise: ``(B, |A|)`` standard normal draws for ``a~``.
      config: SAC configuration.

    Returns:
      ``(loss, info)``; info holds ``actor_loss``, ``entropy`` (``-mean log pi``) and
      ``log_prob`` (the ``(B,)`` log-probs, reused by the temperature loss).
    """
    action, log_prob = sample_policy(actor, obs, noise, config)
    q = critic_values(jax.lax.stop_gradient(critic), obs, action, config.activation)
    loss = jnp.mean(jax.lax.stop_gradient(alpha) * log_prob - jnp.min(q, axis=0))
    return loss, {"actor_loss": loss, "entropy": -jnp.mean(log_prob), "log_prob": log_prob}


def temperature_loss(
    log_alpha: jax.Array, log_prob: jax.Array, target_entropy: float
) -> tuple[jax.Array, Info]:
    """Temperature loss ``J(alpha) = mean_B [-alpha (log pi(a~|s) + Hbar)]`` (eq. 18).

    Parameterised by ``log alpha`` (so alpha stays positive); ``log_prob`` is held fixed.

    Args:
      log_alpha: scalar ``log alpha`` (differentiated).
      log_prob: ``(B,)`` log-probs of fresh policy samples.
      target_entropy: ``Hbar``.

    Returns:
      ``(loss, info)`` with ``temperature_loss`` and ``alpha``.
    """
    alpha = jnp.exp(log_alpha)
    loss = jnp.mean(-alpha * (jax.lax.stop_gradient(log_prob) + target_entropy))
    return loss, {"temperature_loss": loss, "alpha": alpha}
