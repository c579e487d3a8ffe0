"""Outcome and DynE-action-space neighbourhoods (App. 5.D): the measures against references."""

from __future__ import annotations

import itertools

import jax
import numpy as np
import pytest
from scipy.stats import spearmanr

from frugalrl.core.errors import InputError
from frugalrl.dyne import DynEConfig, init_dyne_params
from frugalrl.dyne.action_space_measures import (
    distance_rank_correlation,
    embed_action_sequences,
    knn_overlap,
    pointmass_outcomes,
)


def _brute_neighbours(x, i, knn):
    d = np.linalg.norm(x - x[i], axis=1)
    d[i] = np.inf
    return set(np.argsort(d, kind="stable")[:knn])


def test_knn_overlap_matches_brute_force():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(40, 2)), rng.normal(size=(40, 3))
    queries = np.arange(0, 40, 3)
    want = np.mean([len(_brute_neighbours(a, q, 4) & _brute_neighbours(b, q, 4)) / 4
                    for q in queries])  # fmt: skip
    assert knn_overlap(a, b, queries, 4) == pytest.approx(want)
    assert knn_overlap(a, 5 * a + 1, queries, 4) == 1.0  # neighbourhoods kept exactly
    with pytest.raises(InputError, match="^b"):
        knn_overlap(a, b[:10], queries, 4)
    with pytest.raises(InputError, match="^knn"):
        knn_overlap(a, b, queries, 40)


def test_distance_rank_correlation_of_pairs():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(30, 2))
    pairs = np.array(list(itertools.combinations(range(30), 2)))
    i, j = pairs[:, 0], pairs[:, 1]
    assert distance_rank_correlation(a, 3 * a, i, j) == pytest.approx(1.0)
    b = rng.normal(size=(30, 4))
    want = spearmanr(np.linalg.norm(a[i] - a[j], axis=1), np.linalg.norm(b[i] - b[j], axis=1))
    assert distance_rank_correlation(a, b, i, j) == pytest.approx(want.statistic)


def test_pointmass_outcomes_are_displacements_from_the_origin():
    seqs = np.zeros((3, 4, 2), np.float32)
    seqs[1] = 1.0
    seqs[2] = -1.0
    out = pointmass_outcomes(seqs)
    assert out.shape == (3, 2)
    np.testing.assert_allclose(out[0], 0.0, atol=1e-7)
    assert np.all(out[1] > 0) and np.all(out[2] < 0)
    np.testing.assert_allclose(out[1], -out[2], atol=1e-6)  # the origin is a symmetric start


def test_embedded_sequences_are_z_scored():
    cfg = DynEConfig(hidden=(8,))
    params = init_dyne_params(jax.random.key(0), 2, 2, 4, cfg)
    seqs = np.random.default_rng(2).uniform(-1, 1, (50, 4, 2)).astype(np.float32)
    z = embed_action_sequences(params["action_encoder"], seqs, -1.0, 1.0, cfg.activation)
    assert z.shape[0] == 50 and z.ndim == 2 and z.dtype == np.float64
    np.testing.assert_allclose(z.mean(0), 0.0, atol=1e-9)
    np.testing.assert_allclose(z.std(0), 1.0, atol=1e-9)
