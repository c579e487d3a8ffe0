"""The ``hallway`` experiment runs end to end on a tiny config; claims read the numbers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from frugalrl.agents import SACConfig
from frugalrl.experiments import hallway as hw
from frugalrl.explore import DEEPConfig
from frugalrl.runner.registry import get_experiment

TINY = replace(
    hw.make_config("quick"),
    seeds=1,
    episodes=2,
    episode_steps=12,
    eval_every=4,  # not a divisor: the final policy is still evaluated
    sac=SACConfig(actor_hidden=(8,), critic_hidden=(8,), batch_size=8, warmup_steps=8),
    deep=DEEPConfig(
        hidden=(8,), batch_size=8, warmup_steps=8, update_candidates=4, behaviour_candidates=4
    ),
    counter_capacity=64,
    buffer_size=1000,
    tasks=("small-near-goal",),
)


def test_cells_claims_and_plots(tmp_path):
    assert get_experiment("hallway") is hw.EXPERIMENT
    cells = hw.cells(TINY)
    assert len(cells) == 2 and len({c.id for c in cells}) == 2
    metrics = {c.id: hw.run_cell(TINY, c, tmp_path) for c in cells}
    for m in metrics.values():
        assert len(m["train_return"]) == 2 and len(m["train_max_x"]) == 2
        assert list(m["eval_episode"]) == [2.0]  # the final evaluation
        assert 1 <= m["first_goal_episode"] <= 3
        assert m["final_reaches_goal"] == float(m["final_max_reward"] >= TINY.hit_reward)
    claims = {c.id: c for c in hw.claims(TINY, metrics)}
    assert set(claims) == {"small-goal-sac-first-deep-eventually"}
    ev = claims["small-goal-sac-first-deep-eventually"].evidence
    assert claims["small-goal-sac-first-deep-eventually"].reproduced == bool(
        ev["sac_mean_first_hit_episode"] < ev["deep_mean_first_hit_episode"]
        and ev["deep_frac_found"] >= 0.5
    )
    assert all(p.stat().st_size > 0 for p in hw.plots(TINY, metrics, tmp_path))


def test_claims_from_hand_made_metrics():
    def cell(task, method, final_max, first):
        return {
            "task": task,
            "method": method,
            "final_max_reward": final_max,
            "final_reaches_goal": float(final_max >= 0.5),
            "final_at_distractor": float(0.05 <= final_max < 0.5),
            "first_goal_episode": float(first),
            "max_x_reached": 0.0,
        }

    cfg = replace(TINY, episodes=10, seeds=2, tasks=hw.TASKS)
    good = {
        "a": cell("far-goal-with-distractor", "sac", 0.1, 11),
        "b": cell("far-goal-with-distractor", "sac", 0.1, 11),
        "c": cell("far-goal-with-distractor", "deep", 1.0, 3),
        "d": cell("far-goal-with-distractor", "deep", 0.1, 11),
        "e": cell("small-near-goal", "sac", 1.0, 1),
        "f": cell("small-near-goal", "sac", 1.0, 2),
        "g": cell("small-near-goal", "deep", 1.0, 5),
        "h": cell("small-near-goal", "deep", 0.0, 11),  # never found
    }
    a, b = hw.claims(cfg, good)
    assert a.reproduced and b.reproduced
    assert b.evidence["deep_mean_first_hit_episode"] == 8.0
    bad = dict(good, c=cell("far-goal-with-distractor", "deep", 0.1, 11))
    bad["g"] = cell("small-near-goal", "deep", 0.0, 11)
    a, b = hw.claims(cfg, bad)
    assert not a.reproduced and not b.reproduced
    assert np.isclose(a.evidence["deep_frac_at_goal"], 0.0)
