"""agents-sanity: configs, a tiny end-to-end run, claims computed from the numbers."""

import json
from dataclasses import replace

import pytest

from frugalrl.core.errors import InputError
from frugalrl.experiments import agents_sanity as exp
from frugalrl.runner import get_experiment


def test_configs_cells_and_registration():
    quick, paper = exp.make_config("quick"), exp.make_config("paper")
    assert paper.pendulum_threshold == -250.0 and paper.cartpole_threshold == 475.0
    assert paper.sac_steps == paper.td3_steps == 20_000 and paper.seeds == 5
    assert quick.sac_steps <= paper.sac_steps and quick.hidden is None
    ids = [c.id for c in exp.cells(paper)]
    assert len(ids) == len(set(ids)) == 15 and "ddqn-cartpole-seed4" in ids
    with pytest.raises(InputError, match="scale"):
        exp.make_config("huge")
    assert get_experiment("agents-sanity") is exp.EXPERIMENT
    assert exp.agent_config(quick, "td3").warmup_steps == quick.pendulum_warmup


def _metrics(best, final=None, steps=10_000):
    return {
        "steps": steps,
        "best_eval_return": best,
        "final_eval_return": best if final is None else final,
        "env_steps_per_s": 100.0,
        "eval_step": [1],
        "eval_return": [best],
    }


def test_claims_read_the_numbers():
    cfg = replace(exp.make_config("quick"), seeds=2)
    metrics = {
        "sac-pendulum-seed0": _metrics(-200.0, steps=4000),  # stopped at the threshold
        "sac-pendulum-seed1": _metrics(-280.0),  # mean -240 >= -250
        "td3-pendulum-seed0": _metrics(-240.0),
        "td3-pendulum-seed1": _metrics(-300.0),  # mean -270 < -250
        "ddqn-cartpole-seed0": _metrics(500.0),  # seed 1 missing
    }
    claims = {c.id: c for c in exp.claims(cfg, metrics)}
    assert claims["sac-pendulum"].reproduced
    assert claims["sac-pendulum"].evidence["best_eval_return_mean"] == -240.0
    assert claims["sac-pendulum"].evidence["best_eval_return_min"] == -280.0
    assert claims["sac-pendulum"].evidence["steps_taken_mean"] == 7000.0
    assert not claims["td3-pendulum"].reproduced
    assert not claims["ddqn-cartpole"].reproduced  # a claim needs every seed
    assert (
        "-250" in claims["sac-pendulum"].statement and "10000" in claims["sac-pendulum"].statement
    )


def test_tiny_end_to_end(tmp_path):
    # warm-up longer than the budget: no gradient step is compiled, the glue is what is tested
    cfg = replace(
        exp.make_config("quick"),
        sac_steps=200,
        td3_steps=200,
        ddqn_steps=200,
        pendulum_eval_every=100,
        cartpole_eval_every=200,
        eval_episodes=1,
        pendulum_warmup=1000,
        hidden=(16, 16),
    )
    metrics = {}
    for cell in exp.cells(cfg):
        workdir = tmp_path / cell.id
        workdir.mkdir()
        metrics[cell.id] = exp.run_cell(cfg, cell, workdir)
        assert (workdir / "run" / "report.md").is_file()
    json.dumps(metrics)
    assert metrics["sac-pendulum-seed0"]["eval_step"] == [100, 200]
    claims = exp.claims(cfg, metrics)
    assert len(claims) == 3
    for c in claims:  # 200 random steps cannot reach the thresholds
        assert not c.reproduced and c.evidence["seeds_finished"] == 1.0
    (path,) = exp.plots(cfg, metrics, tmp_path)
    assert path.stat().st_size > 1000
    # a rerun of a cell resumes (here: returns the finished run) instead of failing
    cell = exp.cells(cfg)[0]
    again = exp.run_cell(cfg, cell, tmp_path / cell.id)
    assert again["eval_return"] == metrics[cell.id]["eval_return"]


def test_standard_scale_is_paper():
    assert exp.EXPERIMENT.scales == ("quick", "standard", "paper")
    standard = exp.make_config("standard")
    assert standard == exp.make_config("paper") and standard.seeds >= 5
    assert not standard.stop_at_threshold


def test_claims_are_decided_by_the_per_seed_interval():
    cfg = exp.make_config("standard")
    metrics = {}
    for s, (sac, td3, ddqn) in enumerate(
        [
            (-150, -240, 500),
            (-160, -400, 500),
            (-140, -180, 500),
            (-155, -200, 500),
            (-170, -300, 500),
        ]
    ):
        metrics[f"sac-pendulum-seed{s}"] = _metrics(float(sac))
        metrics[f"td3-pendulum-seed{s}"] = _metrics(float(td3))
        metrics[f"ddqn-cartpole-seed{s}"] = _metrics(float(ddqn))
    claims = {c.id: c for c in exp.claims(cfg, metrics)}
    assert claims["sac-pendulum"].reproduced and claims["sac-pendulum"].decisive
    assert claims["sac-pendulum"].evidence["sac_best_eval_return_ci_low"] > -250.0
    assert (
        claims["ddqn-cartpole"].decisive and "not a thesis claim" in claims["ddqn-cartpole"].thesis
    )
    td3 = claims["td3-pendulum"]  # mean -264 < -250, but the interval straddles it
    assert not td3.reproduced and not td3.decisive and "straddles" in td3.why
    del metrics["sac-pendulum-seed4"]
    assert not {c.id: c for c in exp.claims(cfg, metrics)}["sac-pendulum"].decisive
