"""``gridworld-exploration``: the standard scale's settings and the claim's decisiveness
on hand-made per-seed numbers (the end-to-end run is in test_gridworld_experiments.py)."""

from __future__ import annotations

import pytest

from frugalrl.core.errors import InputError
from frugalrl.experiments import gridworld_exploration as ge
from frugalrl.runner.experiment import SCALES


def test_standard_config():
    std = ge.make_config("standard")
    assert ge.EXPERIMENT.scales == SCALES
    assert std.seeds >= 5 and std.episodes == 100
    assert std.methods.hidden == (512, 512) and std.methods.explore_updates == 10
    assert len(ge.cells(std)) == len(ge.METHODS) * std.seeds
    assert ge.make_config("quick").episodes == 12  # quick unchanged
    with pytest.raises(InputError, match="^scale:"):
        ge.make_config("huge")


def _metrics(cov):
    return {
        f"{m}-seed{s}": {"method": m, "final_distinct_states": cov[m][s]}
        for m in ge.METHODS
        for s in range(len(cov[m]))
    }


def test_claim_decisive_both_ways():
    cfg = ge.make_config("standard")
    cov = {
        "uniform": [400, 420, 410, 395, 405],
        "bbe": [900, 950, 920, 910, 940],
        "fast": [1500, 1480, 1520, 1490, 1510],
    }
    (c,) = ge.claims(cfg, _metrics(cov))
    assert c.reproduced and c.decisive and c.thesis
    assert c.evidence["fast_minus_bbe_states_ci_low"] > 0
    # BBE below uniform in every seed: decided against
    (c,) = ge.claims(cfg, _metrics(dict(cov, bbe=[300, 310, 305, 290, 300])))
    assert not c.reproduced and c.decisive
    # fast and BBE swap places from seed to seed: not decided
    (c,) = ge.claims(cfg, _metrics(dict(cov, fast=[1000, 850, 990, 860, 980])))
    assert not c.decisive and "straddles" in c.why
    # fewer than 5 seeds never decide
    (c,) = ge.claims(cfg, _metrics({m: v[:3] for m, v in cov.items()}))
    assert c.reproduced and not c.decisive
