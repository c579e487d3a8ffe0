"""``gridworld-warmstart``: the standard scale's settings and the claims' decisiveness on
hand-made per-seed numbers (the end-to-end run is in test_gridworld_experiments.py)."""

from __future__ import annotations

import pytest

from frugalrl.core.errors import InputError
from frugalrl.experiments import gridworld_warmstart as gw
from frugalrl.runner.experiment import SCALES


def test_standard_config():
    std = gw.make_config("standard")
    assert gw.EXPERIMENT.scales == SCALES
    assert std.seeds >= 5 and std.episodes == 100 and std.warmstart_episodes == 20
    assert std.methods.hidden == (512, 512) and std.methods.task_updates == 1
    assert std.auc_ratio == gw.make_config("paper").auc_ratio == 0.8
    assert len(gw.cells(std)) == len(gw.METHODS) * std.seeds
    assert gw.make_config("quick").methods.task_updates == 4  # quick unchanged
    with pytest.raises(InputError, match="^scale:"):
        gw.make_config("huge")


def _metrics(auc, states):
    """Cells of 5 seeds: ``auc[method]`` / ``states[method]`` are per-seed lists."""
    return {
        f"{m}-seed{s}": {
            "method": m,
            "eval_auc": auc[m][s],
            "final_distinct_states": states[m][s],
        }
        for m in gw.METHODS
        for s in range(5)
    }


def test_claims_decisive_both_ways():
    cfg = gw.make_config("standard")
    auc = {
        "ddqn": [0.70, 0.72, 0.68, 0.71, 0.69],
        "bbe": [0.20, 0.25, 0.22, 0.18, 0.24],
        "deep": [0.69, 0.70, 0.71, 0.66, 0.72],
    }
    states = {
        "ddqn": [300, 320, 310, 305, 315],
        "bbe": [600, 620, 610, 590, 605],
        "deep": [1400, 1420, 1390, 1410, 1405],
    }
    claims = {c.id: c for c in gw.claims(cfg, _metrics(auc, states))}
    for c in claims.values():
        assert c.reproduced and c.decisive, c.id
        assert c.thesis and c.evidence["interval_seeds"] == 5.0
    assert claims["deep-visits-more"].evidence["deep_minus_bbe_states_ci_low"] > 0
    # DEEP far below 80% of DDQN in every seed: decided against
    slow = dict(auc, deep=[0.10, 0.12, 0.08, 0.11, 0.09])
    c = next(c for c in gw.claims(cfg, _metrics(slow, states)) if c.id == "deep-as-fast-as-ddqn")
    assert not c.reproduced and c.decisive and "wrong side" in c.why
    # a difference whose sign changes from seed to seed decides nothing
    mixed = dict(states, deep=[700, 500, 650, 550, 640])
    c = next(c for c in gw.claims(cfg, _metrics(auc, mixed)) if c.id == "deep-visits-more")
    assert not c.decisive and "straddles" in c.why
