"""DynE from pixels: S-DynE, SA-DynE, their deterministic ablations and a per-frame VAE
(thesis §5.6.2, App. 5.A.1, App. 5.B "Training on pixels").

Networks (DCGAN style, Radford et al. 2015; channel-last ``(B, H, W, C)`` frames):

* state encoder ``e_s``: 4x4 stride-2 convolutions ``size -> size/2 -> ... -> 4`` with
  ``base_channels * 2^i`` channels and leaky-ReLU(0.2), a dense layer of ``hidden`` units,
  then a diagonal-Gaussian head ``(mu, log_var)`` of size ``state_embed_dim`` (100 in the
  paper preset);
* action encoder ``e_a`` (SA-DynE): an MLP ``k|A| -> hidden -> hidden -> 2 z_a`` (SELU),
  ``z_a`` = |A| by default (App. 5.B);
* predictor ``f``: an MLP ``-> hidden -> hidden`` (ReLU), a dense layer to a 4x4 map and
  4x4 stride-2 transposed convolutions back to ``size x size`` with ``3P`` output channels:
  the logits of the ``P`` = 2 latest frames of the stack at ``t+k`` (App. 5.B).

Methods (``PixelDynEConfig.method``):

* ``"s-dyne"``: ``f(z_s, a_1..a_k)``, the raw actions (rescaled to [-1, 1]) feed the
  predictor directly; KL on ``z_s`` only;
* ``"sa-dyne"``: ``f(z_s, z_a)`` with ``z_a ~ e_a(a_1..a_k)``; KL on both (eq. 5.1-5.3);
* ``"vae"``: the single-frame baseline: ``e_s`` of ONE frame, ``f(z)`` reconstructs that
  frame; a stack is encoded frame by frame and the means concatenated (§5.6.2);
* ``deterministic=True`` (S-/SA-Deterministic): the same prediction objective, latents are
  the encoder means, no noise and no KL.

Loss per example (pure functions below): ``NLL(target | logits)`` summed over pixels
(divided by their number when ``nll_per_dim``) ``+ w_t (β KL(e_s) + γ KL(e_a))`` with the
cyclic annealing weight ``w_t`` (Liu et al. 2019a, App. 5.B). The likelihood is Bernoulli
on pixels in [0, 1] (the authors' binary cross-entropy) or an isotropic Gaussian with
fixed variance on ``sigmoid(logits)``. Defaults follow the thesis text, β = γ = 1 on a
summed likelihood, i.e. a variational lower bound on p(s'|s, a); the authors' code instead
divides the likelihood by the pixel count and uses β = γ = 5e-7 (set ``nll_per_dim=True``
to follow it). Departures: no batch normalisation (the authors' DCGAN nets have it), one
predictor emitting both frames (theirs has one per frame).

The S-/SA-DynE predictor always sees the state, ``f(z_s, ·)`` with ``z_s ~ e_s`` of the
real frame stack at ``t``: that encoder is what the pixel experiments keep. The authors'
pixel code feeds the real stack too (their pixel data are neither deltas nor whitened),
so the action-only question of the flat-state model (``DynEConfig.condition_on_state``)
does not arise here and the pixel config has no such option.
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from frugalrl.core.errors import InputError
from frugalrl.core.io import atomic_write_bytes, atomic_write_json, read_json
from frugalrl.core.networks import mlp_apply, mlp_init
from frugalrl.dyne.pixels import PixelWindowDataset

METHODS = ("s-dyne", "sa-dyne", "vae")
LIKELIHOODS = ("bernoulli", "gaussian")
Params = dict[str, Any]
ProgressFn = Callable[[int, dict[str, float]], None]


@dataclass(frozen=True)
class PixelDynEConfig:
    """Model and training hyperparameters of the pixel representations (App. 5.B)."""

    method: str = "sa-dyne"
    """``"s-dyne"``, ``"sa-dyne"`` or ``"vae"`` (see the module docstring)."""
    deterministic: bool = False
    """Ablation: encoder means as latents, no noise, no KL (S-/SA-Deterministic)."""
    state_embed_dim: int = 100
    """Size of z_s (App. 5.B: 100); for ``"vae"`` the size per frame."""
    action_embed_dim: int | None = None
    """Size of z_a for SA-DynE; ``None`` = one action's dimension |A|."""
    base_channels: int = 32
    """Channels of the first conv layer; doubled at every halving (authors: 32)."""
    hidden: int = 400
    """Width of the dense layers (App. 5.B: 400)."""
    kl_state: float = 1.0
    """β, weight of KL(e_s) (App. 5.B: 1)."""
    kl_action: float = 1.0
    """γ, weight of KL(e_a) (App. 5.B: 1)."""
    likelihood: str = "bernoulli"
    """Pixel likelihood: ``"bernoulli"`` or ``"gaussian"``."""
    pixel_variance: float = 0.01
    """Variance of the Gaussian likelihood (pixels in [0, 1])."""
    nll_per_dim: bool = False
    """Divide the summed NLL by the number of target pixels (the authors' scaling)."""
    kl_cycles: int = 4
    """Cycles of the KL annealing schedule over training; 0 = constant weight 1."""
    kl_ramp: float = 0.5
    """Fraction of each cycle over which the KL weight rises linearly from 0 to 1."""
    learning_rate: float = 1e-4
    """Adam step size (App. 5.B: 1e-4)."""
    batch_size: int = 128
    """Windows (or frames for the VAE) per minibatch."""
    steps: int = 4000
    """Adam updates."""


