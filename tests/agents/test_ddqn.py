import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.agents import DDQN_PRESETS, DDQNConfig
from frugalrl.agents.ddqn import act, init, update, update_many
from frugalrl.agents.ddqn.losses import (
    q_loss,
    q_target,
    q_value,
    q_values_all,
    soft_double_q_target,
)
from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec, Transition

SPEC = EnvSpec(obs_dim=3, num_actions=2)
CFG = DDQNConfig(
    gamma=0.9, batch_size=64, hidden=(32, 32), learning_rate=3e-3, target_update_period=3
)
U = 4


def np_mlp(params, x):
    for layer in params[:-1]:
        x = np.maximum(x @ np.asarray(layer["w"]) + np.asarray(layer["b"]), 0.0)
    return x @ np.asarray(params[-1]["w"]) + np.asarray(params[-1]["b"])


def np_q_all(params, obs, num_actions=2):
    cols = []
    for a in range(num_actions):
        onehot = np.zeros((len(obs), num_actions), np.float32)
        onehot[:, a] = 1
        cols.append(np_mlp(params, np.concatenate([obs, onehot], -1))[:, 0])
    return np.stack(cols, -1)


def np_softmax(x):
    z = np.exp(x - x.max(-1, keepdims=True))
    return z / z.sum(-1, keepdims=True)


def _batch(rng, b=6, terminated=None, truncated=None):
    return Transition(
        obs=rng.normal(size=(b, 3)).astype(np.float32),
        action=rng.integers(0, 2, size=b).astype(np.int32),
        reward=rng.normal(size=b).astype(np.float32),
        next_obs=rng.normal(size=(b, 3)).astype(np.float32),
        terminated=(rng.uniform(size=b) < 0.3 if terminated is None else terminated).astype(
            np.float32
        ),
        truncated=(np.zeros(b) if truncated is None else truncated).astype(np.float32),
    )


@pytest.fixture(scope="module")
def state():
    s = init(jax.random.key(0), SPEC, CFG)
    return s.replace(target_q=jax.tree.map(lambda p: 1.5 * p, s.q))


def test_soft_double_q_target_matches_numpy_with_clipping():
    rng = np.random.default_rng(0)
    q_online = rng.normal(size=(5, 4)).astype(np.float32)
    q_targ = (3 * rng.normal(size=(5, 4))).astype(np.float32)
    r = rng.normal(size=5).astype(np.float32)
    d = np.array([0, 1, 0, 0, 1], np.float32)
    expected = r + 0.9 * (1 - d) * (np_softmax(q_online / 0.1) * q_targ).sum(-1)
    y = soft_double_q_target(r, d, q_online, q_targ, 0.9, 0.1)
    np.testing.assert_allclose(y, expected, rtol=1e-5, atol=1e-6)
    y_clip = soft_double_q_target(r, d, q_online, q_targ, 0.9, 0.1, clip=(0.0, 1.0))
    np.testing.assert_allclose(y_clip, np.clip(expected, 0.0, 1.0), rtol=1e-5, atol=1e-6)
    assert np.any(expected < 0) and np.any(expected > 1)  # clipping was exercised
    # the online net chooses (weights), the target net evaluates
    y_swap = soft_double_q_target(r, d, q_targ, q_online, 0.9, 0.1)
    assert not np.allclose(y_swap, y)


def test_q_network_on_state_and_one_hot_action(state):
    obs = np.random.default_rng(1).normal(size=(4, 3)).astype(np.float32)
    all_q = np.asarray(jax.jit(q_values_all, static_argnums=2)(state.q, obs, CFG))
    np.testing.assert_allclose(all_q, np_q_all(state.q, obs), rtol=1e-5, atol=1e-6)
    single = jax.jit(q_value, static_argnums=3)(state.q, obs, jnp.array([1, 0, 1, 1]), CFG)
    np.testing.assert_allclose(single, all_q[np.arange(4), [1, 0, 1, 1]], rtol=1e-5, atol=1e-6)


def test_loss_matches_numpy_and_stops_target_gradients(state):
    batch = _batch(np.random.default_rng(2))
    loss_fn = jax.jit(jax.value_and_grad(q_loss, argnums=(0, 1), has_aux=True), static_argnums=3)
    (loss, info), (g_online, g_target) = loss_fn(state.q, state.target_q, batch, CFG)
    w = np_softmax(np_q_all(state.q, batch.next_obs) / 0.1)
    y = batch.reward + 0.9 * (1 - batch.terminated) * (
        w * np_q_all(state.target_q, batch.next_obs)
    ).sum(-1)
    q = np_q_all(state.q, batch.obs)[np.arange(6), batch.action]
    np.testing.assert_allclose(loss, ((q - y) ** 2).mean(), rtol=1e-4)
    assert all(float(jnp.abs(g).max()) == 0.0 for g in jax.tree.leaves(g_target))
    assert any(float(jnp.abs(g).max()) > 0.0 for g in jax.tree.leaves(g_online))


