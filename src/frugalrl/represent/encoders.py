"""Encoders to evaluate: the VAE and CNN representations of Table 4.1 / Fig 4.3
(thesis App. 4.A.1), in plain JAX + optax.

* **VAE**: encoder 784-400-400-400 (ReLU), Gaussian heads to an 8-d latent, decoder
  8-400-400-784 with Bernoulli pixel likelihood; representation = the encoder mean
  (:func:`train_vae`, :func:`vae_loss`, :func:`vae_features`).
* **CNN**: conv 32 3x3 - ReLU - maxpool 2 - conv 64 3x3 - ReLU - maxpool 2 - flatten
  (1600) - dense 784 ReLU (= the representation) - dense 10, trained by cross-entropy on a
  labelled dataset other than the one evaluated (App. 4.A.1 used CIFAR-10)
  (:func:`train_cnn`, :func:`cnn_loss`, :func:`cnn_features`).

Parameters are plain pytrees; each trainer is one jitted ``lax.scan`` over minibatch
updates, minibatches drawn with explicit JAX keys. The features they return are what
:func:`~frugalrl.represent.evaluate_representations` measures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from frugalrl.core.networks import mlp_apply, mlp_init

Params = Any


@dataclass(frozen=True)
class TrainConfig:
    """Minibatch Adam training of a representation network (App. 4.A.1: Adam, lr 1e-4)."""

    steps: int = 2000
    """Number of Adam updates."""
    batch_size: int = 128
    """Minibatch size (examples drawn uniformly with replacement each step)."""
    learning_rate: float = 1e-3
    """Adam learning rate. App. 4.A.1 uses 1e-4 for everything; 1e-3 reaches a usable
    representation in far fewer steps, which is what a CPU run can afford."""


@dataclass(frozen=True)
class VAEArchitecture:
    """VAE shape of App. 4.A.1."""

    latent: int = 8
    """Latent dimension (= representation dimension)."""
    encoder_hidden: tuple[int, ...] = (400, 400, 400)
    """Encoder hidden widths (ReLU)."""
    decoder_hidden: tuple[int, ...] = (400, 400)
    """Decoder hidden widths (ReLU)."""


def _train_loop(
    loss_fn: Callable[[Params, jax.Array, jax.Array, jax.Array], jax.Array],
    params: Params,
    x: jax.Array,
    y: jax.Array,
    key: jax.Array,
    config: TrainConfig,
) -> tuple[Params, np.ndarray]:
    """Run ``config.steps`` Adam updates on ``loss_fn(params, xb, yb, key)``; return losses."""
    opt = optax.adam(config.learning_rate)
    n = x.shape[0]
    batch = min(config.batch_size, n)

    def step(carry: tuple[Params, Any], k: jax.Array) -> tuple[tuple[Params, Any], jax.Array]:
        p, s = carry
        k_idx, k_loss = jax.random.split(k)
        idx = jax.random.randint(k_idx, (batch,), 0, n)
        loss, grads = jax.value_and_grad(loss_fn)(p, x[idx], y[idx], k_loss)
        updates, s = opt.update(grads, s, p)
        return (optax.apply_updates(p, updates), s), loss

    @jax.jit
    def run(p: Params, k: jax.Array) -> tuple[Params, jax.Array]:
        (p, _), losses = jax.lax.scan(step, (p, opt.init(p)), jax.random.split(k, config.steps))
        return p, losses

    params, losses = run(params, key)
    return params, np.asarray(losses)


# ----------------------------------------------------------------------------- VAE


def vae_init(key: jax.Array, input_dim: int, arch: VAEArchitecture = VAEArchitecture()) -> Params:
    """Initialise VAE parameters.

    Args:
      key: PRNG key.
      input_dim: number of pixels (784).
      arch: widths.

    Returns:
      ``{"encoder", "mean", "logvar", "decoder"}`` MLP parameter lists.
    """
    k_enc, k_mu, k_lv, k_dec = jax.random.split(key, 4)
    h = arch.encoder_hidden[-1]
    return {
        "encoder": mlp_init(k_enc, (input_dim, *arch.encoder_hidden)),
        "mean": mlp_init(k_mu, (h, arch.latent)),
        "logvar": mlp_init(k_lv, (h, arch.latent)),
        "decoder": mlp_init(k_dec, (arch.latent, *arch.decoder_hidden, input_dim)),
    }


def _vae_encode(params: Params, x: jax.Array) -> tuple[jax.Array, jax.Array]:
    # ReLU after every encoder layer, including the last (App. 4.A.1).
    h = jax.nn.relu(mlp_apply(params["encoder"], x))
    return mlp_apply(params["mean"], h), mlp_apply(params["logvar"], h)


def vae_loss(params: Params, x: jax.Array, _y: jax.Array, key: jax.Array) -> jax.Array:
    """Negative ELBO per example (nats), Bernoulli likelihood on pixels in ``[0, 1]``.

    ``-ELBO = -E_q[log p(x|z)] + KL(q(z|x) || N(0, I))`` (Kingma & Welling 2014), one
    reparameterised sample.
    """
    mu, logvar = _vae_encode(params, x)
    z = mu + jnp.exp(0.5 * logvar) * jax.random.normal(key, mu.shape)
    logits = mlp_apply(params["decoder"], z)
    rec = jnp.sum(optax.sigmoid_binary_cross_entropy(logits, x), axis=-1)
    kl = 0.5 * jnp.sum(jnp.exp(logvar) + mu**2 - 1.0 - logvar, axis=-1)
    return jnp.mean(rec + kl)


def train_vae(
    images: np.ndarray,
    key: jax.Array,
    config: TrainConfig = TrainConfig(),
    arch: VAEArchitecture = VAEArchitecture(),
) -> tuple[Params, np.ndarray]:
    """Train the VAE of App. 4.A.1 on flattened images.

    Args:
      images: ``(N, D)`` pixels in ``[0, 1]``.
      key: PRNG key (init, minibatches, reparameterisation noise).
      config: optimisation settings.
      arch: widths.

    Returns:
      ``(params, losses)``: trained parameters and the per-step minibatch -ELBO.
    """
    x = jnp.asarray(images, jnp.float32)
    k_init, k_train = jax.random.split(key)
    params = vae_init(k_init, x.shape[1], arch)
    return _train_loop(vae_loss, params, x, jnp.zeros(x.shape[0]), k_train, config)


def vae_features(params: Params, images: np.ndarray) -> np.ndarray:
    """The VAE representation: the encoder mean ``mu(x)``.

    Args:
      params: from :func:`train_vae`.
      images: ``(N, D)`` pixels.

    Returns:
      ``(N, latent)`` float32 numpy array.
    """
    mu, _ = jax.jit(_vae_encode)(params, jnp.asarray(images, jnp.float32))
    return np.asarray(mu)


# ----------------------------------------------------------------------------- CNN


def cnn_init(key: jax.Array, side: int = 28, num_classes: int = 10) -> Params:
    """Initialise the convolutional net of App. 4.A.1 (LeCun-normal weights, zero biases).

    Args:
      key: PRNG key.
      side: input image side (28 gives the 1600-d flatten of the thesis).
      num_classes: output classes.

    Returns:
      ``{"conv1", "conv2", "dense"}``; dense is an MLP ``flat -> 784 -> num_classes``.
    """
    k1, k2, k3 = jax.random.split(key, 3)
    flat_side = ((side - 2) // 2 - 2) // 2
    return {
        "conv1": {
            "w": jax.random.normal(k1, (3, 3, 1, 32)) / jnp.sqrt(9.0),
            "b": jnp.zeros((32,)),
        },
        "conv2": {
            "w": jax.random.normal(k2, (3, 3, 32, 64)) / jnp.sqrt(9.0 * 32),
            "b": jnp.zeros((64,)),
        },
        "dense": mlp_init(k3, (flat_side * flat_side * 64, 784, num_classes)),
    }


def _conv_relu_pool(layer: Params, h: jax.Array) -> jax.Array:
    # A 3x3 "valid" convolution as im2col + one matmul: on CPU its gradient is many
    # times faster than ``lax.conv_general_dilated``'s, and the result is identical.
    kh, kw, c_in, c_out = layer["w"].shape
    out_h, out_w = h.shape[1] - kh + 1, h.shape[2] - kw + 1
    patches = jnp.concatenate(
        [h[:, i : i + out_h, j : j + out_w, :] for i in range(kh) for j in range(kw)], axis=-1
    )
    h = jax.nn.relu(patches @ layer["w"].reshape(kh * kw * c_in, c_out) + layer["b"])
    # 2x2 max-pool, stride 2, floor (PyTorch's MaxPool2d(2)).
    n, hh, ww, c = h.shape
    h = h[:, : hh // 2 * 2, : ww // 2 * 2, :].reshape(n, hh // 2, 2, ww // 2, 2, c)
    return h.max(axis=(2, 4))


def _cnn_hidden(params: Params, x: jax.Array) -> jax.Array:
    side = int(round(x.shape[-1] ** 0.5))
    h = x.reshape(x.shape[0], side, side, 1)
    h = _conv_relu_pool(params["conv1"], h)
    h = _conv_relu_pool(params["conv2"], h)
    first = params["dense"][0]
    return jax.nn.relu(h.reshape(h.shape[0], -1) @ first["w"] + first["b"])


def cnn_logits(params: Params, x: jax.Array) -> jax.Array:
    """Class logits of the CNN for flattened square images ``(N, side*side)``."""
    last = params["dense"][-1]
    return _cnn_hidden(params, x) @ last["w"] + last["b"]


def cnn_loss(params: Params, x: jax.Array, y: jax.Array, _key: jax.Array) -> jax.Array:
    """Mean softmax cross-entropy (nats) of the CNN on a batch."""
    return jnp.mean(optax.softmax_cross_entropy_with_integer_labels(cnn_logits(params, x), y))


def train_cnn(
    images: np.ndarray,
    labels: np.ndarray,
    key: jax.Array,
    config: TrainConfig = TrainConfig(),
) -> tuple[Params, np.ndarray]:
    """Train the CNN of App. 4.A.1 to classify flattened square images.

    Args:
      images: ``(N, side*side)`` pixels.
      labels: ``(N,)`` integer classes in ``[0, 10)``.
      key: PRNG key (init and minibatches).
      config: optimisation settings.

    Returns:
      ``(params, losses)``: trained parameters and the per-step minibatch cross-entropy.
    """
    x = jnp.asarray(images, jnp.float32)
    side = int(round(x.shape[1] ** 0.5))
    if side * side != x.shape[1]:
        raise ValueError(f"images: rows must be flattened square images, got width {x.shape[1]}")
    k_init, k_train = jax.random.split(key)
    params = cnn_init(k_init, side=side)
    return _train_loop(cnn_loss, params, x, jnp.asarray(labels, jnp.int32), k_train, config)


def cnn_features(params: Params, images: np.ndarray, batch_size: int = 1000) -> np.ndarray:
    """The CNN representation: the 784-d last hidden layer (after ReLU).

    Args:
      params: from :func:`train_cnn`.
      images: ``(N, side*side)`` pixels.
      batch_size: images per forward pass (bounds memory).

    Returns:
      ``(N, 784)`` float32 numpy array.
    """
    fn = jax.jit(_cnn_hidden)
    x = np.asarray(images, np.float32)
    parts = [
        np.asarray(fn(params, jnp.asarray(x[i : i + batch_size])))
        for i in range(0, len(x), batch_size)
    ]
    return np.concatenate(parts, axis=0)
