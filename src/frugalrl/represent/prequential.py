"""True prequential (online) codelength of the labels (eq. 4.6; Blier & Ollivier 2018).

The training split is put in a seeded random order; the labels of the first block
(``block_ends[0]`` examples) are sent with the uniform code, and each later block
``order[block_ends[j]:block_ends[j+1]]`` is sent with a probe trained on the first
``block_ends[j]`` examples (Voita & Titov 2020's chunked online code). All block probes
train in one vmapped program (:func:`train_probes`).

Keys: ``order_key, probe_root = split(jax.random.key(seed))``; the order is
``permutation(order_key, N)`` and the probe trained on the first e examples uses key
``fold_in(probe_root, e)``.

Note: the features were whitened (``ProbeData.whiten``) with statistics of the whole
training split, so the code is online in the labels, not in the whitening.

There is no left/right ``convention`` here (unlike :func:`~frugalrl.represent.mdl`): this
is an actual code, and a decoder can only use a probe trained on labels it has already
decoded, so block ``j + 1`` is always coded by the probe trained on the first
``block_ends[j]`` examples and the first block by the uniform code: the left edge. The
right edge exists only as an estimate of the area under the loss-data curve.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.represent.curves import check_sizes, default_sizes
from frugalrl.represent.data import ProbeData
from frugalrl.represent.probes import (
    DEFAULT_PROBE_CONFIG,
    ProbeConfig,
    per_example_losses,
    train_probes,
)


@dataclass(frozen=True)
class PrequentialCode:
    """Online codelength of the training labels, block by block (nats)."""

    block_ends: np.ndarray
    """(J,) int64 cumulative example counts at the end of each block, strictly increasing."""
    block_codelengths: np.ndarray
    """(J,) nats per block; the first is ``uniform_cost * block_ends[0]``."""
    total: float
    """Sum of the block codelengths (nats)."""


def prequential_keys(seed: int, n_train: int) -> tuple[np.ndarray, jax.Array]:
    """(order, probe_root): the example order and the root key of the block probes."""
    order_key, probe_root = jax.random.split(jax.random.key(seed))
    return np.asarray(jax.random.permutation(order_key, n_train)), probe_root


def prequential_codelength(
    data: ProbeData,
    *,
    block_ends: Sequence[int] | np.ndarray | None = None,
    config: ProbeConfig = DEFAULT_PROBE_CONFIG,
    seed: int = 0,
    metric: str = "nll",
) -> PrequentialCode:
    """Prequential (online) codelength of ``data.y_train`` given the features (eq. 4.6).

    Args:
      data: probe data; only the training split is coded.
      block_ends: strictly increasing block ends in [1, N]; default
        :func:`default_sizes` (N) (log-uniform from 10 to N).
      config: probe configuration.
      seed: seed of the example order and the probes.
      metric: must be "nll" (a codelength needs the log-loss).

    Returns:
      A :class:`PrequentialCode` with per-block and total codelength in nats.
    """
    if metric != "nll":
        raise InputError(f"metric: a codelength needs 'nll', got {metric!r}")
    n = data.n_train
    ends = default_sizes(n) if block_ends is None else check_sizes(block_ends, n, "block_ends")
    order, probe_root = prequential_keys(seed, n)
    codes = np.zeros(ends.size, np.float64)
    codes[0] = data.uniform_cost() * int(ends[0])
    if ends.size > 1:
        train_ends = ends[:-1]
        subsets = [order[:e] for e in train_ends]
        keys = jax.vmap(lambda e: jax.random.fold_in(probe_root, e))(train_ends.astype(np.uint32))
        params = train_probes(data, subsets, keys, config)
        coded = order[int(ends[0]) : int(ends[-1])]
        losses = per_example_losses(
            params, data.x_train[coded], data.y_train[coded], data.task, data.num_classes, config
        )["nll"].astype(np.float64)
        for j in range(ends.size - 1):
            lo, hi = int(ends[j]) - int(ends[0]), int(ends[j + 1]) - int(ends[0])
            codes[j + 1] = losses[j, lo:hi].sum()
    return PrequentialCode(block_ends=ends, block_codelengths=codes, total=float(codes.sum()))
