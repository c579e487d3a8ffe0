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

import numpy as np

from frugalrl.core.errors import InputError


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
