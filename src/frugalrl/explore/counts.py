"""Visit counts and kernel pseudo-counts (thesis §3.4.1, App. 3.B; SPEC §1.A, §5).

Two counters share one interface (frozen, hashable configs; the counts live in a pytree
state so everything jits):

* :class:`TabularCounter` — exact visit counts ``N(s, a)`` of a discrete problem
  (App. 3.B.2: the grid-world uses tabular counts).
* :class:`KernelCounter` — kernel pseudo-counts ``N(x) = sum_i w_i k(x, x_i)`` over
  normalised keys ``x = [s~, a~]`` (eq. 3.7, 3.8) with the max-1 diagonal Gaussian kernel
  ``k(x, x_i) = exp(-1/2 (x - x_i)^T Sigma^-1 (x - x_i))`` (eq. 3.6). The state
  bandwidth follows the rule of thumb (eq. 3.9-3.10), the action variance is 1. New keys
  whose kernel with some of their ``merge_candidates`` most similar entries exceeds
  ``merge_threshold`` are merged (App. 3.B.1: ``1/|M|`` added to each match; the authors
  compared with the 16 most similar entries). A full table evicts a uniformly random
  entry and redistributes its weight uniformly over the others, so the total count always
  equals the number of insertions.

Every counter has ``init() -> state``, ``insert(state, obs, action, key)`` (one
transition), ``insert_batch`` (a ``lax.scan`` of ``insert``), ``pairs(state, obs, action)
-> (M,)`` (counts at ``M`` pairs), ``grid(state, obs, actions) -> (M, K)`` (``M`` states
times ``K`` candidate actions shared by every state) and ``per_state(state, obs, actions)
-> (M, K)`` (``K`` candidates per state).

Speed: the Gaussian kernel factorises over state and action dimensions,
``k([s, a], x_i) = k_s(s, s_i) k_a(a, a_i)``, so the state part is computed once per
state and shared by all its actions. ``grid`` is then one ``(M, T) @ (T, K)`` matmul of
``w_i k_s`` against ``k_a`` (T = table entries) — DEEP's query pattern of 128 next states
times 64 uniform candidates on a full 2^15 table (see ``benchmarks/counts.py``). Squared
distances use ``|x|^2 + |y|^2 - 2 x.y`` on centred, bandwidth-scaled keys (float32).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.errors import InputError

Array = jax.Array


def rule_of_thumb_bandwidth(dim: int, n: int, spread: float = 0.3) -> float:
    """Per-dimension Gaussian kernel bandwidth (a standard deviation), thesis eq. 3.9-3.10.

    ``h = spread * (4 / (d + 2))^(1 / (d + 4)) * n^(-1 / (d + 4))`` (Henderson & Parmeter
    2012's rule of thumb with the data spread ``sigma_j ~ 0.3`` of App. 3.B). The kernel
    variance of each state dimension is ``h^2``.

    Args:
      dim: data dimension ``d`` (the state dimension).
      n: number of data points the rule assumes.
      spread: assumed per-dimension spread of the normalised data.

    Returns:
      The bandwidth ``h > 0``.
    """
    if not isinstance(dim, int) or dim < 1:
        raise InputError(f"dim: must be a positive integer, got {dim!r}")
    if not isinstance(n, int) or n < 1:
        raise InputError(f"n: must be a positive integer, got {n!r}")
    if not spread > 0:
        raise InputError(f"spread: must be positive, got {spread!r}")
    return float(spread * (4.0 / (dim + 2)) ** (1.0 / (dim + 4)) * n ** (-1.0 / (dim + 4)))


def _is_concrete(x: Any) -> bool:
    return not isinstance(x, jax.core.Tracer)


def check_finite(x: Any, name: str) -> None:
    """Raise InputError if a concrete array has NaN/inf (no-op on traced values)."""
    if _is_concrete(x):
        arr = np.asarray(x)
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0].tolist()
            raise InputError(f"{name}: contains NaN or inf (first at index {bad})")


def _sqdist(x: Array, y: Array) -> Array:
    """``|x_m - y_i|^2`` for ``x (M, d)``, ``y (T, d)`` via one matmul, clamped at 0."""
    d = jnp.sum(x * x, axis=-1)[:, None] + jnp.sum(y * y, axis=-1)[None, :] - 2.0 * (x @ y.T)
    return jnp.maximum(d, 0.0)


class KernelCountState(NamedTuple):
    """The kernel count table (a pytree).

    Fields:
      state_keys: ``(T, d_s)`` normalised, centred, bandwidth-scaled state keys.
      action_keys: ``(T, d_a)`` scaled action keys (``d_a = 0`` for state-only counts).
      weights: ``(T,)`` weight of each entry; 0 for empty slots.
      size: int32 number of filled entries.
      inserted: float32 number of insertions so far (equals ``weights.sum()``).
    """

    state_keys: Array
    action_keys: Array
    weights: Array
    size: Array
    inserted: Array


def _as_tuple(value: Any, name: str) -> tuple[float, ...]:
    if value is None:
        raise InputError(f"{name}: bounds are required (per-task observation/action bounds)")
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: bounds must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class KernelCounter:
    """Kernel pseudo-counts over ``[s, a]`` (thesis eq. 3.6-3.10, App. 3.B.1).

    Keys (eq. 3.7, SPEC §5): ``s~ = (s - low) / (high - low)`` per dimension (and the same
    for actions); the kernel has standard deviation ``state_bandwidth`` on every state
    dimension and ``action_bandwidth`` on every action dimension.
    """

    obs_low: tuple[float, ...]
    """Per-dimension lower observation bounds of the task (eq. 3.7)."""
    obs_high: tuple[float, ...]
    """Per-dimension upper observation bounds; must exceed ``obs_low``."""
    action_low: tuple[float, ...] = ()
    """Lower action bounds; empty for state-only counts."""
    action_high: tuple[float, ...] = ()
    """Upper action bounds."""
    capacity: int = 2**15
    """Table size; a full table evicts uniformly at random (App. 3.B.1: 2^15)."""
    state_bandwidth: float | None = None
    """Kernel std of each normalised state dim; ``None`` = rule of thumb (eq. 3.10)."""
    action_bandwidth: float = 1.0
    """Kernel std of each normalised action dim (App. 3.B: variance 1)."""
    bandwidth_samples: int | None = None
    """``n`` of the rule of thumb (eq. 3.10); ``None`` = ``capacity`` (thesis silent)."""
    merge_threshold: float = 0.95
    """Merge a new key into existing entries with kernel above this (App. 3.B.1: 0.95;
    the authors used 0.9 for ball_in_cup/reacher/hallway and 0.5 for finger/walker)."""
    merge_candidates: int = 16
    """How many most similar entries a new key is compared with (authors: 16)."""

    def __post_init__(self) -> None:
        low = _as_tuple(self.obs_low, "obs_low")
        high = _as_tuple(self.obs_high, "obs_high")
        if len(low) == 0:
            raise InputError("obs_low: bounds are required (per-task observation bounds)")
        if len(low) != len(high):
            raise InputError(f"obs_high: length {len(high)} differs from obs_low ({len(low)})")
        if any(h <= lo for lo, h in zip(low, high, strict=True)):
            raise InputError(f"obs_high: must exceed obs_low in every dim, got {low} / {high}")
        alow = _as_tuple(self.action_low, "action_low")
        ahigh = _as_tuple(self.action_high, "action_high")
        if len(alow) != len(ahigh):
            raise InputError(
                f"action_high: length {len(ahigh)} differs from action_low ({len(alow)})"
            )
        if any(h <= lo for lo, h in zip(alow, ahigh, strict=True)):
            raise InputError(
                f"action_high: must exceed action_low in every dim, got {alow} / {ahigh}"
            )
        object.__setattr__(self, "obs_low", low)
        object.__setattr__(self, "obs_high", high)
        object.__setattr__(self, "action_low", alow)
        object.__setattr__(self, "action_high", ahigh)
        if not isinstance(self.capacity, int) or isinstance(self.capacity, bool):
            raise InputError(f"capacity: must be an integer >= 1, got {self.capacity!r}")
        if self.capacity < 1:
            raise InputError(f"capacity: must be >= 1, got {self.capacity!r}")
        if self.state_bandwidth is not None and not self.state_bandwidth > 0:
            raise InputError(f"state_bandwidth: must be positive, got {self.state_bandwidth!r}")
        if not self.action_bandwidth > 0:
            raise InputError(f"action_bandwidth: must be positive, got {self.action_bandwidth!r}")
        if self.bandwidth_samples is not None and (
            not isinstance(self.bandwidth_samples, int) or self.bandwidth_samples < 1
        ):
            raise InputError(
                f"bandwidth_samples: must be a positive integer, got {self.bandwidth_samples!r}"
            )
        if not 0.0 < self.merge_threshold <= 1.0:
            raise InputError(f"merge_threshold: must be in (0, 1], got {self.merge_threshold!r}")
        if not isinstance(self.merge_candidates, int) or self.merge_candidates < 1:
            raise InputError(
                f"merge_candidates: must be a positive integer, got {self.merge_candidates!r}"
            )

    @classmethod
    def from_spaces(cls, observation_space: Any, action_space: Any = None, **kwargs: Any) -> Any:
        """A counter with the bounds of Gymnasium Box spaces (they must be finite).

        Args:
          observation_space: a Box with finite bounds.
          action_space: a Box (or ``None`` for state-only counts).
          **kwargs: the other :class:`KernelCounter` fields.

        Returns:
          A :class:`KernelCounter`.
        """
        a_low = () if action_space is None else tuple(np.ravel(action_space.low))
        a_high = () if action_space is None else tuple(np.ravel(action_space.high))
        return cls(
            tuple(np.ravel(observation_space.low)),
            tuple(np.ravel(observation_space.high)),
            a_low,
            a_high,
            **kwargs,
        )

    @property
    def obs_dim(self) -> int:
        """State dimension ``d_s``."""
        return len(self.obs_low)

    @property
    def action_dim(self) -> int:
        """Action dimension ``d_a`` (0 for state-only counts)."""
        return len(self.action_low)

    @property
    def bandwidth(self) -> float:
        """The state bandwidth in use (explicit or eq. 3.10)."""
        if self.state_bandwidth is not None:
            return float(self.state_bandwidth)
        n = self.capacity if self.bandwidth_samples is None else self.bandwidth_samples
        return rule_of_thumb_bandwidth(self.obs_dim, n)

    # ----- keys -----
    def state_key(self, obs: Array) -> Array:
        """Normalised (eq. 3.7), centred and bandwidth-scaled state key ``(..., d_s)``."""
        low = jnp.asarray(self.obs_low, jnp.float32)
        high = jnp.asarray(self.obs_high, jnp.float32)
        s = (jnp.asarray(obs, jnp.float32) - low) / (high - low) - 0.5
        return s / self.bandwidth

    def action_key(self, action: Array) -> Array:
        """Scaled action key ``(..., d_a)``."""
        a = jnp.asarray(action, jnp.float32)
        if self.action_dim == 0:
            return jnp.zeros((*a.shape[:-1], 0), jnp.float32) if a.ndim else jnp.zeros((0,))
        low = jnp.asarray(self.action_low, jnp.float32)
        high = jnp.asarray(self.action_high, jnp.float32)
        return ((a - low) / (high - low) - 0.5) / self.action_bandwidth

    # ----- state -----
    def init(self) -> KernelCountState:
        """An empty table."""
        c = self.capacity
        return KernelCountState(
            state_keys=jnp.zeros((c, self.obs_dim), jnp.float32),
            action_keys=jnp.zeros((c, self.action_dim), jnp.float32),
            weights=jnp.zeros((c,), jnp.float32),
            size=jnp.zeros((), jnp.int32),
            inserted=jnp.zeros((), jnp.float32),
        )

    def eviction_slot(self, key: Array) -> Array:
        """The slot a full table evicts for an insertion with PRNG ``key`` (uniform)."""
        return jax.random.randint(key, (), 0, self.capacity)

    def insert(self, state: KernelCountState, obs: Array, action: Array, key: Array) -> Any:
        """Add one visit of ``(s, a)`` (App. 3.B.1: merge duplicates, evict when full).

        Args:
          state: count table.
          obs: ``(d_s,)`` state.
          action: ``(d_a,)`` action (ignored for state-only counts).
          key: PRNG key choosing the evicted slot when the table is full.

        Returns:
          The new table; its total weight grew by exactly 1.
        """
        check_finite(obs, "obs")
        check_finite(action, "action")
        sk = self.state_key(obs)
        ak = self.action_key(jnp.reshape(jnp.asarray(action, jnp.float32), (self.action_dim,)))
        valid = jnp.arange(self.capacity) < state.size
        d2 = jnp.sum((state.state_keys - sk) ** 2, axis=-1) + jnp.sum(
            (state.action_keys - ak) ** 2, axis=-1
        )
        sims = jnp.where(valid, jnp.exp(-0.5 * d2), -1.0)
        m = min(self.merge_candidates, self.capacity)
        top, idx = jax.lax.top_k(sims, m)
        match = top > self.merge_threshold
        n_match = jnp.sum(match)

        def merge(s: KernelCountState) -> KernelCountState:
            add = jnp.where(match, 1.0 / jnp.maximum(n_match, 1), 0.0)
            return s._replace(weights=s.weights.at[idx].add(add))

        def append(s: KernelCountState) -> KernelCountState:
            full = s.size >= self.capacity
            slot = jnp.where(full, self.eviction_slot(key), s.size)
            evicted = jnp.where(full, s.weights[slot], 0.0)
            if self.capacity > 1:
                weights = s.weights + evicted / (self.capacity - 1)
                new_weight: Any = 1.0
            else:  # nobody to redistribute to: the new entry keeps the evicted weight
                weights = s.weights
                new_weight = 1.0 + evicted
            return s._replace(
                state_keys=s.state_keys.at[slot].set(sk),
                action_keys=s.action_keys.at[slot].set(ak),
                weights=weights.at[slot].set(new_weight),
                size=jnp.minimum(s.size + 1, self.capacity).astype(jnp.int32),
            )

        new = jax.lax.cond(n_match > 0, merge, append, state)
        return new._replace(inserted=state.inserted + 1.0)

    def insert_batch(self, state: KernelCountState, obs: Array, action: Array, key: Array) -> Any:
        """Insert ``N`` visits in order (``lax.scan`` of :meth:`insert`).

        Args:
          state: count table.
          obs: ``(N, d_s)``.
          action: ``(N, d_a)``.
          key: PRNG key; row ``n`` uses ``jax.random.split(key, N)[n]``.

        Returns:
          The new table.
        """
        check_finite(obs, "obs")
        check_finite(action, "action")
        obs = jnp.asarray(obs, jnp.float32)
        action = jnp.reshape(jnp.asarray(action, jnp.float32), (obs.shape[0], self.action_dim))
        keys = jax.random.split(key, obs.shape[0])

        def body(s: KernelCountState, xs: tuple[Array, Array, Array]) -> tuple[Any, None]:
            return self.insert(s, xs[0], xs[1], xs[2]), None

        state, _ = jax.lax.scan(body, state, (obs, action, keys))
        return state

    # ----- query views -----
    def query_rows(self, size: int, min_rows: int = 1024) -> int:
        """Table rows a query must cover when ``size`` slots are filled.

        Slots fill in order and empty ones weigh 0, so queries over the first
        ``query_rows(size)`` rows equal queries over the whole table. The number is a
        power of two (at least ``min_rows``, at most ``capacity``) so that a growing table
        recompiles a jitted query only a handful of times.
        """
        rows = max(int(min_rows), 1 << max(int(size) - 1, 0).bit_length())
        return min(rows, self.capacity)

    def view(self, state: KernelCountState, rows: int) -> KernelCountState:
        """The first ``rows`` slots, for queries only (``pairs``, ``grid``, ``per_state``).

        Exact whenever ``rows >= size`` (see :meth:`query_rows`); never insert into a view.
        """
        if rows >= self.capacity:
            return state
        return state._replace(
            state_keys=state.state_keys[:rows],
            action_keys=state.action_keys[:rows],
            weights=state.weights[:rows],
        )

    # ----- queries -----
    def _state_part(self, state: KernelCountState, obs: Array) -> Array:
        """``w_i k_s(s_m, s_i)``: ``(M, T)``."""
        sk = self.state_key(obs)
        return state.weights[None, :] * jnp.exp(-0.5 * _sqdist(sk, state.state_keys))

    def pairs(self, state: KernelCountState, obs: Array, action: Array) -> Array:
        """Pseudo-counts ``N([s_m, a_m])`` at ``M`` pairs (eq. 3.8).

        Args:
          state: count table.
          obs: ``(M, d_s)``.
          action: ``(M, d_a)``.

        Returns:
          ``(M,)`` counts.
        """
        check_finite(obs, "obs")
        obs = jnp.asarray(obs, jnp.float32)
        sk = self.state_key(obs)
        d2 = _sqdist(sk, state.state_keys)
        if self.action_dim:
            ak = self.action_key(jnp.reshape(action, (obs.shape[0], self.action_dim)))
            d2 = d2 + _sqdist(ak, state.action_keys)
        return jnp.exp(-0.5 * d2) @ state.weights

    def grid(self, state: KernelCountState, obs: Array, actions: Array) -> Array:
        """Counts at every ``(s_m, a_k)``: ``M`` states times ``K`` shared candidate actions.

        ``N(s_m, a_k) = sum_i [w_i k_s(s_m, s_i)] k_a(a_k, a_i)``: one ``(M, T) @ (T, K)``.

        Args:
          state: count table.
          obs: ``(M, d_s)``.
          actions: ``(K, d_a)`` candidates shared by every state.

        Returns:
          ``(M, K)`` counts.
        """
        check_finite(obs, "obs")
        u = self._state_part(state, jnp.asarray(obs, jnp.float32))
        if not self.action_dim:
            return jnp.broadcast_to(jnp.sum(u, axis=-1)[:, None], (u.shape[0], actions.shape[0]))
        ak = self.action_key(jnp.reshape(actions, (-1, self.action_dim)))
        ka = jnp.exp(-0.5 * _sqdist(ak, state.action_keys))  # (K, T)
        return u @ ka.T

    def per_state(self, state: KernelCountState, obs: Array, actions: Array) -> Array:
        """Counts at ``K`` candidate actions per state (the state part shared per state).

        Args:
          state: count table.
          obs: ``(M, d_s)``.
          actions: ``(M, K, d_a)``.

        Returns:
          ``(M, K)`` counts.
        """
        check_finite(obs, "obs")
        obs = jnp.asarray(obs, jnp.float32)
        u = self._state_part(state, obs)  # (M, T)
        if not self.action_dim:
            return jnp.broadcast_to(jnp.sum(u, axis=-1)[:, None], actions.shape[:2])
        ak = self.action_key(jnp.reshape(actions, (obs.shape[0], -1, self.action_dim)))

        def one(ui: Array, aki: Array) -> Array:
            return jnp.exp(-0.5 * _sqdist(aki, state.action_keys)) @ ui

        return jax.lax.map(lambda xs: one(*xs), (u, ak))


class TabularCountState(NamedTuple):
    """Tabular counts (a pytree).

    Fields:
      table: ``(num_states, num_actions)`` float32 visit counts.
      inserted: float32 number of insertions.
    """

    table: Array
    inserted: Array


def _identity_index(obs: Array) -> Array:
    return jnp.asarray(obs, jnp.int32).reshape(jnp.shape(obs)[: max(jnp.ndim(obs) - 1, 0)])


@dataclass(frozen=True)
class TabularCounter:
    """Exact visit counts ``N(s, a)`` of a finite problem (App. 3.B.2)."""

    num_states: int
    """Number of states."""
    num_actions: int
    """Number of actions."""
    state_index: Callable[[Array], Array] | None = None
    """Jittable ``obs (..., d) -> (...) int`` state index (a module-level function);
    ``None``: observations are ``(..., 1)`` integer indices."""

    def __post_init__(self) -> None:
        for name in ("num_states", "num_actions"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise InputError(f"{name}: must be a positive integer, got {v!r}")

    def index(self, obs: Array) -> Array:
        """State indices of ``obs``."""
        fn = _identity_index if self.state_index is None else self.state_index
        return jnp.asarray(fn(obs), jnp.int32)

    def init(self) -> TabularCountState:
        """All-zero counts."""
        return TabularCountState(
            jnp.zeros((self.num_states, self.num_actions), jnp.float32), jnp.zeros((), jnp.float32)
        )

    def insert(self, state: TabularCountState, obs: Array, action: Array, key: Array) -> Any:
        """Count one visit of ``(s, a)`` (``key`` unused)."""
        del key
        check_finite(obs, "obs")
        i = self.index(obs)
        a = jnp.asarray(action, jnp.int32).reshape(())
        return TabularCountState(state.table.at[i, a].add(1.0), state.inserted + 1.0)

    def insert_batch(self, state: TabularCountState, obs: Array, action: Array, key: Array) -> Any:
        """Count ``N`` visits: ``obs (N, d)``, ``action (N,)``."""
        del key
        check_finite(obs, "obs")
        i = self.index(obs)
        a = jnp.asarray(action, jnp.int32).reshape(i.shape)
        return TabularCountState(state.table.at[i, a].add(1.0), state.inserted + i.shape[0])

    def pairs(self, state: TabularCountState, obs: Array, action: Array) -> Array:
        """``N(s_m, a_m)``: ``(M,)``."""
        i = self.index(obs)
        return state.table[i, jnp.asarray(action, jnp.int32).reshape(i.shape)]

    def grid(self, state: TabularCountState, obs: Array, actions: Array) -> Array:
        """``N(s_m, a_k)`` for shared candidates ``actions (K,)``: ``(M, K)``."""
        rows = state.table[self.index(obs)]
        return rows[:, jnp.asarray(actions, jnp.int32)]

    def per_state(self, state: TabularCountState, obs: Array, actions: Array) -> Array:
        """``N(s_m, a_mk)`` for ``actions (M, K)``: ``(M, K)``."""
        rows = state.table[self.index(obs)]
        return jnp.take_along_axis(rows, jnp.asarray(actions, jnp.int32), axis=1)

    def state_visits(self, state: TabularCountState) -> Array:
        """Visits per state ``(num_states,)``."""
        return jnp.sum(state.table, axis=1)


def brute_force_counts(
    counter: KernelCounter, state: KernelCountState, obs: Any, action: Any
) -> np.ndarray:
    """Reference pseudo-counts by the direct kernel sum in float64 numpy (for tests).

    Args:
      counter: the kernel counter.
      state: its table.
      obs: ``(M, d_s)``.
      action: ``(M, d_a)``.

    Returns:
      ``(M,)`` float64 counts ``sum_i w_i exp(-1/2 sum_j (x_j - x_ij)^2 / sigma_j^2)``.
    """
    n = int(state.size)
    low = np.asarray(counter.obs_low)
    high = np.asarray(counter.obs_high)
    q = ((np.asarray(obs, np.float64) - low) / (high - low) - 0.5) / counter.bandwidth
    keys = np.asarray(state.state_keys, np.float64)[:n]
    d2 = ((q[:, None, :] - keys[None]) ** 2).sum(-1)
    if counter.action_dim:
        alow = np.asarray(counter.action_low)
        ahigh = np.asarray(counter.action_high)
        qa = (np.asarray(action, np.float64) - alow) / (ahigh - alow) - 0.5
        qa = qa / counter.action_bandwidth
        akeys = np.asarray(state.action_keys, np.float64)[:n]
        d2 = d2 + ((qa[:, None, :] - akeys[None]) ** 2).sum(-1)
    return np.exp(-0.5 * d2) @ np.asarray(state.weights, np.float64)[:n]


__all__ = [
    "KernelCountState",
    "KernelCounter",
    "TabularCountState",
    "TabularCounter",
    "brute_force_counts",
    "check_finite",
    "rule_of_thumb_bandwidth",
]
