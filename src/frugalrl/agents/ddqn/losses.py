"""DDQN losses with soft-DoubleDQN targets (thesis App. 3.C, eq. 3.12; Hasselt et al. 2016).

The Q network takes ``[s, one_hot(a)]`` and outputs one value (App. 3.E.2), so the same
network serves discrete and continuous actions. The target replaces Double DQN's
``Q'(s', argmax_a Q(s', a))`` by an expectation under the online network's Boltzmann policy:

    y = clip(r + gamma (1 - terminated) sum_a' softmax(Q(s', .)/tau)_a' Q'(s', a'), lo, hi)

(online net chooses through the softmax weights, target net evaluates); loss
``mean_B (Q(s, a) - y)^2`` with ``y`` under ``stop_gradient``. Truncation still bootstraps.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from frugalrl.agents.common import Info
from frugalrl.agents.ddqn.config import DDQNConfig
from frugalrl.core.distributions import softmax_expectation
from frugalrl.core.networks import MLPParams, mlp_apply
from frugalrl.core.types import Transition, bootstrap_mask


def q_value(params: MLPParams, obs: jax.Array, action: jax.Array, config: DDQNConfig) -> jax.Array:
    """``Q(s, a)`` for integer actions: the MLP on ``[s, one_hot(a)]``.

    Args:
      params: Q MLP parameters.
      obs: ``(..., obs_dim)``.
      action: ``(...)`` ints in ``[0, num_actions)``.
      config: DDQN configuration (activation).

    Returns:
      ``(...)`` values.
    """
    num_actions = params[0]["w"].shape[0] - obs.shape[-1]
    x = jnp.concatenate([obs, jax.nn.one_hot(action, num_actions, dtype=obs.dtype)], axis=-1)
    return mlp_apply(params, x, config.activation)[..., 0]


def q_values_all(params: MLPParams, obs: jax.Array, config: DDQNConfig) -> jax.Array:
    """``Q(s, a)`` for every action: ``(..., num_actions)``.

    Args:
      params: Q MLP parameters.
      obs: ``(..., obs_dim)``.
      config: DDQN configuration.

    Returns:
      ``(..., num_actions)`` values.
    """
    num_actions = params[0]["w"].shape[0] - obs.shape[-1]
    actions = jnp.arange(num_actions)
    tiled = jnp.broadcast_to(obs[..., None, :], (*obs.shape[:-1], num_actions, obs.shape[-1]))
    return q_value(params, tiled, jnp.broadcast_to(actions, tiled.shape[:-1]), config)


def soft_double_q_target(
    reward: jax.Array,
    terminated: jax.Array,
    next_q_online: jax.Array,
    next_q_target: jax.Array,
    gamma: float,
    temperature: float,
    clip: tuple[float, float] | None = None,
) -> jax.Array:
    """Soft-DoubleDQN target (thesis eq. 3.12, without optimism).

    ``y = clip(r + gamma (1 - d) sum_a' softmax(Q(s',.)/tau)_a' Q'(s', a'), lo, hi)``.

    Args:
      reward: ``(B,)``.
      terminated: ``(B,)`` terminal flags (not truncation).
      next_q_online: ``(B, A)`` online values at ``s'`` (choose the weights).
      next_q_target: ``(B, A)`` target values at ``s'`` (evaluated).
      gamma: discount.
      temperature: softmax temperature ``tau``.
      clip: optional ``(lo, hi)``.

    Returns:
      ``(B,)`` targets (not yet stop-gradiented).
    """
    value = softmax_expectation(next_q_online, next_q_target, temperature)
    target = reward + gamma * bootstrap_mask(terminated) * value
    if clip is not None:
        target = jnp.clip(target, clip[0], clip[1])
    return target


def q_target(
    params: MLPParams, target_params: MLPParams, batch: Transition, config: DDQNConfig
) -> jax.Array:
    """Stop-gradiented soft-DoubleDQN target of a batch (:func:`soft_double_q_target`).

    Args:
      params: online Q parameters (choose the softmax weights at ``s'``).
      target_params: target Q parameters (evaluate ``Q'(s', a')``).
      batch: ``(B,)`` transitions.
      config: DDQN configuration (gamma, target temperature, target clip).

    Returns:
      ``(B,)`` targets.
    """
    next_online = q_values_all(params, batch.next_obs, config)
    next_target = q_values_all(target_params, batch.next_obs, config)
    return jax.lax.stop_gradient(
        soft_double_q_target(
            batch.reward,
            batch.terminated,
            next_online,
            next_target,
            config.gamma,
            config.target_temperature,
            config.target_clip,
        )
    )


def q_loss(
    params: MLPParams, target_params: MLPParams, batch: Transition, config: DDQNConfig
) -> tuple[jax.Array, Info]:
    """``mean_B (Q(s, a) - y)^2`` with the soft-DoubleDQN target ``y`` under stop_gradient.

    Args:
      params: online Q parameters (differentiated).
      target_params: target Q parameters.
      batch: ``(B,)`` transitions with integer actions.
      config: DDQN configuration.

    Returns:
      ``(loss, info)`` with ``q_loss``, ``q_mean``, ``target_mean``.
    """
    target = q_target(jax.lax.stop_gradient(params), target_params, batch, config)
    q = q_value(params, batch.obs, batch.action, config)
    loss = jnp.mean((q - target) ** 2)
    return loss, {"q_loss": loss, "q_mean": jnp.mean(q), "target_mean": jnp.mean(target)}
