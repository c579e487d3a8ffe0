"""The offline-mujoco experiment through the runner protocol (tiny data, tiny networks)."""

from dataclasses import replace

import numpy as np
import pytest

from frugalrl.agents.sac.config import SACConfig
from frugalrl.core.errors import InputError
from frugalrl.experiments import offline_mujoco as exp
from frugalrl.offline import SWEEPS
from frugalrl.offline.behaviour import GenerateConfig
from frugalrl.offline.sweep import SweepRun
from frugalrl.runner.experiment import SCALES, Cell


def test_scales_follow_tables_7_1_to_7_3():
    paper, quick = exp.make_config("paper"), exp.make_config("quick")
    assert paper.seeds == 3 and paper.eval_episodes == 100 and paper.hidden == (1024, 1024)
    assert set(paper.algos) == set(exp.PAPER_ALGOS) and len(paper.mixtures) == 7
    assert paper.sweeps["revkl"] == (0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
    assert set(quick.sweeps["revkl"]) <= set(paper.sweeps["revkl"])
    assert len(exp.cells(paper)) == 3 * (4 + 7) * 3
    runs = quick.runs("medium")
    assert ("bc", None, None) in runs and ("iterative-revkl", "alpha", 10.0) in runs
    assert {r[0] for r in paper.runs("mixture-0.4")} == set(paper.mixture_algos)
    # Fig 7.3/7.5 (App. 7.C.2): halfcheetah-medium, 1000 pairs x 3 rollouts, checkpoints
    # every 5000 steps, independent Q^pi by 1M FQE steps on beta_hat data of the same size
    assert paper.mc_pairs == 1000 and paper.mc_rollouts == 3 and paper.diag_every == 5000
    assert paper.heldout_q_steps == 1_000_000 and paper.heldout_steps is None
    assert paper.diagnoses("HalfCheetah-v5", "medium")
    assert not paper.diagnoses("Hopper-v5", "medium")
    assert quick.diagnoses("Hopper-v5", "medium")
    assert not quick.diagnoses("Hopper-v5", "random")


def test_standard_scale_compares_methods_over_five_seeds():
    std = exp.make_config("standard")
    assert exp.EXPERIMENT.scales == SCALES and std.scale == "standard"
    assert std.seeds >= 5 and std.envs == ("HalfCheetah-v5", "Hopper-v5", "Walker2d-v5")
    assert std.kinds == ("random", "medium") and not std.mixtures
    assert {"onestep-revkl", "iterative-revkl"} <= set(std.algos)
    assert set(std.sweeps["revkl"]) <= set(SWEEPS["revkl"][1]) and len(std.sweeps["revkl"]) >= 3
    assert std.generation.sac_steps == 100_000 and std.generation.dataset_steps == 100_000
    assert std.preset == "paper" and std.hidden == (256, 256) and std.batch_size == 256
    assert (std.bc_steps, std.q_steps, std.pi_steps) == (10_000, 20_000, 5_000)
    assert std.diagnoses("HalfCheetah-v5", "medium")
    assert not std.diagnoses("Hopper-v5", "medium")
    assert std.mc_rollouts == 3 and std.independent_q_steps() == 30_000
    cfg = exp._offline_config(std, SweepRun("iterative-revkl", "alpha", 1.0))
    assert cfg.revkl_q == "single" and cfg.lr == 1e-4 and cfg.policy.hidden == (256, 256)
    quick = exp._offline_config(exp.make_config("quick"), SweepRun("onestep-revkl", "alpha", 1.0))
    assert quick.revkl_q == "shared"
    grid = exp.cells(std)
    assert len(grid) == 3 * 2 * 5 and len({c.id for c in grid}) == len(grid)
    # the tasks come innermost, so the first cells generate the three tasks' data side by side
    assert [c.params["env"] for c in grid[:3]] == list(std.envs)
    with pytest.raises(InputError, match="scale"):
        exp.make_config("huge")


def _metrics(one, it, one_spread=(0.0, 0.0), it_spread=(0.0, 0.0)):
    """Two seeds of hand-set scores: one-step and iterative at alpha 0.1 and 1."""
    rows = {}
    for s in range(2):
        for kind, (a, b) in (("medium", (one, it)), ("random", (one, it))):
            rows[f"Hopper-v5-{kind}-seed{s}"] = {
                "onestep-revkl@0.1:score": a - one_spread[s],
                "onestep-revkl@1:score": a,
                "iterative-revkl@0.1:score": b - it_spread[s],
                "iterative-revkl@1:score": b,
            }
    return rows


def test_claims_read_the_tuned_scores():
    cfg = replace(exp.make_config("quick"), algos=("onestep-revkl", "iterative-revkl"),
                  sweeps={"revkl": (0.1, 1.0)})  # fmt: skip
    claims = {c.id: c for c in exp.claims(cfg, _metrics(50.0, 40.0, (1.0, 3.0), (20.0, 30.0)))}
    medium = claims["onestep-geq-iterative-medium"]
    assert medium.reproduced and medium.evidence["Hopper-v5:onestep-revkl"] == 50.0
    assert not claims["iterative-beats-onestep-random"].reproduced  # 40 < 50 on random too
    robust = claims["onestep-robust-to-alpha"]
    assert robust.reproduced and robust.evidence["Hopper-v5:onestep_spread"] == pytest.approx(2.0)
    assert robust.evidence["Hopper-v5:iterative_spread"] == pytest.approx(25.0)
    flipped = {c.id: c for c in exp.claims(cfg, _metrics(30.0, 40.0))}
    assert not flipped["onestep-geq-iterative-medium"].reproduced
    assert flipped["iterative-beats-onestep-random"].reproduced
    assert not flipped["onestep-robust-to-alpha"].reproduced  # equal spreads are not "less"
    assert not any(c.reproduced for c in exp.claims(cfg, {}))
    assert not any(c.decisive for c in exp.claims(cfg, _metrics(50.0, 40.0)))  # 2 seeds


def _five_seeds(one, it, spread_one=1.0, spread_it=20.0, task="Hopper-v5"):
    """Five seeds of medium and random scores: per-seed lists at alpha 1, and alpha 0.1
    lower by the given spread."""
    rows = {}
    for kind in ("medium", "random"):
        for s in range(5):
            rows[f"{task}-{kind}-seed{s}"] = {
                "onestep-revkl@0.1:score": one[s] - spread_one,
                "onestep-revkl@1:score": one[s],
                "iterative-revkl@0.1:score": it[s] - spread_it,
                "iterative-revkl@1:score": it[s],
            }
    return rows


def test_claims_are_decisive_when_the_seed_interval_clears_zero():
    cfg = replace(
        exp.make_config("standard"),
        envs=("Hopper-v5",),
        algos=("onestep-revkl", "iterative-revkl"),
        sweeps={"revkl": (0.1, 1.0)},
    )
    got = {
        c.id: c for c in exp.claims(cfg, _five_seeds([50, 52, 49, 51, 50], [40, 43, 38, 41, 40]))
    }
    medium = got["onestep-geq-iterative-medium"]
    assert medium.reproduced and medium.decisive and "claimed side" in medium.why
    assert medium.evidence["Hopper-v5:onestep_minus_iterative_ci_low"] > 0
    assert medium.evidence["interval_seeds"] == 5 and "55.2 vs 51.2" in medium.thesis
    random = got["iterative-beats-onestep-random"]  # iterative is 10 below: decided against
    assert not random.reproduced and random.decisive and "wrong side" in random.why
    robust = got["onestep-robust-to-alpha"]  # spreads 1 vs 20 on every seed
    assert robust.reproduced and robust.decisive
    assert robust.evidence["Hopper-v5:iterative_minus_onestep_spread_ci_low"] == pytest.approx(19)
    noisy = _five_seeds([50, 40, 52, 38, 51], [45, 47, 44, 46, 45], spread_one=5.0, spread_it=5.0)
    got = {c.id: c for c in exp.claims(cfg, noisy)}
    assert got["onestep-geq-iterative-medium"].reproduced  # 46.2 vs 45.4 on the means ...
    assert not got["onestep-geq-iterative-medium"].decisive  # ... but the interval has 0 in it
    assert "straddle" in got["onestep-geq-iterative-medium"].why
    assert not got["onestep-robust-to-alpha"].decisive  # equal spreads: exactly 0, not above


def _diag_metrics(train, heldout, onestep, mse_first, mse_last, kls=(0.1, 1.0), seeds=2):
    """Medium seeds of hand-set diagnostics at alpha 0.1 and 1 (a list per alpha)."""
    rows = {}
    for s in range(seeds):
        m = {}
        for j, v in enumerate(("0.1", "1")):
            it, one = f"iterative-revkl@{v}", f"onestep-revkl@{v}"
            m[f"{it}:train_overest"], m[f"{it}:heldout_overest"] = train[j], heldout[j]
            m[f"{one}:train_overest"] = onestep[j]
            m[f"{it}:kl_curve"] = [kls[j] / 2 + s, kls[j] + s]
            m[f"{it}:heldout_mse_curve"] = [mse_first[j] + s, mse_last[j] + s]
        rows[f"Hopper-v5-medium-seed{s}"] = m
    return rows


def test_diagnostic_claims_read_the_seed_means():
    cfg = replace(exp.make_config("quick"), algos=("onestep-revkl", "iterative-revkl"),
                  sweeps={"revkl": (0.1, 1.0)})  # fmt: skip
    got = {c.id: c for c in exp.claims(cfg, _diag_metrics((5.0, 1.0), (2.0, 3.0), (0.0, 0.0),
                                                          (1.0, 2.0), (3.0, 4.0)))}  # fmt: skip
    indep = got["training-q-overestimates-more"]
    assert indep.evidence["pairs_tested"] == 2 and indep.evidence["pairs_supporting"] == 1
    assert not indep.reproduced  # 1 of 2 alphas is not "most"
    assert indep.evidence["Hopper-v5:medium:alpha=0.1:training_q"] == 5.0
    assert got["iterative-overestimates-more-than-onestep"].reproduced
    # (KL, MSE) per seed: (0.05, 1), (0.1, 3), (0.5, 2), (1, 4), then (+1, +1) for seed 1;
    # by hand: KL ranks 1..8, MSE ranks (1, 4.5, 2.5, 6.5, 2.5, 6.5, 4.5, 8)
    corr = got["kl-mse-correlated"]
    assert corr.reproduced and corr.evidence["policies"] == 8
    assert corr.evidence["spearman"] == pytest.approx(28.5 / np.sqrt(42 * 40.5))
    assert got["mse-increases-over-training"].reproduced
    assert got["mse-increases-over-training"].evidence["Hopper-v5:medium:alpha=1:final_mse"] == 4.5
    flipped = {c.id: c for c in exp.claims(cfg, _diag_metrics((5.0, 4.0), (2.0, 3.0), (6.0, 5.0),
                                                              (3.0, 4.0), (1.0, 2.0)))}  # fmt: skip
    assert flipped["training-q-overestimates-more"].reproduced
    assert not flipped["iterative-overestimates-more-than-onestep"].reproduced
    assert not flipped["mse-increases-over-training"].reproduced
    anti = _diag_metrics((1.0, 1.0), (1.0, 1.0), (1.0, 1.0), (1.0, 1.0), (1.0, 1.0))
    for m in anti.values():  # MSE falls as KL rises
        for v in ("0.1", "1"):
            kl = m[f"iterative-revkl@{v}:kl_curve"]
            m[f"iterative-revkl@{v}:heldout_mse_curve"] = [10.0 - x for x in kl]
    assert not {c.id: c for c in exp.claims(cfg, anti)}["kl-mse-correlated"].reproduced
    # five seeds with the same per-seed differences: every interval is a point
    five = _diag_metrics((5.0, 1.0), (2.0, 3.0), (0.0, 0.0), (1.0, 2.0), (3.0, 4.0), seeds=5)
    five = {c.id: c for c in exp.claims(cfg, five)}
    assert not five["training-q-overestimates-more"].reproduced  # +3 at 0.1, -2 at 1: no majority
    assert five["training-q-overestimates-more"].decisive
    assert "no majority is possible" in five["training-q-overestimates-more"].why
    assert five["iterative-overestimates-more-than-onestep"].decisive
    assert five["mse-increases-over-training"].reproduced
    assert five["mse-increases-over-training"].decisive
    corr = five["kl-mse-correlated"]  # Spearman 0.8 within every seed
    assert (
        corr.reproduced
        and corr.decisive
        and corr.evidence["spearman_per_seed_ci_low"] == pytest.approx(0.8)
    )
    assert not any(c.decisive for c in exp.claims(cfg, _diag_metrics(
        (5.0, 4.0), (2.0, 3.0), (6.0, 5.0), (3.0, 4.0), (1.0, 2.0))))  # fmt: skip


@pytest.mark.slow
def test_a_tiny_cell_runs_end_to_end(tmp_path):
    gen = GenerateConfig(
        sac_steps=300, dataset_steps=300, eval_every=150, eval_episodes=1,
        sac_config=SACConfig(actor_hidden=(16,), critic_hidden=(16,), warmup_steps=100,
                             buffer_size=300, batch_size=32),
    )  # fmt: skip
    cfg = replace(
        exp.make_config("quick"), seeds=1, kinds=("medium",),
        algos=("bc", "onestep-revkl", "iterative-revkl"),
        sweeps={"revkl": (1.0,)}, generation=gen, data_dir=str(tmp_path / "data"),
        hidden=(16,), batch_size=32, bc_steps=20, q_steps=20, pi_steps=10, eval_episodes=2,
        kl_states=50, curve_every=4, diag_every=4, mc_pairs=3, mc_rollouts=2, mc_horizon=30,
        heldout_steps=64, heldout_q_steps=8,
    )  # fmt: skip
    cell = Cell(id="Hopper-v5-medium-seed0", params={"env": "Hopper-v5", "kind": "medium"}, seed=0)
    (tmp_path / "cell").mkdir()
    m = exp.run_cell(cfg, cell, tmp_path / "cell")
    assert m["dataset_size"] == 300 and np.isfinite(m["bc:score"])
    assert np.isfinite(m["iterative-revkl@1:kl"]) and m["iterative-revkl@1:kl"] >= -1e-3
    assert len(m["iterative-revkl@1:q_minus_mc"]) == 2 and "bc:q_minus_mc" not in m
    # learning curve: evaluations at the chunk ends past 4 and 8 policy steps, then the final one
    assert m["iterative-revkl@1:curve_steps"] == [4.0, 8.0, 10.0]
    assert m["iterative-revkl@1:curve_score"][-1] == m["iterative-revkl@1:score"]
    assert "bc:curve_steps" not in m
    # Fig 7.3/7.5 diagnostics at the same checkpoints and at the final policy
    it, one = "iterative-revkl@1", "onestep-revkl@1"
    assert m[f"{it}:diag_steps"] == [4.0, 8.0, 10.0] == m[f"{one}:diag_steps"]
    assert m[f"{it}:kl_curve"][-1] == m[f"{it}:kl"]
    for name in ("kl_curve", "mse_curve", "overest_curve", "heldout_mse_curve"):
        assert len(m[f"{it}:{name}"]) == 3 and np.all(np.isfinite(m[f"{it}:{name}"]))
    assert len(m[f"{it}:train_q_errors"]) == 3 == len(m[f"{it}:heldout_q_errors"])
    assert m[f"{it}:train_mse"] == pytest.approx(m[f"{it}:mse_curve"][-1])
    assert m[f"{it}:heldout_mse"] == pytest.approx(m[f"{it}:heldout_mse_curve"][-1])
    assert f"{one}:heldout_q_errors" not in m and f"{one}:train_overest" in m
    assert "bc:diag_steps" not in m
    claims = {c.id: c for c in exp.claims(cfg, {cell.id: m})}
    assert claims["training-q-overestimates-more"].evidence["pairs_tested"] == 1
    assert claims["kl-mse-correlated"].evidence["policies"] == 3
    assert (tmp_path / "data" / "Hopper-v5" / "medium.hdf5").is_file()
    paths = exp.plots(cfg, {cell.id: m}, tmp_path)
    assert {p.name for p in paths} == {
        "score_vs_alpha.png", "best_scores.png", "learning_curves.png",
        "iterative_overestimation.png", "fig7_3_mse_kl.png", "fig7_5_overestimation.png",
    }  # fmt: skip


def test_a_continued_run_refuses_data_regenerated_differently_before_training(
    tmp_path, monkeypatch
):
    """Data regenerated on another machine (SAC is not bit-reproducible across CPU models)
    must not be mixed with the finished cells' data in one run."""
    from types import SimpleNamespace

    from frugalrl.runner.shared_inputs import SharedInputMismatchError

    refs = {"random_return": -249.6, "expert_return": 4011.3}
    gen = SimpleNamespace(paths={"medium": tmp_path / "medium.hdf5"},
                          dataset_returns={"medium": 1150.83}, cached=("medium",),
                          references=refs)  # fmt: skip
    monkeypatch.setattr(exp, "generate", lambda *a, **k: gen)
    monkeypatch.setattr(exp, "load_d4rl", lambda path: SimpleNamespace(size=100, extras={}))

    def must_not_train(*a, **k):
        raise AssertionError("trained on mismatched data")

    monkeypatch.setattr(exp, "fit_shared", must_not_train)
    cells = tmp_path / "cells"
    (cells / "Hopper-v5-medium-seed0").mkdir(parents=True)
    (cells / "Hopper-v5-medium-seed0" / "metrics.json").write_text(
        '{"dataset_size": 100, "dataset_return": 611.38, "random_return": -249.6, '
        '"expert_return": 2526.5}'
    )
    cell = Cell(id="Hopper-v5-medium-seed1", params={"env": "Hopper-v5", "kind": "medium"}, seed=1)
    (cells / cell.id).mkdir()
    with pytest.raises(SharedInputMismatchError, match="Hopper-v5-medium-seed0"):
        exp.run_cell(exp.make_config("quick"), cell, cells / cell.id)
    assert exp.data_fingerprint(gen, "medium", 100) == {
        "dataset_size": 100.0, "dataset_return": 1150.83,
        "random_return": -249.6, "expert_return": 4011.3,
    }  # fmt: skip