PIXEL_PRESETS: dict[str, PixelDynEConfig] = {
    "paper": PixelDynEConfig(),
    "quick": PixelDynEConfig(
        state_embed_dim=16,
        base_channels=8,
        hidden=64,
        batch_size=32,
        steps=300,
        learning_rate=1e-3,
    ),
}
"""``paper``: App. 5.B sizes (z_s = 100, DCGAN widths, 400-unit dense layers); ``quick``:
a small model for CPU smoke runs."""


def check_config(config: PixelDynEConfig) -> None:
    """Raise :class:`InputError` naming the first bad field of ``config``."""
    if not isinstance(config, PixelDynEConfig):
        raise InputError(f"config: expected a PixelDynEConfig, got {type(config).__name__}")
    if config.method not in METHODS:
        raise InputError(f"config.method: must be one of {METHODS}, got {config.method!r}")
    if config.likelihood not in LIKELIHOODS:
        raise InputError(
            f"config.likelihood: must be one of {LIKELIHOODS}, got {config.likelihood!r}"
        )
    for name in ("state_embed_dim", "base_channels", "hidden", "batch_size", "steps"):
        v = getattr(config, name)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InputError(f"config.{name}: must be an integer >= 1, got {v!r}")
    if config.action_embed_dim is not None and int(config.action_embed_dim) < 1:
        raise InputError(
            f"config.action_embed_dim: must be >= 1 or None, got {config.action_embed_dim}"
        )
    for name in ("kl_state", "kl_action"):
        if not getattr(config, name) >= 0:
            raise InputError(f"config.{name}: must be >= 0, got {getattr(config, name)}")
    if not config.pixel_variance > 0:
        raise InputError(f"config.pixel_variance: must be > 0, got {config.pixel_variance}")
    if not config.learning_rate > 0:
        raise InputError(f"config.learning_rate: must be > 0, got {config.learning_rate}")
    if int(config.kl_cycles) != config.kl_cycles or config.kl_cycles < 0:
        raise InputError(f"config.kl_cycles: must be an integer >= 0, got {config.kl_cycles}")
    if not 0 < config.kl_ramp <= 1:
        raise InputError(f"config.kl_ramp: must be in (0, 1], got {config.kl_ramp}")


def check_size(size: int) -> int:
    """Frame side accepted by the conv nets: a power of two >= 8."""
    if isinstance(size, bool) or int(size) != size or size < 8 or int(size) & (int(size) - 1):
        raise InputError(f"size: the conv nets need a power of two >= 8, got {size!r}")
    return int(size)


# ---------------------------------------------------------------- losses (pure functions)


def kl_std_normal(mu: jax.Array, log_var: jax.Array) -> jax.Array:
    """KL(N(mu, diag exp(log_var)) || N(0, I)) summed over the last axis (eq. 5.2-5.3)."""
    return 0.5 * jnp.sum(mu**2 + jnp.exp(log_var) - 1.0 - log_var, axis=-1)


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


# ---------------------------------------------------------------- networks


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
    return int(round(math.log2(size))) - 2


def init_conv_encoder(
    key: jax.Array, size: int, c_in: int, embed_dim: int, base: int, hidden: int
) -> Params:
    """DCGAN encoder ``(B, size, size, c_in) -> (mu, log_var)`` of size ``embed_dim``."""
    n = _levels(size)
    keys = jax.random.split(key, n + 1)
    convs, c = [], c_in
    for i in range(n):
        convs.append(_conv_init(keys[i], c, base * 2**i))
        c = base * 2**i
    return {"convs": convs, "head": mlp_init(keys[n], (16 * c, hidden, 2 * embed_dim))}


