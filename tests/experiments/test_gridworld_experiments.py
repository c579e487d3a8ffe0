"""The grid-world exploration experiments run end to end on a tiny grid; claims read numbers."""

from dataclasses import replace

import numpy as np

from frugalrl.experiments import gridworld_exploration as ge
from frugalrl.experiments import gridworld_warmstart as gw
from frugalrl.experiments._gridworld_explore import GridMethods

TINY = GridMethods(size=6, hidden=(16,), explore_updates=2)


def test_warmstart_cells_claims_plots_and_panel(tmp_path):
    cfg = replace(
        gw.make_config("quick"),
        seeds=1,
        episodes=2,
        warmstart_episodes=1,
        eval_every=1,
        methods=TINY,
    )
    metrics = {}
    for cell in gw.cells(cfg):
        work = tmp_path / cell.id
        work.mkdir()
        metrics[cell.id] = gw.run_cell(cfg, cell, work)
        assert (work / f"panel-{cell.params['method']}.png").stat().st_size > 0
        assert len(metrics[cell.id]["eval_return"]) == 2
    claims = {c.id: c for c in gw.claims(cfg, metrics)}
    assert set(claims) == {"deep-as-fast-as-ddqn", "bbe-lags", "deep-visits-more"}
    states = claims["deep-visits-more"].evidence
    assert claims["deep-visits-more"].reproduced == (
        states["distinct_states_deep"]
        > max(states["distinct_states_ddqn"], states["distinct_states_bbe"])
    )
    assert all(p.exists() for p in gw.plots(cfg, metrics, tmp_path))


def test_exploration_claim_is_computed(tmp_path):
    cfg = replace(ge.make_config("quick"), seeds=1, episodes=2, methods=TINY)
    metrics = {c.id: ge.run_cell(cfg, c, tmp_path) for c in ge.cells(cfg)}
    (claim,) = ge.claims(cfg, metrics)
    cov = claim.evidence
    assert claim.reproduced == (
        cov["distinct_states_fast"] > cov["distinct_states_bbe"] > cov["distinct_states_uniform"]
    )
    assert all(1 <= m["final_distinct_states"] <= 36 for m in metrics.values())
    assert np.all(np.diff(metrics["uniform-seed0"]["distinct_states"]) >= 0)
    assert ge.plots(cfg, metrics, tmp_path)[0].exists()
