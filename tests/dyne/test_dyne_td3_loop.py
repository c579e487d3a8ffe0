"""DynE-TD3 on the one online loop: run folders, exact resume mid-plan, the named learner."""

from __future__ import annotations

import importlib
import json
from dataclasses import replace

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.dyne import (
    DYNE_TD3_PRESETS,
    DecoderConfig,
    DynEConfig,
    DynETD3Learner,
    collect_random_windows,
    save_embedding,
    train_decoder,
    train_dyne,
    train_dyne_td3,
)
from frugalrl.envs import make_env
from frugalrl.loop import TIMING_KEYS, Learner, load_checkpoint, load_trained_agent, train
from frugalrl.loop.learner import PlanLearner
from frugalrl.loop.learners import LearnerOptions

train_mod = importlib.import_module("frugalrl.loop.train")
ENV = "frugalrl/PointMass-v0"  # 100-step episodes
STEPS = 450
CFG = replace(
    DYNE_TD3_PRESETS["quick"],
    warmup_steps=100,
    batch_size=32,
    actor_hidden=(16, 16),
    critic_hidden=(16, 16),
)


@pytest.fixture(scope="module")
def embedding():
    env = make_env(ENV)
    data = collect_random_windows(env, num_steps=600, k=4, seed=0)
    model, _ = train_dyne(data, jax.random.key(0), DynEConfig(hidden=(16,), steps=100))
    emb, _ = train_decoder(model, data, jax.random.key(1), DecoderConfig(hidden=(16,), steps=100))
    return emb


def _reproducible(metrics):
    return {k: v for k, v in metrics.items() if k not in TIMING_KEYS}


def _run(learner, out=None, **kw):
    args = {"steps": STEPS, "seed": 3, "eval_every": 225, "eval_episodes": 1, "out": out, **kw}
    return train(learner, None, ENV, **args)


def test_dyne_td3_is_a_plan_learner_and_resumes_exactly_mid_plan(embedding, tmp_path, monkeypatch):
    learner = DynETD3Learner(embedding, CFG)
    assert isinstance(learner, Learner) and isinstance(learner, PlanLearner)
    reference = _run(learner)
    # one gradient step per stored raw step once warm: 4-step plans end at 4, 8, ..., 448
    # (the plan still running at step 450 is never stored); those ending at 100..448
    # bring their 4 updates each
    assert reference["updates"] == 4 * ((448 - 100) // 4 + 1)
    out = tmp_path / "run"
    real_save = train_mod.ckpt.save_checkpoint
    calls = []

    def crash_after_first_checkpoint(*args, **kwargs):
        real_save(*args, **kwargs)
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("simulated crash")

    monkeypatch.setattr(train_mod.ckpt, "save_checkpoint", crash_after_first_checkpoint)
    with pytest.raises(RuntimeError, match="simulated crash"):
        _run(learner, out, checkpoint_every=150)
    monkeypatch.setattr(train_mod.ckpt, "save_checkpoint", real_save)
    saved = load_checkpoint(out / "checkpoint.npz")
    assert saved.meta["t"] == 150
    assert int(saved.arrays["carry.left"]) == 2  # 150 = 37 plans and 2 steps: mid-plan
    resumed = _run(learner, out, checkpoint_every=150, resume=True)
    assert _reproducible(resumed) == _reproducible(reference)
    run = json.loads((out / "config.json").read_text())["run"]
    assert run["learner"] == "dyne-td3"
    described = run["learner_config"]["embedding"]
    assert described["k"] == 4 and len(described["sha256"]) == 64  # a digest, not arrays


def test_train_dyne_td3_is_the_loop_without_a_run_folder(embedding):
    env, eval_env = make_env(ENV), make_env(ENV)
    state, hist = train_dyne_td3(
        env, embedding, 3, CFG, STEPS, eval_env=eval_env, eval_every=225, eval_episodes=1
    )
    reference = _run(DynETD3Learner(embedding, CFG))
    np.testing.assert_array_equal(hist.eval_steps, reference["eval_step"])
    np.testing.assert_array_equal(hist.eval_returns, reference["eval_return"])
    np.testing.assert_array_equal(hist.episode_end_steps, [100, 200, 300, 400])
    assert int(state.step) == reference["updates"]


def test_named_dyne_td3_learner_trains_reloads_and_refuses_bad_options(embedding, tmp_path):
    folder = tmp_path / "emb"
    save_embedding(folder, embedding)
    options = LearnerOptions(preset="quick", embedding=str(folder), overrides={"batch_size": 32})
    out = tmp_path / "run"
    m = train("dyne-td3", None, ENV, steps=200, eval_every=200, eval_episodes=1, out=out,
              options=options)  # fmt: skip
    assert m["steps"] == 200 and np.isfinite(m["final_eval_return"])
    learner, loaded, state = load_trained_agent(out)
    assert isinstance(learner, DynETD3Learner) and loaded == options
    u = np.asarray(learner.act(state, np.zeros(4, np.float32), jax.random.key(0), True))
    assert u.shape == (embedding.embed_dim,) and np.all(np.abs(u) <= 1)
    with pytest.raises(InputError, match="^--embedding"):
        train("dyne-td3", None, ENV, steps=10, options=LearnerOptions())
    with pytest.raises(InputError, match="^--preset"):
        train("dyne-td3", None, ENV, steps=10,
              options=LearnerOptions(preset="huge", embedding=str(folder)))  # fmt: skip
    with pytest.raises(InputError, match="^action_space"):  # 1-d: not the embedding's
        train("dyne-td3", None, "MountainCarContinuous-v0", steps=10,
              options=LearnerOptions(embedding=str(folder)))  # fmt: skip


def test_cli_trains_dyne_td3_from_a_saved_embedding(embedding, tmp_path, capsys):
    from frugalrl.cli.main import main

    folder = tmp_path / "emb"
    save_embedding(folder, embedding)
    out = tmp_path / "cli"
    rc = main(["train", "dyne-td3", "--env", ENV, "--embedding", str(folder), "--preset", "quick",
               "--set", "warmup_steps=50", "--steps", "120", "--eval-every", "120",
               "--eval-episodes", "1", "--out", str(out), "--no-progress"])  # fmt: skip
    assert rc == 0
    assert (out / "metrics.csv").is_file() and (out / "checkpoint.npz").is_file()
    rc = main(["train", "sac", "--env", "Pendulum-v1", "--embedding", str(folder),
               "--steps", "10", "--out", str(tmp_path / "bad")])  # fmt: skip
    assert rc != 0
    assert "--embedding" in capsys.readouterr().err
