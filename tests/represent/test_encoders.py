"""The VAE / CNN encoders of App. 4.A.1: losses and layers against hand-computed or
brute-force references, the trainer's first Adam step, and the features' shapes."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.represent import (
    TrainConfig,
    VAEArchitecture,
    cnn_features,
    cnn_init,
    cnn_logits,
    cnn_loss,
    train_cnn,
    train_vae,
    vae_features,
    vae_init,
    vae_loss,
)
from frugalrl.represent.encoders import _conv_relu_pool, _train_loop


def _zeros(params):
    return jax.tree.map(jnp.zeros_like, params)


def test_vae_loss_by_hand():
    # zero weights: the encoder gives mu = 1, log var = 0 for any x, the decoder logit 0 for
    # any z, so the noise cannot matter; -ELBO = 2 * BCE(0) + KL(N(1, 1) || N(0, 1))
    arch = VAEArchitecture(latent=1, encoder_hidden=(3,), decoder_hidden=(3,))
    params = _zeros(vae_init(jax.random.key(0), 2, arch))
    params["mean"][0]["b"] = jnp.ones(1)
    x = jnp.array([[1.0, 0.0], [0.0, 1.0]])
    got = vae_loss(params, x, jnp.zeros(2), jax.random.key(1))
    assert float(got) == pytest.approx(2 * math.log(2) + 0.5, rel=1e-6)
    # mu, log var are the representation's mean and what the KL reads
    np.testing.assert_allclose(vae_features(params, np.asarray(x)), [[1.0], [1.0]])


def test_cnn_loss_by_hand():
    # zero weights and a last-layer bias log 3 on class 0: p(0) = 3 / 12, p(other) = 1 / 12
    params = _zeros(cnn_init(jax.random.key(0), side=10))
    params["dense"][-1]["b"] = params["dense"][-1]["b"].at[0].set(math.log(3.0))
    x = jnp.ones((2, 100))
    assert cnn_logits(params, x).shape == (2, 10)
    got = cnn_loss(params, x, jnp.array([0, 1]), jax.random.key(0))
    assert float(got) == pytest.approx((math.log(4) + math.log(12)) / 2, rel=1e-6)


def test_conv_relu_pool_matches_loops():
    rng = np.random.default_rng(0)
    w, b = rng.normal(size=(3, 3, 2, 3)), rng.normal(size=3)
    h = rng.normal(size=(1, 7, 7, 2))
    conv = np.zeros((1, 5, 5, 3))
    for i in range(5):
        for j in range(5):
            conv[0, i, j] = np.einsum("hwc,hwco->o", h[0, i : i + 3, j : j + 3], w) + b
    conv = np.maximum(conv, 0.0)
    # 2x2 max pool, stride 2, the odd last row and column dropped
    want = conv[:, :4, :4].reshape(1, 2, 2, 2, 2, 3).max(axis=(2, 4))
    layer = {"w": jnp.asarray(w, jnp.float32), "b": jnp.asarray(b, jnp.float32)}
    got = _conv_relu_pool(layer, jnp.asarray(h, jnp.float32))
    np.testing.assert_allclose(np.asarray(got), want, rtol=1e-5, atol=1e-5)


def test_first_adam_step_moves_each_parameter_by_the_learning_rate():
    # Adam's first step is lr * g / |g| (bias-corrected moments): a loss of slope 2 in p
    def loss(p, xb, _yb, _key):
        return jnp.sum(p * xb.mean())

    p0 = jnp.array([0.5, -1.0])
    x = jnp.full((4, 1), 2.0)
    p1, losses = _train_loop(loss, p0, x, jnp.zeros(4), jax.random.key(0),
                             TrainConfig(steps=1, batch_size=2, learning_rate=0.1))  # fmt: skip
    np.testing.assert_allclose(np.asarray(p1), [0.4, -1.1], atol=1e-6)  # float32
    assert losses.shape == (1,) and losses[0] == pytest.approx(2.0 * (0.5 - 1.0))


def test_trainers_are_seeded_and_features_have_the_appendix_widths():
    x = np.random.default_rng(0).random((24, 100)).astype(np.float32)
    y = np.arange(24) % 10
    cfg = TrainConfig(steps=3, batch_size=8)
    arch = VAEArchitecture(latent=4, encoder_hidden=(8,), decoder_hidden=(8,))
    p, losses = train_vae(x, jax.random.key(0), cfg, arch)
    p2, losses2 = train_vae(x, jax.random.key(0), cfg, arch)
    np.testing.assert_array_equal(losses, losses2)
    assert vae_features(p, x[:5]).shape == (5, 4)
    p, losses = train_cnn(x, y, jax.random.key(0), cfg)
    assert losses.shape == (3,) and np.all(np.isfinite(losses))
    assert cnn_features(p, x[:5], batch_size=2).shape == (5, 784)
    with pytest.raises(ValueError, match="images"):
        train_cnn(x[:, :99], y, jax.random.key(0), cfg)
