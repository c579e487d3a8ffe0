"""DynE state wrapper: observations replaced by the state-encoder mean z_s."""

from __future__ import annotations

from dataclasses import replace

import jax
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import TimeLimit

from frugalrl.core.errors import InputError
from frugalrl.core.networks import mlp_apply
from frugalrl.dyne import (
    DynEConfig,
    DynEStateWrapper,
    collect_random_windows,
    encode_states,
    train_dyne,
)
from frugalrl.envs.pointmass import PointMassEnv


@pytest.fixture(scope="module")
def model():
    data = collect_random_windows(TimeLimit(PointMassEnv(), 20), num_steps=200, k=4, seed=0)
    cfg = DynEConfig(hidden=(8,), steps=5, state_embed_dim=3)
    return train_dyne(data, jax.random.key(0), cfg)[0]


def test_observations_are_the_state_encoder_mean(model):
    env = DynEStateWrapper(TimeLimit(PointMassEnv(), 20), model)
    assert env.observation_space.shape == (3,)
    obs, _ = env.reset(seed=0)
    raw, _ = env.unwrapped.reset(seed=0)
    white = (raw - model.state_mean) / model.state_std
    expected = np.asarray(mlp_apply(model.params["state_encoder"], white, "selu"))[:3]
    np.testing.assert_allclose(obs, expected, rtol=1e-5, atol=1e-6)
    obs, *_ = env.step(env.action_space.sample())
    assert obs.shape == (3,) and obs.dtype == np.float32
    check_env(DynEStateWrapper(TimeLimit(PointMassEnv(), 20), model), skip_render_check=True)


def test_bad_input(model):
    actions_only = replace(
        model, params={n: p for n, p in model.params.items() if n != "state_encoder"}
    )
    with pytest.raises(InputError, match="^model"):
        DynEStateWrapper(PointMassEnv(), actions_only)
    with pytest.raises(InputError, match="^states"):
        encode_states(model, np.zeros((5, 3)))
    with pytest.raises(InputError, match="^states"):
        encode_states(model, np.full(4, np.nan))
