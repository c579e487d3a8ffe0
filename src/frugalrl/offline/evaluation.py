"""Evaluate a policy on many episodes at once: one batched policy call per time step.

Offline experiments evaluate dozens of policies (every algorithm x hyperparameter x
seed, the policy mean over 100 episodes). Stepping ``N`` environments in lock
step and asking the policy for all ``N`` actions in one (jitted) call costs one policy
call per time step instead of one per episode step. Episodes that have ended are left
alone; their rows are padded with the last observation so the batch keeps its shape
(and a jitted policy is compiled once).

Besides the undiscounted returns, :func:`rollout_returns` keeps each episode's first
observation, first action and discounted return: with a deterministic policy and a
deterministic simulator that return is a one-rollout Monte-Carlo estimate of
``Q^pi(s_0, a_0)``, which the over-estimation diagnostic of Fig 7.5 compares with the
learned Q.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from frugalrl.core.errors import InputError

if TYPE_CHECKING:
    import jax


@dataclass(frozen=True)
class Rollouts:
    """What :func:`rollout_returns` measured, one row per episode."""

    returns: np.ndarray
    """``(N,)`` undiscounted returns."""
    discounted: np.ndarray
    """``(N,)`` discounted returns from the first step (``gamma``)."""
    first_obs: np.ndarray
    """``(N, obs_dim)`` initial observations."""
    first_actions: np.ndarray
    """``(N, act_dim)`` actions taken there."""
    lengths: np.ndarray
    """``(N,)`` episode lengths."""


def rollout_returns(
    policy: Callable[[np.ndarray], np.ndarray],
    env_id: str,
    episodes: int,
    *,
    seed: int = 0,
    gamma: float = 0.99,
) -> Rollouts:
    """Run ``episodes`` episodes of ``env_id`` side by side with a batched policy.

    Args:
      policy: ``(N, obs_dim) float32 -> (N, act_dim)`` actions in ``[-1, 1]``.
      env_id: any id :func:`frugalrl.envs.make_env` accepts.
      episodes: number of episodes ``N`` (episode ``i`` resets with ``seed + i``).
      seed: seed of the first episode.
      gamma: discount of :attr:`Rollouts.discounted`.

    Returns:
      :class:`Rollouts`.

    Raises:
      InputError: ``episodes < 1``, ``gamma`` outside ``[0, 1]``, or the policy returns
        the wrong shape.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise InputError(f"episodes: must be a positive integer, got {episodes!r}")
    if not 0.0 <= gamma <= 1.0:
        raise InputError(f"gamma: must lie in [0, 1], got {gamma}")
    from frugalrl.envs import make_env

    envs = [make_env(env_id) for _ in range(episodes)]
    try:
        obs = np.stack(
            [np.asarray(e.reset(seed=seed + i)[0], np.float32) for i, e in enumerate(envs)]
        )
        act_dim = int(np.prod(envs[0].action_space.shape or (1,)))
        returns, discounted = np.zeros(episodes), np.zeros(episodes)
        lengths = np.zeros(episodes, np.int64)
        alive = np.ones(episodes, bool)
        first_obs, first_act = obs.copy(), None
        discount = 1.0
        while alive.any():
            actions = np.asarray(policy(obs), np.float32)
            if actions.shape != (episodes, act_dim):
                raise InputError(
                    f"policy: returned shape {actions.shape}, expected {(episodes, act_dim)}"
                )
            if first_act is None:
                first_act = actions.copy()
            for i in np.flatnonzero(alive):
                nxt, r, term, trunc, _ = envs[i].step(actions[i])
                returns[i] += float(r)
                discounted[i] += discount * float(r)
                lengths[i] += 1
                obs[i] = np.asarray(nxt, np.float32)
                alive[i] = not (term or trunc)
            discount *= gamma
    finally:
        for e in envs:
            e.close()
    assert first_act is not None
    return Rollouts(returns, discounted, first_obs, first_act, lengths)


def evaluate_fit(
    result: Any, cfg: Any, env_id: str, episodes: int, *, key: jax.Array, seed: int = 0
) -> Rollouts:
    """The policy mean of a fit (:func:`~frugalrl.offline.act`) on episodes side by side.

    Args:
      result: a :class:`~frugalrl.offline.FitResult`.
      cfg: the config it was fitted with.
      env_id: the evaluation task.
      episodes: number of episodes.
      key: key of the operator's action sampling (Easy BCQ's argmax over samples; the
        same key at every step).
      seed: seed of the first episode.

    Returns:
      :class:`Rollouts` (discounted with 0.99).
    """
    import jax.numpy as jnp

    from frugalrl.offline.drivers import act

    def policy(obs: np.ndarray) -> np.ndarray:
        return np.asarray(act(result, jnp.asarray(obs), cfg, key=key, deterministic=True))

    return rollout_returns(policy, env_id, episodes, seed=seed)


def first_step_q_errors(q_params: Any, rollouts: Rollouts) -> np.ndarray:
    """``Q(s_0, a_0)`` minus each episode's discounted return: the learned Q's error
    against a one-rollout Monte-Carlo ``Q^pi`` (exact for a deterministic policy and
    simulator when the discount matches the Q's).

    Args:
      q_params: Q parameters (:func:`~frugalrl.offline.fqe.q_apply`).
      rollouts: from :func:`rollout_returns` or :func:`evaluate_fit`.

    Returns:
      ``(N,)`` errors (positive = over-estimation).
    """
    import jax.numpy as jnp

    from frugalrl.offline.fqe import q_apply

    q0 = q_apply(q_params, jnp.asarray(rollouts.first_obs), jnp.asarray(rollouts.first_actions))
    return np.asarray(q0) - rollouts.discounted
