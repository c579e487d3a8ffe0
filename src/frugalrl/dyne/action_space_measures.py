"""Does a DynE action space keep outcomes' neighbourhoods? (thesis App. 5.D, Fig 5.10).

Random k-action sequences are run on PointMass (:func:`pointmass_outcomes`, their
displacement) and embedded by a DynE action encoder (:func:`embed_action_sequences`,
whitened per dimension as the agent's action space is). Two numbers compare the two
spaces: :func:`distance_rank_correlation` (Spearman's ρ of pairwise distances) and
:func:`knn_overlap` (shared nearest neighbours).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from scipy.stats import spearmanr

from frugalrl.core.errors import InputError
from frugalrl.dyne.model import encode_actions_raw, normalise_actions
from frugalrl.dyne.value_smoothness import standardise
from frugalrl.envs.pointmass import PointMassEnv


def pointmass_outcomes(sequences: np.ndarray) -> np.ndarray:
    """Run each ``(k, 2)`` sequence from the origin of PointMass: ``(N, 2)`` displacements."""
    env = PointMassEnv(init_range=0.0)
    out = np.zeros((len(sequences), 2))
    for n, seq in enumerate(sequences):
        obs, _ = env.reset(seed=0)
        start = obs[:2].copy()
        for a in seq:
            obs, *_ = env.step(a)
        out[n] = obs[:2] - start
    return out


def embed_action_sequences(
    encoder: Any, sequences: np.ndarray, low: Any, high: Any, activation: str
) -> np.ndarray:
    """Posterior means of ``(N, k, A)`` action sequences under a DynE action encoder,
    per-dimension z-scored (:func:`~frugalrl.dyne.standardise`).

    Args:
      encoder: the action encoder's parameters (``model.params["action_encoder"]``).
      sequences: ``(N, k, A)`` raw actions.
      low, high: the action bounds the model was trained with.
      activation: the model's activation.
    """
    unit = normalise_actions(sequences, low, high)
    mu, _ = encode_actions_raw(encoder, unit, activation)
    return standardise(np.asarray(mu, np.float64))


def knn_overlap(a: np.ndarray, b: np.ndarray, queries: np.ndarray, knn: int) -> float:
    """Mean fraction of each query's ``knn`` nearest neighbours in ``a`` also nearest in ``b``.

    Args:
      a, b: ``(N, Da)`` and ``(N, Db)``: the same N points in two spaces.
      queries: indices of the query points.
      knn: neighbours per query (the point itself excluded).

    Returns:
      The overlap in ``[0, 1]``.

    Raises:
      InputError: ``a`` and ``b`` of different lengths, or ``knn`` not in ``[1, N - 1]``.
    """
    if len(a) != len(b):
        raise InputError(f"b: must hold the {len(a)} points of a, got {len(b)}")
    if not 1 <= knn < len(a):
        raise InputError(f"knn: must be in [1, {len(a) - 1}], got {knn}")
    na = cKDTree(a).query(a[queries], knn + 1)[1][:, 1:]
    nb = cKDTree(b).query(b[queries], knn + 1)[1][:, 1:]
    return float(np.mean([len(set(x) & set(y)) / knn for x, y in zip(na, nb, strict=True)]))


def distance_rank_correlation(a: np.ndarray, b: np.ndarray, i: np.ndarray, j: np.ndarray) -> float:
    """Spearman's ρ between ``||a_i - a_j||`` and ``||b_i - b_j||`` over the given pairs."""
    da = np.linalg.norm(a[i] - a[j], axis=-1)
    db = np.linalg.norm(b[i] - b[j], axis=-1)
    return float(spearmanr(da, db).statistic)
