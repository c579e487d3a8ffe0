"""`frugalrl train --set KEY=VALUE` and the evaluation schedule (none in the warm-up)."""

import json

import pytest

from frugalrl.cli.main import main

TINY = ["--set", "actor_hidden=[16,16]", "--set", "critic_hidden=[16,16]",
        "--set", "batch_size=16", "--set", "warmup_steps=100"]  # fmt: skip


def _err_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def _argv(out, *extra):
    return ["train", "sac", "--env", "Pendulum-v1", "--steps", "300", "--eval-every", "50",
            "--eval-episodes", "1", "--checkpoint-every", "150", "--out", str(out),
            "--no-progress", *extra]  # fmt: skip


def test_overrides_are_recorded_trained_and_resumed(tmp_path, capsys):
    from frugalrl.loop import train

    out = tmp_path / "run"
    assert main(_argv(out, *TINY)) == 0
    assert "final evaluation return" in capsys.readouterr().out
    run = json.loads((out / "config.json").read_text())["run"]
    assert run["preset"] == "default+overrides"
    cfg = run["agent_config"]
    assert cfg["actor_hidden"] == [16, 16] and cfg["critic_hidden"] == [16, 16]
    assert cfg["batch_size"] == 16 and cfg["warmup_steps"] == 100
    assert cfg["actor_lr"] == 3e-4  # the rest is the preset's
    assert run["eval_from"] == 100
    metrics = json.loads((out / "summary.json").read_text())["metrics"]
    # warm-up 100, every 50: the multiples of 50 from the warm-up's end on, 300 the last
    assert metrics["eval_step"] == [100, 150, 200, 250, 300]
    assert metrics["updates"] > 0
    # the same --set resumes (the finished run is reported); another one is refused
    assert main(_argv(out, *TINY, "--resume")) == 0
    capsys.readouterr()
    other = [*TINY[:-1], "warmup_steps=50"]
    assert main(_argv(out, *other, "--resume")) == 2
    assert "agent_config.warmup_steps differ" in _err_line(capsys)
    assert main(_argv(out, "--resume")) == 2  # no --set at all: the preset differs
    assert "different config" in _err_line(capsys)
    # skipping the warm-up evaluations changes none of the evaluations that remain
    every = train(
        "sac", env_id="Pendulum-v1", steps=300, eval_every=50, eval_episodes=1,
        overrides={"actor_hidden": [16, 16], "critic_hidden": [16, 16], "batch_size": 16,
                   "warmup_steps": 100},
    )  # fmt: skip
    assert every["eval_step"] == [50, 100, 150, 200, 250, 300]
    assert every["eval_return"][1:] == metrics["eval_return"]


def test_the_last_step_is_evaluated_even_inside_the_warm_up(tmp_path):
    from frugalrl.loop import train

    # DDQN's warm-up is 1000 steps: a 300-step run evaluates once, at its end
    m = train("ddqn", env_id="CartPole-v1", steps=300, eval_every=100, eval_episodes=1,
              skip_warmup_evals=True)  # fmt: skip
    assert m["eval_step"] == [300]
    m = train("ddqn", env_id="CartPole-v1", steps=300, eval_every=100, eval_episodes=1)
    assert m["eval_step"] == [100, 200, 300]  # the library's default: every eval_every


@pytest.mark.parametrize(
    ("agent", "sets", "message"),
    [
        (
            "sac",
            ["actor_hiden=[8]"],
            "--set: sac has no hyperparameter 'actor_hiden'; close matches: actor_hidden",
        ),
        ("sac", ["zzz=1"], "--set: sac has no hyperparameter 'zzz'; known: "),
        ("sac", ["batch_size=abc"], "--set batch_size: must be int, got 'abc'"),
        ("sac", ["batch_size=1.5"], "--set batch_size: must be int, got 1.5"),
        ("sac", ["actor_hidden=64"], "--set actor_hidden: must be tuple"),
        ("sac", ["learn_temperature=1"], "--set learn_temperature: must be bool"),
        ("sac", ["tau=2"], "--set: config.tau: must be in (0, 1]"),
        ("sac", ["batch_size"], "--set: expected KEY=VALUE, got 'batch_size'"),
        ("sac", ["explore.gamma=0.9"], "--set explore.gamma: only deep-* learners"),
        ("bbe-sac", ["explore.gamma=0.9"], "--set explore.gamma: only deep-* learners"),
        (
            "deep-sac",
            ["explore.hiden=[8]"],
            "--set: DEEP has no hyperparameter 'hiden'; close matches: hidden",
        ),
        ("deep-sac", ["actor_lr=x"], "--set actor_lr: must be float"),
    ],
)
def test_bad_overrides_exit_2_with_one_line(agent, sets, message, tmp_path, capsys):
    argv = ["train", agent, "--env", "Pendulum-v1", "--out", str(tmp_path / "x"), "--no-progress"]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 2
    assert message in _err_line(capsys)
    assert not (tmp_path / "x" / "config.json").exists()


def test_exploration_learners_take_task_and_explore_overrides():
    from frugalrl.envs import make_env
    from frugalrl.loop.learners import LearnerOptions, build_learner

    options = LearnerOptions(
        preset="default",
        overrides={"actor_hidden": [8, 8], "explore.hidden": [32], "explore.gamma": 0.9},
    )
    env = make_env("Pendulum-v1")
    try:
        learner = build_learner("deep-sac", "Pendulum-v1", env, options)
    finally:
        env.close()
    assert learner.task_config.actor_hidden == (8, 8)
    assert learner.config.hidden == (32,) and learner.config.gamma == 0.9
    assert LearnerOptions.from_dict(options.to_dict()) == options
    assert "overrides" not in LearnerOptions().to_dict()  # older runs keep their hash


def test_help_lists_every_agents_presets(capsys):
    from frugalrl.agents import get_agent
    from frugalrl.cli.train_cmd import AGENT_PRESETS, EXPLORE_PRESETS
    from frugalrl.explore import DEEP_PRESETS

    for name, presets in AGENT_PRESETS.items():
        assert tuple(sorted(get_agent(name).presets)) == tuple(sorted(presets))
    assert sorted(EXPLORE_PRESETS) == sorted(DEEP_PRESETS)
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "sac: default, deep-paper" in text and "td3: default, paper" in text
    assert "ddqn: default, deep-explore" in text and "--set KEY=VALUE" in text
