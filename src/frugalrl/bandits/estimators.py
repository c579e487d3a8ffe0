"""Off-policy value estimators (Open Bandit Pipeline definitions) and true values.

All functions take the target policy's action probabilities at each logged context
``target_probs`` (N, K) and return a scalar. Inputs are validated when they are
concrete arrays (bad input raises :class:`InputError` naming the argument); under
``jax.jit`` the checks are skipped and the same formulas are traced.

Notation: w_i = π(a_i|x_i) / p_i, the importance weight of round i.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.bandits.data import check_actions, check_probabilities, check_propensities
from frugalrl.core.errors import InputError


def _traced(*arrays: object) -> bool:
    return any(isinstance(a, jax.core.Tracer) for a in arrays)


def _check_logged(
    rewards: object, actions: object, propensities: object, target_probs: object
) -> None:
    tp = np.asarray(target_probs)
    if tp.ndim != 2:
        raise InputError(f"target_probs: expected shape (N, K), got {tp.shape}")
    n, k = tp.shape
    if n == 0:
        raise InputError("target_probs: empty (N=0)")
    r = np.asarray(rewards, dtype=np.float64)
    if r.ndim != 1:
        raise InputError(f"rewards: expected shape (N,), got {r.shape}")
    if r.shape[0] != n:
        raise InputError(f"rewards: length {r.shape[0]} does not match target_probs N={n}")
    if not np.all(np.isfinite(r)):
        raise InputError(f"rewards: contains NaN or inf at index {int(np.argmax(~np.isfinite(r)))}")
    check_probabilities("target_probs", tp, n)
    check_actions(actions, k, n)
    check_propensities(propensities, n)


def _check_q(estimated_rewards: object, target_probs: object) -> None:
    q = np.asarray(estimated_rewards, dtype=np.float64)
    tp = np.asarray(target_probs)
    if q.shape != tp.shape:
        raise InputError(
            f"estimated_rewards: shape {q.shape} does not match target_probs {tp.shape}"
        )
    if not np.all(np.isfinite(q)):
        raise InputError("estimated_rewards: contains NaN or inf")


def _weights(actions: jax.Array, propensities: jax.Array, target_probs: jax.Array) -> jax.Array:
    pi_a = jnp.take_along_axis(target_probs, actions[:, None].astype(jnp.int32), axis=1)[:, 0]
    return pi_a / propensities


def ips_value(
    rewards: object, actions: object, propensities: object, target_probs: object
) -> jax.Array:
    """Inverse propensity weighting (IPW): V̂ = (1/N) Σ_i r_i · π(a_i|x_i) / p_i (eq. 6.3).

    Args:
      rewards: (N,) logged rewards r_i(a_i).
      actions: (N,) logged actions in [0, K).
      propensities: (N,) p_i = β(a_i|x_i) in (0, 1].
      target_probs: (N, K) π(·|x_i), rows summing to 1.

    Returns:
      Scalar estimate of V(π).
    """
    if not _traced(rewards, actions, propensities, target_probs):
        _check_logged(rewards, actions, propensities, target_probs)
    w = _weights(jnp.asarray(actions), jnp.asarray(propensities), jnp.asarray(target_probs))
    return jnp.mean(jnp.asarray(rewards) * w)


def snips_value(
    rewards: object, actions: object, propensities: object, target_probs: object
) -> jax.Array:
    """Self-normalised IPW (SNIPW): V̂ = Σ_i w_i r_i / Σ_i w_i (Swaminathan & Joachims 2015).

    Args: as :func:`ips_value`. If every weight is zero the estimate is 0.

    Returns:
      Scalar estimate of V(π).
    """
    if not _traced(rewards, actions, propensities, target_probs):
        _check_logged(rewards, actions, propensities, target_probs)
    w = _weights(jnp.asarray(actions), jnp.asarray(propensities), jnp.asarray(target_probs))
    total = jnp.sum(w)
    return jnp.where(
        total > 0, jnp.sum(w * jnp.asarray(rewards)) / jnp.where(total > 0, total, 1.0), 0.0
    )


def dm_value(target_probs: object, estimated_rewards: object) -> jax.Array:
    """Direct method (DM): V̂ = (1/N) Σ_i Σ_a π(a|x_i) q̂(x_i, a) (Dudík et al. 2011).

    Args:
      target_probs: (N, K) π(·|x_i).
      estimated_rewards: (N, K) q̂(x_i, ·) from a reward model.

    Returns:
      Scalar estimate of V(π).
    """
    if not _traced(target_probs, estimated_rewards):
        tp = np.asarray(target_probs)
        if tp.ndim != 2 or tp.shape[0] == 0:
            raise InputError(f"target_probs: expected a non-empty (N, K) array, got {tp.shape}")
        check_probabilities("target_probs", tp)
        _check_q(estimated_rewards, target_probs)
    return jnp.mean(jnp.sum(jnp.asarray(target_probs) * jnp.asarray(estimated_rewards), axis=1))


def dr_value(
    rewards: object,
    actions: object,
    propensities: object,
    target_probs: object,
    estimated_rewards: object,
) -> jax.Array:
    """Doubly robust (DR, Dudík et al. 2011; eq. 6.36 as an estimator):

    V̂ = (1/N) Σ_i [ Σ_a π(a|x_i) q̂(x_i, a) + w_i (r_i - q̂(x_i, a_i)) ].

    Args: as :func:`ips_value`, plus ``estimated_rewards`` (N, K) q̂(x_i, ·).

    Returns:
      Scalar estimate of V(π).
    """
    if not _traced(rewards, actions, propensities, target_probs, estimated_rewards):
        _check_logged(rewards, actions, propensities, target_probs)
        _check_q(estimated_rewards, target_probs)
    tp = jnp.asarray(target_probs)
    q = jnp.asarray(estimated_rewards)
    a = jnp.asarray(actions).astype(jnp.int32)
    w = _weights(a, jnp.asarray(propensities), tp)
    q_a = jnp.take_along_axis(q, a[:, None], axis=1)[:, 0]
    return jnp.mean(jnp.sum(tp * q, axis=1) + w * (jnp.asarray(rewards) - q_a))


def _expected_value(name: str, target_probs: object, expected_rewards: object) -> jax.Array:
    if not _traced(target_probs, expected_rewards):
        tp = np.asarray(target_probs)
        if tp.ndim != 2 or tp.shape[0] == 0:
            raise InputError(f"target_probs: expected a non-empty (N, K) array, got {tp.shape}")
        check_probabilities("target_probs", tp)
        q = np.asarray(expected_rewards, dtype=np.float64)
        if q.shape != tp.shape:
            raise InputError(f"{name}: shape {q.shape} does not match target_probs {tp.shape}")
        if not np.all(np.isfinite(q)):
            raise InputError(f"{name}: contains NaN or inf")
    return jnp.mean(jnp.sum(jnp.asarray(target_probs) * jnp.asarray(expected_rewards), axis=1))


def true_value(target_probs: object, expected_rewards: object) -> jax.Array:
    """V(π) = E_x Σ_a π(a|x) Q(x, a) (§6.2.1), estimated on held-out contexts.

    Args:
      target_probs: (M, K) π(·|x_j) at test contexts drawn from the context distribution.
      expected_rewards: (M, K) Q(x_j, ·) = E[r|x_j] (known for synthetic / labelled data).

    Returns:
      Scalar V(π) (exact in the rewards, a Monte Carlo average over contexts).
    """
    return _expected_value("expected_rewards", target_probs, expected_rewards)


def in_sample_value(target_probs: object, expected_rewards: object) -> jax.Array:
    """In-sample value V(π; S) = (1/N) Σ_i E_{r|x_i} E_{a~π(·|x_i)} r(a) (eq. 6.7).

    Args:
      target_probs: (N, K) π(·|x_i) at the training contexts of S.
      expected_rewards: (N, K) E[r|x_i] at those contexts.

    Returns:
      Scalar V(π; S).
    """
    return _expected_value("expected_rewards", target_probs, expected_rewards)
