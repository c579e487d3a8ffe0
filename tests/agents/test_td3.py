import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.agents import TD3_PRESETS, TD3Config
from frugalrl.agents.td3 import act, init, update, update_many
from frugalrl.agents.td3.losses import (
    actor_loss,
    clipped_double_q_target,
    critic_loss,
    critic_target,
    smoothed_target_action,
)
from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec, Transition

SPEC = EnvSpec(obs_dim=2, action_dim=2)
CFG = TD3Config(
    batch_size=64,
    warmup_steps=0,
    actor_hidden=(32, 32),
    critic_hidden=(32, 32),
    actor_lr=3e-3,
    critic_lr=3e-3,
)
U = 4


def np_mlp(params, x):
    for layer in params[:-1]:
        x = np.maximum(x @ np.asarray(layer["w"]) + np.asarray(layer["b"]), 0.0)
    return x @ np.asarray(params[-1]["w"]) + np.asarray(params[-1]["b"])


def np_critics(critic, obs, action):
    x = np.concatenate([obs, action], -1)
    members = [jax.tree.map(lambda p, j=j: p[j], critic) for j in range(2)]
    return np.stack([np_mlp(m, x)[:, 0] for m in members])


def _batch(rng, b=6, terminated=None, truncated=None):
    return Transition(
        obs=rng.normal(size=(b, 2)).astype(np.float32),
        action=rng.uniform(-1, 1, size=(b, 2)).astype(np.float32),
        reward=rng.normal(size=b).astype(np.float32),
        next_obs=rng.normal(size=(b, 2)).astype(np.float32),
        terminated=(rng.uniform(size=b) < 0.3 if terminated is None else terminated).astype(
            np.float32
        ),
        truncated=(np.zeros(b) if truncated is None else truncated).astype(np.float32),
    )


@pytest.fixture(scope="module")
def state():
    s = init(jax.random.key(0), SPEC, CFG)
    return s.replace(
        target_critic=jax.tree.map(lambda p: 0.9 * p, s.critic),
        target_actor=jax.tree.map(lambda p: 2.0 * p, s.actor),
    )


def test_target_smoothing_and_clipped_double_q_by_hand():
    a = smoothed_target_action(jnp.array([0.9, -0.2, 0.0]), jnp.array([0.3, -0.8, 0.1]), 0.5)
    np.testing.assert_allclose(a, [1.0, -0.7, 0.1], rtol=1e-6)
    y = clipped_double_q_target(
        jnp.array([1.0, 2.0]), jnp.array([0.0, 1.0]), jnp.array([[3.0, 5.0], [4.0, 1.0]]), 0.5
    )
    np.testing.assert_allclose(y, [1.0 + 0.5 * 3.0, 2.0])


def _np_target(state, batch, noise):
    next_a = np.tanh(np_mlp(state.target_actor, batch.next_obs))
    next_a = np.clip(next_a + np.clip(0.2 * noise, -0.5, 0.5), -1, 1)
    next_q = np_critics(state.target_critic, batch.next_obs, next_a).min(0)
    return batch.reward + 0.99 * (1 - batch.terminated) * next_q


def test_critic_and_actor_losses_match_numpy(state):
    batch = _batch(np.random.default_rng(0))
    noise = 3 * np.random.default_rng(1).normal(size=(6, 2)).astype(np.float32)  # some clipped
    loss, _ = jax.jit(critic_loss, static_argnums=5)(
        state.critic, state.target_critic, state.target_actor, batch, noise, CFG
    )
    y = _np_target(state, batch, noise)
    q = np_critics(state.critic, batch.obs, batch.action)
    np.testing.assert_allclose(loss, ((q - y) ** 2).mean(-1).sum(), rtol=1e-4)
    a_loss, _ = jax.jit(actor_loss, static_argnums=3)(state.actor, state.critic, batch.obs, CFG)
    pi = np.tanh(np_mlp(state.actor, batch.obs))
    np.testing.assert_allclose(
        a_loss, -np_critics(state.critic, batch.obs, pi)[0].mean(), rtol=1e-4
    )


def test_truncation_bootstraps_and_termination_does_not(state):
    b = _batch(
        np.random.default_rng(2),
        4,
        terminated=np.array([0, 0, 1, 1]),
        truncated=np.array([0, 1, 0, 1]),
    )
    b = b._replace(reward=np.full(4, 0.5, np.float32))
    target_critic = jax.tree.map(lambda p: p, state.target_critic)
    target_critic[-1]["b"] = target_critic[-1]["b"] + 3.0
    st = state.replace(target_critic=target_critic)
    noise = np.zeros((4, 2), np.float32)
    y = np.asarray(
        jax.jit(critic_target, static_argnums=4)(target_critic, st.target_actor, b, noise, CFG)
    )
    np.testing.assert_allclose(y[:2], _np_target(st, b, noise)[:2], rtol=1e-4)
    assert np.all(np.abs(y[:2] - 0.5) > 1.0)  # truncated row 1 bootstraps like row 0
    np.testing.assert_array_equal(y[2:], [0.5, 0.5])


