"""Kernel and tabular counts against brute-force float64 references."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.explore import KernelCounter, TabularCounter, rule_of_thumb_bandwidth


class RefTable:
    """Float64 numpy re-implementation of App. 3.B.1 (same eviction slots as the counter)."""

    def __init__(self, counter):
        self.c = counter
        self.keys = []  # normalised [s~, a~] / bandwidth, float64
        self.w = []

    def key(self, s, a):
        c = self.c
        s = (np.asarray(s, np.float64) - c.obs_low) / (np.subtract(c.obs_high, c.obs_low)) - 0.5
        a = (np.asarray(a, np.float64) - c.action_low) / np.subtract(c.action_high, c.action_low)
        return np.concatenate([s / c.bandwidth, (a - 0.5) / c.action_bandwidth])

    def insert(self, s, a, key):
        x = self.key(s, a)
        if self.keys:
            sims = np.exp(-0.5 * ((np.asarray(self.keys) - x) ** 2).sum(-1))
            order = np.argsort(-sims, kind="stable")[: self.c.merge_candidates]
            match = [i for i in order if sims[i] > self.c.merge_threshold]
            if match:
                for i in match:
                    self.w[i] += 1.0 / len(match)
                return
        if len(self.keys) < self.c.capacity:
            self.keys.append(x)
            self.w.append(1.0)
        else:
            slot = int(self.c.eviction_slot(key))
            ev = self.w[slot]
            self.w = [w + ev / (self.c.capacity - 1) for w in self.w]
            self.keys[slot] = x
            self.w[slot] = 1.0

    def count(self, s, a):
        x = np.stack([self.key(si, ai) for si, ai in zip(s, a, strict=True)])
        k = np.exp(-0.5 * ((x[:, None] - np.asarray(self.keys)[None]) ** 2).sum(-1))
        return k @ np.asarray(self.w)


def _counter(**kw):
    return KernelCounter((-1.0,) * 3, (1.0,) * 3, (-1.0,) * 2, (1.0,) * 2, **kw)


@pytest.mark.parametrize("capacity,threshold", [(48, 0.95), (16, 0.5)])
def test_kernel_counts_exact_after_merges_and_evictions(capacity, threshold):
    counter = _counter(capacity=capacity, state_bandwidth=0.3, merge_threshold=threshold)
    rng = np.random.default_rng(0)
    n = 70
    s = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
    s[::5] = s[1::5][: len(s[::5])]  # exact duplicates force merges
    a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
    a[::5] = a[1::5][: len(a[::5])]
    key = jax.random.PRNGKey(1)
    state = jax.jit(counter.insert_batch)(counter.init(), s, a, key)
    ref = RefTable(counter)
    for si, ai, ki in zip(s, a, jax.random.split(key, n), strict=True):
        ref.insert(si, ai, ki)
    assert int(state.size) == len(ref.keys) <= capacity
    np.testing.assert_allclose(float(state.weights.sum()), n, rtol=1e-5)
    assert float(state.inserted) == n
    qs = rng.uniform(-1, 1, (30, 3)).astype(np.float32)
    qa = rng.uniform(-1, 1, (30, 2)).astype(np.float32)
    want = ref.count(np.concatenate([qs, s[:5]]), np.concatenate([qa, a[:5]]))
    got = counter.pairs(state, np.concatenate([qs, s[:5]]), np.concatenate([qa, a[:5]]))
    np.testing.assert_allclose(np.asarray(got), want, rtol=1e-4, atol=1e-6)
    # grid (shared candidates) and per-state queries agree with the pair query
    grid = counter.grid(state, qs[:4], qa[:6])
    per = counter.per_state(state, qs[:4], np.broadcast_to(qa[:6], (4, 6, 2)))
    pair = ref.count(np.repeat(qs[:4], 6, 0), np.tile(qa[:6], (4, 1))).reshape(4, 6)
    np.testing.assert_allclose(np.asarray(grid), pair, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(np.asarray(per), pair, rtol=1e-4, atol=1e-6)


def test_visit_adds_one_and_merge_and_capacity_one():
    counter = _counter(capacity=1, state_bandwidth=0.2)
    st = counter.init()
    s, a = jnp.zeros(3), jnp.zeros(2)
    st = counter.insert(st, s, a, jax.random.PRNGKey(0))
    assert float(counter.pairs(st, s[None], a[None])[0]) == pytest.approx(1.0)
    st = counter.insert(st, s, a, jax.random.PRNGKey(1))  # duplicate: merged
    assert float(counter.pairs(st, s[None], a[None])[0]) == pytest.approx(2.0)
    far = jnp.ones(3)
    st = counter.insert(st, far, a, jax.random.PRNGKey(2))  # evicts; weight kept
    assert float(st.weights.sum()) == pytest.approx(3.0)


def test_rule_of_thumb_and_bad_input():
    assert rule_of_thumb_bandwidth(2, 1) == pytest.approx(0.3)
    h = _counter(capacity=2**15).bandwidth
    assert h == pytest.approx(0.3 * (4 / 5) ** (1 / 7) * (2**15) ** (-1 / 7))
    with pytest.raises(InputError, match="obs_high"):
        KernelCounter((0.0,), (0.0,))
    with pytest.raises(InputError, match="obs_low"):
        KernelCounter((), ())
    with pytest.raises(InputError, match="obs_low"):
        KernelCounter((-np.inf,), (1.0,))
    with pytest.raises(InputError, match="state_bandwidth"):
        _counter(state_bandwidth=0.0)
    with pytest.raises(InputError, match="capacity"):
        _counter(capacity=0)
    counter = _counter()
    with pytest.raises(InputError, match="obs"):
        counter.insert(
            counter.init(), jnp.array([np.nan, 0, 0]), jnp.zeros(2), jax.random.PRNGKey(0)
        )


def test_tabular_counts():
    counter = TabularCounter(5, 2)
    st = counter.init()
    obs = jnp.array([[0], [3], [3], [4]])
    act = jnp.array([1, 0, 0, 1])
    st = counter.insert_batch(st, obs, act, jax.random.PRNGKey(0))
    st = counter.insert(st, jnp.array([0]), jnp.array(1), jax.random.PRNGKey(0))
    assert float(st.inserted) == 5 == float(st.table.sum())
    np.testing.assert_array_equal(counter.pairs(st, obs, act), [2, 2, 2, 1])
    np.testing.assert_array_equal(counter.grid(st, jnp.array([[3]]), jnp.array([0, 1])), [[2, 0]])
    np.testing.assert_array_equal(counter.state_visits(st), [2, 0, 0, 2, 1])


def test_query_views_give_the_full_table_counts_while_it_fills():
    import jax
    import jax.numpy as jnp
    import numpy as np

    from frugalrl.explore import KernelCounter

    counter = KernelCounter(
        (-1.0,) * 3, (1.0,) * 3, (-1.0,), (1.0,), capacity=64, state_bandwidth=0.3,
        merge_threshold=0.99,
    )  # fmt: skip
    rows_for = [counter.query_rows(n, min_rows=8) for n in (0, 1, 8, 9, 33, 64)]
    assert rows_for == [8, 8, 8, 16, 64, 64]
    rng = np.random.default_rng(0)
    s, a = rng.uniform(-1, 1, (20, 3)), rng.uniform(-1, 1, (20, 1))
    st = counter.insert_batch(counter.init(), s, a, jax.random.PRNGKey(0))
    rows = counter.query_rows(int(st.size), min_rows=8)
    view = counter.view(st, rows)
    assert view.weights.shape == (rows,) and int(st.size) <= rows < 64
    obs, act = jnp.asarray(rng.uniform(-1, 1, (5, 3))), jnp.asarray(rng.uniform(-1, 1, (5, 1)))
    cand = jnp.asarray(rng.uniform(-1, 1, (7, 1)))
    for query, args in ((counter.pairs, (obs, act)), (counter.grid, (obs, cand))):
        np.testing.assert_allclose(query(view, *args), query(st, *args), rtol=1e-6)
    assert counter.view(st, 64) is st
