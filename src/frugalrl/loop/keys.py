"""Step keys of the online loops: step ``t``'s JAX keys as a function of (base key, t).

Computing them one at a time costs a dispatch per step; :class:`StepKeys` computes a
table of ``KEY_CHUNK`` steps at once and serves rows of it, so a resumed run (which
starts the table at its own step) gets the same keys as the uninterrupted one.
"""

from __future__ import annotations

import jax
import numpy as np

KEY_CHUNK = 1024


@jax.jit
def _key_table(base: jax.Array, steps: jax.Array) -> jax.Array:
    return jax.vmap(lambda t: jax.random.split(jax.random.fold_in(base, t), 3))(steps)


@jax.jit
def _fold_table(base: jax.Array, steps: jax.Array) -> jax.Array:
    return jax.vmap(lambda t: jax.random.fold_in(base, t))(steps)


class StepKeys:
    """``keys(t)``: step ``t``'s keys, computed ``KEY_CHUNK`` steps at a time as one numpy
    table: the three keys ``split(fold_in(base, t), 3)`` (act, sample, update), or with
    ``split=False`` the one key ``fold_in(base, t)``; shared by every online loop."""

    def __init__(self, base: jax.Array, *, split: bool = True) -> None:
        self._base = base
        self._split = split
        self._start = -1
        self._table = np.zeros((0, 3, 2) if split else (0, 2), np.uint32)

    def __call__(self, t: int) -> np.ndarray:
        if not self._start <= t < self._start + len(self._table):
            self._start = t
            steps = np.arange(t, t + KEY_CHUNK, dtype=np.uint32)
            table = _key_table if self._split else _fold_table
            self._table = np.asarray(table(self._base, steps))
        return self._table[t - self._start]
