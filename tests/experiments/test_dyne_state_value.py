"""dyne-state-value experiment (Fig 5.4): the measure, exact Monte-Carlo values, claims from
hand-set numbers, and one tiny real cell in a fresh interpreter (its pixel part, with the
pixel S-DynE model, is skipped when EGL rendering is unavailable)."""

from __future__ import annotations

import textwrap
from dataclasses import replace

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.dyne import active_dims, final_distance, knn_value_variance, linear_r2, neighbours
from frugalrl.dyne import reacher_policy_values as policy_values
from frugalrl.experiments.dyne_state_value import (
    EXPERIMENT,
    DynEStateValueConfig,
    cells,
    claims,
    collect_states,
    make_config,
    plots,
)
from frugalrl.runner.registry import module_path

TINY = DynEStateValueConfig(
    seeds=1,
    td3_steps=300,
    td3_warmup=100,
    policy_episodes=1,
    random_episodes=1,
    value_horizon=5,
    dyne_data_steps=300,
    dyne_hidden=(16,),
    dyne_steps=50,
    pixels=False,
    knn=5,
    tsne_points=60,
    tsne_iterations=250,
)


def _untrained_td3():
    from frugalrl.agents.td3 import init
    from frugalrl.dyne import DYNE_TD3_PRESETS
    from frugalrl.envs import env_spec, make_env

    env = make_env("frugalrl/ReacherVertical-v0")
    spec = env_spec(env)
    env.close()
    return init(jax.random.key(0), spec, DYNE_TD3_PRESETS["quick"])


def test_plot_from_metrics(tmp_path):
    rng = np.random.default_rng(0)
    m = {"tsne_value": rng.normal(size=30)}
    for name in ("state", "dyne", "pixels"):
        m[f"tsne_{name}_x"], m[f"tsne_{name}_y"] = rng.normal(size=(2, 30))
        m[f"knn_var_ratio_{name}"] = 0.5
    (path,) = plots(TINY, {"seed0": m}, tmp_path)
    assert path.exists() and path.stat().st_size > 0
    assert plots(TINY, {}, tmp_path) == []


def test_monte_carlo_values_replay_the_recorded_rollout():
    state = _untrained_td3()
    cfg = replace(TINY, policy_episodes=1, random_episodes=0, behaviour_noise=0.0)
    data = collect_states(cfg, state, seed=3, pixels=False)
    assert data["obs"].shape == (100, 10) and data["qpos"].shape == (100, 2)
    # the deterministic policy restarted from each state takes the recorded action
    np.testing.assert_allclose(policy_values(state, data, 1, chunk=40), data["reward"], atol=1e-6)
    gamma = state.config.gamma
    r = data["reward"]
    want = r[:-2] + gamma * r[1:-1] + gamma**2 * r[2:]
    np.testing.assert_allclose(policy_values(state, data, 3)[:-2], want, atol=1e-6)
    with pytest.raises(InputError, match="^horizon"):
        policy_values(state, data, 0)


def test_measure_on_known_representations():
    rng = np.random.default_rng(0)
    x = rng.uniform(size=(400, 1))
    values = np.sin(6 * x[:, 0])
    smooth = np.concatenate([x, 1e-3 * rng.normal(size=(400, 1))], axis=1)
    noise = rng.normal(size=(400, 3))
    assert knn_value_variance(x, values, 5) < 0.01
    # per-dimension standardisation lets a tiny noisy dimension count as much as x
    assert knn_value_variance(smooth, values, 5, scale=False) < 0.01
    assert knn_value_variance(smooth, values, 5) > 5 * knn_value_variance(x, values, 5)
    assert 0.6 < knn_value_variance(noise, values, 5) < 1.2  # chance: about (k-1)/k = 0.8
    assert np.isnan(knn_value_variance(x, np.ones(400), 5))
    with pytest.raises(InputError, match="^values"):
        knn_value_variance(x, values[:10], 5)
    with pytest.raises(InputError, match="^knn"):
        knn_value_variance(x, values, 400)


def test_neighbours_exclude_the_point_even_with_duplicates():
    x = np.array([[0.0], [0.0], [0.0], [1.0], [5.0]])
    idx = neighbours(x, 2)
    assert all(i not in row for i, row in enumerate(idx))
    assert set(idx[0]) == {1, 2} and set(idx[3]) <= {0, 1, 2}


