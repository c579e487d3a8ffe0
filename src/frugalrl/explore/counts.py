"""Visit counts and kernel pseudo-counts (thesis §3.4.1, App. 3.B).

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
state and shared by all its actions. ``grid`` is then ``counts = (K_s * w) @ K_a^T``:
one ``(M, T) @ (T, K)`` matmul of ``w_i k_s`` against ``k_a`` (T = table entries) —
DEEP's query pattern of 128 next states times 64 uniform candidates on a full 2^15 table
(see ``benchmarks/counts.py``). Every query walks the table in chunks of a few hundred to
a few thousand rows (``lax.scan``) so that the kernel factors of one chunk stay in cache,
and accumulates its counts over the chunks; each factor entry costs one ``exp``. For a
batch of states (more than 8 key dimensions, at least 8 rows) the log2 of a factor is
one matmul of augmented keys, ``[x, -|x|^2/2, 1] . [y, 1, -|y|^2/2] = -|x - y|^2/2``
(scaled by ``log2 e``), clamped at 0; the actions (few dimensions) and single states sum
their squared differences directly in the fused ``exp`` pass. The ``exp`` is a degree-6
polynomial ``2^z`` (relative error ~1e-7; factors below ``2^-126.5`` are 0, as float32
flushes them anyway). Squared distances through ``|x|^2 + |y|^2 - 2 x.y`` cancel in
float32 when the keys are far from the origin, so the keys of every query are first
re-centred on the mean of its query keys (distances do not change): the cancellation
error is then set by the spread of the queries, not by where they are.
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


def check_finite_argument(x: Any, name: str) -> None:
    """Raise InputError naming the argument ``name`` if its concrete array has NaN/inf
    (no-op on traced values). Environment outputs are checked by
    :func:`frugalrl.loop.evaluate.check_finite`, which names the env and the step."""
    if _is_concrete(x):
        arr = np.asarray(x)
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0].tolist()
            raise InputError(f"{name}: contains NaN or inf (first at index {bad})")


_LOG2E = 1.4426950408889634
# 2^f on [-1/2, 1/2]: least-squares fit of the relative error at Chebyshev nodes (max
# relative error 1.9e-9 in exact arithmetic), lowest degree first.
_EXP2_COEFFS = (
    1.0000000005920204,
    0.6931472056005106,
    0.24022646608713902,
    0.055503289975178886,
    0.009618519534355316,
    0.0013399860363039558,
    0.00015337576831086252,
)
_EXP2_MIN = -127.0
# kernel-factor entries of one table chunk per query row set (~512 KiB of float32)
_CHUNK_ENTRIES = 2**17
_MIN_CHUNK, _MAX_CHUNK = 256, 4096
# a kernel factor sums squared differences directly up to this many key dimensions, or
# for fewer query rows than _MATMUL_MIN_ROWS (a matmul would be too thin to run fast)
_DIRECT_MAX_DIM = 8
_MATMUL_MIN_ROWS = 8


def _exp2_nonpositive(z: Array) -> Array:
    """``2^min(z, 0)`` in float32 (0 below ``2^-126.5``), one fused elementwise pass.

    ``2^z = 2^n 2^f`` with ``n = round(z)``, ``f = z - n`` exact, ``2^f`` a degree-6
    polynomial and ``2^n`` built from its exponent bits (``n = -127`` gives exactly 0).
    Cheaper than XLA's ``exp``, which also handles overflow, NaN and the whole real line.
    """
    zc = jnp.clip(z, _EXP2_MIN, 0.0)
    n = jnp.round(zc)
    f = zc - n
    p = jnp.full_like(f, _EXP2_COEFFS[-1])
    for c in _EXP2_COEFFS[-2::-1]:
        p = p * f + c
    scale = jax.lax.bitcast_convert_type((n.astype(jnp.int32) + 127) << 23, jnp.float32)
    return p * scale


def _centre(x: Array) -> Array:
    """Mean of the query keys ``x (M, d)`` (zeros when there are none)."""
    if x.shape[0] == 0:
        return jnp.zeros((x.shape[-1],), x.dtype)
    return jnp.mean(x, axis=0)


def _augment_keys(y: Array) -> Array:
    """``[y, 1, -|y|^2/2]``: ``(T, d) -> (T, d + 2)``."""
    sq = y[:, 0] * y[:, 0]
    for j in range(1, y.shape[1]):  # unrolled: fuses with the centring and the concat
        sq = sq + y[:, j] * y[:, j]
    half = (-0.5 * sq)[:, None]
    return jnp.concatenate([y, jnp.ones_like(half), half], axis=-1)


class _Factor(NamedTuple):
    """One Gaussian kernel factor ``exp(-|x_m - y_i|^2 / 2)`` over ``M`` query keys.

    ``c`` = the mean query key. A ``matmul`` factor (``d > _DIRECT_MAX_DIM`` and ``M >=
    _MATMUL_MIN_ROWS``: batches of states) holds ``log2(e) [x - c, -|x - c|^2/2, 1]``;
    per table chunk one ``(M, d + 2) @ (d + 2, T_c)`` against ``[y - c, 1, -|y - c|^2/2]``
    gives ``-log2(e) |x - y|^2 / 2``, and its values are ``(M, T_c)``. Otherwise (the
    actions, single states) the squared differences are summed directly in the same fused
    pass as the ``exp`` (no cancellation, and no matmul too short or too thin to run
    fast), and the values are ``(T_c, M)`` (XLA's CPU loops in a ``scan`` body ran
    several times slower with the queries on the minor axis).
    """

    queries: Array
    centre: Array
    matmul: bool

    @classmethod
    def of(cls, x: Array) -> _Factor:
        """The factor of query keys ``x (M, d)``."""
        centre = _centre(x)
        xc = x - centre
        if x.shape[-1] <= _DIRECT_MAX_DIM or x.shape[0] < _MATMUL_MIN_ROWS:
            return cls(xc.T, centre, False)
        half = -0.5 * jnp.sum(xc * xc, axis=-1, keepdims=True)
        return cls(_LOG2E * jnp.concatenate([xc, half, jnp.ones_like(half)], -1), centre, True)

    def subscripts(self, q: str) -> str:
        """``einsum`` subscripts of :meth:`values` with query axis ``q``, table axis ``t``."""
        return q + "t" if self.matmul else "t" + q

    def values(self, chunk: Array) -> Array:
        """Kernel values against table keys ``chunk (T_c, d)``: ``(M, T_c)`` or ``(T_c, M)``
        (see :meth:`subscripts`). Centring and augmenting the chunk here, in cache, is
        faster than doing it for the whole table once per query."""
        chunk = chunk - self.centre
        if self.matmul:
            return _exp2_nonpositive(self.queries @ _augment_keys(chunk).T)
        d2 = jnp.zeros((chunk.shape[0], self.queries.shape[1]), jnp.float32)
        for j in range(chunk.shape[1]):
            d2 = d2 + (chunk[:, j : j + 1] - self.queries[j][None, :]) ** 2
        return _exp2_nonpositive((-0.5 * _LOG2E) * d2)

    def weighted(self, values: Array, w: Array) -> Array:
        """``values`` times the entry weights ``w (T_c,)`` along the table axis."""
        return values * (w[None, :] if self.matmul else w[:, None])


def _chunk_size(table_rows: int, query_rows: int) -> int:
    """Table rows per chunk: ``~_CHUNK_ENTRIES / query_rows``, a power of two in
    ``[_MIN_CHUNK, _MAX_CHUNK]``, or the whole table when that is smaller."""
    target = _CHUNK_ENTRIES // max(int(query_rows), 1)
    target = min(max(target, _MIN_CHUNK), _MAX_CHUNK)
    tc = 1 << (target.bit_length() - 1)
    return max(min(tc, table_rows), 1)


def _table_sum(body: Callable[..., Array], tables: list[Array], query_rows: int) -> Array:
    """``sum_chunks body(*chunks)`` over chunks of table rows.

    ``tables``: arrays with the table entries on axis 0; ``body`` gets their chunks (the
    same rows) in order. Full chunks run in a ``lax.scan``; a remainder, if the table
    size is not a multiple of the chunk, is one more call.
    """
    rows = int(tables[0].shape[0])
    tc = _chunk_size(rows, query_rows)
    n_full = rows // tc
    full = n_full * tc
    if n_full == 1:
        total = body(*[a[:tc] for a in tables])
    else:

        def step(acc: Array, chunks: tuple[Array, ...]) -> tuple[Array, None]:
            return acc + body(*chunks), None

        xs = tuple(jnp.reshape(a[:full], (n_full, tc, *a.shape[1:])) for a in tables)
        shape = jax.eval_shape(body, *[x[0] for x in xs])
        total, _ = jax.lax.scan(step, jnp.zeros(shape.shape, shape.dtype), xs)
    if rows % tc:
        total = total + body(*[a[full:] for a in tables])
    return total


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

    Keys (eq. 3.7): ``s~ = (s - low) / (high - low)`` per dimension (and the same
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

    def insert(
        self,
        state: KernelCountState,
        obs: Array,
        action: Array,
        key: Array,
        *,
        search_rows: int | None = None,
    ) -> Any:
        """Add one visit of ``(s, a)`` (App. 3.B.1: merge duplicates, evict when full).

        Args:
          state: count table.
          obs: ``(d_s,)`` state.
          action: ``(d_a,)`` action (ignored for state-only counts).
          key: PRNG key choosing the evicted slot when the table is full.
          search_rows: compare the new key with the first ``search_rows`` slots only
            (``None``: all of them). Exact whenever it covers the filled slots
            (``>= size``, e.g. :meth:`query_rows`): empty slots never match, and the
            candidates that do not match add nothing.

        Returns:
          The new table; its total weight grew by exactly 1.
        """
        check_finite_argument(obs, "obs")
        check_finite_argument(action, "action")
        sk = self.state_key(obs)
        ak = self.action_key(jnp.reshape(jnp.asarray(action, jnp.float32), (self.action_dim,)))
        rows = self.capacity if search_rows is None else int(search_rows)
        if not min(self.merge_candidates, self.capacity) <= rows <= self.capacity:
            raise InputError(
                f"search_rows: must be in [{min(self.merge_candidates, self.capacity)}, "
                f"{self.capacity}], got {search_rows!r}"
            )
        if _is_concrete(state.size) and int(state.size) > rows:
            raise InputError(f"search_rows: {rows} misses filled slots (size {int(state.size)})")
        valid = jnp.arange(rows) < state.size
        d2 = jnp.sum((state.state_keys[:rows] - sk) ** 2, axis=-1) + jnp.sum(
            (state.action_keys[:rows] - ak) ** 2, axis=-1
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
        check_finite_argument(obs, "obs")
        check_finite_argument(action, "action")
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
    def pairs(self, state: KernelCountState, obs: Array, action: Array) -> Array:
        """Pseudo-counts ``N([s_m, a_m])`` at ``M`` pairs (eq. 3.8).

        Per table chunk: one kernel value per pair and entry over the concatenated key
        ``[s~, a~]``, and one matrix-vector product with the weights.

        Args:
          state: count table.
          obs: ``(M, d_s)``.
          action: ``(M, d_a)``.

        Returns:
          ``(M,)`` counts.
        """
        check_finite_argument(obs, "obs")
        obs = jnp.asarray(obs, jnp.float32)
        q = self.state_key(obs)
        if self.action_dim:
            ak = self.action_key(jnp.reshape(action, (obs.shape[0], self.action_dim)))
            q = jnp.concatenate([q, ak], axis=-1)
        f = _Factor.of(q)
        sub = f.subscripts("m") + ",t->m"

        def body(y: Array, w: Array) -> Array:
            return jnp.einsum(sub, f.values(y), w)

        keys = jnp.concatenate([state.state_keys, state.action_keys], axis=-1)
        return _table_sum(body, [keys, state.weights], q.shape[0])

    def grid(self, state: KernelCountState, obs: Array, actions: Array) -> Array:
        """Counts at every ``(s_m, a_k)``: ``M`` states times ``K`` shared candidate actions.

        ``N(s_m, a_k) = sum_i w_i k_s(s_m, s_i) k_a(a_k, a_i)``: per table chunk, one
        ``exp`` per state factor and per action factor, and one ``(M, T_c) @ (T_c, K)``.

        Args:
          state: count table.
          obs: ``(M, d_s)``.
          actions: ``(K, d_a)`` candidates shared by every state.

        Returns:
          ``(M, K)`` counts.
        """
        check_finite_argument(obs, "obs")
        obs = jnp.asarray(obs, jnp.float32)
        m, k = obs.shape[0], actions.shape[0]
        if not self.action_dim:
            n = self.pairs(state, obs, jnp.zeros((m, 0), jnp.float32))
            return jnp.broadcast_to(n[:, None], (m, k))
        fs = _Factor.of(self.state_key(obs))
        fa = _Factor.of(self.action_key(jnp.reshape(actions, (k, self.action_dim))))
        sub = f"{fs.subscripts('m')},{fa.subscripts('k')}->mk"
        weigh_states = m <= k  # the weights multiply the smaller factor

        def body(ys: Array, ya: Array, w: Array) -> Array:
            ks, ka = fs.values(ys), fa.values(ya)
            if weigh_states:
                ks = fs.weighted(ks, w)
            else:
                ka = fa.weighted(ka, w)
            return jnp.einsum(sub, ks, ka)

        tables = [state.state_keys, state.action_keys, state.weights]
        return _table_sum(body, tables, max(m, k))

    def per_state(self, state: KernelCountState, obs: Array, actions: Array) -> Array:
        """Counts at ``K`` candidate actions per state (the state part shared per state).

        ``N(s_m, a_mk) = sum_i [w_i k_s(s_m, s_i)] k_a(a_mk, a_i)``: per table chunk, one
        ``exp`` per state factor and per action factor and a batched matrix-vector product.

        Args:
          state: count table.
          obs: ``(M, d_s)``.
          actions: ``(M, K, d_a)``.

        Returns:
          ``(M, K)`` counts.
        """
        check_finite_argument(obs, "obs")
        obs = jnp.asarray(obs, jnp.float32)
        m = obs.shape[0]
        if not self.action_dim:
            n = self.pairs(state, obs, jnp.zeros((m, 0), jnp.float32))
            return jnp.broadcast_to(n[:, None], actions.shape[:2])
        ak = self.action_key(jnp.reshape(actions, (m, -1, self.action_dim)))
        k = ak.shape[1]
        fs = _Factor.of(self.state_key(obs))
        fa = _Factor.of(jnp.reshape(ak, (m * k, self.action_dim)))
        sub = f"{fs.subscripts('m')},{'mkt' if fa.matmul else 'tmk'}->mk"

        def body(ys: Array, ya: Array, w: Array) -> Array:
            ks = fs.weighted(fs.values(ys), w)
            ka = fa.values(ya)
            ka = ka.reshape((m, k, -1) if fa.matmul else (-1, m, k))
            return jnp.einsum(sub, ks, ka)

        tables = [state.state_keys, state.action_keys, state.weights]
        return _table_sum(body, tables, m * k)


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
        check_finite_argument(obs, "obs")
        i = self.index(obs)
        a = jnp.asarray(action, jnp.int32).reshape(())
        return TabularCountState(state.table.at[i, a].add(1.0), state.inserted + 1.0)

    def insert_batch(self, state: TabularCountState, obs: Array, action: Array, key: Array) -> Any:
        """Count ``N`` visits: ``obs (N, d)``, ``action (N,)``."""
        del key
        check_finite_argument(obs, "obs")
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
    "check_finite_argument",
    "rule_of_thumb_bandwidth",
]
