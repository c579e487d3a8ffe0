"""Action decoder (eq. 5.4), save/load, and the DynE action wrapper."""

from __future__ import annotations

import gymnasium
import jax
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit

from frugalrl.core.errors import InputError
from frugalrl.dyne import (
    DecoderConfig,
    DynEActionWrapper,
    DynEConfig,
    collect_random_windows,
    load_embedding,
    save_embedding,
    train_decoder,
    train_dyne,
)
from frugalrl.envs.pointmass import PointMassEnv


@pytest.fixture(scope="module")
def trained():
    env = TimeLimit(PointMassEnv(), 100)
    data = collect_random_windows(env, num_steps=1000, k=4, seed=0)
    cfg = DynEConfig(hidden=(32, 32), steps=600, learning_rate=1e-3, batch_size=64)
    model, _ = train_dyne(data, jax.random.key(0), cfg)
    dcfg = DecoderConfig(hidden=(32, 32), steps=1500, learning_rate=1e-3, batch_size=64)
    emb, losses = train_decoder(model, data, jax.random.key(1), dcfg)
    return emb, losses


def test_decoder_inverts_encoder_on_held_out_z(trained):
    emb, losses = trained
    assert losses[-100:].mean() < 0.1 * losses[:100].mean()
    held_out = collect_random_windows(TimeLimit(PointMassEnv(), 100), num_steps=300, seed=9)
    z = emb.encode(held_out.actions)
    decoded = emb.decode(z)
    assert decoded.shape == (len(held_out), 4, 2)
    assert np.all(np.abs(decoded) <= 1.0)
    err = np.sum((emb.encode(decoded) - z) ** 2, axis=-1).mean()
    assert err < 0.05 * np.sum(z**2, axis=-1).mean()


def test_save_load_round_trip(trained, tmp_path):
    emb, _ = trained
    save_embedding(tmp_path / "emb", emb)
    back = load_embedding(tmp_path / "emb", action_space=PointMassEnv().action_space)
    assert back.k == emb.k and back.max_embedding == emb.max_embedding
    z = np.linspace(-1, 1, 6, dtype=np.float32).reshape(3, 2)
    np.testing.assert_array_equal(back.decode(z), emb.decode(z))


def test_load_onto_other_action_space_fails(trained, tmp_path):
    emb, _ = trained
    save_embedding(tmp_path / "emb", emb)
    with pytest.raises(InputError, match="action_space"):
        load_embedding(tmp_path / "emb", action_space=spaces.Box(-1, 1, (3,)))
    with pytest.raises(InputError, match="action_space"):
        load_embedding(tmp_path / "emb", action_space=spaces.Box(-2, 2, (2,)))
    with pytest.raises(InputError, match="action_space"):
        DynEActionWrapper(gymnasium.make("Pendulum-v1"), emb)
    with pytest.raises(InputError, match="path"):
        load_embedding(tmp_path / "missing")


def test_wrapper_runs_k_raw_steps_and_sums_rewards(trained):
    emb, _ = trained
    env = DynEActionWrapper(TimeLimit(PointMassEnv(), 10), emb)
    assert env.action_space.shape == (2,)
    ref = TimeLimit(PointMassEnv(), 10)
    obs, _ = env.reset(seed=3)
    ref_obs, _ = ref.reset(seed=3)
    np.testing.assert_array_equal(obs, ref_obs)
    u = np.array([0.5, -0.3], np.float32)
    plan = env.plan(u)
    obs, reward, term, trunc, info = env.step(u)
    ref_rewards = [ref.step(a)[1] for a in plan]
    assert info["steps"] == 4 and len(info["rewards"]) == 4
    np.testing.assert_allclose(info["rewards"], ref_rewards)
    assert reward == pytest.approx(sum(ref_rewards))
    np.testing.assert_allclose(obs[:2], ref.unwrapped.data.qpos, atol=1e-6)
    # the 10-step limit ends the third plan after 2 raw steps
    env.step(u)
    _, _, term, trunc, info = env.step(u)
    assert trunc and not term and info["steps"] == 2
    with pytest.raises(InputError, match="action"):
        env.step(np.zeros(3, np.float32))
