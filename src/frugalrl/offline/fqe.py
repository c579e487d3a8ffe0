"""Fitted Q evaluation (eq. 7.2) with a soft target network.

``Q(s_i, a_i) <- r_i + gamma * (1 - terminal_i) * Q_target(s'_i, a'_i)`` where ``a'`` is
the *logged* next action (SARSA, for ``Q^beta``) or a sample from the policy being
evaluated (for ``Q^pi``). Time-outs are not terminals: they bootstrap. The target
moves softly, ``theta' <- (1 - tau) theta' + tau theta`` with ``tau = 0.005`` every
``target_every = 2`` steps (the authors' code; the thesis text says every step).
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from frugalrl.core.networks import MLPParams, mlp_apply, mlp_init
from frugalrl.core.targets import soft_update as polyak


@dataclass(frozen=True)
class QConfig:
    """The Q network and its evaluation (App. 7.C)."""

    hidden: tuple[int, ...] = (1024, 1024)
    """Hidden widths (2x1024 ReLU)."""
    gamma: float = 0.99
    """Discount."""
    tau: float = 0.005
    """Soft target update rate."""
    target_every: int = 2
    """Update the target every this many gradient steps."""


def q_init(key: jax.Array, obs_dim: int, act_dim: int, cfg: QConfig) -> MLPParams:
    """Initialise ``Q(s, a)`` parameters (input ``[s, a]``, scalar output)."""
    return mlp_init(key, (obs_dim + act_dim, *cfg.hidden, 1))


def q_apply(params: MLPParams, obs: jax.Array, act: jax.Array) -> jax.Array:
    """``Q(s, a)`` of shape ``(...)``; ``obs`` broadcasts against ``act``'s leading axes."""
    obs = jnp.broadcast_to(obs, act.shape[:-1] + obs.shape[-1:])
    return mlp_apply(params, jnp.concatenate([obs, act], axis=-1))[..., 0]


def td_target(reward: jax.Array, terminal: jax.Array, next_q: jax.Array, gamma: float):
    """``r + gamma (1 - terminal) Q'(s', a')`` (eq. 7.2), gradient stopped.

    Args:
      reward: ``(B,)``.
      terminal: ``(B,)`` 1 for an absorbing end; time-outs are 0 here.
      next_q: ``(B,)`` target-network value at the next state-action.
      gamma: discount.

    Returns:
      ``(B,)`` targets.
    """
    return jax.lax.stop_gradient(reward + gamma * (1.0 - terminal) * next_q)


def fqe_loss(params: MLPParams, obs, act, target):
    """Mean squared TD error ``mean (Q(s, a) - y)^2``; returns ``(loss, info)``."""
    q = q_apply(params, obs, act)
    loss = jnp.mean((q - target) ** 2)
    return loss, {"q_loss": loss, "q_mean": jnp.mean(q)}


def soft_update(target: MLPParams, params: MLPParams, tau: float, do: jax.Array) -> MLPParams:
    """``(1 - tau) target + tau params`` where ``do`` is true, else ``target`` unchanged.

    The Polyak step itself is :func:`frugalrl.core.targets.soft_update`.
    """
    moved = polyak(target, params, tau)
    return jax.tree.map(lambda m, t: jnp.where(do, m, t), moved, target)
