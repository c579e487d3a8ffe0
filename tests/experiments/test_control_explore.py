"""control-explore runs end to end with a tiny config; claims read the cells' numbers."""

from dataclasses import replace

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.experiments import control_explore as ce
from frugalrl.runner.registry import get_experiment

TINY_SAC = dict(
    ce.QUICK_SAC, actor_hidden=(16,), critic_hidden=(16,), batch_size=16, warmup_steps=16
)
TINY_DEEP = dict(ce.QUICK_DEEP, hidden=(16,), batch_size=16, warmup_steps=16)


def _tiny(**kw):
    base = replace(
        ce.make_config("quick"),
        seeds=1,
        tasks=("walker-walk", "walker-walk_explore"),
        methods=("sac", "sac_deep"),
        episodes=2,
        episode_steps=12,
        eval_every=1,
        final_eval_episodes=1,
        sac_overrides=TINY_SAC,
        deep_overrides=TINY_DEEP,
        count_capacity=64,
        buffer_size=1000,
        n_boot=50,
    )
    return replace(base, **kw)


def test_configs_and_registration():
    assert get_experiment("control-explore") is ce.EXPERIMENT
    paper = ce.make_config("paper")
    assert set(paper.tasks) == set(ce.ORIGINAL_TASKS + ce.EXPLORE_TASKS)
    assert paper.episodes == 100 and paper.episode_steps == 1000 and paper.seeds == 8
    sc = ce.sac_config(paper)
    assert sc.actor_hidden == (1024, 1024) and sc.batch_size == 1024 and sc.init_temperature == 0.1
    assert ("sac_2q" in paper.methods) == ce.sac2q_available()
    quick = ce.make_config("quick")
    assert set(quick.tasks) == {"walker-walk", "walker-walk_explore"}
    assert quick.seeds == 2 and quick.methods == ce.BASE_METHODS
    # the table holds every quick step, so no visit is ever evicted
    assert quick.count_capacity >= quick.episodes * quick.episode_steps
    with pytest.raises(InputError, match="^tasks:"):
        replace(quick, tasks=("cheetah-run",))
    with pytest.raises(InputError, match="^episode_steps:"):
        replace(quick, episode_steps=2000)
    # overrides are typed as `--set` types them, and a bad one fails before any cell runs
    assert ce.deep_config(replace(quick, deep_overrides={"hidden": [32, 32]})).hidden == (32, 32)
    with pytest.raises(InputError, match="^sac_overrides: sac has no hyperparameter 'actor_hiden'"):
        replace(quick, sac_overrides={"actor_hiden": [8]})
    with pytest.raises(InputError, match="^deep_overrides hidden: must be tuple"):
        replace(quick, deep_overrides={"hidden": "wide"})
    with pytest.raises(InputError, match="^sac_preset: unknown preset 'nope'"):
        replace(quick, sac_preset="nope")


def test_quick_tasks_give_a_signal():
    """Each quick task pays a nonzero reward at every one of a few random-action steps,
    so the quick run can decide the claims (a sparse task gives exactly 0 nearly always)."""
    quick = ce.make_config("quick")
    for task in quick.tasks:
        env = ce.make_task_env(task, quick.episode_steps)
        rng = np.random.default_rng(0)
        env.reset(seed=0)
        rewards = [
            env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))[1]
            for _ in range(10)
        ]
        env.close()
        assert min(rewards) > 0.0, task


def test_tiny_run_claims_and_plots(tmp_path):
    cfg = _tiny()
    cells = ce.cells(cfg)
    assert len(cells) == 4 and cells[0].params["method"] == "sac_deep"
    assert [c.params["method"] for c in cells] == ["sac_deep", "sac", "sac", "sac_deep"]
    metrics = {c.id: ce.run_cell(cfg, c, tmp_path) for c in cells}
    for m in metrics.values():
        assert len(m["eval_return"]) == 2 and len(m["train_return"]) == 2
        assert np.isfinite(m["final_return"])
    claims = {c.id: c for c in ce.claims(cfg, metrics)}
    orig, expl = claims["deep-matches-sac-originals"], claims["deep-beats-sac-explore"]
    # the walker's stand reward is never exactly 0, so both tasks decide their claim
    assert orig.evidence["tasks_tested"] == 1 and expl.evidence["tasks_tested"] == 1
    assert "walker-walk" in orig.statement and "walker-walk_explore" in expl.statement
    e, o = expl.evidence, orig.evidence
    assert expl.reproduced == (
        e["walker-walk_explore/sac_deep/mean"] > e["walker-walk_explore/sac/mean"]
    )
    assert orig.reproduced == (o["walker-walk/sac_deep/mean"] >= o["walker-walk/sac/ci_low"])
    paths = ce.plots(cfg, metrics, tmp_path)
    assert len(paths) == 2 and all(p.stat().st_size > 0 for p in paths)


def test_claims_without_data_are_not_reproduced():
    cfg = _tiny(tasks=("reacher-hard",), methods=("sac", "sac_bbe"))
    fake = {
        "a": {"task": "reacher-hard", "method": "sac", "final_return": 1.0},
        "b": {"task": "reacher-hard", "method": "sac_bbe", "final_return": 2.0},
    }
    for claim in ce.claims(cfg, fake):
        assert not claim.reproduced
        assert claim.evidence["tasks_tested"] == 0
        assert "Not decided" in claim.statement


