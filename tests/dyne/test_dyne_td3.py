"""DynE-TD3 (eq. 5.5-5.6): hand-computed targets, terminal vs time-out, a short run."""

from __future__ import annotations

from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit

from frugalrl.core.errors import InputError
from frugalrl.dyne import (
    DYNE_TD3_PRESETS,
    DecoderConfig,
    DynEConfig,
    PlanBatch,
    collect_random_windows,
    evaluate_dyne_td3,
    init_dyne_td3,
    plan_targets,
    train_decoder,
    train_dyne,
    train_dyne_td3,
)
from frugalrl.dyne.td3_losses import actor_loss, critic_target
from frugalrl.envs.pointmass import PointMassEnv

GAMMA, K = 0.9, 3
CFG = replace(DYNE_TD3_PRESETS["quick"], gamma=GAMMA, critic_hidden=(5,), target_noise=0.0)


def _hand_state():
    """obs_dim 1, z_a 1, k 3. Q'_1(s, z, i) = v[i] + z with v = (10, 20, 30); Q'_2 = Q'_1 -
    0.5 (so the min is Q'_2); π'(s) = tanh(atanh(0.5)) = 0.5 for every s."""
    state = init_dyne_td3(jax.random.key(0), 1, 1, K, CFG)
    # Critic input [s, z, one_hot(i)] (5 values) -> 5 relu units:
    # units 0..2 copy one_hot(i), unit 3 = relu(z), unit 4 = relu(-z).
    w1 = np.zeros((5, 5), np.float32)
    w1[2, 0] = w1[3, 1] = w1[4, 2] = 1.0
    w1[1, 3], w1[1, 4] = 1.0, -1.0
    w2 = np.array([[10.0], [20.0], [30.0], [1.0], [-1.0]], np.float32)
    critic = [
        {"w": jnp.stack([w1, w1]), "b": jnp.zeros((2, 5))},
        {"w": jnp.stack([w2, w2]), "b": jnp.array([[0.0], [-0.5]])},
    ]
    actor = jax.tree.map(jnp.zeros_like, state.target_actor)
    actor[-1]["b"] = jnp.full((1,), np.arctanh(0.5), jnp.float32)
    return state.replace(target_critic=critic, target_actor=actor, critic=critic, actor=actor)


def _batch(rewards, terminated, z=-0.25):
    ret, disc, nidx = plan_targets(rewards, GAMMA, K, terminated)
    n = len(rewards)
    return PlanBatch(
        obs=jnp.zeros((n, 1)),
        z=jnp.full((n, 1), z),
        index=jnp.arange(n, dtype=jnp.int32),
        ret=jnp.asarray(ret),
        next_obs=jnp.ones((n, 1)),
        discount=jnp.asarray(disc),
        next_index=jnp.asarray(nidx),
    )


def _target(state, batch):
    noise = jnp.zeros((batch.ret.shape[0], 1))
    return np.asarray(critic_target(state.target_critic, state.target_actor, batch, noise, CFG, K))


def test_plan_targets_hand_computed():
    # rewards 1, 2, 3 over a full plan: ret_0 = 1 + .9*2 + .81*3 = 5.23, ret_1 = 2 + .9*3.
    ret, disc, nidx = plan_targets([1.0, 2.0, 3.0], GAMMA, K, terminated=False)
    np.testing.assert_allclose(ret, [5.23, 4.7, 3.0], rtol=1e-6)
    np.testing.assert_allclose(disc, [0.729, 0.81, 0.9], rtol=1e-6)
    np.testing.assert_array_equal(nidx, [0, 0, 0])


def test_critic_target_full_plan_hand_computed():
    # Plan completed: bootstrap min Q'(s_3, π'(s_3) = 0.5, i = 0) = 10 + 0.5 - 0.5 = 10.
    y = _target(_hand_state(), _batch([1.0, 2.0, 3.0], terminated=False))
    np.testing.assert_allclose(y, [5.23 + 7.29, 4.7 + 8.1, 3.0 + 9.0], rtol=1e-5)


def test_terminal_mid_plan_cuts_the_bootstrap():
    y = _target(_hand_state(), _batch([1.0, 2.0], terminated=True))
    np.testing.assert_allclose(y, [2.8, 2.0], rtol=1e-6)


def test_time_out_mid_plan_bootstraps_from_the_same_plan():
    # Cut after 2 of 3 steps: finish the plan, min Q'(s_2, z = -0.25, i = 2) = 30 - .25 - .5.
    batch = _batch([1.0, 2.0], terminated=False)
    np.testing.assert_array_equal(np.asarray(batch.next_index), [2, 2])
    y = _target(_hand_state(), batch)
    np.testing.assert_allclose(y, [2.8 + 0.81 * 29.25, 2.0 + 0.9 * 29.25], rtol=1e-5)


def test_actor_loss_is_the_critic_at_step_zero():
    state = _hand_state()
    loss, _ = actor_loss(state.actor, state.critic, jnp.zeros((4, 1)), CFG, K)
    np.testing.assert_allclose(float(loss), -(10.0 + 0.5), rtol=1e-5)


def test_bad_input():
    with pytest.raises(InputError, match="^rewards"):
        plan_targets([1.0] * 4, GAMMA, K, terminated=False)
    with pytest.raises(InputError, match="^k"):
        init_dyne_td3(jax.random.key(0), 1, 1, 0, CFG)


