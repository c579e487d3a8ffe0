"""dyne-exploration: tiny real cells (PointMass, ReacherVertical), claims from the numbers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.experiments.dyne_exploration import (
    EXPERIMENT,
    DynEExplorationConfig,
    _make_env,
    cells,
    claims,
    make_config,
    plots,
    run_cell,
)

TINY = DynEExplorationConfig(
    seeds=1, data_steps=600, hidden=(16,), model_steps=100, decoder_steps=200, episodes=2
)


def test_tiny_cells_and_plot(tmp_path):
    cs = cells(TINY)
    assert [c.params["env"] for c in cs] == ["pointmass", "reacher_vertical"]
    metrics = {}
    for cell in cs:
        m = run_cell(TINY, cell, tmp_path)
        assert m["env"] == cell.params["env"]
        assert 0.0 <= m["raw_far_fraction"] <= 0.1  # 95th percentile of its own distances
        assert 0.0 <= m["dyne_far_fraction"] <= 1.0
        assert np.sum(m["raw_hist"]) == np.sum(m["dyne_hist"]) == TINY.episodes * TINY.horizon
        metrics[cell.id] = m
    assert metrics["reacher_vertical-seed0"]["raw_tip_far_fraction"] <= 0.1
    (path,) = plots(TINY, metrics, tmp_path)
    assert path.exists()


def test_reacher_dyne_state_is_joint_angles_and_velocities():
    env = _make_env("reacher_vertical", 100, rollout=False)
    obs, info = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape == (4,)
    np.testing.assert_allclose(obs, np.concatenate([info["qpos"], info["qvel"]]), rtol=1e-6)


def test_claims_follow_the_numbers():
    cfg = replace(TINY, min_ratio=3.0)
    far = {"raw_far_fraction": 0.05, "dyne_far_fraction": 0.3}
    near = {"raw_far_fraction": 0.05, "dyne_far_fraction": 0.1}
    tip = {"raw_tip_far_fraction": 0.05, "dyne_tip_far_fraction": 0.05}
    dist = {"raw_mean_distance": 1.0, "dyne_mean_distance": 2.0}
    metrics = {
        "pointmass-seed0": {"env": "pointmass", **far},
        "reacher_vertical-seed0": {"env": "reacher_vertical", **near, **tip, **dist},
    }
    pm, rv = claims(cfg, metrics)
    assert pm.id == "dyne-reaches-far-states" and pm.reproduced
    assert rv.id == "dyne-reaches-far-states-reacher" and not rv.reproduced
    assert rv.evidence["visit_ratio"] == pytest.approx(2.0)
    assert rv.evidence["tip_visit_ratio"] == pytest.approx(1.0)
    metrics["reacher_vertical-seed0"].update(far)
    assert claims(cfg, metrics)[1].reproduced
    assert not any(c.reproduced for c in claims(cfg, {}))


def test_registered_shape_and_bad_env():
    assert EXPERIMENT.name == "dyne-exploration"
    assert make_config("paper").hidden == (400, 400) and make_config("quick").seeds >= 1
    assert len(cells(make_config("quick"))) == 2 * make_config("quick").seeds
    with pytest.raises(InputError, match="config.envs"):
        cells(replace(TINY, envs=("cartpole",)))


def test_standard_scale_is_paper_with_more_seeds():
    standard, paper = make_config("standard"), make_config("paper")
    assert EXPERIMENT.scales == ("quick", "standard", "paper")
    assert standard.seeds >= 5 and standard == replace(paper, seeds=standard.seeds)
    assert standard.min_ratio == make_config("quick").min_ratio == 3.0  # fixed before any run
    with pytest.raises(InputError, match="^scale"):
        make_config("huge")


def _seeds(env, dyne_fractions):
    return {
        f"{env}-seed{s}": {"env": env, "raw_far_fraction": 0.05, "dyne_far_fraction": d}
        for s, d in enumerate(dyne_fractions)
    }


def test_claims_are_decided_by_the_per_seed_interval():
    cfg = replace(TINY, envs=("pointmass",), seeds=5)
    (far,) = claims(cfg, _seeds("pointmass", [0.30, 0.32, 0.28, 0.31, 0.29]))
    assert far.reproduced and far.decisive and "claimed side" in far.why
    assert far.evidence["dyne_minus_3x_raw_far_fraction_ci_low"] > 0.0
    assert "Fig 5.12" in far.thesis
    (near,) = claims(cfg, _seeds("pointmass", [0.08, 0.09, 0.07, 0.08, 0.09]))
    assert not near.reproduced and near.decisive and "wrong side" in near.why
    (open_,) = claims(cfg, _seeds("pointmass", [0.05, 0.3, 0.1, 0.2, 0.1]))
    assert not open_.decisive and "straddles" in open_.why
    (few,) = claims(cfg, _seeds("pointmass", [0.3, 0.3]))
    assert few.reproduced and not few.decisive
