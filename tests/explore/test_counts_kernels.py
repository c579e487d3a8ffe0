"""The chunked, factorised kernel-count queries against a float64 numpy brute force.

Every query path of :class:`KernelCounter` (matmul or direct kernel factors, one chunk
or a ``scan`` over chunks with a remainder, shared or per-state candidates, one state or
many) is compared with the direct float64 sum ``sum_i w_i exp(-|x - x_i|^2 / 2)`` on
tables that went through merges and evictions, and on states far from the origin.
"""

from functools import cache

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.explore import KernelCounter, brute_force_counts
from frugalrl.explore import counts as counts_mod

RTOL = 3e-5  # float32 tolerance of the counts (the cancellation-free reference is float64)


def _ref(counter, state, obs, action):
    return brute_force_counts(counter, state, np.asarray(obs), np.asarray(action))


def _ref_grid(counter, state, obs, cand):
    m, k = len(obs), len(cand)
    rows = _ref(counter, state, np.repeat(obs, k, 0), np.tile(cand, (m, 1)))
    return rows.reshape(m, k)


def _ref_per_state(counter, state, obs, cand):
    m, k = cand.shape[:2]
    rows = _ref(counter, state, np.repeat(obs, k, 0), cand.reshape(m * k, -1))
    return rows.reshape(m, k)


@pytest.fixture(params=["default", "all_matmul", "all_direct"])
def path(request, monkeypatch):
    """Force the kernel-factor path and small chunks (scan + remainder) in every query."""
    monkeypatch.setattr(counts_mod, "_CHUNK_ENTRIES", 2**9)
    monkeypatch.setattr(counts_mod, "_MIN_CHUNK", 8)
    if request.param == "all_matmul":
        monkeypatch.setattr(counts_mod, "_DIRECT_MAX_DIM", 0)
        monkeypatch.setattr(counts_mod, "_MATMUL_MIN_ROWS", 1)
    elif request.param == "all_direct":
        monkeypatch.setattr(counts_mod, "_DIRECT_MAX_DIM", 10**6)
    return request.param


def _filled(counter, n, seed, centre=0.0, spread=1.0):
    """A table after ``n`` insertions with exact duplicates (merges) and, when ``n``
    exceeds the capacity, evictions; and the inserted states and actions."""
    rng = np.random.default_rng(seed)
    s = (centre + spread * rng.uniform(-1, 1, (n, counter.obs_dim))).astype(np.float32)
    a = rng.uniform(-1, 1, (n, counter.action_dim)).astype(np.float32)
    s[::4] = s[1::4][: len(s[::4])]
    a[::4] = a[1::4][: len(a[::4])]
    state = jax.jit(counter.insert_batch)(counter.init(), s, a, jax.random.PRNGKey(3))
    return state, s, a


@cache
def _merged_table(capacity):
    counter = KernelCounter(
        (-1.0,) * 12, (1.0,) * 12, (-1.0,) * 3, (1.0,) * 3, capacity=capacity,
        state_bandwidth=0.4, merge_threshold=0.9,
    )  # fmt: skip
    return (counter, *_filled(counter, 150, 0))


@cache
def _far_table():
    counter = KernelCounter(
        (-1.0,) * 24, (1.0,) * 24, (-1.0,) * 6, (1.0,) * 6, capacity=256,
        state_bandwidth=0.3, merge_threshold=0.95,
    )  # fmt: skip
    return (counter, *_filled(counter, 200, 1, centre=18.0, spread=0.6))


@pytest.mark.parametrize("capacity", [61, 64])  # a remainder chunk, or none
def test_queries_match_float64_after_merges_and_evictions(path, capacity):
    counter, state, s, a = _merged_table(capacity)
    rng = np.random.default_rng(0)
    assert int(state.size) == capacity  # full: later insertions evicted entries
    assert float(state.inserted) == 150
    np.testing.assert_allclose(float(state.weights.sum()), 150, rtol=1e-5)
    assert np.any(np.asarray(state.weights) > 1.5)  # merges happened
    # queries near the stored entries (counts of order 1) and random ones
    obs = np.concatenate([s[-10:], rng.uniform(-1, 1, (10, 12))]).astype(np.float32)
    act = np.concatenate([a[-10:], rng.uniform(-1, 1, (10, 3))]).astype(np.float32)
    cand = rng.uniform(-1, 1, (7, 3)).astype(np.float32)
    per = rng.uniform(-1, 1, (20, 5, 3)).astype(np.float32)

    pairs, grid, per_state = (jax.jit(q) for q in (counter.pairs, counter.grid, counter.per_state))
    got = pairs(state, obs, act)
    np.testing.assert_allclose(got, _ref(counter, state, obs, act), rtol=RTOL, atol=1e-30)
    assert np.max(np.asarray(got)) > 0.5
    want = _ref_grid(counter, state, obs, cand)
    np.testing.assert_allclose(grid(state, obs, cand), want, rtol=RTOL, atol=1e-30)
    # fewer states than candidates, and one state (the behaviour policy's query)
    np.testing.assert_allclose(grid(state, obs[:3], cand), want[:3], rtol=RTOL, atol=1e-30)
    np.testing.assert_allclose(grid(state, obs[:1], cand), want[:1], rtol=RTOL, atol=1e-30)
    want_per = _ref_per_state(counter, state, obs, per)
    np.testing.assert_allclose(per_state(state, obs, per), want_per, rtol=RTOL, atol=1e-30)


