"""The offline-mujoco experiment through the runner protocol (tiny data, tiny networks)."""

from dataclasses import replace

import numpy as np
import pytest

from frugalrl.agents.sac.config import SACConfig
from frugalrl.experiments import offline_mujoco as exp
from frugalrl.offline.behaviour import GenerateConfig
from frugalrl.runner.experiment import Cell


def test_scales_follow_tables_7_1_to_7_3():
    paper, quick = exp.make_config("paper"), exp.make_config("quick")
    assert paper.seeds == 3 and paper.eval_episodes == 100 and paper.hidden == (1024, 1024)
    assert set(paper.algos) == set(exp.PAPER_ALGOS) and len(paper.mixtures) == 7
    assert paper.sweeps["revkl"] == (0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
    assert set(quick.sweeps["revkl"]) <= set(paper.sweeps["revkl"])
    assert len(exp.cells(paper)) == 3 * (4 + 7) * 3
    runs = exp.runs_of(quick, "medium")
    assert ("bc", None, None) in runs and ("iterative-revkl", "alpha", 10.0) in runs
    assert {r[0] for r in exp.runs_of(paper, "mixture-0.4")} == set(paper.mixture_algos)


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


@pytest.mark.slow
def test_a_tiny_cell_runs_end_to_end(tmp_path):
    gen = GenerateConfig(
        sac_steps=300, dataset_steps=300, eval_every=150, eval_episodes=1,
        sac_config=SACConfig(actor_hidden=(16,), critic_hidden=(16,), warmup_steps=100,
                             buffer_size=300, batch_size=32),
    )  # fmt: skip
    cfg = replace(
        exp.make_config("quick"), seeds=1, kinds=("medium",), algos=("bc", "iterative-revkl"),
        sweeps={"revkl": (1.0,)}, generation=gen, data_dir=str(tmp_path / "data"),
        hidden=(16,), batch_size=32, bc_steps=20, q_steps=20, pi_steps=10, eval_episodes=2,
        kl_states=50, curve_every=4,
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
    assert (tmp_path / "data" / "Hopper-v5" / "medium.hdf5").is_file()
    paths = exp.plots(cfg, {cell.id: m}, tmp_path)
    assert {p.name for p in paths} == {
        "score_vs_alpha.png", "best_scores.png", "learning_curves.png",
        "iterative_overestimation.png",
    }  # fmt: skip