def test_final_distance_of_the_policy_rollouts():
    obs = np.zeros((6, 10))
    obs[:, 8:10] = [[3, 4], [0, 1], [6, 8], [1, 0], [0, 2], [9, 9]]
    data = {"obs": obs, "t": np.array([0, 1, 2, 0, 1, 2]), "policy": np.array([1, 1, 1, 1, 1, 0])}
    assert final_distance(data) == pytest.approx(10.0)  # last policy states only: (6, 8)
    data["t"] = np.array([0, 1, 0, 1, 2, 3])  # episodes of 2 and 4 states
    assert final_distance(data) == pytest.approx(1.0)  # (0, 1); (9, 9) is a random one
    assert np.isnan(final_distance(data | {"policy": np.zeros(6)}))


def test_active_dims_and_linear_r2():
    z = np.stack([np.linspace(-2, 2, 50), 1e-3 * np.arange(50), np.cos(np.arange(50))], 1)
    np.testing.assert_array_equal(active_dims(z, 0.01), [0, 2])
    np.testing.assert_array_equal(active_dims(1e-3 * z, 0.01), [0, 1, 2])  # none: keep all
    y = 3 * z[:, :1] - 1
    assert linear_r2(z, y) == pytest.approx(1.0)
    assert linear_r2(z[:, 2:], y) < 0.2


def _metrics(dyne, state, pixels, pixel_dyne=None, available=1.0):
    m = {
        "knn_var_ratio_dyne": dyne,
        "knn_var_ratio_state": state,
        "knn_var_ratio_pixels": pixels,
        "pixels_available": available,
        "value_critic_mc_spearman": 0.9,
        "td3_final_eval_return": -10.0,
        "dyne_target_r2": 0.1,
        "knn_var_ratio_dyne_with_target": 0.05,
        "policy_final_distance": 0.2,
    }
    if pixel_dyne is not None:
        m["knn_var_ratio_pixel_dyne"] = pixel_dyne
    return m


def test_claims_follow_the_numbers():
    (good,) = claims(TINY, {"a": _metrics(0.1, 0.2, 0.5), "b": _metrics(0.15, 0.3, 0.4)})
    assert good.reproduced and good.evidence["knn_var_ratio_dyne"] == pytest.approx(0.125)
    assert good.evidence["seeds_lowest"] == 2 and good.evidence["chance_ratio"] == 0.8
    # the diagnostics that explain a verdict travel with it
    assert good.evidence["dyne_target_r2"] == pytest.approx(0.1)
    assert good.evidence["knn_var_ratio_dyne_with_target"] == pytest.approx(0.05)
    assert good.evidence["policy_final_distance"] == pytest.approx(0.2)
    assert "stand-in" in good.statement and "Fig 5.4a" in good.statement
    (beaten,) = claims(TINY, {"a": _metrics(0.25, 0.2, 0.5)})
    assert not beaten.reproduced and beaten.evidence["seeds_lowest"] == 0
    (tie,) = claims(TINY, {"a": _metrics(0.2, 0.2, 0.5)})
    assert not tie.reproduced
    (no_pixels,) = claims(TINY, {"a": _metrics(0.1, 0.2, float("nan"), available=0.0)})
    assert not no_pixels.reproduced
    assert not claims(TINY, {})[0].reproduced
    with_pix = replace(TINY, pixel_dyne=True)
    state_claim, pixel_claim = claims(with_pix, {"a": _metrics(0.3, 0.2, 0.5, pixel_dyne=0.1)})
    assert pixel_claim.id == "pixel-dyne-smoothest-value" and pixel_claim.reproduced
    assert "knn_var_ratio_dyne_with_target" not in pixel_claim.evidence
    assert not state_claim.reproduced


def test_registered_scales_and_bad_config():
    assert EXPERIMENT.name == "dyne-state-value"
    assert module_path("dyne-state-value") == "frugalrl.experiments.dyne_state_value"
    quick, paper = make_config("quick"), make_config("paper")
    assert quick.policy_episodes + quick.random_episodes == 10 and not quick.pixel_dyne
    assert paper.random_episodes == 100 and paper.policy_episodes == 0 and paper.pixel_dyne
    with pytest.raises(InputError, match="^scale"):
        make_config("huge")
    with pytest.raises(InputError, match="^config.value"):
        cells(replace(TINY, value="td"))
    with pytest.raises(InputError, match="^config.policy_episodes"):
        cells(replace(TINY, policy_episodes=0, random_episodes=0))


