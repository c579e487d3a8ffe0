"""The DynE action space of an SA-DynE pixel model (thesis §5.6.2 "SA-DynE", eq. 5.4).

SA-DynE "combines the DynE state and action representations": the policy sees the state
embedding ``e_s`` of the frame stack (:class:`~frugalrl.dyne.PixelEmbeddingWrapper`) and
acts in the embedded action space of the SAME model's action encoder ``e_a``. The pixel
model's ``e_a`` is the MLP ``k|A| -> hidden -> hidden -> 2 z_a`` (SELU, inputs in
[-1, 1]) of :mod:`frugalrl.dyne.pixel_model`, the same form as the low-dimensional DynE
model's, so the decoder of eq. 5.4 is fitted to it by
:func:`~frugalrl.dyne.train_decoder` unchanged: :func:`pixel_action_embedding` hands it
the frozen encoder and the random-policy action sequences of the pixel data set. The
result is an :class:`~frugalrl.dyne.ActionEmbedding` for
:func:`~frugalrl.dyne.train_dyne_td3`.
"""

from __future__ import annotations

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.dyne.collect import WindowDataset
from frugalrl.dyne.decoder import ActionEmbedding, DecoderConfig, train_decoder
from frugalrl.dyne.model import DynEConfig, DynEModel
from frugalrl.dyne.pixel_model import PixelModel
from frugalrl.dyne.pixels import PixelWindowDataset

ACTION_ENCODER_ACTIVATION = "selu"
"""Hidden activation of the pixel models' action encoder (:func:`pixel_loss`)."""


def action_model(model: PixelModel) -> DynEModel:
    """The action half of an SA-DynE pixel model as a :class:`~frugalrl.dyne.DynEModel`.

    Only ``e_a`` is carried (what :func:`~frugalrl.dyne.train_decoder` reads); the state
    statistics are placeholders of size 1 and there is no predictor.

    Raises:
      InputError: ``model`` is not an SA-DynE (or SA-Deterministic) pixel model.
    """
    if not isinstance(model, PixelModel):
        raise InputError(f"model: expected a PixelModel, got {type(model).__name__}")
    if model.config.method != "sa-dyne" or "action_encoder" not in model.params:
        raise InputError(
            f"model: only an SA-DynE pixel model has an action encoder, got method "
            f"{model.config.method!r}"
        )
    one, zero = np.ones(1, np.float32), np.zeros(1, np.float32)
    return DynEModel(
        config=DynEConfig(activation=ACTION_ENCODER_ACTIVATION),
        params={"action_encoder": model.params["action_encoder"]},
        k=model.k,
        action_low=np.asarray(model.action_low, np.float32),
        action_high=np.asarray(model.action_high, np.float32),
        state_mean=zero,
        state_std=one,
        delta_mean=zero,
        delta_std=one,
    )


def pixel_action_embedding(
    model: PixelModel,
    data: PixelWindowDataset,
    key: jax.Array,
    config: DecoderConfig | None = None,
) -> tuple[ActionEmbedding, np.ndarray]:
    """Fit the eq. 5.4 decoder to an SA-DynE pixel model's frozen action encoder.

    Args:
      model: a trained SA-DynE or SA-Deterministic :class:`PixelModel`.
      data: the windows it was trained on (their action sequences define the z marginal).
      key: PRNG key of the decoder training.
      config: decoder hyperparameters (``activation`` must be ``"selu"``); ``None``:
        :class:`~frugalrl.dyne.DecoderConfig`'s defaults.

    Returns:
      ``(embedding, losses)`` as :func:`~frugalrl.dyne.train_decoder`.
    """
    if not isinstance(data, PixelWindowDataset):
        raise InputError(f"data: expected a PixelWindowDataset, got {type(data).__name__}")
    dyne = action_model(model)
    config = DecoderConfig() if config is None else config
    if data.k != model.k or data.action_dim != dyne.action_dim:
        raise InputError(
            f"data: windows of k={data.k}, |A|={data.action_dim} for a model of "
            f"k={model.k}, |A|={dyne.action_dim}"
        )
    n = len(data)
    placeholder = np.zeros((n, 1), np.float32)
    windows = WindowDataset(
        states=placeholder,
        actions=np.asarray(data.actions, np.float32),
        next_states=placeholder,
        action_low=dyne.action_low,
        action_high=dyne.action_high,
    )
    return train_decoder(dyne, windows, key, config)
