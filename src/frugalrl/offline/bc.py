"""The policy network and behaviour cloning (Alg. 3's ``beta_hat``; App. 7.C).

An MLP maps a state to ``(mu, log_sigma)`` with ``mu = tanh(.)`` in ``(-1, 1)`` and
``log_sigma`` squashed into ``(-5, 0)`` . The action distribution is the
truncated normal on ``[-1, 1]`` (default; reparameterised through the inverse CDF) or a
plain ``normal`` (reparameterised ``mu + sigma eps``; samples may leave ``[-1, 1]``
during training and are clipped only when acting). Behaviour cloning maximises
``E_D[log pi(a | s)]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from frugalrl.core.distributions import gaussian_log_prob
from frugalrl.core.errors import InputError
from frugalrl.core.networks import MLPParams, mlp_apply, mlp_init
from frugalrl.offline.truncated_normal import truncnorm_log_prob, truncnorm_mean, truncnorm_sample

DISTS = ("truncnorm", "normal")


@dataclass(frozen=True)
class PolicyConfig:
    """The policy network (App. 7.C)."""

    hidden: tuple[int, ...] = (1024, 1024)
    """Hidden widths (2x1024 ReLU in the thesis)."""
    dist: str = "truncnorm"
    """Action distribution: ``"truncnorm"`` on [-1, 1] (thesis) or ``"normal"``."""
    log_std_min: float = -5.0
    """Lower end of the squashed log standard deviation."""
    log_std_max: float = 0.0
    """Upper end of the squashed log standard deviation."""

    def __post_init__(self) -> None:
        if self.dist not in DISTS:
            raise InputError(f"dist: expected one of {DISTS}, got {self.dist!r}")
        if not self.log_std_max > self.log_std_min:
            raise InputError("log_std_max: must exceed log_std_min")


class TrainState(NamedTuple):
    """Parameters and optimiser state of one network (plus a target copy for Q)."""

    params: Any
    opt_state: Any
    target: Any
    step: jax.Array


def policy_init(key: jax.Array, obs_dim: int, act_dim: int, cfg: PolicyConfig) -> MLPParams:
    """Initialise policy parameters (outputs ``2 * act_dim``: means and log-stds)."""
    return mlp_init(key, (obs_dim, *cfg.hidden, 2 * act_dim))


def policy_head(params: MLPParams, obs: jax.Array, cfg: PolicyConfig):
    """``(mu, log_sigma)`` of shape ``(..., act_dim)`` each, squashed into ``(-5, 0)``."""
    out = mlp_apply(params, obs)
    d = out.shape[-1] // 2
    mu = jnp.tanh(out[..., :d])
    lo, hi = cfg.log_std_min, cfg.log_std_max
    log_std = lo + 0.5 * (hi - lo) * (jnp.tanh(out[..., d:]) + 1.0)
    return mu, log_std


def policy_log_prob(params: MLPParams, obs: jax.Array, act: jax.Array, cfg: PolicyConfig):
    """``log pi(a | s)``, exact, shape ``(...)``.

    Args:
      params: policy parameters.
      obs: ``(..., obs_dim)``.
      act: ``(..., act_dim)`` (broadcast against ``obs``'s batch shape).
      cfg: policy config.

    Returns:
      Log-densities.
    """
    mu, log_std = policy_head(params, obs, cfg)
    if cfg.dist == "normal":
        return gaussian_log_prob(act, mu, log_std)
    return truncnorm_log_prob(act, mu, jnp.exp(log_std))


def policy_sample(
    key: jax.Array, params: MLPParams, obs: jax.Array, cfg: PolicyConfig, n: int | None = None
) -> jax.Array:
    """Reparameterised action samples, ``(B, d)`` or ``(n, B, d)`` when ``n`` is given."""
    mu, log_std = policy_head(params, obs, cfg)
    std = jnp.exp(log_std)
    shape = () if n is None else (n,)
    if cfg.dist == "normal":
        return mu + std * jax.random.normal(key, shape + mu.shape)
    return truncnorm_sample(key, mu, std, shape=shape)


def policy_mode(params: MLPParams, obs: jax.Array, cfg: PolicyConfig) -> jax.Array:
    """The deterministic action used at evaluation: the distribution's mean, in [-1, 1]."""
    mu, log_std = policy_head(params, obs, cfg)
    if cfg.dist == "normal":
        return jnp.clip(mu, -1.0, 1.0)
    return truncnorm_mean(mu, jnp.exp(log_std))


def bc_loss(params: MLPParams, obs: jax.Array, act: jax.Array, cfg: PolicyConfig):
    """Behaviour-cloning loss ``-mean_i log pi(a_i | s_i)``; returns ``(loss, info)``."""
    loss = -jnp.mean(policy_log_prob(params, obs, act, cfg))
    return loss, {"bc_nll": loss}


def adam(lr: float) -> optax.GradientTransformation:
    """Adam (App. 7.C uses lr 1e-4 for every network)."""
    return optax.adam(lr)


def new_state(params: Any, opt: optax.GradientTransformation, target: bool = False) -> TrainState:
    """A :class:`TrainState` with fresh optimiser state (and a target copy if asked)."""
    return TrainState(
        params=params,
        opt_state=opt.init(params),
        target=jax.tree.map(jnp.array, params) if target else None,
        step=jnp.zeros((), jnp.int32),
    )
