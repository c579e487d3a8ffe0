"""dyne-td3 experiment (Fig 5.5): grid, claims on hand-set curves, a tiny real run."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.experiments import dyne_td3 as exp
from frugalrl.runner.registry import module_path

TINY = exp.DynETD3ExpConfig(
    seeds=1,
    tasks=("ReacherVertical", "ReacherTurn"),
    steps=120,
    eval_every=60,
    eval_episodes=1,
    embedding=exp.EmbeddingConfig(
        data_steps=200, hidden=(8,), model_steps=20, decoder_steps=20, learning_rate=1e-3
    ),
    td3=exp.TD3Settings(hidden=(8,), warmup_steps=40, batch_size=16),
)


def test_scales_and_grid():
    assert module_path("dyne-td3") == "frugalrl.experiments.dyne_td3"
    paper, quick = exp.make_config("paper"), exp.make_config("quick")
    assert paper.seeds == 8 and paper.steps == 1_000_000 and len(paper.tasks) == 6
    assert exp.td3_config(paper.td3).actor_hidden == (400, 300)
    assert exp.task_k(paper, "Thrower") == 8 and exp.task_k(paper, "Pusher") == 4
    assert paper.embedding.data_steps == 100_000
    grid = exp.cells(paper)
    assert len(grid) == 6 * 2 * 8 and len({c.id for c in grid}) == len(grid)
    assert set(quick.tasks) <= set(exp.FAMILIES["reacher"])
    assert quick.tasks[0] == "ReacherVertical"  # the source task is always run
    first = exp.cells(quick)[0]
    assert first.params == {"task": "ReacherVertical", "method": "dyne-td3", "family": "reacher"}
    with pytest.raises(InputError, match="task"):
        exp.cells(replace(quick, tasks=("Hopper",)))
    with pytest.raises(InputError, match="scale"):
        exp.make_config("huge")
    with pytest.raises(InputError, match="td3.preset"):
        exp.td3_config(exp.TD3Settings(preset="fast"))


def _cells(aucs: dict[str, tuple[float, float]], seeds: int = 1) -> dict:
    rows = {}
    for task, (dyne, td3) in aucs.items():
        for s in range(seeds):
            for method, auc in (("dyne-td3", dyne), ("td3", td3)):
                rows[f"{task}-{method}-seed{s}"] = {
                    "task": task,
                    "method": method,
                    "auc": auc + s,  # seeds differ; means are auc + (seeds-1)/2
                    "final_return": auc / 2,
                }
    return rows


def test_claims_from_hand_set_aucs():
    cfg = replace(TINY, seeds=2)
    got = {
        c.id: c
        for c in exp.claims(
            cfg, _cells({"ReacherVertical": (-40, -50), "ReacherTurn": (-100, -200)}, 2)
        )
    }
    faster = got["dyne-td3-faster-reacher"]
    assert faster.reproduced
    assert faster.evidence["ReacherVertical:auc_dyne_td3"] == -39.5
    assert faster.evidence["ReacherTurn:auc_gain"] == 100.0
    grows = got["dyne-gain-grows-reacher"]
    assert grows.reproduced
    assert grows.evidence["ReacherVertical:relative_auc_gain"] == pytest.approx(10.0 / 49.5)
    assert grows.evidence["ReacherTurn:relative_auc_gain"] == pytest.approx(100.0 / 199.5)
    assert not any(c.id.endswith("7dof") for c in got.values())

    # faster on the source only: neither claim holds
    got = {
        c.id: c
        for c in exp.claims(
            TINY, _cells({"ReacherVertical": (-40, -50), "ReacherTurn": (-210, -200)})
        )
    }
    assert not got["dyne-td3-faster-reacher"].reproduced
    assert not got["dyne-gain-grows-reacher"].reproduced
    # a smaller loss on the harder task is not a growing gain
    got = {
        c.id: c
        for c in exp.claims(
            TINY, _cells({"ReacherVertical": (-90, -30), "ReacherTurn": (-210, -200)})
        )
    }
    assert not got["dyne-gain-grows-reacher"].reproduced
    # a missing cell: not reproduced, whatever the others say
    rows = _cells({"ReacherVertical": (-40, -50), "ReacherTurn": (-100, -200)})
    del rows["ReacherTurn-td3-seed0"]
    assert not any(c.reproduced for c in exp.claims(TINY, rows))
    assert not any(c.reproduced for c in exp.claims(TINY, {}))
    # one task only: no "grows" claim
    one = exp.claims(replace(TINY, tasks=("ReacherTurn",)), _cells({"ReacherTurn": (-1, -2)}))
    assert [c.id for c in one] == ["dyne-td3-faster-reacher"] and one[0].reproduced


@pytest.mark.slow
def test_tiny_run_shares_the_embedding(tmp_path):
    grid = exp.cells(TINY)
    by_id = {c.id: c for c in grid}
    cells_dir = tmp_path / "cells"
    metrics = {}
    # the TD3 cells are frugalrl.loop.train (tested there); the DynE cells share a space
    for cid in ("ReacherVertical-dyne-td3-seed0", "ReacherTurn-dyne-td3-seed0"):
        (cells_dir / cid).mkdir(parents=True)
        metrics[cid] = exp.run_cell(TINY, by_id[cid], cells_dir / cid)
    first, second = metrics["ReacherVertical-dyne-td3-seed0"], metrics["ReacherTurn-dyne-td3-seed0"]
    assert first["embedding_cached"] == 0.0 and second["embedding_cached"] == 1.0
    assert first["max_embedding"] == second["max_embedding"]
    (folder,) = (cells_dir / "_dyne_embeddings").iterdir()
    assert folder.name.startswith("reacher-k4-seed0-") and (folder / "embedding.npz").is_file()
    for m in metrics.values():
        assert m["eval_step"][-1] >= TINY.steps - 4 and len(m["eval_return"]) >= 2
        assert np.isfinite(m["auc"]) and m["final_return"] == m["eval_return"][-1]
    paths = exp.plots(TINY, metrics, tmp_path)
    assert [p.name for p in paths] == ["dyne_td3_curves.png"] and paths[0].is_file()
    got = exp.claims(TINY, metrics)
    assert len(got) == 2 and not any(c.reproduced for c in got)  # the TD3 cells are missing


def test_standard_scale():
    standard = exp.make_config("standard")
    assert exp.EXPERIMENT.scales == ("quick", "standard", "paper")
    assert standard.seeds >= 5 and standard.tasks == ("ReacherVertical", "ReacherPush")
    assert standard.steps == 100_000 and standard.embedding == exp.PAPER_EMBEDDING
    assert exp.td3_config(standard.td3) == exp.td3_config(exp.make_config("paper").td3)
    assert len(exp.cells(standard)) == 2 * 2 * standard.seeds


def test_claims_are_decided_by_paired_per_seed_intervals():
    cfg = replace(TINY, seeds=5)
    # DynE-TD3 ahead on every seed of both tasks, the harder task's gain the larger
    got = {
        c.id: c
        for c in exp.claims(
            cfg, _cells({"ReacherVertical": (-40, -50), "ReacherTurn": (-100, -200)}, 5)
        )
    }
    faster, grows = got["dyne-td3-faster-reacher"], got["dyne-gain-grows-reacher"]
    assert faster.reproduced and faster.decisive and "claimed side" in faster.why
    assert faster.evidence["ReacherTurn:auc_dyne_td3_minus_td3_ci_low"] == 100.0
    assert grows.reproduced and grows.decisive and "Fig 5.5" in grows.thesis
    mean_td3 = -200 + 2.0  # seeds add 0..4
    assert grows.evidence["ReacherTurn:relative_auc_gain_ci_low"] == pytest.approx(100 / -mean_td3)
    # per-seed differences of both signs: open; a seed short of 5: never decisive
    rows = _cells({"ReacherVertical": (-40, -50), "ReacherTurn": (-100, -200)}, 5)
    for s, delta in enumerate((-30.0, 40.0, -25.0, 35.0, -10.0)):
        rows[f"ReacherTurn-dyne-td3-seed{s}"]["auc"] = -200 + s + delta
    got = {c.id: c for c in exp.claims(cfg, rows)}
    assert not got["dyne-td3-faster-reacher"].decisive
    assert "straddles" in got["dyne-td3-faster-reacher"].why
    # TD3 ahead on ReacherTurn on every seed: decided against
    rows = _cells({"ReacherVertical": (-40, -50), "ReacherTurn": (-210, -200)}, 5)
    got = {c.id: c for c in exp.claims(cfg, rows)}
    for c in got.values():
        assert not c.reproduced and c.decisive and "wrong side" in c.why
    del rows["ReacherTurn-td3-seed4"]
    assert not any(c.decisive for c in exp.claims(cfg, rows))


def test_methods_and_target_smoothing_are_chosen_and_checked():
    quick = exp.make_config("quick")
    assert quick.methods == ("dyne-td3", "td3") and quick.target_smoothing == "td3"
    only = exp.cells(replace(quick, methods=("dyne-td3",)))
    assert [c.params["method"] for c in only] == ["dyne-td3"] * len(quick.tasks)
    assert [c.id for c in only] == [c.id for c in exp.cells(quick) if "-dyne-td3-" in c.id]
    for bad in ((), ("sac",), ("td3", "td3")):
        with pytest.raises(InputError, match="config.methods"):
            exp.cells(replace(quick, methods=bad))
    with pytest.raises(InputError, match="target_smoothing"):
        exp.cells(replace(quick, target_smoothing="wide"))


def test_authors_target_smoothing_reaches_the_dyne_td3_cell(tmp_path, monkeypatch):
    import frugalrl.dyne as dyne

    seen = []

    class _Hist:
        eval_steps, eval_returns = np.array([60, 120]), np.array([-3.0, -2.0])

    def fake_train(env, emb, seed, config, steps, **kw):
        seen.append((config, emb.max_embedding))
        return None, _Hist()

    monkeypatch.setattr(dyne, "train_dyne_td3", fake_train)
    cell = exp.cells(TINY)[0]
    for smoothing in ("td3", "authors"):
        (tmp_path / smoothing).mkdir()
        exp.run_cell(replace(TINY, target_smoothing=smoothing), cell, tmp_path / smoothing)
    (plain, max_e), (authors, _) = seen
    assert plain == exp.td3_config(TINY.td3)
    assert authors.target_noise == pytest.approx(plain.target_noise / 4)
    assert authors.target_noise_clip == pytest.approx(plain.target_noise_clip / max_e)