def test_truncation_bootstraps_and_termination_does_not(state):
    b = _batch(
        np.random.default_rng(3),
        4,
        terminated=np.array([0, 0, 1, 1]),
        truncated=np.array([0, 1, 0, 1]),
    )
    b = b._replace(reward=np.full(4, 0.5, np.float32))
    target_q = jax.tree.map(lambda p: p, state.target_q)
    target_q[-1]["b"] = target_q[-1]["b"] + 3.0
    y = np.asarray(jax.jit(q_target, static_argnums=3)(state.q, target_q, b, CFG))
    w = np_softmax(np_q_all(state.q, b.next_obs) / 0.1)
    expected = 0.5 + 0.9 * (w * np_q_all(target_q, b.next_obs)).sum(-1)
    np.testing.assert_allclose(y[:2], expected[:2], rtol=1e-4)
    assert np.all(np.abs(y[:2] - 0.5) > 1.0)
    np.testing.assert_array_equal(y[2:], [0.5, 0.5])


def test_hard_target_copy_every_period():
    rng = np.random.default_rng(4)
    s = init(jax.random.key(0), SPEC, CFG)
    initial = jax.tree.map(np.array, s.target_q)
    for step in range(1, 4):
        s, _ = update(s, _batch(rng, CFG.batch_size), jax.random.key(step))
        target, online = jax.tree.leaves(s.target_q), jax.tree.leaves(s.q)
        if step < 3:
            for t, t0 in zip(target, jax.tree.leaves(initial), strict=True):
                np.testing.assert_array_equal(t, t0)
        else:
            for t, o in zip(target, online, strict=True):
                np.testing.assert_array_equal(t, o)


def test_update_many_equals_sequential_updates():
    rng = np.random.default_rng(5)
    batches = [_batch(rng, CFG.batch_size) for _ in range(U)]
    stacked = Transition(*(np.stack(x) for x in zip(*batches, strict=True)))
    key = jax.random.key(11)
    fused, _ = update_many(init(jax.random.key(0), SPEC, CFG), stacked, key)
    seq = init(jax.random.key(0), SPEC, CFG)
    for batch, k in zip(batches, jax.random.split(key, U), strict=True):
        seq, _ = update(seq, batch, k)
    assert int(fused.step) == U
    for a, b in zip(jax.tree.leaves(fused), jax.tree.leaves(seq), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)


def test_act_greedy_and_boltzmann(state):
    obs = np.array([0.3, -0.2, 1.0], np.float32)
    q = np_q_all(state.q, obs[None])[0]
    greedy = act(state, obs, jax.random.key(0), True)
    assert greedy.shape == () and greedy.dtype == jnp.int32 and int(greedy) == int(np.argmax(q))
    many = np.asarray(act(state, np.tile(obs, (20_000, 1)), jax.random.key(1), False))
    assert many.shape == (20_000,) and set(np.unique(many)) <= {0, 1}
    np.testing.assert_allclose(
        np.bincount(many, minlength=2) / many.size, np_softmax(q / 0.1), atol=0.015
    )


def test_presets_and_bad_input():
    explore = DDQN_PRESETS["deep-explore"]
    assert (explore.hidden, explore.learning_rate, explore.batch_size) == ((512, 512), 1e-3, 128)
    assert (explore.updates_per_step, explore.target_update_period) == (2, 1)
    assert explore.target_clip == (0.0, 100.0) and explore.temperature == 0.1
    assert DDQN_PRESETS["default"].target_clip is None
    with pytest.raises(InputError, match="spec.*discrete"):
        init(jax.random.key(0), EnvSpec(obs_dim=3, action_dim=2), CFG)
    with pytest.raises(InputError, match="config.temperature"):
        DDQNConfig(temperature=0.0)
    with pytest.raises(InputError, match="config.target_clip"):
        DDQNConfig(target_clip=(1.0, 0.0))
    with pytest.raises(InputError, match="batch.action"):
        bad = _batch(np.random.default_rng(0), CFG.batch_size)
        update(init(jax.random.key(0), SPEC, CFG), bad._replace(action=bad.obs), jax.random.key(0))


def test_learns_a_three_state_chain():
    # states s0, s1, s2 (one-hot); action 1 moves right, from s2 it ends the episode with
    # reward 1; action 0 goes back to s0 with reward 0. Q*(s, right) = gamma^(2 - s).
    eye = np.eye(3, dtype=np.float32)
    obs, act_, rew, nxt, term = [], [], [], [], []
    for s_ in range(3):
        for a in range(2):
            obs.append(eye[s_])
            act_.append(a)
            right_end = a == 1 and s_ == 2
            rew.append(1.0 if right_end else 0.0)
            nxt.append(eye[0] if a == 0 or right_end else eye[s_ + 1])
            term.append(1.0 if right_end else 0.0)
    data = Transition(
        np.stack(obs),
        np.array(act_, np.int32),
        np.array(rew, np.float32),
        np.stack(nxt),
        np.array(term, np.float32),
        np.zeros(6, np.float32),
    )
    s = init(jax.random.key(1), SPEC, CFG)
    key = jax.random.key(2)
    for _ in range(150):
        key, k_idx, k_upd = jax.random.split(key, 3)
        idx = np.asarray(jax.random.randint(k_idx, (U, CFG.batch_size), 0, 6))
        s, _ = update_many(s, Transition(*(x[idx] for x in data)), k_upd)
    greedy = np.asarray(act(s, eye, key, True))
    np.testing.assert_array_equal(greedy, [1, 1, 1])
    q = np_q_all(s.q, eye)
    assert q[2, 1] == pytest.approx(1.0, abs=0.1)
    assert q[1, 1] == pytest.approx(0.9, abs=0.15)
