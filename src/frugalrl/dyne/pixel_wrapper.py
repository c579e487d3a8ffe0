"""A Gymnasium wrapper replacing stacked pixel frames by a pixel model's state embedding
(thesis §5.6.2, App. 5.B "Training on pixels").

"When doing RL we take the state encoder e_s from this model and use it to preprocess all
states from the environment" (App. 5.B). :class:`PixelEmbeddingWrapper` does that for any
agent: around a :class:`~frugalrl.dyne.pixels.PixelStack` env, each uint8 frame stack
``(size, size, 3F)`` becomes the posterior mean of ``e_s`` (:func:`~frugalrl.dyne.
pixel_model.encode`), a float32 vector of the model's ``embed_dim`` (for the per-frame VAE
baseline, the F per-frame means concatenated). Actions, rewards, episode ends and
``info`` (including ``info["state"]``, the low-dimensional state) are unchanged.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError
from frugalrl.dyne.pixel_model import PixelModel, encode
from frugalrl.dyne.pixels import PixelStack


def find_pixel_stack(env: Any) -> PixelStack | None:
    """The outermost :class:`PixelStack` in ``env``'s wrapper chain, or ``None``."""
    current = env
    while isinstance(current, gymnasium.Wrapper):
        if isinstance(current, PixelStack):
            return current
        current = current.env
    return None


class PixelEmbeddingWrapper(gymnasium.ObservationWrapper):  # type: ignore[type-arg]
    """Observations become the pixel model's state embedding (float32, ``(embed_dim,)``).

    Args:
      env: a :class:`~frugalrl.dyne.pixels.PixelStack` (or a wrapper around one that keeps
        its observation space) whose frames have the size and stack depth the model was
        trained on.
      model: a trained :class:`~frugalrl.dyne.pixel_model.PixelModel` (S-DynE, SA-DynE, a
        deterministic ablation or the per-frame VAE).

    Raises:
      InputError: ``model`` is not a PixelModel or was trained for another frame size or
        stack depth (names ``model``); ``env`` has no PixelStack (names ``env``).
    """

    def __init__(self, env: gymnasium.Env, model: PixelModel) -> None:  # type: ignore[type-arg]
        if not isinstance(model, PixelModel):
            raise InputError(f"model: expected a PixelModel, got {type(model).__name__}")
        if not isinstance(env, gymnasium.Env):
            raise InputError(f"env: expected a gymnasium.Env, got {type(env).__name__}")
        if find_pixel_stack(env) is None:
            raise InputError(
                f"env: expected a PixelStack env (frugalrl.dyne.PixelStack), got "
                f"{type(env).__name__} with observation space {env.observation_space}"
            )
        want = (model.size, model.size, 3 * model.stack)
        space = env.observation_space
        if not isinstance(space, spaces.Box) or space.shape != want or space.dtype != np.uint8:
            raise InputError(
                f"model: trained on {model.size}x{model.size} frames stacked {model.stack} "
                f"(uint8 observations of shape {want}), but the env's observations are {space}"
            )
        super().__init__(env)
        self.model = model
        self.observation_space = spaces.Box(
            -np.inf, np.inf, shape=(model.embed_dim,), dtype=np.float32
        )

    def observation(self, observation: Any) -> np.ndarray:
        """The state embedding of one frame stack."""
        return encode(self.model, observation).astype(np.float32)
