"""Policy improvement operators of §7.4.3, as pure functions of arrays.

- Behaviour cloning: return ``beta_hat`` (the baseline every operator should beat).
- Easy BCQ (eq. 7.3): draw ``M`` actions from the current policy, act with the one of
  highest ``Q``; no network is trained.
- Reverse-KL regularisation (eq. 7.4): maximise
  ``E_{a ~ pi}[Q(s, a)] - alpha KL(pi(.|s) || beta_hat(.|s))``, both terms estimated with
  the same ``n = 10`` reparameterised samples from ``pi`` (the authors' code estimates the
  Q term from one separate sample: ``OfflineConfig(revkl_q="single")``).
- Exponentially weighted imitation (eq. 7.5): maximise
  ``sum_i w_i log pi(a_i | s_i)`` with ``w_i = min(exp(tau (Q(s_i, a_i) - V_hat(s_i))), 100)``
  and ``V_hat(s) = mean Q(s, a_j)`` over 10 samples ``a_j ~ beta_hat(.|s)``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

OPERATORS = ("bc", "easybcq", "revkl", "expweight")


def easy_bcq_select(candidates: jax.Array, q_values: jax.Array) -> jax.Array:
    """Eq. 7.3: the candidate of highest Q at every state.

    Args:
      candidates: ``(M, B, d)`` actions sampled from the current policy.
      q_values: ``(M, B)`` their Q values.

    Returns:
      ``(B, d)`` chosen actions.
    """
    best = jnp.argmax(q_values, axis=0)
    return jnp.take_along_axis(candidates, best[None, :, None], axis=0)[0]


def reverse_kl_loss(q_values: jax.Array, logp_pi: jax.Array, logp_beta: jax.Array, alpha: float):
    """Eq. 7.4 as a loss to minimise, from ``n`` samples ``a_j ~ pi(.|s)`` per state.

    ``loss = mean_{s, j} [ -Q(s, a_j) + alpha (log pi(a_j|s) - log beta_hat(a_j|s)) ]``.

    Args:
      q_values: ``(n, B)`` ``Q(s, a_j)``.
      logp_pi: ``(n, B)`` ``log pi(a_j | s)``.
      logp_beta: ``(n, B)`` ``log beta_hat(a_j | s)``.
      alpha: regularisation strength.

    Returns:
      ``(loss, info)`` with the KL estimate ``kl`` and ``q_pi`` (mean Q of the samples).
    """
    kl = jnp.mean(logp_pi - logp_beta)
    q = jnp.mean(q_values)
    return -q + alpha * kl, {"kl": kl, "q_pi": q}


def exp_weights(
    q_data: jax.Array, q_beta_samples: jax.Array, tau: float, clip: float = 100.0
) -> jax.Array:
    """Eq. 7.5 weights ``min(exp(tau (Q(s, a) - V_hat(s))), clip)``, gradient stopped.

    Args:
      q_data: ``(B,)`` Q at the logged actions.
      q_beta_samples: ``(n, B)`` Q at ``n`` samples from ``beta_hat`` (``V_hat`` = their mean).
      tau: temperature.
      clip: upper clip of the weights (100 in App. 7.C).

    Returns:
      ``(B,)`` weights.
    """
    v_hat = jnp.mean(q_beta_samples, axis=0)
    w = jnp.minimum(jnp.exp(tau * (q_data - v_hat)), clip)
    return jax.lax.stop_gradient(w)


def exp_weighted_loss(logp_data: jax.Array, weights: jax.Array):
    """Weighted imitation loss ``-mean_i w_i log pi(a_i | s_i)``; returns ``(loss, info)``."""
    loss = -jnp.mean(weights * logp_data)
    return loss, {"weight_mean": jnp.mean(weights), "weight_max": jnp.max(weights)}
