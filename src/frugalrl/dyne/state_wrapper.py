"""A Gymnasium wrapper replacing observations by their DynE state embedding (thesis §5.2.2).

With a DynE model trained with a state encoder (``DynEConfig(state_embed_dim=...)``),
each observation ``s`` is replaced by the posterior mean of ``e_s(s)``: the state is
whitened with the model's statistics and encoded, ``z_s = mu_s((s - mean) / std)``. This
is the "S-DynE" representation (§5.6.2) for any agent, on flat states; actions, rewards
and episode ends are unchanged.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError
from frugalrl.core.networks import MLPParams, mlp_apply
from frugalrl.dyne.model import DynEModel


@partial(jax.jit, static_argnames=("activation",))
def _encode(params: MLPParams, s: jax.Array, activation: str) -> jax.Array:
    mu, _ = jnp.split(mlp_apply(params, s, activation), 2, axis=-1)
    return mu


def encode_states(model: DynEModel, states: Any) -> np.ndarray:
    """State-encoder means ``(..., z_s)`` of raw states ``(..., S)``.

    Raises:
      InputError: the model has no state encoder (names ``model``) or the states have the
        wrong trailing size or are not finite (names ``states``).
    """
    if not isinstance(model, DynEModel) or "state_encoder" not in model.params:
        raise InputError(
            "model: needs a DynE model trained with a state encoder "
            "(DynEConfig(state_embed_dim=...))"
        )
    s = np.asarray(states, np.float32)
    if s.ndim < 1 or s.shape[-1] != model.state_dim:
        raise InputError(f"states: expected shape (..., {model.state_dim}), got {np.shape(states)}")
    if not np.all(np.isfinite(s)):
        raise InputError("states: contains NaN or inf")
    white = (s - model.state_mean) / model.state_std
    params = jax.tree.map(jnp.asarray, model.params["state_encoder"])
    return np.asarray(_encode(params, jnp.asarray(white), model.config.activation))


class DynEStateWrapper(gymnasium.ObservationWrapper):  # type: ignore[type-arg]
    """Observations become the DynE state embedding ``z_s`` (float32, ``(z_s,)``).

    Args:
      env: an env with a flat Box observation of the model's state dimension.
      model: a trained :class:`~frugalrl.dyne.DynEModel` with a state encoder.
    """

    def __init__(self, env: gymnasium.Env, model: DynEModel) -> None:  # type: ignore[type-arg]
        if not isinstance(model, DynEModel) or "state_encoder" not in model.params:
            raise InputError(
                "model: needs a DynE model trained with a state encoder "
                "(DynEConfig(state_embed_dim=...))"
            )
        space = env.observation_space
        if not isinstance(space, spaces.Box) or int(np.prod(space.shape)) != model.state_dim:
            raise InputError(
                f"env: observation space {space} does not match the model's state "
                f"dimension {model.state_dim}"
            )
        super().__init__(env)
        self.model = model
        dim = int(model.params["state_encoder"][-1]["b"].shape[0]) // 2
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)

    def observation(self, observation: Any) -> np.ndarray:
        """``z_s`` of one observation."""
        flat = np.asarray(observation, np.float32).reshape(-1)
        return encode_states(self.model, flat).astype(np.float32)
