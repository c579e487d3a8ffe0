"""dyne-pixels experiment (Fig 5.6): grid, claims on hand-made metrics, the SA action space,
and tiny real cells of pixel TD3, the VAE and SA-DynE (skipped when EGL rendering is
unavailable)."""

from __future__ import annotations

import textwrap
from dataclasses import replace

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.dyne.pixel_representations import pixel_model_config
from frugalrl.experiments import dyne_pixels as exp
from frugalrl.runner.registry import module_path


def _metrics(finals: dict[str, list[float]], task: str = "ReacherVertical") -> dict:
    return {
        f"{task}-{method}-seed{s}": {
            "task": task,
            "method": method,
            "final_return": v,
            "rendering_available": 1.0,
        }
        for method, values in finals.items()
        for s, v in enumerate(values)
    }


ALL = exp.DynEPixelsConfig(seeds=2, methods=exp.METHODS, n_boot=200)


def test_scales_and_grid():
    assert exp.EXPERIMENT.name == "dyne-pixels"
    assert module_path("dyne-pixels") == "frugalrl.experiments.dyne_pixels"
    paper, quick = exp.make_config("paper"), exp.make_config("quick")
    assert paper.seeds == 8 and paper.frame_size == 64 and paper.data_steps == 100_000
    assert paper.tasks == ("ReacherVertical", "ReacherTurn", "ReacherPush")
    assert paper.methods == exp.METHODS and paper.model.state_embed_dim == 100
    assert exp.td3_config(paper.td3).actor_hidden == (400, 300)
    assert len(exp.cells(paper)) == 3 * 6 * 8
    assert quick.tasks == ("ReacherVertical",) and set(quick.methods) <= set(exp.METHODS)
    cfg = pixel_model_config(paper.model, "sa-deterministic")
    assert cfg.method == "sa-dyne" and cfg.deterministic and cfg.state_embed_dim == 100
    assert pixel_model_config(paper.model, "vae").method == "vae"
    with pytest.raises(InputError, match="^method"):
        pixel_model_config(paper.model, "pixel-td3")
    with pytest.raises(InputError, match="^config.methods"):
        exp.cells(replace(quick, methods=("darla",)))
    with pytest.raises(InputError, match="^config.tasks"):
        exp.cells(replace(quick, tasks=("Hopper",)))
    with pytest.raises(InputError, match="^size"):
        exp.cells(replace(quick, frame_size=24))
    with pytest.raises(InputError, match="^scale"):
        exp.make_config("huge")


def test_claims_hold_on_the_thesis_ordering():
    finals = {
        "pixel-td3": [-60.0, -58.0],
        "vae": [-50.0, -48.0],
        "s-deterministic": [-30.0, -28.0],
        "s-dyne": [-20.0, -18.0],
        "sa-deterministic": [-15.0, -13.0],
        "sa-dyne": [-10.0, -8.0],
    }
    ranking, ablation = exp.claims(ALL, _metrics(finals))
    assert ranking.id == "dyne-pixels-ranking" and ranking.reproduced
    assert ablation.id == "dyne-beats-deterministic" and ablation.reproduced
    ev = ranking.evidence
    assert ev["ReacherVertical/s-dyne/mean"] == -19.0
    assert ev["ReacherVertical/s-dyne/ci_low"] >= -20.0
    assert ev["ReacherVertical/s-dyne/ci_high"] <= -18.0
    assert ev["comparisons_tested"] == 3 == ev["comparisons_total"]
    assert "Tested on" not in ranking.statement


def test_claims_fail_when_an_ordering_breaks():
    finals = {m: [-20.0, -20.0] for m in exp.METHODS}
    finals["vae"] = [-10.0, -10.0]  # a single-frame VAE beats S-DynE
    finals["sa-dyne"] = [-20.0, -20.0]  # ties are allowed for SA >= S
    finals["s-deterministic"] = [-20.0, -20.0]  # a tie is no win over the ablation
    ranking, ablation = exp.claims(ALL, _metrics(finals))
    assert not ranking.reproduced and not ablation.reproduced
    assert ranking.evidence["ReacherVertical/sa-dyne-vs-s-dyne"] == 1.0
    assert ranking.evidence["ReacherVertical/s-dyne-vs-vae"] == 0.0
    assert ablation.evidence["ReacherVertical/s-dyne-vs-s-deterministic"] == 0.0