@pytest.fixture(scope="module")
def embedding():
    env = TimeLimit(PointMassEnv(), 100)
    data = collect_random_windows(env, num_steps=1000, k=4, seed=0)
    cfg = DynEConfig(hidden=(32,), steps=400, learning_rate=3e-3, batch_size=64)
    model, _ = train_dyne(data, jax.random.key(0), cfg)
    dcfg = DecoderConfig(hidden=(32,), steps=400, learning_rate=3e-3, batch_size=64)
    emb, _ = train_decoder(model, data, jax.random.key(1), dcfg)
    return emb


RUN_CFG = replace(
    DYNE_TD3_PRESETS["quick"], warmup_steps=400, actor_hidden=(32, 32), critic_hidden=(32, 32)
)


def test_smoke_run_with_time_outs_inside_plans(embedding):
    # 6-step episodes with k = 4: every second plan is cut by the time limit.
    state, hist = train_dyne_td3(
        TimeLimit(PointMassEnv(), 6),
        embedding,
        0,
        RUN_CFG,
        432,
        eval_env=TimeLimit(PointMassEnv(), 6),
        eval_every=216,
        eval_episodes=2,
    )
    np.testing.assert_array_equal(hist.episode_end_steps, np.arange(6, 433, 6))
    np.testing.assert_array_equal(hist.eval_steps, [216, 432])
    # One gradient step per env step once warm: the plan ending at t = 400 is the first.
    assert int(state.step) == 432 - 396
    assert np.all(np.isfinite(hist.eval_returns))
    again, _ = train_dyne_td3(TimeLimit(PointMassEnv(), 6), embedding, 0, RUN_CFG, 432)
    np.testing.assert_array_equal(np.asarray(again.actor[0]["w"]), np.asarray(state.actor[0]["w"]))


def test_learns_to_reach_the_origin_on_pointmass(embedding):
    state, hist = train_dyne_td3(TimeLimit(PointMassEnv(), 100), embedding, 0, RUN_CFG, 2000)
    random_plans = hist.episode_returns[:4].mean()  # the warm-up episodes: random DynE plans
    learned = evaluate_dyne_td3(state, TimeLimit(PointMassEnv(), 100), embedding, episodes=5)
    # Returns are -sum ||qpos||: the learned policy must at least halve the random cost.
    assert learned.mean() > 0.5 * random_plans, (learned, random_plans)


def test_step_encodings_hand_computed():
    from frugalrl.dyne.td3_losses import action_repeat, critic_action, critic_action_dim

    z = jnp.array([[0.5], [-0.25]])
    index = jnp.array([0, 2], jnp.int32)
    one_hot = np.asarray(critic_action(12, z, index, K))
    np.testing.assert_array_equal(one_hot, [[0.5, 1, 0, 0], [-0.25, 0, 0, 1]])
    # the authors' critic: [z, i] repeated max(1, (S/2) // (z_a + 1)) times, 3 for S = 12
    assert action_repeat(12, 1) == 3 and action_repeat(2, 1) == 1
    authors = np.asarray(critic_action(12, z, index, K, "authors"))
    np.testing.assert_array_equal(
        authors, [[0.5, 0, 0.5, 0, 0.5, 0], [-0.25, 2, -0.25, 2, -0.25, 2]]
    )
    assert critic_action_dim(12, 1, K) == 1 + K
    assert critic_action_dim(12, 1, K, "authors") == 6


def test_step_encoding_default_and_authors_critic_widths():
    default = init_dyne_td3(jax.random.key(0), 12, 1, K, CFG)
    assert default.step_encoding == "one_hot"
    assert default.critic[0]["w"].shape[1] == 12 + 1 + K  # [s, z, one_hot(i)], as before
    authors = init_dyne_td3(jax.random.key(0), 12, 1, K, CFG, step_encoding="authors")
    assert authors.step_encoding == "authors"
    assert authors.critic[0]["w"].shape[1] == 12 + 6
    with pytest.raises(InputError, match="^step_encoding"):
        init_dyne_td3(jax.random.key(0), 12, 1, K, CFG, step_encoding="scalar")


def test_smoke_run_with_the_authors_step_encoding(embedding):
    cfg = replace(RUN_CFG, warmup_steps=40, batch_size=16)
    state, hist = train_dyne_td3(
        TimeLimit(PointMassEnv(), 20), embedding, 0, cfg, 80, step_encoding="authors"
    )
    assert state.step_encoding == "authors" and int(state.step) > 0
    assert np.all(np.isfinite(np.asarray(state.critic[0]["w"])))
    with pytest.raises(InputError, match="^step_encoding"):
        train_dyne_td3(TimeLimit(PointMassEnv(), 20), embedding, 0, cfg, 8, step_encoding="x")


def test_authors_target_smoothing_restates_their_z_units_in_u_units():
    from frugalrl.agents.td3.config import TD3Config
    from frugalrl.dyne import authors_target_smoothing

    base = TD3Config(target_noise=0.2, target_noise_clip=0.5)
    got = authors_target_smoothing(base, 4, 2.0)
    # their code: sigma_z = 0.2 * max_e / k = 0.1, clip_z = 0.5; u = z / max_e
    assert got.target_noise == pytest.approx(0.1 / 2.0)
    assert got.target_noise_clip == pytest.approx(0.5 / 2.0)
    assert replace(got, target_noise=0.2, target_noise_clip=0.5) == base
    assert base.target_noise == 0.2  # the input is not modified
    for k, max_e, name in ((0, 1.0, "k"), (2.5, 1.0, "k"), (4, 0.0, "max_embedding")):
        with pytest.raises(InputError, match=name):
            authors_target_smoothing(base, k, max_e)
    with pytest.raises(InputError, match="max_embedding"):
        authors_target_smoothing(base, 4, float("nan"))