def conv_encoder_apply(params: Params, x: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Apply :func:`init_conv_encoder`'s net to ``(B, H, W, C)`` floats in [0, 1]."""
    h = x
    for p in params["convs"]:
        h = jax.nn.leaky_relu(_conv(h, p), 0.2)
    out = mlp_apply(params["head"], h.reshape(h.shape[0], -1), "relu")
    mu, log_var = jnp.split(out, 2, axis=-1)
    return mu, jnp.clip(log_var, -20.0, 10.0)


def init_conv_decoder(
    key: jax.Array, size: int, d_in: int, c_out: int, base: int, hidden: int
) -> Params:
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


def conv_decoder_apply(params: Params, z: jax.Array) -> jax.Array:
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
    kl_s = kl_std_normal(mu_s, lv_s)
    kl_a = jnp.zeros_like(kl_s)
    if config.method == "vae":
        inp = z_s
    elif config.method == "sa-dyne":
        flat = actions.reshape(actions.shape[0], -1)
        mu_a, lv_a = jnp.split(mlp_apply(params["action_encoder"], flat, "selu"), 2, axis=-1)
        lv_a = jnp.clip(lv_a, -20.0, 10.0)
        kl_a = kl_std_normal(mu_a, lv_a)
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


# ---------------------------------------------------------------- trained model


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
        """Size of the state representation :func:`encode` gives."""
        d = self.config.state_embed_dim
        return d * self.stack if self.config.method == "vae" else d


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


# ---------------------------------------------------------------- training


def train_pixel_model(
    data: PixelWindowDataset,
    key: jax.Array,
    config: PixelDynEConfig = PixelDynEConfig(),
    *,
    progress: ProgressFn | None = None,
    log_every: int = 100,
) -> tuple[PixelModel, np.ndarray]:
    """Train S-DynE, SA-DynE, an ablation or the per-frame VAE on random-policy windows.

    Minibatches are drawn uniformly with replacement: windows for the DynE methods, single
    frames (every stored frame) for the VAE. Each update is one jitted call (step ``t``
    uses the key ``fold_in(k_train, t)``); a rolled ``lax.scan`` would save the dispatch
    but XLA's CPU backend runs these convolutions ~5x slower inside a loop. Every
    ``log_every`` steps ``progress(step, means)`` gets those steps' mean ``loss``, ``nll``,
    ``kl_state``, ``kl_action`` and ``kl_weight``.

    Args:
      data: from :func:`~frugalrl.dyne.pixels.collect_pixel_windows` (or built by hand).
      key: PRNG key (initialisation, minibatches, reparameterisation noise).
      config: hyperparameters.
      progress: optional callback.
      log_every: steps per chunk (>= 1).

    Returns:
      ``(model, losses)`` with ``losses`` the per-step training loss ``(steps,)``.
    """
    if not isinstance(data, PixelWindowDataset):
        raise InputError(f"data: expected a PixelWindowDataset, got {type(data).__name__}")
    check_config(config)
    if isinstance(log_every, bool) or int(log_every) != log_every or log_every < 1:
        raise InputError(f"log_every: must be an integer >= 1, got {log_every!r}")
    size = check_size(data.size)
    k_init, k_train = jax.random.split(key)
    params = init_pixel_params(
        k_init,
        config,
        size=size,
        stack=data.stack,
        action_dim=data.action_dim,
        k=data.k,
        predict_frames=data.predict_frames,
    )
    frames = jnp.asarray(data.frames)
    obs_index, target_index = jnp.asarray(data.obs_index), jnp.asarray(data.target_index)
    low, high = data.action_low, data.action_high
    actions = jnp.asarray(2.0 * (data.actions - low) / (high - low) - 1.0, jnp.float32)
    n_windows, n_frames = len(data), data.frames.shape[0]
    opt = optax.adam(config.learning_rate)
    total = config.steps

    def gather(index: jax.Array) -> jax.Array:
        x = frames[index]  # (B, F, H, W, 3)
        x = jnp.moveaxis(x, 1, 3)
        return x.reshape(*x.shape[:3], -1).astype(jnp.float32) / 255.0

    def step(carry: Any, inp: tuple[jax.Array, jax.Array]) -> tuple[Any, dict[str, jax.Array]]:
        params, opt_state = carry
        t, key = inp
        k_idx, k_noise = jax.random.split(key)
        if config.method == "vae":
            idx = jax.random.randint(k_idx, (config.batch_size,), 0, n_frames)
            img = frames[idx].astype(jnp.float32) / 255.0
            batch = (img, actions[: config.batch_size], img)
        else:
            idx = jax.random.randint(k_idx, (config.batch_size,), 0, n_windows)
            batch = (gather(obs_index[idx]), actions[idx], gather(target_index[idx]))
        w = cyclic_kl_weight(t, total, config.kl_cycles, config.kl_ramp)
        (loss, parts), grads = jax.value_and_grad(pixel_loss, has_aux=True)(
            params, batch, k_noise, config, w
        )
        updates, opt_state = opt.update(grads, opt_state, params)
        return (optax.apply_updates(params, updates), opt_state), {
            "loss": loss,
            "kl_weight": w,
            **parts,
        }

    @jax.jit
    def update(carry: Any, t: jax.Array) -> tuple[Any, dict[str, jax.Array]]:
        return step(carry, (t, jax.random.fold_in(k_train, t)))

    carry = (params, opt.init(params))
    losses = []
    done = 0
    while done < total:
        n = min(int(log_every), total - done)
        infos = []
        for t in range(done, done + n):
            carry, info = update(carry, jnp.asarray(t, jnp.int32))
            infos.append(info)
        done += n
        chunk = {name: np.asarray([i[name] for i in infos]) for name in infos[0]}
        losses.append(chunk["loss"])
        if progress is not None:
            progress(done, {name: float(np.mean(v)) for name, v in chunk.items()})
    model = PixelModel(
        config=config,
        params=jax.tree_util.tree_map(np.asarray, carry[0]),
        size=size,
        stack=data.stack,
        k=data.k,
        predict_frames=data.predict_frames,
        action_low=np.asarray(low, np.float32),
        action_high=np.asarray(high, np.float32),
    )
    return model, np.concatenate(losses)


# ---------------------------------------------------------------- storage

FORMAT = "frugalrl-pixel-model"
VERSION = 1


def save_pixel_model(path: str | os.PathLike[str], model: PixelModel) -> Path:
    """Write ``model`` to the folder ``path``: ``model.npz`` (weights) + ``model.json``."""
    if not isinstance(model, PixelModel):
        raise InputError(f"model: expected a PixelModel, got {type(model).__name__}")
    folder = Path(path)
    leaves = jax.tree_util.tree_leaves(model.params)
    buf = io.BytesIO()
    np.savez(buf, **{f"p{i}": np.asarray(v) for i, v in enumerate(leaves)})  # type: ignore[arg-type]
    atomic_write_bytes(folder / "model.npz", buf.getvalue())
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "config": asdict(model.config),
        "size": model.size,
        "stack": model.stack,
        "k": model.k,
        "predict_frames": model.predict_frames,
        "action_low": model.action_low.tolist(),
        "action_high": model.action_high.tolist(),
    }
    atomic_write_json(folder / "model.json", meta)
    return folder