def test_missing_methods_and_seeds_are_untested_not_passed():
    config = replace(ALL, methods=("s-deterministic", "s-dyne"))
    metrics = _metrics({"s-deterministic": [-30.0, -30.0], "s-dyne": [-20.0, -10.0]})
    ranking, ablation = exp.claims(config, metrics)
    assert not ranking.reproduced and ranking.evidence["comparisons_tested"] == 0
    assert "NOT TESTED" in ranking.statement
    for m in ("pixel-td3", "vae", "sa-dyne"):
        assert ranking.evidence[f"missing:{m}"] == 1.0
    assert ablation.reproduced and ablation.evidence["comparisons_tested"] == 1
    assert "Tested on 1 of 2" in ablation.statement
    assert ablation.evidence["missing:sa-dyne"] == 1.0
    # one seed short: the pair is not tested either
    short = {k: v for k, v in metrics.items() if k != "ReacherVertical-s-dyne-seed1"}
    _, ablation = exp.claims(config, short)
    assert not ablation.reproduced and ablation.evidence["missing:s-dyne"] == 1.0
    # no renderer: cells carry no returns, nothing is tested
    dead = {k: {**v, "rendering_available": 0.0} for k, v in metrics.items()}
    for v in dead.values():
        del v["final_return"]
    assert not any(c.reproduced for c in exp.claims(config, dead))


def test_sa_action_space_from_a_pixel_model():
    from frugalrl.dyne import DecoderConfig, PixelDynEConfig, PixelWindowDataset
    from frugalrl.dyne.pixel_actions import action_model, pixel_action_embedding
    from frugalrl.dyne.pixel_model import PixelModel, init_pixel_params

    rng = np.random.default_rng(0)
    n, k = 24, 2
    data = PixelWindowDataset.from_arrays(
        rng.integers(0, 255, (n, 8, 8, 6), dtype=np.uint8),
        rng.uniform(-1, 1, (n, k, 2)).astype(np.float32),
        rng.integers(0, 255, (n, 8, 8, 3), dtype=np.uint8),
        -np.ones(2),
        np.ones(2),
    )
    cfg = PixelDynEConfig(state_embed_dim=4, base_channels=2, hidden=8)
    params = init_pixel_params(jax.random.key(0), cfg, size=8, stack=2, action_dim=2, k=k)
    model = PixelModel(cfg, params, 8, 2, k, 2, -np.ones(2, np.float32), np.ones(2, np.float32))
    dyne = action_model(model)
    assert dyne.embed_dim == 2 and dyne.k == k
    emb, losses = pixel_action_embedding(
        model, data, jax.random.key(1), DecoderConfig(hidden=(8,), steps=5, batch_size=8)
    )
    assert losses.shape == (5,) and np.all(np.isfinite(losses))
    assert emb.embed_dim == 2 and emb.k == k
    plans = emb.decode(np.zeros((3, 2), np.float32))
    assert plans.shape == (3, k, 2) and np.all(np.abs(plans) <= 1.0)
    s_model = replace(model, config=replace(cfg, method="s-dyne"))
    with pytest.raises(InputError, match="^model"):
        action_model(s_model)


CELL_SCRIPT = textwrap.dedent(
    """
    import json, sys
    from pathlib import Path
    from frugalrl.experiments import dyne_pixels as exp
    from frugalrl.runner.experiment import Cell
    cfg = exp.DynEPixelsConfig(
        methods=("pixel-td3", "vae", "sa-dyne"), frame_size=8, data_steps=60,
        model=exp.PixelModelSettings(state_embed_dim=4, base_channels=2, hidden=8,
                                     batch_size=8, steps=3, decoder_steps=3),
        pixel_encoder=exp.PixelEncoderConfig(base_channels=2, hidden=8, feature_dim=4),
        steps=40, eval_every=40, eval_episodes=1,
        td3=exp.TD3Settings(hidden=(8,), warmup_steps=20, batch_size=8),
    )
    out = {}
    for cell in exp.cells(cfg):
        out[cell.id] = exp.run_cell(cfg, cell, Path(sys.argv[1]) / cell.id)
    out["claims"] = [[c.id, c.reproduced] for c in exp.claims(cfg, out)]
    print("RESULT " + json.dumps(out))
    """
)


