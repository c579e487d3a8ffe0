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


def _norm_setup():
    from frugalrl.core.networks import mlp_init

    k, adim, za = 4, 2, 2
    decoder = mlp_init(jax.random.key(0), (za, 8, k * adim))
    encoder = mlp_init(jax.random.key(1), (k * adim, 8, 2 * za))
    z = jax.random.normal(jax.random.key(2), (16, za))
    return decoder, encoder, z, k


def test_decoder_norm_penalty_forms_match_numpy():
    from frugalrl.dyne.decoder import _decode_unit, decoder_loss

    decoder, encoder, z, k = _norm_setup()
    a = np.asarray(_decode_unit(decoder, z, "selu", k))  # (16, k, |A|)
    args = (decoder, z, encoder, np.zeros(2), np.ones(2), k, "selu", 0.5)
    loss_d, parts_d = decoder_loss(*args)
    loss_p, parts_p = decoder_loss(*args, "per_step")
    loss_s, parts_s = decoder_loss(*args, "squared")
    per_step = np.linalg.norm(a, axis=-1).sum(-1).mean()  # the authors' Σ_i ||a_i||
    squared = (a**2).sum(axis=(-2, -1)).mean()  # eq. 5.4's ||a||²
    np.testing.assert_allclose(parts_p["norm"], per_step, rtol=1e-5)
    np.testing.assert_allclose(parts_s["norm"], squared, rtol=1e-5)
    assert float(parts_d["norm"]) == float(parts_p["norm"])  # default = per step
    assert float(loss_d) == float(loss_p)
    np.testing.assert_allclose(loss_s, parts_s["recon"] + 0.5 * squared, rtol=1e-5)
    assert DecoderConfig().norm_penalty == "per_step"
    with pytest.raises(InputError, match="norm_penalty"):
        decoder_loss(*args, "l1")


def test_decoder_trains_with_the_squared_penalty_and_refuses_unknown_forms():
    env = TimeLimit(PointMassEnv(), 100)
    data = collect_random_windows(env, num_steps=300, k=4, seed=0)
    model, _ = train_dyne(data, jax.random.key(0), DynEConfig(hidden=(8,), steps=10))
    cfg = DecoderConfig(hidden=(8,), steps=20, norm_penalty="squared")
    emb, losses = train_decoder(model, data, jax.random.key(1), cfg)
    assert losses.shape == (20,) and np.all(np.isfinite(losses))
    with pytest.raises(InputError, match="norm_penalty"):
        train_decoder(model, data, jax.random.key(1), DecoderConfig(norm_penalty="l1"))
