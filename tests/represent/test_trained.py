"""Learned representations: features of every image, training facts, the loss summary."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.represent.encoders import (
    TrainConfig,
    cnn_features,
    train_cnn,
    train_vae,
    vae_features,
)
from frugalrl.represent.trained import (
    cnn_representation,
    training_loss_summary,
    vae_representation,
)

TINY = TrainConfig(steps=3, batch_size=4)


def _images(n, seed):
    return np.random.default_rng(seed).random((n, 784)).astype(np.float32)


def test_loss_summary_windows_by_hand():
    assert training_loss_summary(np.array([4.0, 2.0])) == {
        "rep_train_loss_first": 4.0,
        "rep_train_loss_last": 2.0,
    }
    losses = np.arange(1000, dtype=np.float64)  # window capped at 50
    out = training_loss_summary(losses)
    assert out["rep_train_loss_first"] == pytest.approx(24.5)
    assert out["rep_train_loss_last"] == pytest.approx(974.5)
    assert training_loss_summary(np.arange(30.0))["rep_train_loss_first"] == 1.0  # window 3
    with pytest.raises(InputError, match="losses"):
        training_loss_summary(np.array([]))


def test_vae_representation_trains_on_the_split_only_and_encodes_all():
    images, key = _images(10, 0), jax.random.key(3)
    feats, info = vae_representation(images, np.arange(6), key, TINY)
    params, losses = train_vae(images[:6], key, TINY)
    np.testing.assert_array_equal(feats, vae_features(params, images))
    assert feats.shape[0] == 10
    assert info == training_loss_summary(losses)


def test_cnn_representation_pretrains_elsewhere_and_encodes_the_images():
    images, pre, key = _images(5, 0), _images(8, 1), jax.random.key(4)
    labels = np.arange(8, dtype=np.int32) % 10
    feats, info = cnn_representation(images, pre, labels, key, TINY)
    params, losses = train_cnn(pre, labels, key, TINY)
    np.testing.assert_array_equal(feats, cnn_features(params, images))
    assert feats.shape == (5, 784)
    assert info == training_loss_summary(losses)
