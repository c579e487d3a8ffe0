"""TD3 from pixels with a learned state representation, or none (thesis §5.6.2, Fig 5.6).

Six representations (:data:`REPRESENTATIONS`) of frame stacks, each trained on the same
uniform-random windows with no reward, then frozen:

* ``pixel-td3``: none; TD3 with a conv encoder in the actor and each critic
  (:func:`~frugalrl.dyne.pixel_td3.pixel_learner`);
* ``vae``: a per-frame VAE, the frames' means concatenated;
* ``s-deterministic`` / ``s-dyne``: the state encoder of a pixel DynE model, without /
  with noise and KL on ``z_s``;
* ``sa-deterministic`` / ``sa-dyne``: the same with the actions embedded too; TD3 then
  also acts in the model's own DynE action space (DynE-TD3, decoder of eq. 5.4 fitted by
  :func:`~frugalrl.dyne.pixel_actions.pixel_action_embedding`).

:func:`td3_from_pixels` trains one of them and the policy and returns the learning curve
(:func:`~frugalrl.dyne.curves.curve_metrics`) with the representation's training losses.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import jax
import numpy as np

from frugalrl.agents.td3.config import TD3Config
from frugalrl.core.errors import InputError
from frugalrl.dyne.curves import curve_metrics
from frugalrl.dyne.decoder import DecoderConfig
from frugalrl.dyne.pixel_actions import pixel_action_embedding
from frugalrl.dyne.pixel_config import PixelDynEConfig
from frugalrl.dyne.pixel_td3 import PixelEncoderConfig, flat_learner, pixel_learner, train_td3_env
from frugalrl.dyne.pixel_train import train_pixel_model
from frugalrl.dyne.pixel_wrapper import PixelEmbeddingWrapper
from frugalrl.dyne.pixels import PixelWindowDataset
from frugalrl.dyne.source_embedding import AUTHORS_BATCH, AUTHORS_NORM_WEIGHT
from frugalrl.dyne.td3_learner import train_dyne_td3

REPRESENTATIONS = (
    "pixel-td3",
    "vae",
    "s-deterministic",
    "s-dyne",
    "sa-deterministic",
    "sa-dyne",
)
"""Every representation of Fig 5.6 that is built, in plot order."""

MODEL_OF: dict[str, tuple[str, bool]] = {
    "vae": ("vae", False),
    "s-deterministic": ("s-dyne", True),
    "s-dyne": ("s-dyne", False),
    "sa-deterministic": ("sa-dyne", True),
    "sa-dyne": ("sa-dyne", False),
}
"""Representation -> ``(PixelDynEConfig.method, deterministic)`` of its pixel model."""


@dataclass(frozen=True)
class PixelModelSettings:
    """Sizes and training of every pixel model (App. 5.B "Training on pixels")."""

    state_embed_dim: int = 8
    """z_s (App. 5.B: 100); per frame for the VAE."""
    base_channels: int = 4
    """Channels of the first conv layer (DCGAN: 32, doubled per halving)."""
    hidden: int = 32
    """Dense widths (App. 5.B: 400)."""
    learning_rate: float = 1e-3
    """Adam step size (authors' code: 3e-4)."""
    batch_size: int = 32
    """Windows per update (authors: 128)."""
    steps: int = 150
    """Adam updates (authors: 50 epochs of 10K windows at batch 128, ~3900)."""
    decoder_steps: int = 300
    """Adam updates of the SA decoder (eq. 5.4; authors: 10 x 1000)."""


def pixel_model_config(settings: PixelModelSettings, method: str) -> PixelDynEConfig:
    """The :class:`~frugalrl.dyne.PixelDynEConfig` of representation ``method``.

    Raises:
      InputError: ``method`` has no pixel model (``pixel-td3`` or unknown).
    """
    if method not in MODEL_OF:
        raise InputError(f"method: {method!r} has no pixel model; those that do: {tuple(MODEL_OF)}")
    kind, deterministic = MODEL_OF[method]
    return PixelDynEConfig(
        method=kind,
        deterministic=deterministic,
        state_embed_dim=int(settings.state_embed_dim),
        base_channels=int(settings.base_channels),
        hidden=int(settings.hidden),
        learning_rate=float(settings.learning_rate),
        batch_size=int(settings.batch_size),
        steps=int(settings.steps),
    )


def _tail_mean(losses: Any) -> float:
    """The mean of the last tenth of a loss curve (at least its last value)."""
    return float(losses[-max(len(losses) // 10, 1) :].mean())


def td3_from_pixels(
    method: str,
    make_env: Callable[[], Any],
    windows: Callable[[], PixelWindowDataset],
    seed: int,
    *,
    td3: TD3Config,
    model: PixelModelSettings,
    pixel_encoder: PixelEncoderConfig,
    pixel_replay: int,
    steps: int,
    eval_every: int,
    eval_episodes: int,
) -> dict[str, Any]:
    """Train representation ``method`` (if any) on ``windows()``, then TD3 on top of it.

    Args:
      method: one of :data:`REPRESENTATIONS`.
      make_env: builds a frame-stack env (:class:`~frugalrl.dyne.PixelStack`); called
        twice, for training and evaluation (both closed on return).
      windows: the uniform-random data set the representation trains on (not called for
        ``pixel-td3``).
      seed: seeds the representation (``jax.random.key(seed)``, split for the model and
        the SA decoder) and TD3.
      td3: TD3 hyperparameters of every method.
      model: pixel model sizes and training.
      pixel_encoder: pixel TD3's conv encoder (one per network).
      pixel_replay: pixel TD3's replay capacity (frames are large).
      steps: environment steps of policy training.
      eval_every: steps between deterministic evaluations.
      eval_episodes: episodes per evaluation.

    Returns:
      :func:`~frugalrl.dyne.curves.curve_metrics` of the evaluations, after
      ``model_loss_first`` / ``model_loss_final`` (the mean of the last tenth) for a
      pixel model and ``decoder_loss_final`` for the SA decoder.

    Raises:
      InputError: unknown ``method``.
    """
    if method not in REPRESENTATIONS:
        raise InputError(f"method: must be one of {REPRESENTATIONS}, got {method!r}")
    env, eval_env = make_env(), make_env()
    protocol = {"eval_env": eval_env, "eval_every": eval_every, "eval_episodes": eval_episodes}
    try:
        action_dim = int(np.prod(env.action_space.shape))
        if method == "pixel-td3":
            td3 = dataclasses.replace(td3, buffer_size=min(td3.buffer_size, pixel_replay))
            shape = tuple(int(s) for s in env.observation_space.shape)
            learner = pixel_learner(shape, action_dim, td3, pixel_encoder)  # type: ignore[arg-type]
            _, hist = train_td3_env(env, learner, td3, steps=steps, seed=seed, **protocol)
            return curve_metrics(hist.eval_steps, hist.eval_returns)
        data = windows()
        k_model, k_dec = jax.random.split(jax.random.key(seed))
        pixel_model, losses = train_pixel_model(data, k_model, pixel_model_config(model, method))
        out: dict[str, Any] = {
            "model_loss_first": float(losses[0]),
            "model_loss_final": _tail_mean(losses),
        }
        env = PixelEmbeddingWrapper(env, pixel_model)
        eval_env = protocol["eval_env"] = PixelEmbeddingWrapper(eval_env, pixel_model)
        if method.startswith("sa-"):
            dec = DecoderConfig(
                hidden=(int(model.hidden), int(model.hidden)),
                steps=int(model.decoder_steps),
                learning_rate=float(model.learning_rate),
                norm_weight=AUTHORS_NORM_WEIGHT * AUTHORS_BATCH * action_dim,
                batch_size=AUTHORS_BATCH,
            )
            emb, dec_losses = pixel_action_embedding(pixel_model, data, k_dec, dec)
            out["decoder_loss_final"] = _tail_mean(dec_losses)
            _, dhist = train_dyne_td3(env, emb, seed, td3, steps, **protocol)
            return {**out, **curve_metrics(dhist.eval_steps, dhist.eval_returns)}
        flat = flat_learner(pixel_model.embed_dim, action_dim, td3)
        _, hist = train_td3_env(env, flat, td3, steps=steps, seed=seed, **protocol)
        return {**out, **curve_metrics(hist.eval_steps, hist.eval_returns)}
    finally:
        env.close()
        eval_env.close()