def test_tiny_cells_in_a_fresh_interpreter(tmp_path, fresh_interpreter):
    """Pixel TD3, the VAE (TD3 on its embedding) and SA-DynE (DynE-TD3) end to end on 8x8
    frames; MUJOCO_GL is read once by mujoco, hence the fresh interpreter."""
    m = fresh_interpreter(CELL_SCRIPT, tmp_path)
    cells = {k: v for k, v in m.items() if k != "claims"}
    assert len(cells) == 3
    if any(c["rendering_available"] == 0.0 for c in cells.values()):
        assert not any(ok for _, ok in m["claims"])
        pytest.skip("EGL rendering is unavailable here: the cells could not run")
    for c in cells.values():
        assert c["eval_step"] == [40] and len(c["eval_return"]) == 1
        assert all(np.isfinite(c["eval_return"])) and c["final_return"] == c["eval_return"][-1]
    assert np.isfinite(cells["ReacherVertical-sa-dyne-seed0"]["decoder_loss_final"])
    assert np.isfinite(cells["ReacherVertical-vae-seed0"]["model_loss_final"])
    assert (
        tmp_path / "_shared" / "dyne-pixel-data"
    ).is_dir()  # one data set, shared by both models
    assert [c[0] for c in m["claims"]] == ["dyne-pixels-ranking", "dyne-beats-deterministic"]


def test_standard_scale():
    standard = exp.make_config("standard")
    assert exp.EXPERIMENT.scales == ("quick", "standard", "paper")
    assert standard.seeds >= 5 and standard.frame_size == 64
    assert standard.methods == exp.STANDARD_METHODS and "pixel-td3" not in standard.methods
    assert exp.td3_config(standard.td3).actor_hidden == (400, 300)
    assert len(exp.cells(standard)) == len(standard.tasks) * 5 * standard.seeds


def test_decisive_from_paired_per_seed_differences():
    five = replace(ALL, seeds=5)
    base = {
        "pixel-td3": -60.0,
        "vae": -50.0,
        "s-deterministic": -30.0,
        "s-dyne": -20.0,
        "sa-deterministic": -15.0,
        "sa-dyne": -10.0,
    }
    noise = [0.0, 1.0, -1.0, 2.0, -2.0]
    finals = {m: [v + n for n in noise] for m, v in base.items()}
    ranking, ablation = exp.claims(five, _metrics(finals))
    assert ranking.decisive and ablation.decisive and "claimed side" in ablation.why
    assert ablation.evidence["ReacherVertical/s-dyne-minus-s-deterministic_ci_low"] == 10.0
    assert "Fig 5.6" in ranking.thesis
    # without pixel TD3 the ranking can be decided only against
    no_pix = replace(five, methods=exp.STANDARD_METHODS)
    without = _metrics({m: v for m, v in finals.items() if m != "pixel-td3"})
    ranking, _ = exp.claims(no_pix, without)
    assert ranking.reproduced and not ranking.decisive and "pixel-td3" in ranking.why
    worse = dict(finals, vae=[-5.0 + n for n in noise])  # the VAE beats S-DynE on every seed
    ranking, _ = exp.claims(no_pix, _metrics({m: v for m, v in worse.items() if m != "pixel-td3"}))
    assert not ranking.reproduced and ranking.decisive and "wrong side" in ranking.why
    # S-DynE ahead of its ablation on some seeds only: open
    mixed = dict(finals, **{"s-deterministic": [-20.0 + 3 * n for n in noise]})
    _, ablation = exp.claims(five, _metrics(mixed))
    assert not ablation.decisive and "straddles" in ablation.why
