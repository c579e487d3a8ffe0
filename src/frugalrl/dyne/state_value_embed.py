"""DynE state embeddings of collected states, for comparing representations (thesis Fig 5.4).

Fig 5.4 embeds the same ReacherVertical states several ways. These functions train the
DynE model of one representation on uniform-random-policy data of an environment and embed
given states with the posterior mean of its state encoder:

* :func:`dyne_state_embedding`: the low-d model (eq. 5.1-5.3 with a state encoder ``e_s``)
  on flat observations (:func:`~frugalrl.dyne.encode_states`);
* :func:`pixel_dyne_state_embedding`: the pixel S-DynE model (Fig 5.4a) on frame stacks
  (:func:`~frugalrl.dyne.encode_pixels`).

Each returns the embedding and the model's final training loss; the environment stays
open (the caller owns it).
"""

from __future__ import annotations

from typing import Any

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.dyne.collect import collect_random_windows
from frugalrl.dyne.model import DynEConfig, train_dyne
from frugalrl.dyne.pixel_config import PixelDynEConfig
from frugalrl.dyne.pixel_encode import encode
from frugalrl.dyne.pixel_train import train_pixel_model
from frugalrl.dyne.pixels import collect_pixel_windows
from frugalrl.dyne.state_wrapper import encode_states


def dyne_state_embedding(
    env: Any, obs: np.ndarray, config: DynEConfig, *, data_steps: int, k: int, seed: int
) -> tuple[np.ndarray, float]:
    """Train a low-d DynE model on ``env``'s random-policy windows; embed ``obs`` with it.

    Args:
      env: a Gymnasium environment with flat observations of the states' shape.
      obs: ``(N, D)`` the states to embed.
      config: the DynE model's config; it must have a state encoder (``state_embed_dim``).
      data_steps: uniform-random-policy steps the model is trained on.
      k: action-sequence length of the model.
      seed: seed of the data collection and of the model's PRNG key.

    Returns:
      ``(N, state_embed_dim)`` posterior means of ``e_s``, and the mean of the last 100
      training losses.

    Raises:
      InputError: ``config`` without a state encoder.
    """
    if config.state_embed_dim is None:
        raise InputError("config.state_embed_dim: must be set to embed states, got None")
    data = collect_random_windows(env, num_steps=data_steps, k=k, seed=seed)
    model, losses = train_dyne(data, jax.random.key(seed), config)
    return encode_states(model, obs), float(losses[-100:].mean())


def pixel_dyne_state_embedding(
    env: Any,
    frames: np.ndarray,
    config: PixelDynEConfig,
    *,
    data_steps: int,
    k: int,
    seed: int,
    batch: int = 256,
) -> tuple[np.ndarray, float]:
    """Train a pixel DynE model on ``env``'s random-policy frame windows; embed ``frames``.

    Args:
      env: a :class:`~frugalrl.dyne.PixelStack` environment (frame stacks as observations).
      frames: ``(N, H, W, 3 * frames)`` uint8 frame stacks of the states to embed.
      config: the pixel model's config (``method="s-dyne"`` for Fig 5.4a's embedding).
      data_steps: uniform-random-policy rendered steps the model is trained on.
      k: action-sequence length of the model.
      seed: seed of the data collection and of the model's PRNG key.
      batch: frame stacks encoded at a time (bounds memory only).

    Returns:
      ``(N, state_dim)`` state embeddings, and the mean of the last tenth of the losses.

    Raises:
      InputError: ``batch`` below 1.
    """
    if batch < 1:
        raise InputError(f"batch: must be >= 1, got {batch}")
    data = collect_pixel_windows(env, num_steps=data_steps, k=k, seed=seed)
    model, losses = train_pixel_model(data, jax.random.key(seed), config)
    z = np.concatenate([encode(model, frames[i : i + batch]) for i in range(0, len(frames), batch)])
    return z, float(losses[-max(len(losses) // 10, 1) :].mean())
