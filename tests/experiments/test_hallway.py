"""The ``hallway`` experiment runs end to end on a tiny config; claims read the numbers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from frugalrl.agents import SACConfig
from frugalrl.core.errors import InputError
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
    small_goal=hw.TaskSettings(),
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


def test_small_goal_settings_reach_cells_env_and_claims(tmp_path, monkeypatch):
    quick = hw.make_config("quick")
    assert hw.task_config(quick, "far-goal-with-distractor") == quick  # distractor: shared
    small = hw.task_config(quick, "small-near-goal")
    assert (small.length, small.episode_steps, small.episodes, small.seeds) == (2.4, 200, 8, 8)
    paper = hw.make_config("paper")
    assert hw.task_config(paper, "small-near-goal") == paper  # paper: nothing differs

    cfg = replace(
        TINY,
        tasks=hw.TASKS,
        small_goal=hw.TaskSettings(length=1.5, episode_steps=5, episodes=1, seeds=3),
    )
    ids = [c.id for c in hw.cells(cfg)]
    assert sum(i.startswith("small-near-goal") for i in ids) == 2 * 3
    assert sum(i.startswith("far-goal") for i in ids) == 2 * 1
    made = []
    make_env = hw.make_env

    def recording(config, task):
        env = make_env(config, task)
        made.append((task, env.unwrapped.length, env.env._max_episode_steps))
        return env

    monkeypatch.setattr(hw, "make_env", recording)
    cell = next(
        c for c in hw.cells(cfg) if c.params == {"task": "small-near-goal", "method": "sac"}
    )
    m = hw.run_cell(cfg, cell, tmp_path)
    assert made and all(x == ("small-near-goal", 1.5, 5) for x in made)
    assert len(m["train_return"]) == 1 and list(m["eval_episode"]) == [1.0]
    assert 1 <= m["first_goal_episode"] <= 2  # never found counts as episodes + 1 = 2
    ev = hw.claims(replace(cfg, tasks=("small-near-goal",)), {cell.id: m})[0].evidence
    assert ev["never_found_counts_as"] == 2.0 and ev["length"] == 1.5


def test_task_settings_reject_bad_values():
    with pytest.raises(InputError, match="^episodes:"):
        hw.TaskSettings(episodes=0)
    with pytest.raises(InputError, match="^length:"):
        hw.TaskSettings(length=0.5)
    with pytest.raises(InputError, match="^task:"):
        hw.task_config(TINY, "nope")


def test_standard_config():
    std = hw.make_config("standard")
    assert hw.EXPERIMENT.scales == ("quick", "standard", "paper")
    far, small = (
        hw.task_config(std, "far-goal-with-distractor"),
        hw.task_config(std, "small-near-goal"),
    )
    assert far.seeds >= 5 and small.seeds >= 5
    assert (far.length, far.episode_steps, far.frame_skip, far.episodes) == (2.0, 200, 2, 100)
    assert far.sac.warmup_steps == 5 * far.episode_steps  # the thesis's 5 warm-up episodes
    assert (small.length, small.episodes, small.sac.warmup_steps) == (2.4, 30, 200)
    assert small.sac.actor_hidden == far.sac.actor_hidden == (256, 256)  # only warm-up differs
    assert std.deep == hw.DEEP_PRESETS["fast"] and std.sac.updates_per_step == 1
    assert std.buffer_size >= far.episodes * far.episode_steps  # the replay never wraps
    assert len(hw.cells(std)) == 2 * (far.seeds + small.seeds)
    assert hw.task_config(hw.make_config("quick"), "small-near-goal").sac.warmup_steps == 200
    with pytest.raises(InputError, match="^scale:"):
        hw.make_config("huge")
    with pytest.raises(InputError, match="^warmup_steps:"):
        hw.TaskSettings(warmup_steps=0)


def _seeded(task, method, values):
    """Cells ``TASK-METHOD-seedS`` with hand-made final / first-hit numbers."""
    out = {}
    for s, (final_max, first) in enumerate(values):
        out[f"{task}-{method}-seed{s}"] = {
            "task": task,
            "method": method,
            "final_max_reward": final_max,
            "final_reaches_goal": float(final_max >= 0.5),
            "final_at_distractor": float(0.05 <= final_max < 0.5),
            "first_goal_episode": float(first),
            "max_x_reached": 0.0,
        }
    return out


def test_standard_claims_decisive_both_ways():
    cfg = hw.make_config("standard")
    far, small = "far-goal-with-distractor", "small-near-goal"
    n_far, n_small = cfg.seeds, cfg.small_goal.seeds
    never = cfg.small_goal.episodes + 1
    good = {
        **_seeded(far, "sac", [(0.1, 101)] * n_far),
        **_seeded(far, "deep", [(1.0, 20)] * (n_far - 1) + [(0.1, 101)]),
        **_seeded(small, "sac", [(1.0, 1 + s % 3) for s in range(n_small)]),
        **_seeded(small, "deep", [(1.0, 6 + s % 5) for s in range(n_small)]),
    }
    a, b = hw.claims(cfg, good)
    assert a.reproduced and a.decisive and a.thesis
    assert b.reproduced and b.decisive and b.thesis
    assert a.evidence["interval_seeds"] == n_far and b.evidence["interval_seeds"] == n_small
    # DEEP at the distractor in every seed, and never finding the small goal: decided against
    bad = dict(good)
    bad.update(_seeded(far, "deep", [(0.1, 101)] * n_far))
    bad.update(_seeded(small, "deep", [(0.0, never)] * n_small))
    a, b = hw.claims(cfg, bad)
    assert not a.reproduced and a.decisive and not b.reproduced and b.decisive
    # DEEP at the goal in only 7 of 12 seeds: reproduced, but the interval straddles 0.5
    close = dict(good)
    close.update(_seeded(far, "deep", [(1.0, 20)] * 7 + [(0.1, 101)] * (n_far - 7)))
    a, _ = hw.claims(cfg, close)
    assert a.reproduced and not a.decisive and "deep_at_goal" in a.why
