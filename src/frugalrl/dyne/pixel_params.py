"""The parameter trees of the pixel DynE models: initialisation per method, and the
:class:`PixelModel` record that holds trained ones."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.conv import check_size, init_conv_decoder, init_conv_encoder
from frugalrl.core.errors import InputError
from frugalrl.core.networks import mlp_init
from frugalrl.dyne.pixel_config import PixelDynEConfig, check_config

Params = dict[str, Any]


def init_pixel_params(
    key: jax.Array,
    config: PixelDynEConfig,
    *,
    size: int,
    stack: int,
    action_dim: int,
    k: int,
    predict_frames: int = 2,
) -> Params:
    """Initialise the networks of ``config.method``.

    Args:
      key: PRNG key.
      config: the model config.
      size: frame side (a power of two >= 8).
      stack: frames per observation F.
      action_dim: |A|.
      k: action-sequence length.
      predict_frames: frames per prediction target P.

    Returns:
      ``{"state_encoder", "predictor"[, "action_encoder"]}``.
    """
    check_config(config)
    size = check_size(size)
    for name, v in (("stack", stack), ("action_dim", action_dim), ("k", k)):
        if int(v) != v or v < 1:
            raise InputError(f"{name}: must be an integer >= 1, got {v!r}")
    if int(predict_frames) != predict_frames or not 1 <= predict_frames <= stack:
        raise InputError(f"predict_frames: must be in [1, {stack}], got {predict_frames!r}")
    shapes = jax.eval_shape(
        partial(
            _init_params,
            config=config,
            size=size,
            stack=int(stack),
            action_dim=int(action_dim),
            k=int(k),
            predict_frames=int(predict_frames),
        ),
        key,
    )
    return _draw_params(key, shapes)


def _draw_params(key: jax.Array, shapes: Any) -> Params:
    """Fill a tree of shapes with one normal draw: weights scaled by fan-in (He for convs,
    LeCun for dense layers, as :func:`init_conv_encoder` and :func:`mlp_init`), zero biases.
    One random op instead of one per layer: eager per-layer initialisation compiles a
    program per shape, which costs seconds on a CPU."""
    leaves, treedef = jax.tree_util.tree_flatten(shapes)
    total = sum(math.prod(leaf.shape) for leaf in leaves)
    flat = jax.random.normal(key, (total,))
    out, start = [], 0
    for leaf in leaves:
        n = math.prod(leaf.shape)
        if len(leaf.shape) == 1:  # a bias
            out.append(jnp.zeros(leaf.shape))
        else:
            fan_in = math.prod(leaf.shape[:-1])
            gain = 2.0 if len(leaf.shape) == 4 else 1.0
            out.append(flat[start : start + n].reshape(leaf.shape) * math.sqrt(gain / fan_in))
        start += n
    return jax.tree_util.tree_unflatten(treedef, out)


def _init_params(
    key: jax.Array,
    config: PixelDynEConfig,
    size: int,
    stack: int,
    action_dim: int,
    k: int,
    predict_frames: int,
) -> Params:
    # only the shapes of this tree are used (see init_pixel_params)
    k1, k2, k3 = jax.random.split(key, 3)
    zs, base, hid = config.state_embed_dim, config.base_channels, config.hidden
    if config.method == "vae":
        return {
            "state_encoder": init_conv_encoder(k1, size, 3, zs, base, hid),
            "predictor": init_conv_decoder(k2, size, zs, 3, base, hid),
        }
    params: Params = {"state_encoder": init_conv_encoder(k1, size, 3 * stack, zs, base, hid)}
    if config.method == "sa-dyne":
        za = config.action_embed_dim or action_dim
        params["action_encoder"] = mlp_init(k3, (k * action_dim, hid, hid, 2 * za))
        u = za
    else:
        u = k * action_dim
    params["predictor"] = init_conv_decoder(k2, size, zs + u, 3 * predict_frames, base, hid)
    return params


@dataclass(frozen=True)
class PixelModel:
    """A trained pixel representation.

    Attributes:
      config: the config it was trained with.
      params: the network parameters (numpy arrays).
      size: frame side; stack: frames per observation; k: action-sequence length;
      predict_frames: frames per target; action_low, action_high: ``(|A|,)`` bounds.
    """

    config: PixelDynEConfig
    params: Params
    size: int
    stack: int
    k: int
    predict_frames: int
    action_low: np.ndarray
    action_high: np.ndarray

    @property
    def embed_dim(self) -> int:
        """Size of the state representation :func:`~frugalrl.dyne.pixel_encode.encode` gives."""
        d = self.config.state_embed_dim
        return d * self.stack if self.config.method == "vae" else d
