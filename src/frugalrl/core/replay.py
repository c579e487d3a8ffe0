"""Experience replay: a numpy ring buffer of transitions sampled with explicit JAX keys.

:class:`FieldReplay` stores any named fields of any shapes and dtypes (DynE-TD3's plan
rows, uint8 frames) and returns batches of the caller's type; :class:`ReplayBuffer` is
the transition buffer of the online agents built on it.

The buffer lives at the edge (the environment loop mutates it); agents only ever see the
immutable :class:`~frugalrl.core.types.Transition` batches it returns. ``obs`` and
``next_obs`` are stored separately so the final observation of a truncated episode is kept
(the target of that step bootstraps from it) and never confused with the next reset.

Sampling is uniform with replacement over the stored transitions (Mnih et al. 2015,
experience replay); indices come from ``jax.random.randint(key, ...)`` so the same key and
buffer contents give the same batch. No numpy randomness.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import partial
from typing import Any

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec, Transition


@partial(jax.jit, static_argnums=1)
def _draw(key: jax.Array, shape: tuple[int, ...], size: jax.Array) -> jax.Array:
    return jax.random.randint(key, shape, 0, size, dtype=np.int32)


def _randint(key: jax.Array, shape: tuple[int, ...], size: int) -> np.ndarray:
    # Jitted with the buffer size traced: one compile per batch shape, and the same
    # indices as the eager call (jit does not change what a key draws).
    return np.asarray(_draw(key, tuple(int(s) for s in shape), np.int32(size)))


FieldSpec = tuple[tuple[int, ...], Any]
"""``(shape of one row, dtype)`` of a stored field."""


class FieldReplay:
    """Fixed-capacity ring buffer of named fields; the oldest row is overwritten when full.

    Args:
      capacity: most rows kept.
      fields: ``name -> (shape of one row, dtype)``, in the order batches are built.
      batch: builds a batch from the fields' arrays in ``fields`` order (positional), e.g.
        a ``NamedTuple`` class; ``None`` gives a ``dict``.
    """

    def __init__(
        self,
        capacity: int,
        fields: Mapping[str, FieldSpec],
        batch: Callable[..., Any] | None = None,
    ) -> None:
        if not isinstance(capacity, int | np.integer) or isinstance(capacity, bool) or capacity < 1:
            raise InputError(f"capacity: must be a positive integer, got {capacity!r}")
        if not fields:
            raise InputError("fields: give at least one field")
        self.capacity = int(capacity)
        self.fields: dict[str, tuple[tuple[int, ...], np.dtype[Any]]] = {
            name: (tuple(int(s) for s in shape), np.dtype(dtype))
            for name, (shape, dtype) in fields.items()
        }
        self._batch = batch
        self._data: dict[str, np.ndarray] = {
            name: np.zeros((self.capacity, *shape), dtype)
            for name, (shape, dtype) in self.fields.items()
        }
        self._pointer = 0
        self._size = 0
        self._added = 0

    def __len__(self) -> int:
        return self._size

    @property
    def pointer(self) -> int:
        """Index the next row is written to."""
        return self._pointer

    @property
    def added(self) -> int:
        """Rows ever added (it keeps counting once the buffer is full)."""
        return self._added

    def add_rows(self, rows: Mapping[str, Any]) -> None:
        """Store ``n`` rows (copied): every field as an ``(n, *shape)`` array.

        Raises:
          InputError: a missing or unknown field, a shape mismatch or a non-finite
            value (the message names the field).
        """
        missing, unknown = set(self.fields) - set(rows), set(rows) - set(self.fields)
        if missing or unknown:
            raise InputError(
                f"rows: expected fields {sorted(self.fields)}, missing {sorted(missing)}, "
                f"unknown {sorted(unknown)}"
            )
        values = {name: np.asarray(rows[name], dtype) for name, (_, dtype) in self.fields.items()}
        n = None
        for name, value in values.items():
            shape = self.fields[name][0]
            if value.ndim != 1 + len(shape) or value.shape[1:] != shape:
                raise InputError(f"{name}: expected shape (n, *{shape}), got {value.shape}")
            if n is not None and value.shape[0] != n:
                raise InputError(f"{name}: {value.shape[0]} rows, other fields have {n}")
            n = value.shape[0]
            if np.issubdtype(value.dtype, np.floating) and not np.all(np.isfinite(value)):
                raise InputError(f"{name}: contains a non-finite value")
        assert n is not None
        if n > self.capacity:
            raise InputError(f"rows: {n} rows do not fit a buffer of capacity {self.capacity}")
        idx = (self._pointer + np.arange(n)) % self.capacity
        for name, value in values.items():
            self._data[name][idx] = value
        self._pointer = int((self._pointer + n) % self.capacity)
        self._size = min(self._size + n, self.capacity)
        self._added += n

    def sample_indices(self, key: jax.Array, batch_size: int) -> np.ndarray:
        """Uniform indices (with replacement) into the stored rows.

        Args:
          key: PRNG key; the same key and buffer size give the same indices.
          batch_size: number of indices.

        Returns:
          ``(batch_size,)`` int32 array with values in ``[0, len(self))``.
        """
        return self._indices(key, (batch_size,))

    def _indices(self, key: jax.Array, shape: tuple[int, ...]) -> np.ndarray:
        if self._size == 0:
            raise InputError("buffer: cannot sample from an empty replay buffer")
        for s in shape:
            if not isinstance(s, int | np.integer) or s < 1:
                raise InputError(f"batch_size/updates: must be positive integers, got {shape}")
        return _randint(key, shape, self._size)

    def _gather(self, idx: np.ndarray) -> Any:
        arrays = [self._data[name][idx] for name in self.fields]
        if self._batch is None:
            return dict(zip(self.fields, arrays, strict=True))
        return self._batch(*arrays)

    def gather(self, idx: Any) -> Any:
        """The rows stored at slots ``idx`` (any integer array shape).

        For learners that keep per-slot side data aligned with the buffer (e.g. bonuses
        logged at collection time) and draw the slots themselves.

        Raises:
          InputError: a slot outside the filled part of the buffer.
        """
        idx = np.asarray(idx)
        if idx.size and (not np.issubdtype(idx.dtype, np.integer) or idx.min() < 0
                         or idx.max() >= self._size):  # fmt: skip
            raise InputError(f"idx: slots must be integers in [0, {self._size}), got {idx!r}")
        return self._gather(idx)

    def sample(self, key: jax.Array, batch_size: int) -> Any:
        """A batch of rows drawn uniformly with replacement.

        Args:
          key: PRNG key.
          batch_size: number of rows.

        Returns:
          A batch of numpy arrays with leading axis ``batch_size``.
        """
        return self._gather(self.sample_indices(key, batch_size))

    def sample_many(self, key: jax.Array, updates: int, batch_size: int) -> Any:
        """``updates`` independent batches at once, for a fused multi-update call.

        Args:
          key: PRNG key.
          updates: number of batches ``U``.
          batch_size: rows per batch ``B``.

        Returns:
          A batch of numpy arrays with leading axes ``(U, B)``.
        """
        return self._gather(self._indices(key, (updates, batch_size)))

    def _shape_meta(self) -> dict[str, Any]:
        return {"fields": {n: [list(s), d.name] for n, (s, d) in self.fields.items()}}

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to restore the buffer exactly (copies of the filled rows).

        Returns:
          Dict with the stored arrays (first ``len(self)`` rows of each field), ``pointer``,
          ``size``, ``added``, ``capacity`` and the buffer's shapes.
        """
        n = self._size
        state: dict[str, Any] = {name: self._data[name][:n].copy() for name in self.fields}
        state.update(pointer=self._pointer, size=n, added=self._added, capacity=self.capacity)
        state.update(self._shape_meta())
        return state

    def _check_shapes(self, state: Mapping[str, Any]) -> None:
        got = state.get("fields")
        expected = self._shape_meta()["fields"]
        if got is not None and {n: [list(s), d] for n, (s, d) in got.items()} != expected:
            raise InputError(f"state.fields: buffer has {expected!r}, state has {got!r}")

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore from :meth:`state_dict` output (arrays are copied in).

        Args:
          state: a dict produced by :meth:`state_dict` of a buffer with the same shapes.

        Raises:
          InputError: if capacity, shapes or counters do not match this buffer.
        """
        got = state.get("capacity")
        if got is not None and int(got) != self.capacity:
            raise InputError(f"state.capacity: buffer has {self.capacity!r}, state has {got!r}")
        self._check_shapes(state)
        size, pointer = int(state["size"]), int(state["pointer"])
        added = int(state.get("added", size))  # absent in checkpoints older than the counter
        if not 0 <= size <= self.capacity or not 0 <= pointer < self.capacity or added < size:
            raise InputError(f"state.size/pointer: out of range ({size}, {pointer}, {added})")
        for name in self.fields:
            arr = np.asarray(state[name])
            if arr.shape != (size, *self._data[name].shape[1:]):
                raise InputError(f"state.{name}: expected {size} rows, got shape {arr.shape}")
        for name in self.fields:
            self._data[name][:size] = np.asarray(state[name], self._data[name].dtype)
            self._data[name][size:] = 0
        self._size, self._pointer, self._added = size, pointer, added


class ReplayBuffer(FieldReplay):
    """The transition buffer of the online agents: ``obs``, ``action``, ``reward``,
    ``next_obs``, ``terminated``, ``truncated``, sampled as :class:`Transition` batches.

    Args:
      capacity: most transitions kept.
      obs_dim: observation length.
      action_shape: shape of one action, ``()`` for discrete (stored int32) or
        ``(action_dim,)`` for continuous (stored float32).
      action_dtype: storage dtype of actions; defaults to int32 for ``()`` else float32.
    """

    def __init__(
        self,
        capacity: int,
        obs_dim: int,
        action_shape: tuple[int, ...] = (),
        action_dtype: Any = None,
    ) -> None:
        if not isinstance(obs_dim, int | np.integer) or obs_dim < 1:
            raise InputError(f"obs_dim: must be a positive integer, got {obs_dim!r}")
        self.obs_dim = int(obs_dim)
        self.action_shape = tuple(int(s) for s in action_shape)
        if action_dtype is None:
            action_dtype = np.int32 if self.action_shape == () else np.float32
        self.action_dtype = np.dtype(action_dtype)
        fields: dict[str, FieldSpec] = {
            "obs": ((self.obs_dim,), np.float32),
            "action": (self.action_shape, self.action_dtype),
            "reward": ((), np.float32),
            "next_obs": ((self.obs_dim,), np.float32),
            "terminated": ((), np.float32),
            "truncated": ((), np.float32),
        }
        super().__init__(capacity, fields, Transition)

    @classmethod
    def for_spec(cls, spec: EnvSpec, capacity: int) -> ReplayBuffer:
        """A buffer shaped for ``spec`` (int32 scalar actions if discrete, else float32).

        Args:
          spec: the environment's spaces.
          capacity: most transitions kept.

        Returns:
          An empty :class:`ReplayBuffer`.
        """
        return cls(capacity, spec.obs_dim, spec.action_shape)

    def add(
        self,
        obs: Any,
        action: Any,
        reward: Any,
        next_obs: Any,
        terminated: Any,
        truncated: Any,
    ) -> None:
        """Store one transition (copied), overwriting the oldest when full.

        Args:
          obs: ``(obs_dim,)`` observation ``s_t``.
          action: action ``a_t`` of shape ``action_shape``.
          reward: scalar ``r_t``.
          next_obs: ``(obs_dim,)`` observation reached, ``s_{t+1}`` (the true final
            observation when the episode ends, not the reset observation).
          terminated: whether ``s_{t+1}`` is terminal (the target does not bootstrap).
          truncated: whether a time limit cut the episode at ``s_{t+1}`` (it bootstraps).

        Raises:
          InputError: on a shape mismatch or a non-finite value (the message names the field).
        """
        values = {
            "obs": np.asarray(obs, np.float32),
            "action": np.asarray(action, self.action_dtype),
            "reward": np.asarray(reward, np.float32),
            "next_obs": np.asarray(next_obs, np.float32),
            "terminated": np.asarray(terminated, np.float32),
            "truncated": np.asarray(truncated, np.float32),
        }
        for name, value in values.items():
            expected = self._data[name].shape[1:]
            if value.shape != expected:
                raise InputError(f"{name}: expected shape {expected}, got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise InputError(f"{name}: contains a non-finite value ({value!r})")
        if self.action_shape == () and not 0 <= int(values["action"]) < np.iinfo(np.int32).max:
            raise InputError(f"action: discrete actions must be non-negative, got {action!r}")
        # One row written in place (the per-step path: no (1, ...) arrays built).
        i = self._pointer
        for name, value in values.items():
            self._data[name][i] = value
        self._pointer = (i + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)
        self._added += 1

    def sample(self, key: jax.Array, batch_size: int) -> Transition:
        """A batch of transitions drawn uniformly with replacement (see
        :meth:`FieldReplay.sample`)."""
        return super().sample(key, batch_size)  # type: ignore[no-any-return]

    def sample_many(self, key: jax.Array, updates: int, batch_size: int) -> Transition:
        """``(U, B)`` transitions (see :meth:`FieldReplay.sample_many`)."""
        return super().sample_many(key, updates, batch_size)  # type: ignore[no-any-return]

    def gather(self, idx: Any) -> Transition:
        """The transitions at slots ``idx`` (see :meth:`FieldReplay.gather`)."""
        return super().gather(idx)  # type: ignore[no-any-return]

    def _shape_meta(self) -> dict[str, Any]:
        return {
            "obs_dim": self.obs_dim,
            "action_shape": list(self.action_shape),
            "action_dtype": self.action_dtype.name,
        }

    def _check_shapes(self, state: Mapping[str, Any]) -> None:
        for name, expected in (
            ("obs_dim", self.obs_dim),
            ("action_shape", list(self.action_shape)),
        ):
            got = state.get(name)
            got = [int(s) for s in got] if name == "action_shape" and got is not None else got
            if got is not None and not isinstance(got, list):
                got = int(got)
            if got != expected:
                raise InputError(f"state.{name}: buffer has {expected!r}, state has {got!r}")
