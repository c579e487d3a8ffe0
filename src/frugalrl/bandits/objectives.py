"""Training objectives of §6.2.3 and the action-stability check of Definition 6.1.

Losses are written to be *minimised* (the negated value objectives), take a minibatch
and are pure JAX. ``log_probs`` are the log-softmax outputs of a policy network,
``q_values`` the K outputs of a Q network.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.errors import InputError


def _take(values: jax.Array, actions: jax.Array) -> jax.Array:
    return jnp.take_along_axis(values, actions[:, None].astype(jnp.int32), axis=1)[:, 0]


def full_feedback_loss(log_probs: jax.Array, full_rewards: jax.Array) -> jax.Array:
    """-V̂_F(π; S_F) = -(1/N) Σ_i <r_i, π(·|x_i)> (eq. 6.1)."""
    return -jnp.mean(jnp.sum(jnp.exp(log_probs) * full_rewards, axis=1))


def ips_loss(
    log_probs: jax.Array,
    actions: jax.Array,
    rewards: jax.Array,
    propensities: jax.Array,
    baseline: float | jax.Array = 0.0,
) -> jax.Array:
    """-V̂_B(π; S_B) with a constant baseline b: -(1/N) Σ_i (r_i - b)/p_i · π(a_i|x_i) (eq. 6.3).

    b = 0 is the vanilla objective; §6.6.2's "unstable" variant uses b = -0.1 and the
    "stable" one b = 0.1 (App. 6.A: f(z(a)) = (r(a) - b)/p(a)).
    """
    pi_a = jnp.exp(_take(log_probs, actions))
    return -jnp.mean((rewards - baseline) / propensities * pi_a)


def dm_loss(q_values: jax.Array, actions: jax.Array, rewards: jax.Array) -> jax.Array:
    """Squared error of the logged action's Q value: (1/N) Σ_i (Q(x_i, a_i) - r_i)² (eq. 6.5)."""
    return jnp.mean((_take(q_values, actions) - rewards) ** 2)


def dr_loss(
    log_probs: jax.Array,
    actions: jax.Array,
    rewards: jax.Array,
    propensities: jax.Array,
    q_hat: jax.Array,
) -> jax.Array:
    """-V̂_DR(π) = -(1/N) Σ_i [Σ_a π(a|x_i) q̂(x_i,a) + π(a_i|x_i)/p_i (r_i - q̂(x_i,a_i))] (eq. 6.36).

    ``q_hat`` (N, K) is a fixed reward model (its gradient is stopped).
    """
    q_hat = jax.lax.stop_gradient(q_hat)
    probs = jnp.exp(log_probs)
    dm = jnp.sum(probs * q_hat, axis=1)
    correction = _take(probs, actions) / propensities * (rewards - _take(q_hat, actions))
    return -jnp.mean(dm + correction)


# --- Definition 6.1: action-stability of an objective at one datapoint -----------------


def _vector(name: str, v: object, k: int | None = None) -> np.ndarray:
    arr = np.asarray(v, dtype=np.float64)
    if arr.ndim != 1:
        raise InputError(f"{name}: expected shape (K,), got {arr.shape}")
    if arr.shape[0] < 2:
        raise InputError(f"{name}: needs K >= 2 actions, got K={arr.shape[0]}")
    if k is not None and arr.shape[0] != k:
        raise InputError(f"{name}: length {arr.shape[0]} does not match K={k}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains NaN or inf")
    return arr


def linear_policy_objective_stable(coefficients: object, atol: float = 1e-9) -> bool:
    """Definition 6.1 for policy objectives linear in π at a datapoint.

    When action a is logged the per-datapoint objective (to maximise) is ``c_a · π``
    over π in the simplex; its maximisers are the face spanned by argmax_j c_a[j]. The
    objective is action-stable iff one π is optimal for every a, i.e. iff the argmax
    sets of all rows share an action.

    Args:
      coefficients: (K, K) matrix, row a = c_a.
      atol: ties within ``atol`` of the maximum count as maximisers.

    Returns:
      True iff the objective is action-stable at this datapoint.
    """
    c = np.asarray(coefficients, dtype=np.float64)
    if c.ndim != 2 or c.shape[0] != c.shape[1]:
        raise InputError(f"coefficients: expected shape (K, K), got {c.shape}")
    if c.shape[0] < 2:
        raise InputError(f"coefficients: needs K >= 2 actions, got K={c.shape[0]}")
    if not np.all(np.isfinite(c)):
        raise InputError("coefficients: contains NaN or inf")
    common = np.ones(c.shape[1], dtype=bool)
    for row in c:
        common &= row >= row.max() - atol
    return bool(common.any())


def ips_objective_coefficients(
    rewards: object, propensities: object, baseline: float = 0.0
) -> np.ndarray:
    """Rows c_a = f(z(a)) e_a with f(z(a)) = (r(a) - b)/p(a) (eq. 6.9, Lemma 6.3).

    Args:
      rewards: (K,) the datapoint's reward vector r.
      propensities: (K,) behaviour probabilities p(a) in (0, 1].
      baseline: constant baseline b.
    """
    r = _vector("rewards", rewards)
    p = _vector("propensities", propensities, r.shape[0])
    if np.any((p <= 0) | (p > 1)):
        raise InputError("propensities: values must lie in (0, 1]")
    return np.diag((r - baseline) / p)


def dr_objective_coefficients(rewards: object, propensities: object, q_hat: object) -> np.ndarray:
    """Rows c_a = q̂ + e_a (r(a) - q̂(a))/p(a) of the DR objective at a datapoint (eq. 6.42)."""
    r = _vector("rewards", rewards)
    p = _vector("propensities", propensities, r.shape[0])
    q = _vector("q_hat", q_hat, r.shape[0])
    if np.any((p <= 0) | (p > 1)):
        raise InputError("propensities: values must lie in (0, 1]")
    return q[None, :] + np.diag((r - q) / p)


def policy_objective_stable(rewards: object, propensities: object, baseline: float = 0.0) -> bool:
    """Is the (baselined) IPS objective action-stable at z = (x, r, p)? (Lemma 6.3).

    Stable iff exactly one action has (r(a) - b)/p(a) > 0 (or none is positive and some
    is exactly zero, a measure-zero boundary case Lemma 6.3 leaves aside).
    """
    return linear_policy_objective_stable(
        ips_objective_coefficients(rewards, propensities, baseline)
    )


def dr_objective_stable(rewards: object, propensities: object, q_hat: object) -> bool:
    """Is the DR policy objective (eq. 6.36) with reward model q̂ action-stable at z? (Lemma 6.12)"""
    return linear_policy_objective_stable(dr_objective_coefficients(rewards, propensities, q_hat))


def value_objective_stable(rewards: object) -> bool:
    """Is the squared-loss value objective (eq. 6.8) action-stable at z? (Lemma 6.2).

    For each logged a the loss (r(a) - Q(x, a))² is minimised at Q(x, a) = r(a), so
    y* = r is optimal for every a at once: always True for finite rewards. The check
    evaluates y* = r against each per-action minimum.
    """
    r = _vector("rewards", rewards)
    y_star = r.copy()
    return bool(np.all((r - y_star) ** 2 <= 0.0))
