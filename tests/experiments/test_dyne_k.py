"""dyne-k experiment (Fig 5.9): grid, the interior-best claim on hand-set returns, a tiny cell."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.experiments import dyne_k as exp
from frugalrl.experiments.dyne_td3 import EmbeddingConfig, TD3Settings
from frugalrl.runner.registry import module_path

TINY = exp.DynEKConfig(
    seeds=1,
    ks=(2,),
    steps=100,
    eval_every=50,
    eval_episodes=1,
    embedding=EmbeddingConfig(
        data_steps=200, hidden=(8,), model_steps=20, decoder_steps=20, learning_rate=1e-3
    ),
    td3=TD3Settings(hidden=(8,), warmup_steps=40, batch_size=16),
)


def test_scales_and_grid():
    assert module_path("dyne-k") == "frugalrl.experiments.dyne_k"
    paper, quick = exp.make_config("paper"), exp.make_config("quick")
    assert paper.ks == (1, 2, 4, 8) and paper.seeds == 4 and paper.steps == 1_000_000
    assert paper.task == quick.task == "ReacherPush"
    assert set(quick.ks) <= set(paper.ks) and len(quick.ks) >= 3
    assert min(quick.ks) == 1 and max(quick.ks) == 8  # both ends of the thesis's grid
    assert [c.id for c in exp.cells(replace(quick, seeds=2))][:2] == ["k1-seed0", "k1-seed1"]
    for bad in ((), (0, 2), (2, 2), (True,)):
        with pytest.raises(InputError, match="config.ks"):
            exp.cells(replace(quick, ks=bad))
    with pytest.raises(InputError, match="task"):
        exp.cells(replace(quick, task="Hopper"))


def _rows(finals: dict[int, list[float]]) -> dict:
    return {
        f"k{k}-seed{s}": {"k": k, "final_return": v, "auc": v - 10}
        for k, vals in finals.items()
        for s, v in enumerate(vals)
    }


def test_claim_needs_an_interior_best_k():
    cfg = replace(exp.make_config("paper"), seeds=2)
    (c,) = exp.claims(cfg, _rows({1: [-90, -70], 2: [-60, -40], 4: [-30, -10], 8: [-50, -50]}))
    assert c.reproduced and c.evidence["best_k"] == 4.0
    assert c.evidence["k4:final_return"] == -20.0 and c.evidence["k4:final_return_min"] == -30
    assert c.evidence["k1:auc"] == -90.0
    rising = _rows({1: [-90, -70], 2: [-60, -40], 4: [-30, -10], 8: [-5, -5]})
    (c,) = exp.claims(cfg, rising)
    assert not c.reproduced and c.evidence["best_k"] == 8.0
    (c,) = exp.claims(cfg, _rows({1: [0, 0], 2: [-60, -40], 4: [-30, -10], 8: [-5, -5]}))
    assert not c.reproduced and c.evidence["best_k"] == 1.0
    missing = _rows({1: [-90, -70], 2: [-60, -40], 4: [-30], 8: [-50, -50]})
    assert not exp.claims(cfg, missing)[0].reproduced
    two = replace(cfg, ks=(1, 4))
    assert not exp.claims(two, _rows({1: [-9, -9], 4: [-1, -1]}))[0].reproduced


def test_plots_from_hand_set_metrics(tmp_path):
    rows = {
        cid: {**m, "task": "ReacherPush", "method": f"k={m['k']}", "eval_step": [50, 100],
              "eval_return": [m["auc"], m["final_return"]]}
        for cid, m in _rows({1: [-9], 4: [-1], 8: [-3]}).items()
    }  # fmt: skip
    cfg = replace(exp.make_config("quick"), ks=(1, 4, 8))
    paths = exp.plots(cfg, rows, tmp_path)
    assert [p.name for p in paths] == ["dyne_k_final.png", "dyne_k_curves.png"]
    assert all(p.is_file() for p in paths)
    assert exp.plots(cfg, {}, tmp_path) == []


@pytest.mark.slow
def test_tiny_cell(tmp_path):
    (cell,) = exp.cells(TINY)
    m = exp.run_cell(TINY, cell, tmp_path / "cells" / cell.id)
    assert m["k"] == 2 and m["task"] == "ReacherPush" and m["embedding_cached"] == 0.0
    assert len(m["eval_return"]) >= 2 and np.isfinite(m["final_return"])
    assert (tmp_path / "cells" / "_dyne_embeddings").is_dir()
    (claim,) = exp.claims(TINY, {cell.id: m})
    assert not claim.reproduced  # one k cannot show an interior optimum


def test_standard_scale():
    standard, paper = exp.make_config("standard"), exp.make_config("paper")
    assert exp.EXPERIMENT.scales == ("quick", "standard", "paper")
    assert standard.ks == paper.ks and standard.task == "ReacherPush"
    assert standard.seeds >= 5 and standard.steps == 100_000
    assert standard.embedding == paper.embedding and standard.td3 == paper.td3
    with pytest.raises(InputError, match="^scale"):
        exp.make_config("huge")


def test_claim_is_decided_by_paired_per_seed_intervals():
    cfg = replace(exp.make_config("standard"), seeds=5)
    noise = np.array([0.0, 1.0, -1.0, 2.0, -2.0])
    clear = {1: -60 + noise, 2: -40 + noise, 4: -20 + noise, 8: -50 + noise}
    (c,) = exp.claims(cfg, _rows({k: list(v) for k, v in clear.items()}))
    assert c.reproduced and c.decisive and c.why.startswith("k = 2")  # k = 2 is enough
    assert c.evidence["k4_minus_k1:final_return_ci_low"] == 40.0
    assert "Fig 5.9" in c.thesis
    rising = {1: -60 + noise, 2: -40 + noise, 4: -20 + noise, 8: -5 + noise}
    (c,) = exp.claims(cfg, _rows({k: list(v) for k, v in rising.items()}))
    assert not c.reproduced and c.decisive and c.why.startswith("every interior k")
    close = {1: -21 + 5 * noise, 2: -40 + noise, 4: -20 + noise, 8: -50 + noise}
    (c,) = exp.claims(cfg, _rows({k: list(v) for k, v in close.items()}))
    assert c.reproduced and not c.decisive and "straddles" in c.why
    (c,) = exp.claims(replace(cfg, seeds=2), _rows({k: list(v[:2]) for k, v in clear.items()}))
    assert c.reproduced and not c.decisive
