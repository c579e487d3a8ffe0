"""The one loop runs the exploration learners: run folders, exact resume, named learners."""

import csv
import importlib
import json

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.explore import DEEPConfig, KernelCounter, bbe, deep, sac2q
from frugalrl.loop import TIMING_KEYS, Learner, load_checkpoint, load_trained_agent, train
from frugalrl.loop.learners import LEARNERS, LearnerOptions

train_mod = importlib.import_module("frugalrl.loop.train")
STEPS = 450  # Pendulum episodes are 200 steps: the checkpoints at 150 and 300 are mid-episode


def _reproducible(metrics):
    return {k: v for k, v in metrics.items() if k not in TIMING_KEYS}


def _pendulum_counter():
    # Pendulum's observation box is finite: cos, sin in [-1, 1], angular velocity in [-8, 8]
    return KernelCounter((-1.0, -1.0, -8.0), (1.0, 1.0, 8.0), (-1.0,), (1.0,), capacity=256)


def _learners(tiny):
    small = DEEPConfig(hidden=(16, 16), batch_size=32, warmup_steps=50, updates_per_step=1)
    return {
        "deep": deep("sac", _pendulum_counter(), task_config=tiny("sac"), config=small),
        "bbe": bbe("sac", _pendulum_counter(), config=tiny("sac")),
        "sac2q": sac2q(_pendulum_counter(), config=tiny("sac"), buffer_size=10_000),
    }


def _run(learner, out=None, **kw):
    args = {"steps": STEPS, "seed": 5, "eval_every": 225, "eval_episodes": 1, "out": out, **kw}
    return train(learner, None, "Pendulum-v1", **args)


@pytest.mark.parametrize("name", ["deep", "bbe", "sac2q"])
def test_exploration_learner_resumes_exactly_after_a_crash_mid_episode(
    name, tiny, tmp_path, monkeypatch
):
    learner = _learners(tiny)[name]
    assert isinstance(learner, Learner)
    reference = _run(learner)
    assert reference["updates"] == STEPS - 100 + 1  # the task agent's 100 warm-up steps
    out = tmp_path / "run"
    real_save = train_mod.ckpt.save_checkpoint
    calls = []

    def crash_after_second_checkpoint(*args, **kwargs):
        real_save(*args, **kwargs)
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("simulated crash")

    monkeypatch.setattr(train_mod.ckpt, "save_checkpoint", crash_after_second_checkpoint)
    with pytest.raises(RuntimeError, match="simulated crash"):
        _run(learner, out, checkpoint_every=150)
    monkeypatch.setattr(train_mod.ckpt, "save_checkpoint", real_save)
    assert load_checkpoint(out / "checkpoint.npz").meta["t"] == 300
    resumed = _run(learner, out, checkpoint_every=150, resume=True)
    assert _reproducible(resumed) == _reproducible(reference)
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    assert [int(r["step"]) for r in rows] == [225, 450]
    run = json.loads((out / "config.json").read_text())["run"]
    assert run["learner"] == learner.name and run["options"] is None
    assert "counter" in run["learner_config"]
    # a learner built in Python is not rebuilt from the folder: the error says what to do
    with pytest.raises(InputError, match="built in Python"):
        load_trained_agent(out)


def test_bbe_logs_the_bonus_augmented_reward_and_deep_the_task_reward(tiny):
    from frugalrl.envs import make_env
    from frugalrl.loop.online import OnlineLoop

    got = {}
    for name in ("bbe", "deep"):
        learner = _learners(tiny)[name]
        env, eval_env = make_env("Pendulum-v1"), make_env("Pendulum-v1")
        run = {"seed": 0, "env": "Pendulum-v1", "steps": 60, "eval_episodes": 1}
        loop = OnlineLoop(learner, _spec(env), env, eval_env, run, None, 0)
        task_return = 0.0
        for _ in range(60):
            before = loop.ep_return
            loop.step()
            task_return += loop.ep_return - before
        stored = float(np.sum(loop.buffer.state_dict()["reward"]))
        got[name] = stored - task_return
    # every BBE reward carries a bonus in (0, 1]; DEEP stores the task reward itself
    assert 0 < got["bbe"] <= 60 and got["deep"] == pytest.approx(0.0, abs=1e-3)


def _spec(env):
    from frugalrl.envs import env_spec

    return env_spec(env)


def test_named_learners_build_on_bounded_and_stored_bound_envs():
    from frugalrl.envs import make_env

    env = make_env("CartPole-v1")  # unbounded velocities and no stored bounds
    with pytest.raises(InputError, match="unbounded observations"):
        LEARNERS["bbe-ddqn"]("CartPole-v1", env, LearnerOptions())
    env.close()
    env = make_env("Pendulum-v1")
    for name in ("deep-sac", "bbe-sac", "sac2q", "sac"):
        learner = LEARNERS[name]("Pendulum-v1", env, LearnerOptions(preset="default"))
        assert isinstance(learner, Learner) and not learner.discrete
    with pytest.raises(InputError, match="explore-preset"):
        LEARNERS["deep-sac"](
            "Pendulum-v1", make_env("Pendulum-v1"), LearnerOptions(explore_preset="x")
        )
    env.close()
    with pytest.raises(InputError, match="bonus_scale"):
        LearnerOptions(bonus_scale=0.0)
    with pytest.raises(InputError, match="options"):
        train("sac", None, "Pendulum-v1", steps=10, options=LearnerOptions())
    with pytest.raises(InputError, match="unknown learner options"):
        LearnerOptions.from_dict({"nope": 1})


def test_cli_trains_a_named_exploration_learner_and_reloads_it(tmp_path, capsys):
    import jax

    from frugalrl.cli.main import main

    out = tmp_path / "deep"
    argv = ["train", "bbe-sac", "--env", "Pendulum-v1", "--steps", "120", "--out", str(out)]
    assert main([*argv, "--eval-every", "60", "--eval-episodes", "1", "--no-progress"]) == 0
    assert "bbe-sac on Pendulum-v1" in capsys.readouterr().out
    run = json.loads((out / "config.json").read_text())["run"]
    assert run["learner"] == "bbe-sac" and run["options"]["bonus_scale"] == 1.0
    assert "| learner | `bbe-sac` |" in (out / "report.md").read_text()
    learner, options, state = load_trained_agent(out)
    assert options == LearnerOptions() and learner.name == "bbe"
    action = learner.act(state, np.zeros(3, np.float32), jax.random.PRNGKey(0), True)
    assert np.all(np.abs(np.asarray(action)) <= 1)
    code = main(
        ["train", "sac", "--env", "Pendulum-v1", "--bonus-scale", "2", "--out", str(tmp_path / "x")]
    )
    assert code == 2 and "--bonus-scale: only the exploration learners" in capsys.readouterr().err


def test_cli_learner_names_are_the_registry_names():
    from frugalrl.cli.train_cmd import LEARNER_NAMES

    assert tuple(LEARNERS) == LEARNER_NAMES