def load_pixel_model(path: str | os.PathLike[str]) -> PixelModel:
    """Read a model written by :func:`save_pixel_model`."""
    folder = Path(path)
    try:
        meta = read_json(folder / "model.json")
        arrays = np.load(folder / "model.npz")
    except (OSError, ValueError, json.JSONDecodeError) as err:
        raise InputError(f"path: cannot read a pixel model from {folder}: {err}") from err
    if not isinstance(meta, dict) or meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise InputError(f"path: {folder} does not hold a {FORMAT} v{VERSION}")
    config = PixelDynEConfig(**meta["config"])
    low = np.asarray(meta["action_low"], np.float32)
    template = init_pixel_params(
        jax.random.key(0),
        config,
        size=meta["size"],
        stack=meta["stack"],
        action_dim=int(low.shape[0]),
        k=meta["k"],
        predict_frames=meta["predict_frames"],
    )
    leaves, treedef = jax.tree_util.tree_flatten(template)
    try:
        loaded = [np.asarray(arrays[f"p{i}"]) for i in range(len(leaves))]
    except KeyError as err:
        raise InputError(f"path: {folder}/model.npz is missing weights ({err})") from err
    for got, want in zip(loaded, leaves, strict=True):
        if got.shape != want.shape:
            raise InputError(
                f"path: {folder}/model.npz has a weight of shape {got.shape}, expected {want.shape}"
            )
    return PixelModel(
        config=config,
        params=jax.tree_util.tree_unflatten(treedef, loaded),
        size=int(meta["size"]),
        stack=int(meta["stack"]),
        k=int(meta["k"]),
        predict_frames=int(meta["predict_frames"]),
        action_low=low,
        action_high=np.asarray(meta["action_high"], np.float32),
    )
