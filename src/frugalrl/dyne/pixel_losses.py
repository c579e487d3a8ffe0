"""The pixel DynE objective (eq. 5.1-5.3, App. 5.B) and its pure pieces.

Per example: ``NLL(target | logits)`` summed over pixels (divided by their number when
``nll_per_dim``) ``+ w_t (β KL(e_s) + γ KL(e_a))`` with the cyclic annealing weight
``w_t`` of :func:`cyclic_kl_weight`. The KL of a diagonal Gaussian to N(0, I) is the one
the flat-state model uses, :func:`~frugalrl.dyne.model.kl_diag_gaussian_std_normal`.
"""

from __future__ import annotations

import math
from typing import Any

import jax
import jax.numpy as jnp

from frugalrl.core.conv import conv_decoder_apply, conv_encoder_apply
from frugalrl.core.networks import mlp_apply
from frugalrl.dyne.model import kl_diag_gaussian_std_normal
from frugalrl.dyne.pixel_config import PixelDynEConfig
from frugalrl.dyne.pixel_params import Params


def bernoulli_nll(logits: jax.Array, target: jax.Array) -> jax.Array:
    """Binary cross-entropy of targets in [0, 1] under ``sigmoid(logits)``, summed per example.

    Args:
      logits: ``(B, ...)`` pixel logits.
      target: ``(B, ...)`` pixel intensities in [0, 1].

    Returns:
      ``(B,)``: ``Σ softplus(l) - t l`` (= ``-Σ t log p + (1-t) log(1-p)``).
    """
    per = jax.nn.softplus(logits) - target * logits
    return jnp.sum(per.reshape(per.shape[0], -1), axis=-1)


def gaussian_nll(mean: jax.Array, target: jax.Array, variance: float) -> jax.Array:
    """Isotropic Gaussian NLL with fixed variance, summed per example.

    Returns:
      ``(B,)``: ``Σ (t - m)² / (2 var) + ½ log(2π var)``.
    """
    per = (target - mean) ** 2 / (2.0 * variance) + 0.5 * math.log(2.0 * math.pi * variance)
    return jnp.sum(per.reshape(per.shape[0], -1), axis=-1)


def cyclic_kl_weight(step: Any, total_steps: int, cycles: int, ramp: float) -> jax.Array:
    """Cyclic KL annealing weight (Liu et al. 2019a; App. 5.B).

    Training is cut into ``cycles`` equal periods; within each the weight rises linearly
    from 0 to 1 over the first ``ramp`` fraction and then stays at 1. ``cycles == 0`` gives
    a constant 1.

    Args:
      step: the 0-based update index (int or traced int).
      total_steps: updates in the whole run.
      cycles: number of periods.
      ramp: rising fraction of each period, in (0, 1].
    """
    if cycles == 0:
        return jnp.asarray(1.0, jnp.float32)
    period = max(total_steps / cycles, 1.0)
    pos = jnp.mod(jnp.asarray(step, jnp.float32), period) / period
    return jnp.minimum(pos / ramp, 1.0)


def _sample(key: jax.Array, mu: jax.Array, log_var: jax.Array, deterministic: bool) -> jax.Array:
    if deterministic:
        return mu
    return mu + jnp.exp(0.5 * log_var) * jax.random.normal(key, mu.shape)


def pixel_loss(
    params: Params,
    batch: tuple[jax.Array, jax.Array, jax.Array],
    key: jax.Array,
    config: PixelDynEConfig,
    kl_weight: jax.Array | float = 1.0,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """The pixel objective of ``config.method`` on a minibatch, averaged over it.

    Args:
      params: from :func:`init_pixel_params`.
      batch: ``(obs, actions_unit, target)``: ``obs (B, H, W, C)`` floats in [0, 1] (a
        frame stack, or one frame for the VAE), ``actions_unit (B, k, |A|)`` in [-1, 1]
        (ignored by the VAE), ``target (B, H, W, C')`` in [0, 1].
      key: PRNG key of the reparameterised samples.
      config: the model config.
      kl_weight: annealing weight ``w_t`` multiplying both KL terms.

    Returns:
      ``(loss, {"nll", "kl_state", "kl_action"})`` (batch means; ``nll`` after the
      per-dimension scaling when ``config.nll_per_dim``).
    """
    obs, actions, target = batch
    ks, ka = jax.random.split(key)
    det = config.deterministic
    mu_s, lv_s = conv_encoder_apply(params["state_encoder"], obs)
    z_s = _sample(ks, mu_s, lv_s, det)
    kl_s = kl_diag_gaussian_std_normal(mu_s, lv_s)
    kl_a = jnp.zeros_like(kl_s)
    if config.method == "vae":
        inp = z_s
    elif config.method == "sa-dyne":
        flat = actions.reshape(actions.shape[0], -1)
        mu_a, lv_a = jnp.split(mlp_apply(params["action_encoder"], flat, "selu"), 2, axis=-1)
        lv_a = jnp.clip(lv_a, -20.0, 10.0)
        kl_a = kl_diag_gaussian_std_normal(mu_a, lv_a)
        inp = jnp.concatenate([z_s, _sample(ka, mu_a, lv_a, det)], axis=-1)
    else:
        inp = jnp.concatenate([z_s, actions.reshape(actions.shape[0], -1)], axis=-1)
    logits = conv_decoder_apply(params["predictor"], inp)
    if config.likelihood == "bernoulli":
        nll = bernoulli_nll(logits, target)
    else:
        nll = gaussian_nll(jax.nn.sigmoid(logits), target, config.pixel_variance)
    if config.nll_per_dim:
        nll = nll / math.prod(target.shape[1:])
    parts = {"nll": nll.mean(), "kl_state": kl_s.mean(), "kl_action": kl_a.mean()}
    loss = parts["nll"]
    if not det:
        kl = config.kl_state * parts["kl_state"] + config.kl_action * parts["kl_action"]
        loss = loss + kl_weight * kl
    return loss, parts
