"""DCGAN-style convolutional encoder and decoder (Radford et al. 2015) as plain pytrees.

Frames are channel-last ``(B, H, W, C)`` floats. Every layer is a 4x4 convolution with
stride 2, so a ``size x size`` frame (a power of two >= 8) is halved down to a 4x4 map by
the encoder and doubled back up from one by the decoder:

* :func:`init_conv_encoder` / :func:`conv_encoder_apply`: convolutions with
  ``base * 2^i`` channels and leaky-ReLU(0.2), a dense layer of ``hidden`` units, then a
  diagonal-Gaussian head ``(mu, log_var)``;
* :func:`init_conv_decoder` / :func:`conv_decoder_apply`: an MLP to a 4x4 map, then
  transposed convolutions (ReLU between them) to ``c_out`` channels of logits.

The pixel DynE models (:mod:`frugalrl.dyne.pixel_model`) and pixel TD3
(:mod:`frugalrl.dyne.pixel_td3`) build on these.
"""

from __future__ import annotations

import math
from typing import Any

import jax
import jax.numpy as jnp

from frugalrl.core.errors import InputError
from frugalrl.core.networks import mlp_apply, mlp_init

ConvParams = dict[str, Any]


def check_size(size: int) -> int:
    """Frame side accepted by the conv nets: a power of two >= 8."""
    if isinstance(size, bool) or int(size) != size or size < 8 or int(size) & (int(size) - 1):
        raise InputError(f"size: the conv nets need a power of two >= 8, got {size!r}")
    return int(size)


def _conv_init(key: jax.Array, c_in: int, c_out: int) -> dict[str, jax.Array]:
    w = jax.random.normal(key, (4, 4, c_in, c_out)) * math.sqrt(2.0 / (16 * c_in))
    return {"w": w, "b": jnp.zeros((c_out,))}


def _conv(x: jax.Array, p: dict[str, jax.Array]) -> jax.Array:
    """4x4 stride-2 convolution, padding 1: halves H and W."""
    y = jax.lax.conv_general_dilated(
        x, p["w"], (2, 2), ((1, 1), (1, 1)), dimension_numbers=("NHWC", "HWIO", "NHWC")
    )
    return y + p["b"]


def _deconv(x: jax.Array, p: dict[str, jax.Array]) -> jax.Array:
    """4x4 stride-2 transposed convolution (PyTorch ``padding=1``): doubles H and W."""
    y = jax.lax.conv_transpose(
        x, p["w"], (2, 2), ((2, 2), (2, 2)), dimension_numbers=("NHWC", "HWIO", "NHWC")
    )
    return y + p["b"]


def _levels(size: int) -> int:
    """Stride-2 layers between a ``size x size`` frame and the 4x4 map."""
    return int(round(math.log2(size))) - 2


def init_conv_encoder(
    key: jax.Array, size: int, c_in: int, embed_dim: int, base: int, hidden: int
) -> ConvParams:
    """DCGAN encoder ``(B, size, size, c_in) -> (mu, log_var)`` of size ``embed_dim``."""
    n = _levels(size)
    keys = jax.random.split(key, n + 1)
    convs, c = [], c_in
    for i in range(n):
        convs.append(_conv_init(keys[i], c, base * 2**i))
        c = base * 2**i
    return {"convs": convs, "head": mlp_init(keys[n], (16 * c, hidden, 2 * embed_dim))}


def conv_encoder_apply(params: ConvParams, x: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Apply :func:`init_conv_encoder`'s net to ``(B, H, W, C)`` floats in [0, 1]."""
    h = x
    for p in params["convs"]:
        h = jax.nn.leaky_relu(_conv(h, p), 0.2)
    out = mlp_apply(params["head"], h.reshape(h.shape[0], -1), "relu")
    mu, log_var = jnp.split(out, 2, axis=-1)
    return mu, jnp.clip(log_var, -20.0, 10.0)


def init_conv_decoder(
    key: jax.Array, size: int, d_in: int, c_out: int, base: int, hidden: int
) -> ConvParams:
    """DCGAN decoder ``(B, d_in) -> (B, size, size, c_out)`` logits."""
    n = _levels(size)
    keys = jax.random.split(key, n + 1)
    c_top = base * 2 ** (n - 1)
    mlp = mlp_init(keys[n], (d_in, hidden, hidden, 16 * c_top))
    deconvs, c = [], c_top
    for i in range(n):
        nxt = c_out if i == n - 1 else c // 2
        deconvs.append(_conv_init(keys[i], c, nxt))
        c = nxt
    return {"mlp": mlp, "deconvs": deconvs}


def conv_decoder_apply(params: ConvParams, z: jax.Array) -> jax.Array:
    """Apply :func:`init_conv_decoder`'s net: pixel logits ``(B, size, size, c_out)``."""
    h = jax.nn.relu(mlp_apply(params["mlp"], z, "relu"))
    c_top = params["deconvs"][0]["w"].shape[2]
    h = h.reshape(h.shape[0], 4, 4, c_top)
    last = len(params["deconvs"]) - 1
    for i, p in enumerate(params["deconvs"]):
        h = _deconv(h, p)
        if i < last:
            h = jax.nn.relu(h)
    return h
