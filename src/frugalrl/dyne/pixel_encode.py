"""What a trained pixel model computes: the state representation of frame stacks
(:func:`encode`, the input of downstream agents) and, for S-/SA-DynE, its prediction of
future frames (:func:`predict_future_frames`)."""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.conv import conv_decoder_apply, conv_encoder_apply
from frugalrl.core.errors import InputError
from frugalrl.core.networks import mlp_apply
from frugalrl.dyne.pixel_params import Params, PixelModel


def state_embedding(params: Params, obs: jax.Array, method: str) -> jax.Array:
    """Pure, jittable state representation of frame stacks.

    Args:
      params: a :class:`PixelModel`'s params.
      obs: ``(B, H, W, 3F)`` floats in [0, 1].
      method: the model's ``config.method``.

    Returns:
      ``(B, z_s)``: the mean of ``e_s``; for ``"vae"`` the F per-frame means concatenated
      oldest first, ``(B, F z)``.
    """
    if method == "vae":
        b, h, w, c = obs.shape
        f = c // 3
        frames = jnp.moveaxis(obs.reshape(b, h, w, f, 3), 3, 1).reshape(b * f, h, w, 3)
        mu, _ = conv_encoder_apply(params["state_encoder"], frames)
        return mu.reshape(b, -1)
    mu, _ = conv_encoder_apply(params["state_encoder"], obs)
    return mu


def encode(model: PixelModel, frames: Any) -> np.ndarray:
    """The state a downstream agent (e.g. TD3) sees: ``e_s``'s mean of pixel observations.

    Args:
      model: a trained :class:`PixelModel`.
      frames: uint8 frame stacks ``(size, size, 3F)`` or ``(B, size, size, 3F)`` (the
        :class:`~frugalrl.dyne.pixels.PixelStack` layout).

    Returns:
      float32 ``(embed_dim,)`` or ``(B, embed_dim)``.
    """
    if not isinstance(model, PixelModel):
        raise InputError(f"model: expected a PixelModel, got {type(model).__name__}")
    x = np.asarray(frames)
    want = (model.size, model.size, 3 * model.stack)
    single = x.ndim == 3
    if single:
        x = x[None]
    if x.ndim != 4 or x.shape[1:] != want:
        raise InputError(
            f"frames: expected (B, {want[0]}, {want[1]}, {want[2]}), got {np.shape(frames)}"
        )
    if x.dtype != np.uint8:
        raise InputError(f"frames: expected uint8 pixels, got {x.dtype}")
    out = np.asarray(_encode_jit(model.params, jnp.asarray(x), model.config.method))
    return out[0] if single else out


@partial(jax.jit, static_argnames=("method",))
def _encode_jit(params: Params, x: jax.Array, method: str) -> jax.Array:
    return state_embedding(params, x.astype(jnp.float32) / 255.0, method)


def predict_future_frames(model: PixelModel, frames: Any, actions: Any) -> np.ndarray:
    """The model's prediction (posterior means, no noise) of the P latest future frames.

    Args:
      model: a trained S-/SA-DynE model.
      frames: uint8 ``(B, size, size, 3F)`` stacks at time t.
      actions: raw ``(B, k, |A|)`` action sequences.

    Returns:
      float32 ``(B, size, size, 3P)`` pixel means in [0, 1].
    """
    if model.config.method == "vae":
        raise InputError("model: a VAE reconstructs frames, it does not predict them")
    x = np.asarray(frames)
    a = np.asarray(actions, np.float32)
    if x.ndim != 4 or x.shape[1:] != (model.size, model.size, 3 * model.stack):
        raise InputError(f"frames: expected (B, {model.size}, {model.size}, {3 * model.stack})")
    if a.shape != (x.shape[0], model.k, model.action_low.shape[0]):
        raise InputError(f"actions: expected ({x.shape[0]}, {model.k}, |A|), got {a.shape}")
    det = replace(model.config, deterministic=True)
    unit = 2.0 * (a - model.action_low) / (model.action_high - model.action_low) - 1.0
    obs = jnp.asarray(x, jnp.float32) / 255.0
    p = model.params
    mu_s, _ = conv_encoder_apply(p["state_encoder"], obs)
    flat = jnp.asarray(unit).reshape(x.shape[0], -1)
    if det.method == "sa-dyne":
        u, _ = jnp.split(mlp_apply(p["action_encoder"], flat, "selu"), 2, axis=-1)
    else:
        u = flat
    logits = conv_decoder_apply(p["predictor"], jnp.concatenate([mu_s, u], axis=-1))
    return np.asarray(jax.nn.sigmoid(logits))
