"""Learned representations of images: train a VAE or a CNN, return features and training facts.

The two learned columns of Table 4.1: the VAE is trained on the evaluation task's own
training images (never their labels, never the validation images); the CNN is trained to
classify a *different* labelled dataset and then read out on the evaluation images.
"""

from __future__ import annotations

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.represent.encoders import (
    TrainConfig,
    cnn_features,
    train_cnn,
    train_vae,
    vae_features,
)


def training_loss_summary(losses: np.ndarray) -> dict[str, float]:
    """Mean training loss over the first and over the last window of updates.

    The window is a tenth of the updates, at least 1 and at most 50, so that one noisy
    minibatch does not decide whether training made progress.

    Args:
      losses: ``(steps,)`` training loss per update.

    Returns:
      ``{"rep_train_loss_first": ..., "rep_train_loss_last": ...}``.
    """
    losses = np.asarray(losses)
    if losses.ndim != 1 or len(losses) == 0:
        raise InputError(f"losses: must be a non-empty 1-D array, got shape {losses.shape}")
    window = max(1, min(50, len(losses) // 10))
    return {
        "rep_train_loss_first": float(np.mean(losses[:window])),
        "rep_train_loss_last": float(np.mean(losses[-window:])),
    }


def vae_representation(
    images: np.ndarray, train_idx: np.ndarray, key: jax.Array, config: TrainConfig
) -> tuple[np.ndarray, dict[str, float]]:
    """Encoder means of all ``images`` under a VAE trained on ``images[train_idx]`` only.

    Args:
      images: ``(N, 784)`` pixels in ``[0, 1]``.
      train_idx: rows the VAE may train on (the training split).
      key: PRNG key of the VAE's initialisation and minibatches.
      config: VAE training settings.

    Returns:
      ``(features, info)``: ``(N, latent)`` features and :func:`training_loss_summary`.
    """
    params, losses = train_vae(images[train_idx], key, config)
    return vae_features(params, images), training_loss_summary(losses)


def cnn_representation(
    images: np.ndarray,
    pretraining_images: np.ndarray,
    pretraining_labels: np.ndarray,
    key: jax.Array,
    config: TrainConfig,
) -> tuple[np.ndarray, dict[str, float]]:
    """Last hidden layer on ``images`` of a CNN trained to classify another dataset.

    Args:
      images: ``(N, 784)`` pixels in ``[0, 1]`` to represent.
      pretraining_images: ``(M, 784)`` pixels of the pretraining task.
      pretraining_labels: ``(M,)`` class labels of the pretraining task.
      key: PRNG key of the CNN's initialisation and minibatches.
      config: CNN training settings.

    Returns:
      ``(features, info)``: ``(N, 784)`` features and :func:`training_loss_summary`.
    """
    params, losses = train_cnn(pretraining_images, pretraining_labels, key, config)
    return cnn_features(params, images), training_loss_summary(losses)