def test_claim_rules_on_fixed_numbers():
    cfg = _tiny(methods=("sac", "sac_deep"), seeds=2)

    def cell(task, method, r):
        return {"task": task, "method": method, "final_return": r}

    data = [
        cell("reacher-hard", "sac", 10.0),
        cell("reacher-hard", "sac", 20.0),
        cell("reacher-hard", "sac_deep", 12.0),  # mean 13 < 15 but >= SAC's CI low end
        cell("reacher-hard", "sac_deep", 14.0),
        cell("reacher-hard_explore", "sac", 5.0),
        cell("reacher-hard_explore", "sac", 5.0),
        cell("reacher-hard_explore", "sac_deep", 5.0),  # tie: not better
        cell("reacher-hard_explore", "sac_deep", 5.0),
    ]
    claims = {c.id: c for c in ce.claims(cfg, {str(i): m for i, m in enumerate(data)})}
    assert claims["deep-matches-sac-originals"].reproduced
    assert not claims["deep-beats-sac-explore"].reproduced
    data[1] = cell("reacher-hard", "sac", 40.0)  # SAC's interval moves above DEEP
    data[0] = cell("reacher-hard", "sac", 40.0)
    claims = {c.id: c for c in ce.claims(cfg, {str(i): m for i, m in enumerate(data)})}
    assert not claims["deep-matches-sac-originals"].reproduced
    # all-zero returns decide nothing: flagged, not counted, not reproduced
    zeros = {str(i): dict(m, final_return=0.0) for i, m in enumerate(data)}
    for claim in ce.claims(cfg, zeros):
        assert not claim.reproduced and claim.evidence["tasks_tested"] == 0
        assert any(k.endswith("/no_signal") for k in claim.evidence)


def test_standard_config():
    from frugalrl.explore import DEEP_PRESETS

    std = ce.make_config("standard")
    assert ce.EXPERIMENT.scales == ("quick", "standard", "paper")
    assert std.seeds >= 5 and {"sac", "sac_deep"} <= set(std.methods)
    originals = [t for t in std.tasks if t in ce.ORIGINAL_TASKS]
    explores = [t for t in std.tasks if t in ce.EXPLORE_TASKS]
    assert originals and explores  # both claims have a task
    assert all(f"{t}_explore" in explores for t in originals)
    assert std.episode_steps == 1000 and std.episodes >= 20
    sc = ce.sac_config(std)
    assert sc.actor_hidden == (256, 256) and sc.warmup_steps == 5000 and sc.init_temperature == 0.1
    assert ce.deep_config(std) == DEEP_PRESETS["fast"]
    assert std.count_bandwidth_samples == 2**15  # the paper table's kernel width
    assert std.buffer_size >= std.episodes * std.episode_steps
    assert len(ce.cells(std)) == len(std.tasks) * len(std.methods) * std.seeds
    with pytest.raises(InputError, match="^scale:"):
        ce.make_config("huge")


def test_standard_claims_decisive_both_ways():
    cfg = ce.make_config("standard")

    def cells(orig_deep, orig_sac, expl_deep, expl_sac):
        out = {}
        for task, method, vals in (
            ("ball_in_cup-catch", "sac_deep", orig_deep),
            ("ball_in_cup-catch", "sac", orig_sac),
            ("ball_in_cup-catch_explore", "sac_deep", expl_deep),
            ("ball_in_cup-catch_explore", "sac", expl_sac),
        ):
            for s, r in enumerate(vals):
                out[f"{task}-{method}-seed{s}"] = {
                    "task": task,
                    "method": method,
                    "final_return": r,
                }
        return out

    sac = [500.0, 700.0, 600.0, 650.0, 550.0, 620.0]
    deep = [800.0, 850.0, 900.0, 820.0, 880.0, 860.0]
    zero = [0.0, 0.0, 12.0, 0.0, 0.0, 0.0]
    orig, expl = ce.claims(cfg, cells(deep, sac, deep, zero))
    assert orig.reproduced and orig.decisive and orig.thesis
    assert expl.reproduced and expl.decisive and expl.thesis
    assert expl.evidence["ball_in_cup-catch_explore/sac_deep_minus_sac_ci_low"] > 0
    # DEEP far below SAC everywhere: decided against
    orig, expl = ce.claims(cfg, cells([10.0] * 6, sac, zero, deep))
    assert not orig.reproduced and orig.decisive and not expl.reproduced and expl.decisive
    # DEEP ahead in some seeds and behind in others: not decided
    mixed = [900.0, 0.0, 850.0, 0.0, 880.0, 0.0]
    _, expl = ce.claims(cfg, cells(deep, sac, mixed, [400.0] * 6))
    assert expl.reproduced and not expl.decisive and "straddles" in expl.why
    # every return exactly 0 on the explore task: no signal, nothing decided
    _, expl = ce.claims(cfg, cells(deep, sac, [0.0] * 6, [0.0] * 6))
    assert not expl.reproduced and not expl.decisive