def test_actor_and_targets_update_only_every_policy_delay_steps():
    rng = np.random.default_rng(3)
    s = init(jax.random.key(0), SPEC, CFG)
    snap = lambda st: jax.tree.map(np.array, st)  # copies: update donates its input
    s0 = snap(s)
    s, info = update(s, _batch(rng, CFG.batch_size), jax.random.key(1))
    s1 = snap(s)
    assert float(info["actor_updated"]) == 0.0 and float(info["actor_loss"]) == 0.0
    assert not np.allclose(s1.critic[0]["w"], s0.critic[0]["w"])
    for name in ("actor", "target_actor", "target_critic"):
        leaves = zip(
            jax.tree.leaves(getattr(s1, name)), jax.tree.leaves(getattr(s0, name)), strict=True
        )
        for a, b in leaves:
            np.testing.assert_array_equal(a, b)
    s, info = update(s, _batch(rng, CFG.batch_size), jax.random.key(2))
    s2 = snap(s)
    assert float(info["actor_updated"]) == 1.0 and int(s2.step) == 2
    assert not np.allclose(s2.actor[0]["w"], s1.actor[0]["w"])
    tau = CFG.tau
    np.testing.assert_allclose(
        s2.target_actor[0]["w"],
        (1 - tau) * s1.target_actor[0]["w"] + tau * s2.actor[0]["w"],
        rtol=1e-5,
        atol=1e-7,
    )
    np.testing.assert_allclose(
        s2.target_critic[1]["w"],
        (1 - tau) * s1.target_critic[1]["w"] + tau * s2.critic[1]["w"],
        rtol=1e-5,
        atol=1e-7,
    )


def test_update_many_equals_sequential_updates():
    rng = np.random.default_rng(4)
    batches = [_batch(rng, CFG.batch_size) for _ in range(U)]
    stacked = Transition(*(np.stack(x) for x in zip(*batches, strict=True)))
    key = jax.random.key(11)
    fused, fused_info = update_many(init(jax.random.key(0), SPEC, CFG), stacked, key)
    seq = init(jax.random.key(0), SPEC, CFG)
    for batch, k in zip(batches, jax.random.split(key, U), strict=True):
        seq, _ = update(seq, batch, k)
    assert int(fused.step) == U
    assert float(fused_info["actor_updated"]) == 0.5
    for a, b in zip(jax.tree.leaves(fused), jax.tree.leaves(seq), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)


def test_act_shapes_bounds_and_noise(state):
    obs = np.array([0.3, -0.2], np.float32)
    det = np.asarray(act(state, obs, jax.random.key(0), True))
    np.testing.assert_allclose(det, np.tanh(np_mlp(state.actor, obs[None]))[0], rtol=1e-5)
    noisy = np.asarray(act(state, np.tile(obs, (4000, 1)), jax.random.key(1), False))
    assert noisy.shape == (4000, 2) and np.all(np.abs(noisy) <= 1)
    assert np.std(noisy - det, axis=0) == pytest.approx([0.1, 0.1], rel=0.1)
    assert act(state, obs, jax.random.key(1), False).shape == (2,)


def test_presets_and_bad_input():
    d = TD3_PRESETS["default"]
    assert (d.actor_hidden, d.critic_lr, d.batch_size, d.policy_delay) == ((256, 256), 3e-4, 256, 2)
    assert (d.target_noise, d.target_noise_clip, d.exploration_noise, d.tau) == (
        0.2,
        0.5,
        0.1,
        0.005,
    )
    assert TD3_PRESETS["paper"].actor_hidden == (400, 300)
    with pytest.raises(InputError, match="spec.*continuous"):
        init(jax.random.key(0), EnvSpec(obs_dim=2, num_actions=3), CFG)
    with pytest.raises(InputError, match="config.policy_delay"):
        TD3Config(policy_delay=0)
    with pytest.raises(InputError, match="config.target_noise"):
        TD3Config(target_noise=-1.0)


def test_learns_one_step_bandit():
    rng = np.random.default_rng(0)
    n = 4096
    actions = rng.uniform(-1, 1, size=(n, 2)).astype(np.float32)
    data = Transition(
        obs=np.tile(np.array([1.0, 0.0], np.float32), (n, 1)),
        action=actions,
        reward=-((actions - 0.5) ** 2).sum(-1).astype(np.float32),
        next_obs=np.zeros((n, 2), np.float32),
        terminated=np.ones(n, np.float32),
        truncated=np.zeros(n, np.float32),
    )
    s = init(jax.random.key(1), SPEC, CFG)
    key = jax.random.key(2)
    for _ in range(200):  # 800 critic and 400 actor updates
        key, k_idx, k_upd = jax.random.split(key, 3)
        idx = np.asarray(jax.random.randint(k_idx, (U, CFG.batch_size), 0, n))
        s, _ = update_many(s, Transition(*(x[idx] for x in data)), k_upd)
    a = np.asarray(act(s, np.array([1.0, 0.0], np.float32), key, True))
    np.testing.assert_allclose(a, [0.5, 0.5], atol=0.15)  # observed error < 0.09
