"""Experience replay: a numpy ring buffer of transitions sampled with explicit JAX keys.

The buffer lives at the edge (the environment loop mutates it); agents only ever see the
immutable :class:`~frugalrl.core.types.Transition` batches it returns. ``obs`` and
``next_obs`` are stored separately so the final observation of a truncated episode is kept
(the target of that step bootstraps from it) and never confused with the next reset.

Sampling is uniform with replacement over the stored transitions (Mnih et al. 2015,
experience replay); indices come from ``jax.random.randint(key, ...)`` so the same key and
buffer contents give the same batch. No numpy randomness.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec, Transition

_FIELDS = ("obs", "action", "reward", "next_obs", "terminated", "truncated")


@partial(jax.jit, static_argnums=1)
def _draw(key: jax.Array, shape: tuple[int, ...], size: jax.Array) -> jax.Array:
    return jax.random.randint(key, shape, 0, size, dtype=np.int32)


def _randint(key: jax.Array, shape: tuple[int, ...], size: int) -> np.ndarray:
    # Jitted with the buffer size traced: one compile per batch shape, and the same
    # indices as the eager call (jit does not change what a key draws).
    return np.asarray(_draw(key, tuple(int(s) for s in shape), np.int32(size)))


class ReplayBuffer:
    """Fixed-capacity ring buffer; the oldest transition is overwritten when full.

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
        if not isinstance(capacity, int | np.integer) or isinstance(capacity, bool) or capacity < 1:
            raise InputError(f"capacity: must be a positive integer, got {capacity!r}")
        if not isinstance(obs_dim, int | np.integer) or obs_dim < 1:
            raise InputError(f"obs_dim: must be a positive integer, got {obs_dim!r}")
        self.capacity = int(capacity)
        self.obs_dim = int(obs_dim)
        self.action_shape = tuple(int(s) for s in action_shape)
        if action_dtype is None:
            action_dtype = np.int32 if self.action_shape == () else np.float32
        self.action_dtype = np.dtype(action_dtype)
        c = self.capacity
        self._data: dict[str, np.ndarray] = {
            "obs": np.zeros((c, self.obs_dim), np.float32),
            "action": np.zeros((c, *self.action_shape), self.action_dtype),
            "reward": np.zeros((c,), np.float32),
            "next_obs": np.zeros((c, self.obs_dim), np.float32),
            "terminated": np.zeros((c,), np.float32),
            "truncated": np.zeros((c,), np.float32),
        }
        self._pointer = 0
        self._size = 0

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

    def __len__(self) -> int:
        return self._size

    @property
    def pointer(self) -> int:
        """Index the next transition is written to."""
        return self._pointer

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
        i = self._pointer
        for name, value in values.items():
            self._data[name][i] = value
        self._pointer = (i + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)

    def sample_indices(self, key: jax.Array, batch_size: int) -> np.ndarray:
        """Uniform indices (with replacement) into the stored transitions.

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

    def _gather(self, idx: np.ndarray) -> Transition:
        return Transition(*(self._data[name][idx] for name in _FIELDS))

    def gather(self, idx: Any) -> Transition:
        """The transitions stored at slots ``idx`` (any integer array shape).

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

    def sample(self, key: jax.Array, batch_size: int) -> Transition:
        """A batch of transitions drawn uniformly with replacement.

        Args:
          key: PRNG key.
          batch_size: number of transitions.

        Returns:
          :class:`Transition` of numpy arrays with leading axis ``batch_size``.
        """
        return self._gather(self.sample_indices(key, batch_size))

    def sample_many(self, key: jax.Array, updates: int, batch_size: int) -> Transition:
        """``updates`` independent batches at once, for a fused multi-update call.

        Args:
          key: PRNG key.
          updates: number of batches ``U``.
          batch_size: transitions per batch ``B``.

        Returns:
          :class:`Transition` of numpy arrays with leading axes ``(U, B)``.
        """
        return self._gather(self._indices(key, (updates, batch_size)))

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to restore the buffer exactly (copies of the filled rows).

        Returns:
          Dict with the stored arrays (first ``len(self)`` rows of each field), ``pointer``,
          ``size``, ``capacity``, ``obs_dim``, ``action_shape`` and ``action_dtype``.
        """
        n = self._size
        state: dict[str, Any] = {name: self._data[name][:n].copy() for name in _FIELDS}
        state.update(
            pointer=self._pointer,
            size=n,
            capacity=self.capacity,
            obs_dim=self.obs_dim,
            action_shape=list(self.action_shape),
            action_dtype=self.action_dtype.name,
        )
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from :meth:`state_dict` output (arrays are copied in).

        Args:
          state: a dict produced by :meth:`state_dict` of a buffer with the same shapes.

        Raises:
          InputError: if capacity, shapes or counters do not match this buffer.
        """
        for name, expected in (
            ("capacity", self.capacity),
            ("obs_dim", self.obs_dim),
            ("action_shape", list(self.action_shape)),
        ):
            got = state.get(name)
            got = [int(s) for s in got] if name == "action_shape" and got is not None else got
            if got is not None and not isinstance(got, list):
                got = int(got)
            if got != expected:
                raise InputError(f"state.{name}: buffer has {expected!r}, state has {got!r}")
        size, pointer = int(state["size"]), int(state["pointer"])
        if not 0 <= size <= self.capacity or not 0 <= pointer < self.capacity:
            raise InputError(f"state.size/pointer: out of range ({size}, {pointer})")
        for name in _FIELDS:
            arr = np.asarray(state[name])
            if arr.shape != (size, *self._data[name].shape[1:]):
                raise InputError(f"state.{name}: expected {size} rows, got shape {arr.shape}")
        for name in _FIELDS:
            self._data[name][:size] = np.asarray(state[name], self._data[name].dtype)
            self._data[name][size:] = 0
        self._size, self._pointer = size, pointer