def test_states_far_from_the_origin_stay_exact(path):
    """Keys ~ 30 bandwidths from the origin in 24 dims: without re-centring the queries,
    ``|x|^2 + |y|^2 - 2 x.y`` would cancel away ~1e-3 of every count in float32."""
    counter, state, s, a = _far_table()
    rng = np.random.default_rng(1)
    obs = (18.0 + 0.6 * rng.uniform(-1, 1, (16, 24))).astype(np.float32)
    obs[:4] = s[:4]
    act = rng.uniform(-1, 1, (16, 6)).astype(np.float32)
    cand = rng.uniform(-1, 1, (9, 6)).astype(np.float32)
    pairs, grid, per_state = (jax.jit(q) for q in (counter.pairs, counter.grid, counter.per_state))
    np.testing.assert_allclose(
        pairs(state, obs, act), _ref(counter, state, obs, act), rtol=RTOL, atol=1e-30
    )
    want = _ref_grid(counter, state, obs, cand)
    assert np.max(want) > 0.1  # realistic counts, not only tails
    np.testing.assert_allclose(grid(state, obs, cand), want, rtol=RTOL, atol=1e-30)
    per = np.broadcast_to(cand, (16, 9, 6))
    np.testing.assert_allclose(per_state(state, obs, per), want, rtol=RTOL, atol=1e-30)


def test_state_only_counts_and_empty_queries(path):
    counter = KernelCounter((-1.0,) * 10, (1.0,) * 10, capacity=40, state_bandwidth=0.5)
    state, s, _ = _filled(counter, 60, 2)
    rng = np.random.default_rng(2)
    obs = np.concatenate([s[:5], rng.uniform(-1, 1, (9, 10))]).astype(np.float32)
    none = np.zeros((14, 0), np.float32)
    want = _ref(counter, state, obs, none)
    pairs, grid, per_state = (jax.jit(q) for q in (counter.pairs, counter.grid, counter.per_state))
    np.testing.assert_allclose(pairs(state, obs, none), want, rtol=RTOL, atol=1e-30)
    got = grid(state, obs, jnp.zeros((4, 0)))
    np.testing.assert_allclose(got, np.repeat(want[:, None], 4, 1), rtol=RTOL, atol=1e-30)
    assert per_state(state, obs, jnp.zeros((14, 3, 0))).shape == (14, 3)
    action_counter = KernelCounter((-1.0,) * 10, (1.0,) * 10, (-1.0,), (1.0,), capacity=8)
    table = action_counter.init()
    assert action_counter.grid(table, jnp.zeros((0, 10)), jnp.zeros((5, 1))).shape == (0, 5)
    assert action_counter.pairs(table, jnp.zeros((0, 10)), jnp.zeros((0, 1))).shape == (0,)


def test_polynomial_exp2_is_float32_exact():
    z = np.concatenate([np.linspace(-126.0, 0.0, 200_001), [-1e-30, 0.0]]).astype(np.float32)
    got = np.asarray(jax.jit(counts_mod._exp2_nonpositive)(z), np.float64)
    want = np.exp2(z.astype(np.float64))
    normal = want > 1.2e-38
    assert np.max(np.abs(got[normal] - want[normal]) / want[normal]) < 2e-7
    edge = np.asarray([1e-3, 5.0, -126.9, -127.0, -300.0, -np.inf], np.float32)
    np.testing.assert_array_equal(
        np.asarray(counts_mod._exp2_nonpositive(edge)), [1, 1, 0, 0, 0, 0]
    )
