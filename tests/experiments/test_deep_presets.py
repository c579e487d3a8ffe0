"""``deep-presets``: config checks, a tiny end-to-end run, and the claims' verdicts on
hand-made numbers (the coverage measure is tested in tests/explore/test_coverage.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from frugalrl.agents import SACConfig
from frugalrl.core.errors import InputError
from frugalrl.experiments import deep_presets as dp
from frugalrl.runner.registry import get_experiment

TINY = replace(
    dp.make_config("quick"),
    seeds=2,
    episodes=2,
    episode_steps=12,
    sac=SACConfig(actor_hidden=(8,), critic_hidden=(8,), batch_size=8, warmup_steps=8),
    deep_overrides={"batch_size": 8, "warmup_steps": 8, "updates_per_step": 1},
    counter_capacity=64,
    buffer_size=1000,
    n_boot=50,
)


def test_config_errors():
    with pytest.raises(InputError, match="^bins"):
        replace(TINY, bins=(0, 2))
    with pytest.raises(InputError, match="^methods"):
        replace(TINY, methods=("sac", "bbe"))
    # `--set 'deep_overrides={"hidden":[512,512]}'` arrives as a list: it must reach the
    # preset as the tuple a width field holds, and a misspelt field fails before any cell
    wide = replace(TINY, deep_overrides={"hidden": [16, 16]})
    assert dp.deep_config(wide, "deep_fast").hidden == (16, 16)
    with pytest.raises(InputError, match="^deep_overrides: DEEP has no hyperparameter 'hiden'"):
        replace(TINY, deep_overrides={"hiden": [16, 16]})


def test_presets_differ_only_in_the_fast_fields():
    paper, fast = dp.deep_config(TINY, "deep_paper"), dp.deep_config(TINY, "deep_fast")
    assert paper.batch_size == fast.batch_size == 8  # shared override on both
    changed = {k for k in paper.__dataclass_fields__ if getattr(paper, k) != getattr(fast, k)}
    assert changed == {"hidden", "update_candidates", "behaviour_candidates"}
    assert dp.make_config("paper").deep_overrides == {}
    with pytest.raises(InputError, match="^method"):
        dp.deep_config(TINY, "sac")


def test_tiny_run_end_to_end(tmp_path):
    # plain SAC and the fast preset (each DEEP preset compiles its own programs: the
    # paper preset's are the same code with other sizes, see the test above)
    cfg = replace(TINY, seeds=1, methods=("sac", "deep_fast"))
    assert get_experiment("deep-presets") is dp.EXPERIMENT
    cells = dp.cells(cfg)
    assert [c.id for c in cells] == ["deep_fast-seed0", "sac-seed0"]
    metrics = {c.id: dp.run_cell(cfg, c, tmp_path) for c in cells}
    total = cfg.bins[0] * cfg.bins[1]
    for m in metrics.values():
        curve = np.asarray(m["coverage_curve"])
        assert curve.shape == (2,) and np.all(np.diff(curve) >= 0)
        assert 1 <= m["cells_visited"] <= min(total, 2 * (cfg.episode_steps + 1))
        assert m["coverage"] == curve[-1] == m["cells_visited"] / total
        assert 0.0 <= m["max_distance"] <= cfg.length - 0.1 + 1e-6
        assert m["steps_per_s"] > 0
    claims = {c.id: c for c in dp.claims(cfg, metrics)}
    assert set(claims) == {"fast-keeps-coverage", "deep-covers-more-than-sac"}
    # without the paper preset neither claim can be decided
    assert not any(c.reproduced for c in claims.values())
    ev = claims["deep-covers-more-than-sac"].evidence
    assert ev["deep_fast/coverage_mean"] == metrics["deep_fast-seed0"]["coverage"]
    assert ev["deep_paper/seeds"] == 0.0
    assert all(p.stat().st_size > 0 for p in dp.plots(cfg, metrics, tmp_path))


def _cell(method, coverage, speed=100.0):
    return {"method": method, "coverage": coverage, "max_distance": 1.0, "steps_per_s": speed}


def test_claims_from_hand_made_metrics():
    cfg = replace(TINY, seeds=3, n_boot=200)
    good = {
        "p0": _cell("deep_paper", 0.50, 10.0),
        "p1": _cell("deep_paper", 0.60, 10.0),
        "p2": _cell("deep_paper", 0.70, 10.0),
        "f0": _cell("deep_fast", 0.50, 40.0),
        "f1": _cell("deep_fast", 0.55, 40.0),
        "f2": _cell("deep_fast", 0.60, 40.0),
        "s0": _cell("sac", 0.20),
        "s1": _cell("sac", 0.30),
        "s2": _cell("sac", 0.25),
    }
    a, b = dp.claims(cfg, good)
    assert a.reproduced and b.reproduced
    assert np.isclose(a.evidence["deep_fast/coverage_mean"], 0.55)
    assert 0.5 <= a.evidence["deep_paper/coverage_ci_low"] <= 0.6
    assert np.isclose(a.evidence["fast_over_paper_steps_per_s"], 4.0)
    # fast far below paper's interval; SAC above fast: both claims fail
    bad = dict(good, f0=_cell("deep_fast", 0.1), f1=_cell("deep_fast", 0.1))
    bad["s1"] = _cell("sac", 0.9)
    a, b = dp.claims(cfg, bad)
    assert not a.reproduced and not b.reproduced
    # a missing method decides nothing
    a, b = dp.claims(cfg, {k: v for k, v in good.items() if not k.startswith("s")})
    assert a.reproduced and not b.reproduced


def test_standard_config():
    std = dp.make_config("standard")
    assert dp.EXPERIMENT.scales == ("quick", "standard", "paper")
    assert std.seeds >= 5 and std.methods == dp.METHODS and std.episodes == 20
    assert (std.length, std.bins, std.episode_steps, std.frame_skip) == (4.0, (80, 4), 200, 2)
    assert std.deep_overrides == {}  # both presets exactly as they are
    assert dp.deep_config(std, "deep_paper") == dp.deep_config(
        dp.make_config("paper"), "deep_paper"
    )
    assert std.sac.actor_hidden == (256, 256) and std.sac.warmup_steps == 1000
    assert std.counter_capacity >= std.episodes * std.episode_steps  # never evicts
    assert len(dp.cells(std)) == 3 * std.seeds
    with pytest.raises(InputError, match="^scale:"):
        dp.make_config("huge")


def test_standard_claims_decisive_both_ways():
    cfg = dp.make_config("standard")
    n = 6

    def cells(paper, fast, sac):
        out = {}
        for name, vals in (("deep_paper", paper), ("deep_fast", fast), ("sac", sac)):
            out.update({f"{name}-seed{s}": _cell(name, v) for s, v in enumerate(vals)})
        return out

    paper = [0.60, 0.62, 0.58, 0.61, 0.59, 0.60]
    fast = [0.66, 0.65, 0.67, 0.64, 0.66, 0.65]
    sac = [0.15, 0.16, 0.14, 0.15, 0.17, 0.15]
    a, b = dp.claims(cfg, cells(paper, fast, sac))
    assert a.reproduced and a.decisive and b.reproduced and b.decisive
    assert a.thesis and b.thesis and b.evidence["interval_seeds"] == n
    # fast well below paper's interval, SAC above both presets in every seed: decided against
    a, b = dp.claims(cfg, cells(paper, [0.20] * n, [0.90] * n))
    assert not a.reproduced and a.decisive and not b.reproduced and b.decisive
    # fast's interval straddles paper's low end: reproduced but not decided
    a, _ = dp.claims(cfg, cells(paper, [0.40, 0.80, 0.45, 0.75, 0.50, 0.70], sac))
    assert a.reproduced and not a.decisive and "straddles" in a.why
