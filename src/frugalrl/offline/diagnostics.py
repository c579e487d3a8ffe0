"""Diagnostics of off-policy evaluation (thesis §7.6, Figures 7.3 and 7.5, App. 7.C.2/7.C.4).

- :func:`kl_to_behaviour`: ``KL(pi || beta_hat)`` estimated with 10 samples per state
  and averaged over a batch of states (Fig 7.3, right).
- :func:`monte_carlo_q`: the "true" ``Q^pi(s, a)`` of logged state-actions by
  restoring the simulator state (D4RL's ``infos/qpos``/``infos/qvel``, also logged by
  :func:`~frugalrl.offline.generate.collect` on MuJoCo tasks), taking ``a`` and then
  following ``pi``; App. 7.C.2 uses 1000 pairs and 3 rollouts each.
- :func:`q_errors`: MSE (Fig 7.3, left) and the overestimation histogram
  ``Q_hat - Q^pi`` (Fig 7.5).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.offline.bc import PolicyConfig, policy_log_prob, policy_sample


def kl_to_behaviour(
    key: jax.Array,
    pi_params: Any,
    beta_params: Any,
    obs: jax.Array,
    cfg: PolicyConfig,
    n_samples: int = 10,
) -> jax.Array:
    """``mean_s mean_j [log pi(a_j|s) - log beta_hat(a_j|s)]``, ``a_j ~ pi(.|s)`` (App. 7.C.2).

    Args:
      key: PRNG key.
      pi_params: policy parameters.
      beta_params: behaviour-cloned parameters.
      obs: ``(B, obs_dim)`` states (e.g. a training batch).
      cfg: the policy config both share.
      n_samples: samples per state (10).

    Returns:
      Scalar KL estimate.
    """
    a = policy_sample(key, pi_params, obs, cfg, n=n_samples)
    return jnp.mean(
        policy_log_prob(pi_params, obs, a, cfg) - policy_log_prob(beta_params, obs, a, cfg)
    )


def monte_carlo_q(
    env_id: str,
    policy: Callable[[np.ndarray], np.ndarray],
    qpos: np.ndarray,
    qvel: np.ndarray,
    actions: np.ndarray,
    *,
    rollouts: int = 3,
    gamma: float = 0.99,
    horizon: int = 1000,
    seed: int = 0,
) -> np.ndarray:
    """Monte-Carlo ``Q^pi(s_i, a_i)`` from restored MuJoCo states.

    Args:
      env_id: a MuJoCo Gymnasium id (``"Hopper-v5"``).
      policy: ``obs -> action`` in ``[-1, 1]`` (e.g. ``agent.predict``).
      qpos: ``(K, nq)`` positions of the states to evaluate.
      qvel: ``(K, nv)`` velocities.
      actions: ``(K, act_dim)`` first actions in ``[-1, 1]``.
      rollouts: rollouts per state-action (3); their returns are averaged.
      gamma: discount.
      horizon: steps per rollout at most (terminations end it earlier).
      seed: reset seed (MuJoCo dynamics are deterministic; a stochastic policy is not).

    Returns:
      ``(K,)`` discounted returns.

    Raises:
      InputError: lengths differ, or the env cannot restore a MuJoCo state.
    """
    from frugalrl.offline.generate import _make

    k = len(actions)
    if len(qpos) != k or len(qvel) != k:
        raise InputError(f"qpos/qvel: expected {k} rows like actions, got {len(qpos)}/{len(qvel)}")
    if rollouts < 1 or horizon < 1:
        raise InputError("rollouts/horizon: must be >= 1")
    env = _make(env_id, seed)
    base = env.unwrapped
    if not hasattr(base, "set_state") or not hasattr(base, "_get_obs"):
        env.close()
        raise InputError(f"env: {env_id} is not a MuJoCo env whose state can be restored")
    out = np.zeros(k)
    for i in range(k):
        total = 0.0
        for r in range(rollouts):
            env.reset(seed=seed + r)
            base.set_state(np.asarray(qpos[i]), np.asarray(qvel[i]))
            a = np.asarray(actions[i], np.float32)
            ret, disc = 0.0, 1.0
            for _ in range(horizon):
                obs, rew, term, _, _ = env.step(a)
                ret += disc * float(rew)
                disc *= gamma
                if term:
                    break
                a = np.asarray(policy(np.asarray(obs, np.float32)), np.float32)
            total += ret
        out[i] = total / rollouts
    env.close()
    return out


def q_errors(q_pred: np.ndarray, q_true: np.ndarray, bins: int = 30) -> dict[str, Any]:
    """MSE and overestimation statistics of ``q_pred`` against ``q_true`` (Fig 7.3, 7.5).

    Args:
      q_pred: ``(K,)`` estimated Q values.
      q_true: ``(K,)`` Monte-Carlo (or exact) values.
      bins: histogram bins.

    Returns:
      ``{"mse", "mean_error", "fraction_over", "hist_counts", "hist_edges"}`` with errors
      ``q_pred - q_true`` (positive = overestimation).
    """
    p, t = np.asarray(q_pred, np.float64), np.asarray(q_true, np.float64)
    if p.shape != t.shape or p.ndim != 1 or p.size == 0:
        raise InputError(f"q_pred: expected a non-empty 1-D array shaped like q_true {t.shape}")
    err = p - t
    counts, edges = np.histogram(err, bins=bins)
    return {
        "mse": float(np.mean(err**2)),
        "mean_error": float(err.mean()),
        "fraction_over": float(np.mean(err > 0)),
        "hist_counts": counts.tolist(),
        "hist_edges": edges.tolist(),
    }
