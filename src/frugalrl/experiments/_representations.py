"""The VAE / CNN representations of Table 4.1 / Fig 4.3 live in
:mod:`frugalrl.represent.encoders`; these names stay importable from here."""

from frugalrl.represent.encoders import (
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

__all__ = [
    "TrainConfig",
    "VAEArchitecture",
    "cnn_features",
    "cnn_init",
    "cnn_logits",
    "cnn_loss",
    "train_cnn",
    "train_vae",
    "vae_features",
    "vae_init",
    "vae_loss",
]
