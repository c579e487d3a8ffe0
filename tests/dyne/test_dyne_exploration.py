"""dyne-exploration experiment: a tiny real cell, and claims computed from the numbers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from frugalrl.experiments.dyne_exploration import (
    EXPERIMENT,
    DynEExplorationConfig,
    cells,
    claims,
    make_config,
    plots,
    run_cell,
)

TINY = DynEExplorationConfig(
    seeds=1, data_steps=600, hidden=(16,), model_steps=100, decoder_steps=200, episodes=2
)


def test_tiny_cell_and_plot(tmp_path):
    (cell,) = cells(TINY)
    m = run_cell(TINY, cell, tmp_path)
    assert 0.0 <= m["raw_far_fraction"] <= 0.1  # 95th percentile of its own distances
    assert 0.0 <= m["dyne_far_fraction"] <= 1.0
    assert np.sum(m["raw_hist"]) == np.sum(m["dyne_hist"]) == TINY.episodes * TINY.horizon
    (path,) = plots(TINY, {cell.id: m}, tmp_path)
    assert path.exists()


def test_claim_follows_the_numbers():
    cfg = replace(TINY, min_ratio=3.0)
    far = {"raw_far_fraction": 0.05, "dyne_far_fraction": 0.3}
    near = {"raw_far_fraction": 0.05, "dyne_far_fraction": 0.1}
    assert claims(cfg, {"a": far})[0].reproduced
    (c,) = claims(cfg, {"a": near})
    assert not c.reproduced and c.evidence["visit_ratio"] == 2.0
    assert not claims(cfg, {})[0].reproduced


def test_registered_shape():
    assert EXPERIMENT.name == "dyne-exploration"
    assert make_config("paper").hidden == (400, 400) and make_config("quick").seeds >= 1
