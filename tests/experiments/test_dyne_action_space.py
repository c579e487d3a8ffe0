"""dyne-action-space experiment (Fig 5.10): a tiny real cell, metrics, claims from numbers."""

from __future__ import annotations

import numpy as np

from frugalrl.experiments.dyne_action_space import (
    EXPERIMENT,
    DynEActionSpaceConfig,
    cells,
    claims,
    distance_rank_correlation,
    knn_overlap,
    make_config,
    outcomes,
    plots,
    run_cell,
)
from frugalrl.runner.registry import module_path

TINY = DynEActionSpaceConfig(
    seeds=1,
    data_steps=600,
    hidden=(16,),
    model_steps=200,
    sequences=300,
    pairs=500,
    knn=5,
    queries=100,
    plot_points=50,
)


def test_tiny_cell_and_plot(tmp_path):
    (cell,) = cells(TINY)
    m = run_cell(TINY, cell, tmp_path)
    for name in ("spearman", "spearman_random"):
        assert -1.0 <= m[name] <= 1.0
    for name in ("knn_overlap", "knn_overlap_random", "knn_overlap_raw_actions"):
        assert 0.0 <= m[name] <= 1.0
    assert m["knn_chance"] == 5 / 299
    assert len(m["outcome_x"]) == len(m["z_y"]) == 50
    (path,) = plots(TINY, {cell.id: m}, tmp_path)
    assert path.exists()


def test_outcomes_are_the_point_mass_displacement():
    seqs = np.array([[[1.0, 0.0]] * 4, [[0.5, -1.0], [0.5, 1.0], [-1.0, 0.0], [0.0, 1.0]]])
    # velocity control, frame skip 4, timestep 0.02: each step moves 0.08 * action.
    np.testing.assert_allclose(outcomes(seqs), [[0.32, 0.0], [0.0, 0.08]], atol=1e-9)


def test_measures_on_known_maps():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(400, 2))
    i, j = rng.integers(0, 400, 300), rng.integers(0, 400, 300)
    keep = i != j
    i, j = i[keep], j[keep]
    rotated = a @ np.array([[0.0, -1.0], [1.0, 0.0]]) * 3.0
    assert distance_rank_correlation(a, rotated, i, j) > 0.999
    assert knn_overlap(a, rotated, np.arange(50), 5) == 1.0
    shuffled = a[rng.permutation(400)]
    assert abs(distance_rank_correlation(a, shuffled, i, j)) < 0.2
    assert knn_overlap(a, shuffled, np.arange(50), 5) < 0.2


def test_claims_follow_the_numbers():
    good = {
        "spearman": 0.95,
        "spearman_random": 0.1,
        "knn_overlap": 0.6,
        "knn_overlap_random": 0.05,
        "knn_overlap_raw_actions": 0.02,
        "knn_chance": 0.001,
    }
    weak = {**good, "spearman": 0.7, "knn_overlap": 0.08}
    assert all(c.reproduced for c in claims(TINY, {"a": good}))
    rho, nn = claims(TINY, {"a": weak})
    assert not rho.reproduced and rho.evidence["spearman"] == 0.7
    assert not nn.reproduced and np.isclose(nn.evidence["overlap_ratio"], 1.6)
    assert not any(c.reproduced for c in claims(TINY, {}))


def test_registered_shape():
    assert EXPERIMENT.name == "dyne-action-space"
    assert module_path("dyne-action-space") == "frugalrl.experiments.dyne_action_space"
    assert make_config("quick").sequences == 10_000 and make_config("paper").hidden == (400, 400)
