"""DynE state embeddings of given states (Fig 5.4) and the TD3 policy's guards."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.dyne import DynEConfig, collect_random_windows, encode_states, train_dyne
from frugalrl.dyne.state_value_embed import dyne_state_embedding, pixel_dyne_state_embedding
from frugalrl.dyne.state_value_policy import train_td3_policy
from frugalrl.envs import make_env

ENV = "frugalrl/ReacherVertical-v0"
CFG = DynEConfig(hidden=(8,), state_embed_dim=3, steps=20)


def test_embedding_is_the_trained_models_state_encoding():
    obs = np.random.default_rng(0).normal(size=(7, 10)).astype(np.float32)
    env = make_env(ENV)
    z, loss = dyne_state_embedding(env, obs, CFG, data_steps=120, k=4, seed=2)
    data = collect_random_windows(env, num_steps=120, k=4, seed=2)
    env.close()
    model, losses = train_dyne(data, jax.random.key(2), CFG)
    np.testing.assert_array_equal(z, encode_states(model, obs))
    assert z.shape == (7, 3) and loss == float(losses[-100:].mean())


def test_bad_arguments_are_named():
    with pytest.raises(InputError, match="^config.state_embed_dim"):
        dyne_state_embedding(None, np.zeros((2, 10)), DynEConfig(), data_steps=10, k=4, seed=0)
    with pytest.raises(InputError, match="^batch"):
        pixel_dyne_state_embedding(None, np.zeros((1, 8, 8, 12)), None, data_steps=1, k=4,
                                   seed=0, batch=0)  # fmt: skip
    with pytest.raises(InputError, match="^preset"):
        train_td3_policy(ENV, "huge", steps=10, warmup=5, seed=0, out="unused")
    with pytest.raises(InputError, match="^evaluations"):
        train_td3_policy(ENV, "quick", steps=10, warmup=5, seed=0, out="unused", evaluations=0)
