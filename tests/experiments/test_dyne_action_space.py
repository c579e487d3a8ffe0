"""dyne-action-space experiment (Fig 5.10): a tiny real cell, metrics, claims from numbers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from frugalrl.core.errors import InputError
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


def test_standard_scale_is_paper_with_more_seeds():
    standard, paper = make_config("standard"), make_config("paper")
    assert EXPERIMENT.scales == ("quick", "standard", "paper")
    assert standard.seeds >= 5 and standard == replace(paper, seeds=standard.seeds)
    assert (standard.min_spearman, standard.min_overlap, standard.min_overlap_ratio) == (
        0.8,
        0.5,
        2.0,
    )
    with pytest.raises(InputError, match="^scale"):
        make_config("huge")


def test_claims_are_decided_by_per_seed_intervals():
    def seeds(rhos, overlaps, random=0.05):
        return {
            f"seed{s}": {
                "spearman": r,
                "spearman_random": 0.1,
                "knn_overlap": o,
                "knn_overlap_random": random,
                "knn_overlap_raw_actions": 0.02,
                "knn_chance": 0.001,
            }
            for s, (r, o) in enumerate(zip(rhos, overlaps, strict=True))
        }

    rho, nn = claims(TINY, seeds([0.95, 0.96, 0.94, 0.95, 0.97], [0.6, 0.62, 0.58, 0.61, 0.6]))
    assert rho.reproduced and rho.decisive and nn.reproduced and nn.decisive
    assert rho.evidence["spearman_ci_low"] > 0.8 and "Fig 5.10" in nn.thesis
    # the overlap straddles 0.5: the claim is open; a low rho is decided against
    rho, nn = claims(TINY, seeds([0.6, 0.62, 0.58, 0.61, 0.6], [0.3, 0.7, 0.45, 0.55, 0.5]))
    assert not rho.reproduced and rho.decisive
    assert not nn.decisive and "knn_overlap" in nn.why
    # an overlap under twice the random one's decides it against, whatever the rest
    _, nn = claims(TINY, seeds([0.9] * 5, [0.6, 0.62, 0.58, 0.61, 0.6], random=0.4))
    assert not nn.reproduced and nn.decisive and "random" in nn.why
