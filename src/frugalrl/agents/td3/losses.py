"""TD3 losses (Fujimoto et al. 2018), pure functions returning ``(loss, info)``.

* target policy smoothing (eq. 14):
  ``a' = clip(pi'(s') + clip(eps, -c, c), -1, 1)``, ``eps ~ N(0, sigma^2)``;
* clipped double-Q target (eq. 10): ``y = r + gamma (1 - terminated) min_j Q'_j(s', a')``;
* critic loss: ``sum_j mean_B (Q_j(s, a) - y)^2`` (the official code's two MSEs);
* actor loss (deterministic policy gradient through ``Q_1``): ``-mean_B Q_1(s, pi(s))``.

The bootstrap mask is ``1 - terminated`` only: a time-limit truncation still bootstraps.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from frugalrl.agents.common import Info, critic_values
from frugalrl.agents.td3.config import TD3Config
from frugalrl.core.networks import MLPParams, mlp_apply
from frugalrl.core.types import Transition, bootstrap_mask


def policy(actor: MLPParams, obs: jax.Array, config: TD3Config) -> jax.Array:
    """Deterministic policy ``pi(s) = tanh(MLP(s))`` in ``(-1, 1)^|A|``.

    Args:
      actor: policy parameters.
      obs: ``(..., obs_dim)``.
      config: TD3 configuration (activation).

    Returns:
      ``(..., action_dim)`` actions.
    """
    return jnp.tanh(mlp_apply(actor, obs, config.activation))


def smoothed_target_action(
    target_action: jax.Array, noise: jax.Array, noise_clip: float
) -> jax.Array:
    """Target policy smoothing ``clip(pi'(s') + clip(noise, -c, c), -1, 1)`` (eq. 14).

    Args:
      target_action: ``pi'(s')``.
      noise: Gaussian noise ``N(0, sigma^2)`` of the same shape.
      noise_clip: ``c``.

    Returns:
      Smoothed actions in ``[-1, 1]``.
    """
    return jnp.clip(target_action + jnp.clip(noise, -noise_clip, noise_clip), -1.0, 1.0)


def clipped_double_q_target(
    reward: jax.Array, terminated: jax.Array, next_q: jax.Array, gamma: float
) -> jax.Array:
    """Clipped double-Q target ``y = r + gamma (1 - d) min_j Q'_j(s', a')`` (eq. 10).

    Args:
      reward: ``(B,)``.
      terminated: ``(B,)`` terminal flags (not truncation).
      next_q: ``(n, B)`` target critic values.
      gamma: discount.

    Returns:
      ``(B,)`` targets (not yet stop-gradiented).
    """
    return reward + gamma * bootstrap_mask(terminated) * jnp.min(next_q, axis=0)


def critic_target(
    target_critic: MLPParams,
    target_actor: MLPParams,
    batch: Transition,
    noise: jax.Array,
    config: TD3Config,
) -> jax.Array:
    """Stop-gradiented TD3 target ``y = r + gamma (1 - d) min_j Q'_j(s', a')`` (eqs. 10, 14).

    ``a' = clip(pi'(s') + clip(sigma * noise, -c, c), -1, 1)``, ``sigma = target_noise``.

    Args:
      target_critic: stacked target critic parameters.
      target_actor: target policy parameters.
      batch: ``(B,)`` transitions.
      noise: ``(B, |A|)`` standard normal draws (scaled by ``config.target_noise``).
      config: TD3 configuration.

    Returns:
      ``(B,)`` targets.
    """
    next_action = policy(target_actor, batch.next_obs, config)
    next_action = smoothed_target_action(
        next_action, config.target_noise * noise, config.target_noise_clip
    )
    next_q = critic_values(target_critic, batch.next_obs, next_action, config.activation)
    return jax.lax.stop_gradient(
        clipped_double_q_target(batch.reward, batch.terminated, next_q, config.gamma)
    )


def critic_loss(
    critic: MLPParams,
    target_critic: MLPParams,
    target_actor: MLPParams,
    batch: Transition,
    noise: jax.Array,
    config: TD3Config,
) -> tuple[jax.Array, Info]:
    """Twin critic loss ``sum_j mean_B (Q_j(s,a) - y)^2`` with the smoothed clipped target.

    ``y`` is :func:`critic_target` (smoothing from ``noise``).

    Args:
      critic: stacked twin critic parameters (differentiated).
      target_critic: stacked target critic parameters.
      target_actor: target policy parameters.
      batch: ``(B,)`` transitions.
      noise: ``(B, |A|)`` standard normal draws for the target smoothing.
      config: TD3 configuration.

    Returns:
      ``(loss, info)`` with ``critic_loss``, ``q_mean``, ``target_mean``.
    """
    target = critic_target(target_critic, target_actor, batch, noise, config)
    q = critic_values(critic, batch.obs, batch.action, config.activation)
    loss = jnp.sum(jnp.mean((q - target[None]) ** 2, axis=-1))
    return loss, {"critic_loss": loss, "q_mean": jnp.mean(q), "target_mean": jnp.mean(target)}


def actor_loss(
    actor: MLPParams, critic: MLPParams, obs: jax.Array, config: TD3Config
) -> tuple[jax.Array, Info]:
    """Deterministic policy-gradient loss ``-mean_B Q_1(s, pi(s))`` (Silver 2014; TD3 Alg. 1).

    Args:
      actor: policy parameters (differentiated).
      critic: stacked twin critic parameters (held fixed; only the first is used).
      obs: ``(B, obs_dim)``.
      config: TD3 configuration.

    Returns:
      ``(loss, info)`` with ``actor_loss``.
    """
    q1 = jax.tree.map(lambda x: x[:1], jax.lax.stop_gradient(critic))
    q = critic_values(q1, obs, policy(actor, obs, config), config.activation)[0]
    loss = -jnp.mean(q)
    return loss, {"actor_loss": loss}