CELL_SCRIPT = textwrap.dedent(
    """
    import json, sys
    from pathlib import Path
    import numpy as np
    from frugalrl.experiments.dyne_state_value import DynEStateValueConfig, run_cell, claims
    from frugalrl.runner.experiment import Cell
    cfg = DynEStateValueConfig(
        td3_steps=200, td3_warmup=100, policy_episodes=1, random_episodes=1,
        value_horizon=3, dyne_data_steps=200, dyne_hidden=(8,), dyne_steps=20,
        dyne_state_dim=4, frame_size=16, pixel_dyne=True, pixel_steps=2,
        pixel_data_steps=40, knn=5, tsne_points=50, tsne_iterations=250,
    )
    m = run_cell(cfg, Cell("seed0", {}, 0), Path(sys.argv[1]))
    out = {k: v for k, v in m.items() if not isinstance(v, np.ndarray)}
    out["tsne_lengths"] = {k: len(v) for k, v in m.items() if k.startswith("tsne_")}
    out["claims"] = [[c.id, c.reproduced] for c in claims(cfg, {"seed0": m})]
    print("RESULT " + json.dumps(out))
    """
)


def test_tiny_cell_in_a_fresh_interpreter(tmp_path, fresh_interpreter):
    """Low-d part always; pixels and pixel S-DynE where EGL renders (MUJOCO_GL is read
    once, when mujoco is first imported, hence the fresh interpreter). MUJOCO_GL is left
    unset, as for a user: importing the experiment picks EGL where it exists."""
    m = fresh_interpreter(CELL_SCRIPT, tmp_path)
    assert m["states"] == 200 and m["policy_states"] == 100
    for name in ("state", "dyne"):
        assert 0.0 <= m[f"knn_var_ratio_{name}"] < 2.0
        assert m[f"knn_var_ratio_other_value_{name}"] >= 0.0
    assert 1 <= m["dims_dyne"] <= 4 and m["dims_state"] == 10
    assert -1.0 <= m["value_critic_mc_spearman"] <= 1.0
    assert 0.0 <= m["knn_var_ratio_dyne_with_target"] < 2.0
    assert m["policy_final_distance"] > 0.0
    assert m["claims"][0][0] == "state-dyne-smoothest-value"
    assert [c[0] for c in m["claims"]][1:] == ["pixel-dyne-smoothest-value"]
    if m["pixels_available"] == 0.0:
        assert not any(ok for _, ok in m["claims"])  # the claims need the pixels
        assert "MUJOCO_GL" in m["pixels_error"]
        pytest.skip("EGL rendering is unavailable here: pixel representations not checked")
    assert m["dims_pixels"] == 16 * 16 * 3
    assert 1 <= m["dims_pixel_dyne"] <= 16
    for name in ("state", "dyne", "pixels", "pixel_dyne"):
        assert 0.0 <= m[f"knn_var_ratio_{name}"] < 2.0
        assert m["tsne_lengths"][f"tsne_{name}_x"] == 50


def test_standard_scale_runs_the_pixel_claim():
    standard = make_config("standard")
    assert EXPERIMENT.scales == ("quick", "standard", "paper")
    assert standard.seeds >= 5 and standard.pixel_dyne and standard.pixel_preset == "quick"
    assert standard.random_episodes == 100 and standard.policy_episodes == 0  # 10K states
    assert standard.dyne_hidden == (400, 400) and standard.td3_preset == "paper"
    assert [c.id for c in cells(standard)] == [f"seed{s}" for s in range(standard.seeds)]


def test_claims_are_decided_by_paired_per_seed_intervals():
    cfg = replace(TINY, seeds=5, pixel_dyne=True)
    jitter = [0.0, 0.01, -0.01, 0.02, -0.02]
    clear = {f"seed{s}": _metrics(0.3 + j, 0.2 + j, 0.5, pixel_dyne=0.1 + j) for s, j in
             enumerate(jitter)}  # fmt: skip
    state_claim, pixel_claim = claims(cfg, clear)
    assert pixel_claim.reproduced and pixel_claim.decisive and "claimed side" in pixel_claim.why
    assert pixel_claim.evidence["state_minus_pixel_dyne_ratio_ci_low"] == pytest.approx(0.1)
    assert not state_claim.reproduced and state_claim.decisive  # beaten by the state on each
    assert "Fig 5.4" in pixel_claim.thesis
    mixed = {f"seed{s}": _metrics(0.2 + 5 * j, 0.2, 0.5) for s, j in enumerate(jitter)}
    (open_,) = claims(replace(cfg, pixel_dyne=False), mixed)
    assert not open_.decisive and "state_minus_dyne_ratio" in open_.why
    (short,) = claims(replace(cfg, pixel_dyne=False), {"a": _metrics(0.1, 0.2, 0.5)})
    assert short.reproduced and not short.decisive
