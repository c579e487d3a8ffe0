"""State-coverage measures of exploration (thesis Fig 3.3, §3.5.1).

How much of a bounded observation space a behaviour has visited: a fixed grid of equal
cells covers the bounds (:func:`cell_indices`), the coverage after ``n`` episodes is the
fraction of cells holding an observation of the first ``n`` (:func:`coverage_curve`), and
the farthest distance from the start along one dimension (:func:`max_distance_curve`).
Plain NumPy on recorded observations (e.g. :class:`frugalrl.envs.recorders.ObservationRecorder`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from frugalrl.core.errors import InputError


def cell_indices(obs: Any, bins: tuple[int, ...], low: Any = -1.0, high: Any = 1.0) -> np.ndarray:
    """Grid cell of each observation: ``(M, d)`` -> ``(M, d)`` int indices.

    Cell ``i`` of dimension ``k`` holds ``low_k + i w_k <= o_k < low_k + (i + 1) w_k`` with
    ``w_k = (high_k - low_k) / bins_k``; the upper bound belongs to the last cell and
    values outside the bounds are clipped into the first / last cell.

    Args:
      obs: ``(M, d)`` observations (or one ``(d,)``).
      bins: cells per dimension (``d`` positive integers).
      low: lower bounds (scalar or ``(d,)``).
      high: upper bounds (scalar or ``(d,)``), above ``low``.

    Returns:
      ``(M, d)`` int64 cell indices.

    Raises:
      InputError: shapes or bounds do not fit.
    """
    o = np.atleast_2d(np.asarray(obs, np.float64))
    nb = np.asarray(bins, np.int64)
    if nb.ndim != 1 or nb.size != o.shape[1] or np.any(nb < 1):
        raise InputError(f"bins: expected {o.shape[1]} positive integers, got {bins!r}")
    lo = np.broadcast_to(np.asarray(low, np.float64), nb.shape)
    hi = np.broadcast_to(np.asarray(high, np.float64), nb.shape)
    if np.any(hi <= lo):
        raise InputError(f"high: must exceed low in every dim, got {low!r} / {high!r}")
    idx = np.floor((o - lo) / (hi - lo) * nb).astype(np.int64)
    return np.clip(idx, 0, nb - 1)


def coverage_curve(
    episodes: Sequence[Any], bins: tuple[int, ...], low: Any = -1.0, high: Any = 1.0
) -> np.ndarray:
    """Fraction of grid cells visited by the first ``n`` episodes, for every ``n``.

    Args:
      episodes: per episode an ``(T_e, d)`` array of its observations.
      bins, low, high: the grid (see :func:`cell_indices`).

    Returns:
      ``(len(episodes),)`` cumulative fractions in ``[0, 1]``.
    """
    total = int(np.prod(bins))
    seen: set[tuple[int, ...]] = set()
    out = []
    for ep in episodes:
        seen.update(map(tuple, cell_indices(ep, bins, low, high).tolist()))
        out.append(len(seen) / total)
    return np.asarray(out, np.float64)


def max_distance_curve(episodes: Sequence[Any], dim: int = 0, scale: float = 1.0) -> np.ndarray:
    """Farthest distance from the start along ``dim`` reached by the first ``n`` episodes.

    The start is the first observation of the first episode; distances are
    ``|o_dim - start_dim|`` after multiplying the coordinate by ``scale`` (e.g. half a
    hallway's length, to turn a ``[-1, 1]`` rescaled position back into its units).

    Args:
      episodes: per episode an ``(T_e, d)`` array of its observations (``T_e >= 1``).
      dim: the observation dimension measured.
      scale: factor applied to that coordinate before measuring.

    Returns:
      ``(len(episodes),)`` non-decreasing distances.

    Raises:
      InputError: no episodes, an empty episode, or ``dim`` out of range.
    """
    eps = [np.atleast_2d(np.asarray(e, np.float64)) for e in episodes]
    if not eps or any(e.shape[0] == 0 for e in eps):
        raise InputError("episodes: need at least one episode, each with an observation")
    if not 0 <= dim < eps[0].shape[1]:
        raise InputError(f"dim: must be in [0, {eps[0].shape[1]}), got {dim!r}")
    start = float(eps[0][0, dim]) * scale
    dist = np.maximum.accumulate([float(np.max(np.abs(e[:, dim] * scale - start))) for e in eps])
    return np.asarray(dist, float)
