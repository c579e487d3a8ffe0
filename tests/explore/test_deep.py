"""Bonuses, optimism, the exploration target, SNIS behaviour sampling, and a DEEP smoke run."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.agents import DDQNConfig
from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec
from frugalrl.envs.gridworld import GridWorldEnv, decode, state_index
from frugalrl.explore import (
    DEEPConfig,
    TabularCounter,
    count_bonus,
    deep,
    exploration_target,
    optimism_weight,
    optimistic_value,
    plain,
)
from frugalrl.loop import run_online


def test_bonus_clipped_to_unit_interval():
    n = jnp.array([0.0, 0.25, 1.0, 4.0, 100.0])
    np.testing.assert_allclose(count_bonus(n), [1.0, 1.0, 1.0, 0.5, 0.1], rtol=1e-6)


@pytest.mark.parametrize("form", ["thesis", "code"])
def test_optimism_weight_and_value(form):
    n = np.array([0.0, 1.0, 9.0, 1e6])
    c = 0.5
    want = np.sqrt(n) / (np.sqrt(n) + c) if form == "thesis" else np.sqrt(n) / np.sqrt(n + c)
    np.testing.assert_allclose(optimism_weight(n, c, form), want, rtol=1e-6)
    q = np.array([3.0, 2.0, 1.0, 0.5])
    np.testing.assert_allclose(
        optimistic_value(q, n, 0.9, c, form), want * q + (1 - want) * 10.0, rtol=1e-5
    )
    with pytest.raises(InputError, match="form"):
        optimism_weight(n, c, "other")


def test_exploration_target_matches_numpy_with_clipping():
    rng = np.random.default_rng(0)
    b, k, gamma, tau, c = 6, 5, 0.9, 0.1, 1e-3
    bonus = rng.uniform(0, 1, b)
    term = np.array([0, 1, 0, 0, 1, 0], np.float32)
    q_on = rng.uniform(-5, 15, (b, k))
    q_tg = rng.uniform(-5, 15, (b, k))
    q_tg[0] = 50.0  # pushes row 0 above 1/(1-gamma) = 10
    q_tg[2] = -80.0  # pushes row 2 below 0
    counts = rng.uniform(0, 3, (b, k))
    counts[3] = 0.0
    y = exploration_target(
        bonus, term, q_on, q_tg, counts, gamma=gamma, temperature=tau, prior_count=c
    )
    w = np.sqrt(counts) / (np.sqrt(counts) + c)
    on, tg = w * q_on + (1 - w) * 10, w * q_tg + (1 - w) * 10
    p = np.exp((on - on.max(1, keepdims=True)) / tau)
    p /= p.sum(1, keepdims=True)
    want = np.clip(bonus + gamma * (1 - term) * (p * tg).sum(1), 0, 10)
    np.testing.assert_allclose(np.asarray(y), want, rtol=1e-5, atol=1e-5)
    assert float(y[0]) == pytest.approx(10.0) and float(y[2]) == pytest.approx(0.0)
    y_plain = exploration_target(bonus, term, q_on, q_tg, None, gamma=gamma, temperature=tau)
    p = np.exp((q_on - q_on.max(1, keepdims=True)) / tau)
    p /= p.sum(1, keepdims=True)
    want = np.clip(bonus + gamma * (1 - term) * (p * q_tg).sum(1), 0, 10)
    np.testing.assert_allclose(np.asarray(y_plain), want, rtol=1e-5, atol=1e-5)


def _zero_index(obs):
    return jnp.zeros(jnp.shape(obs)[:-1], jnp.int32)


def test_snis_behaviour_matches_exact_distribution():
    spec = EnvSpec(obs_dim=2, num_actions=3)
    counter = TabularCounter(1, 3, _zero_index)
    for kc in (4, 64):
        m = deep(
            "ddqn",
            counter,
            task_config=DDQNConfig(hidden=(8,), temperature=0.5),
            config=DEEPConfig(hidden=(8,), behaviour_candidates=kc, temperature=20.0),
        )
        st = m.init(jax.random.PRNGKey(0), spec)
        counts = st.counts
        for a in (0, 0, 0, 0, 1):
            counts = counter.insert(counts, jnp.zeros(2), jnp.array(a), None)
        st = st.replace(counts=counts)
        obs = jnp.array([0.3, -0.2])
        logits = np.asarray(m.behaviour_logits(st, obs, jnp.arange(3)), np.float64)
        keys = jax.random.split(jax.random.PRNGKey(1), 20000)
        acts = np.asarray(jax.vmap(lambda k, m=m, st=st, obs=obs: m.act(st, obs, k, False))(keys))
        freq = np.bincount(acts, minlength=3) / len(acts)
        product = np.exp(logits - logits.max())
        product /= product.sum()
        if kc == 4:  # exact SNIS law: enumerate every uniform candidate tuple
            exact = np.zeros(3)
            for tup in itertools.product(range(3), repeat=kc):
                w = np.exp(logits[list(tup)] - logits.max())
                for i, a in enumerate(tup):
                    exact[a] += w[i] / w.sum() / 3**kc
            np.testing.assert_allclose(freq, exact, atol=0.015)
            assert np.abs(exact - product).max() > 0.02  # small K is biased towards uniform
        else:
            np.testing.assert_allclose(freq, product, atol=0.02)
    with pytest.raises(InputError, match="task_agent"):
        deep("sac", counter).init(jax.random.PRNGKey(0), spec)


def test_deep_explores_more_than_greedy_ddqn():
    env = GridWorldEnv(size=12, max_episode_steps=30)
    counter = TabularCounter(144, 4, state_index)
    tc = DDQNConfig(hidden=(32,), warmup_steps=64, batch_size=32, target_update_period=20)
    dc = DEEPConfig(
        hidden=(32,),
        updates_per_step=2,
        batch_size=32,
        warmup_steps=64,
        update_candidates=None,
        behaviour_candidates=16,
    )
    runs = {}
    for name, method in (
        ("deep", deep("ddqn", counter, task_config=tc, config=dc)),
        ("ddqn", plain("ddqn", config=tc)),
    ):
        res = run_online(method, env, episodes=6, seed=0, state_id=decode, eval_every=6)
        runs[name] = int(res.distinct_states[-1])
        assert np.isfinite(res.eval_return[-1])
    assert runs["deep"] > runs["ddqn"], runs


def test_exploration_q_sees_states_rescaled_by_the_counter_bounds():
    from frugalrl.core.networks import mlp_apply
    from frugalrl.explore import KernelCounter

    counter = KernelCounter((0.0, -10.0), (4.0, 10.0), (-1.0,), (1.0,), capacity=8)
    spec = EnvSpec(obs_dim=2, action_dim=1)
    obs, act = jnp.array([[1.0, 5.0], [4.0, -10.0]]), jnp.array([[0.5], [-1.0]])
    expected_in = jnp.array([[-0.5, 0.5, 0.5], [1.0, -1.0, -1.0]])  # 2 (s - lo)/(hi - lo) - 1
    for normalize, x in ((True, expected_in), (False, jnp.concatenate([obs, act], -1))):
        m = deep("sac", counter, config=DEEPConfig(hidden=(4,), normalize_inputs=normalize))
        st = m.init(jax.random.PRNGKey(0), spec)
        got = m.explore_values(st.explore.q, spec, obs, act)
        np.testing.assert_allclose(got, mlp_apply(st.explore.q, x, "relu")[:, 0], rtol=1e-6)


def test_updates_on_the_filled_prefix_of_the_table_equal_full_table_updates():
    from frugalrl.core.replay import ReplayBuffer
    from frugalrl.explore import KernelCounter

    counter = KernelCounter((-1.0, -1.0), (1.0, 1.0), (-1.0,), (1.0,), capacity=4096)
    spec = EnvSpec(obs_dim=2, action_dim=1)
    m = deep("sac", counter, config=DEEPConfig(hidden=(8,), batch_size=16, warmup_steps=0))
    st = m.init(jax.random.PRNGKey(0), spec)
    rng = np.random.default_rng(0)
    replay = ReplayBuffer.for_spec(spec, 100)
    for i in range(40):
        o, a = rng.uniform(-1, 1, 2).astype(np.float32), rng.uniform(-1, 1, 1).astype(np.float32)
        st = m.observe(st, jnp.asarray(o), jnp.asarray(a), jax.random.PRNGKey(i))
        replay.add(o, a, 0.0, o, 0.0, 0.0)
    assert m.query_rows(st) == 1024 < counter.capacity
    batch = replay.sample_many(jax.random.PRNGKey(1), 2, 16)
    fast, _ = m._update_explore_only(st, batch, jax.random.PRNGKey(2))
    full, _ = m._update_explore_jit(st, batch, jax.random.PRNGKey(2), None)
    for a, b in zip(jax.tree.leaves(fast.explore.q), jax.tree.leaves(full.q), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    assert fast.counts.weights.shape == (4096,)  # the state keeps the whole table
    obs = jnp.zeros(2)
    np.testing.assert_allclose(m.act(st, obs, jax.random.PRNGKey(3)),
                               m._act_jit(st, obs, jax.random.PRNGKey(3), False, None))  # fmt: skip


@pytest.mark.parametrize("discrete", [True, False])
def test_grid_values_equal_pairwise_values(discrete):
    from frugalrl.explore import KernelCounter

    if discrete:
        spec, counter = EnvSpec(obs_dim=6, num_actions=4), TabularCounter(9, 4, state_index)
        cand = jnp.arange(4)
        m = deep("ddqn", counter, config=DEEPConfig(hidden=(8, 8), activation="tanh"))
    else:
        spec = EnvSpec(obs_dim=2, action_dim=2)
        counter = KernelCounter((0.0, -2.0), (4.0, 2.0), (-1.0, -1.0), (1.0, 1.0), capacity=8)
        cand = jax.random.uniform(jax.random.PRNGKey(1), (5, 2), minval=-1.0, maxval=1.0)
        m = deep("sac", counter, config=DEEPConfig(hidden=(8, 8)))
    st = m.init(jax.random.PRNGKey(0), spec)
    obs = jax.random.uniform(jax.random.PRNGKey(2), (3, spec.obs_dim), maxval=2.0)
    got = m._grid_values(st.explore.q, spec, obs, cand)
    pairs = np.array([[m.explore_values(st.explore.q, spec, o, c) for c in cand] for o in obs])
    assert got.shape == (3, cand.shape[0])
    np.testing.assert_allclose(got, pairs, rtol=1e-5, atol=1e-6)


def test_grid_block_rows_divide_the_states_and_keep_blocks_large():
    import importlib

    rows_of = importlib.import_module("frugalrl.explore.deep").grid_block_rows
    assert rows_of(128, 64, 512) == 16  # paper: 1024 pairs a block
    assert rows_of(128, 16, 128) == 128  # fast: one pass
    assert rows_of(128, 4, 512) == 128  # grid-world: one pass
    assert rows_of(100, 64, 512) == 10
    assert rows_of(7, 64, 512) == 7  # no divisor with >= 256 pairs
    assert rows_of(1, 64, 512) == 1


@pytest.mark.parametrize("states", [64, 48, 40])
def test_grid_values_in_state_blocks_equal_one_pass_exactly(states, monkeypatch):
    """Blocks of states (a lax.map) give the one-pass values bit for bit, and both match
    the pairwise values."""
    import importlib

    from frugalrl.core.networks import mlp_apply
    from frugalrl.explore import KernelCounter

    deep_module = importlib.import_module("frugalrl.explore.deep")
    spec = EnvSpec(obs_dim=3, action_dim=2)
    counter = KernelCounter((0.0,) * 3, (1.0,) * 3, (-1.0, -1.0), (1.0, 1.0), capacity=8)
    m = deep("sac", counter, config=DEEPConfig(hidden=(64, 64)))
    st = m.init(jax.random.PRNGKey(0), spec)
    obs = jax.random.uniform(jax.random.PRNGKey(2), (states, 3))
    cand = jax.random.uniform(jax.random.PRNGKey(1), (16, 2), minval=-1.0, maxval=1.0)
    values = jax.jit(m._grid_values, static_argnums=1)
    monkeypatch.setattr(deep_module, "_GRID_BLOCK_ENTRIES", 16 * 16 * 64)  # <= 16 states
    assert deep_module.grid_block_rows(states, 16, 64) == (16 if states % 16 == 0 else states)
    blocked = values(st.explore.q, spec, obs, cand)
    monkeypatch.setattr(deep_module, "_GRID_BLOCK_ENTRIES", 2**40)  # one pass
    values = jax.jit(m._grid_values, static_argnums=1)
    one_pass = values(st.explore.q, spec, obs, cand)
    np.testing.assert_array_equal(blocked, one_pass)
    x = jnp.concatenate(
        [jnp.repeat(m._obs_features(obs), 16, 0), jnp.tile(cand, (states, 1))], axis=-1
    )
    pairs = mlp_apply(st.explore.q, x, "relu")[:, 0].reshape(states, 16)
    np.testing.assert_allclose(blocked, pairs, rtol=1e-5, atol=1e-6)


def test_observe_counts_with_the_table_prefix_like_the_whole_table():
    """DEEP's insert compares new keys with the filled prefix of the table; the table it
    builds (merges, appends, then evictions) equals the whole-table insert bit for bit."""
    from frugalrl.explore import KernelCounter

    counter = KernelCounter((-1.0,) * 6, (1.0,) * 6, (-1.0,), (1.0,), capacity=2048,
                            merge_threshold=0.9)  # fmt: skip
    m = deep("sac", counter, config=DEEPConfig(hidden=(8,)))
    st = m.init(jax.random.PRNGKey(0), EnvSpec(obs_dim=6, action_dim=1))
    whole = st.counts
    insert = jax.jit(counter.insert)
    rng = np.random.default_rng(0)
    for i in range(1300):
        o, a = rng.uniform(-1, 1, 6).astype(np.float32), rng.uniform(-1, 1, 1).astype(np.float32)
        o, a = (o, a) if i % 10 else (np.zeros(6, np.float32), np.zeros(1, np.float32))  # merges
        st = m.observe(st, jnp.asarray(o), jnp.asarray(a), jax.random.PRNGKey(i))
        whole = insert(whole, jnp.asarray(o), jnp.asarray(a), jax.random.PRNGKey(i))
    assert 1024 < int(st.counts.size) < 1300  # past one prefix size, with merges
    for got, want in zip(st.counts, whole, strict=True):
        np.testing.assert_array_equal(got, want)
    with pytest.raises(InputError, match="search_rows"):
        counter.insert(st.counts, jnp.zeros(6), jnp.zeros(1), jax.random.PRNGKey(0),
                       search_rows=1024)  # fmt: skip
    with pytest.raises(InputError, match="search_rows"):
        counter.insert(whole, jnp.zeros(6), jnp.zeros(1), jax.random.PRNGKey(0), search_rows=8)


def test_task_learner_trains_on_logged_task_rewards_like_the_plain_agent():
    """DEEP's task DDQN, given the same init and batches, ends exactly where DDQN alone does,
    and evaluation (``deterministic``) acts with that task policy alone."""
    from frugalrl.agents import get_agent
    from frugalrl.core.replay import ReplayBuffer
    from frugalrl.envs.gridworld import encode

    size, spec = 5, EnvSpec(obs_dim=10, num_actions=4)
    tc = DDQNConfig(
        hidden=(16,), warmup_steps=8, batch_size=8, target_update_period=3, updates_per_step=2
    )
    dc = DEEPConfig(hidden=(8,), batch_size=8, warmup_steps=8, updates_per_step=3)
    m = deep("ddqn", TabularCounter(25, 4, state_index), task_config=tc, config=dc)
    st = m.init(jax.random.PRNGKey(0), spec)
    ddqn = get_agent("ddqn")
    alone = ddqn.init(jax.random.split(jax.random.PRNGKey(0))[0], spec, tc)
    rng = np.random.default_rng(0)
    replay = ReplayBuffer.for_spec(spec, 64)
    for i in range(40):
        x, y, a = (int(v) for v in rng.integers(0, [size, size, 4]))
        r = float(x == y == size - 1)
        st, logged = m.observe_transition(st, encode((x, y), size), a, r, jax.random.PRNGKey(i))
        assert logged == r
        replay.add(encode((x, y), size), a, logged, encode((min(x + 1, 4), y), size), 0.0, 0.0)
    key = jax.random.PRNGKey(7)
    for _ in range(5):
        key, k_s, k_u = jax.random.split(key, 3)
        st = m.learn(st, replay, k_s, k_u, step=40, episodes_done=1).state
        k_t = jax.random.split(k_s)[0]
        batch = replay.sample_many(k_t, tc.updates_per_step, tc.batch_size)
        alone, _ = ddqn.update_many(alone, batch, k_u)
    assert int(st.task.step) == int(alone.step) == 10
    for a, b in zip(jax.tree.leaves(st.task.q), jax.tree.leaves(alone.q), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    obs = jnp.asarray(np.stack([encode((x, y), size) for x in range(size) for y in range(size)]))
    greedy = ddqn.act(alone, obs, key, True)
    got = jnp.stack([m.act(st, o, jax.random.PRNGKey(i), True) for i, o in enumerate(obs)])
    np.testing.assert_array_equal(got, greedy)
