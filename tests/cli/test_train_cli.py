"""`frugalrl train` and `frugalrl envs`: run directory layout, exit 2 with one line on bad input."""

import json

import pytest

from frugalrl.cli.main import main


def _err_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_train_writes_the_run_directory(tmp_path, capsys):
    out = tmp_path / "run"
    # DDQN's default warm-up is 1000 random steps, so 300 steps train nothing: seconds
    argv = [
        "train",
        "ddqn",
        "--env",
        "CartPole-v1",
        "--steps",
        "300",
        "--eval-every",
        "150",
        "--eval-episodes",
        "2",
        "--eval-in-warmup",  # all 300 steps are warm-up: evaluate them all the same
        "--checkpoint-every",
        "100",
        "--out",
        str(out),
        "--no-progress",
    ]
    assert main(argv) == 0
    assert "final evaluation return" in capsys.readouterr().out
    for name in (
        "config.json",
        "metrics.csv",
        "episodes.csv",
        "checkpoint.npz",
        "summary.json",
        "report.md",
        "plots/learning_curve.png",
    ):
        assert (out / name).is_file(), name
    run = json.loads((out / "config.json").read_text())["run"]
    assert run["agent"] == "ddqn" and run["preset"] == "default" and run["steps"] == 300
    assert json.loads((out / "summary.json").read_text())["metrics"]["eval_step"] == [150, 300]
    # rerunning into the same directory needs --resume; with it, the finished run is reported
    assert main(argv) == 2
    assert "--resume" in _err_line(capsys)
    assert main([*argv, "--resume"]) == 0
    assert main([*argv[:-3], "--seed", "1", "--out", str(out), "--resume"]) == 2
    assert "different config (seed differ)" in _err_line(capsys)
    # --stop-at-return ends the run at the first evaluation that clears the bar
    stopped = tmp_path / "stopped"
    assert main([*argv[:-2], str(stopped), "--no-progress", "--stop-at-return=-1e9"]) == 0
    assert "after 150 steps (reached --stop-at-return)" in capsys.readouterr().out
    assert json.loads((stopped / "summary.json").read_text())["metrics"]["eval_step"] == [150]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "sac", "--env", "Pendulm-v1"], "close matches: Pendulum-v1"),
        (["train", "ddqn", "--env", "Pendulum-v1"], "ddqn needs discrete"),
        (["train", "sac", "--env", "CartPole-v1"], "sac needs continuous"),
        (
            ["train", "sac", "--env", "Pendulum-v1", "--preset", "huge"],
            "known: deep-paper, default",
        ),
        (["train", "sac", "--env", "Pendulum-v1", "--steps", "0"], "--steps"),
        (["train", "ppo", "--env", "Pendulum-v1"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, message, tmp_path, capsys):
    try:
        code = main([*argv, "--out", str(tmp_path / "x"), "--no-progress"])
    except SystemExit as stop:  # argparse errors exit from inside parse_args
        code = stop.code
    assert code == 2
    assert message in _err_line(capsys)
    assert not (tmp_path / "x").exists()  # nothing written for bad input


def test_resume_without_a_run_exits_2(tmp_path, capsys):
    argv = ["train", "sac", "--env", "Pendulum-v1", "--out", str(tmp_path / "none"), "--resume"]
    assert main(argv) == 2
    assert "no training run to resume" in _err_line(capsys)


def test_envs_lists_the_namespace_and_the_accepted_ids(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    assert "frugalrl/" in out and "dmc:DOMAIN-TASK" in out and "Pendulum-v1" in out
    assert main(["envs", "--all"]) == 0
    out = capsys.readouterr().out
    assert "HalfCheetah-v5" in out and "dmc:cheetah-run" in out
    assert "dm_control/" not in out


def test_seeds_write_one_run_folder_per_seed_and_resume(tmp_path, capsys):
    out = tmp_path / "group"
    argv = ["train", "ddqn", "--env", "CartPole-v1", "--steps", "200", "--eval-every", "100",
            "--eval-episodes", "1", "--checkpoint-every", "100", "--seeds", "0,3",
            "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "seed 3: final evaluation return" in printed and "env-steps/s in total" in printed
    for s in (0, 3):
        for name in ("config.json", "metrics.csv", "episodes.csv", "checkpoint.npz",
                     "summary.json", "report.md", "plots/learning_curve.png"):  # fmt: skip
            assert (out / f"seed{s}" / name).is_file(), name
        assert json.loads((out / f"seed{s}" / "config.json").read_text())["run"]["seed"] == s
    assert main(argv) == 2
    assert "--resume" in _err_line(capsys)
    assert main([*argv, "--resume"]) == 0


@pytest.mark.parametrize(
    ("seeds", "message"),
    [
        (["--seeds", "1,1"], "argument --seeds: each seed once"),
        (["--seeds", "-1"], "argument --seeds: must be an integer"),
        (["--seeds", "2147483648"], "argument --seeds: must be an integer in [0, 2147483647]"),
        (["--seeds="], "argument --seeds: must be comma-separated seeds"),
        (["--seeds", ",".join(map(str, range(65)))], "argument --seeds: at most 64 seeds"),
        (["--seeds", "0,1", "--seed", "2"], "not allowed with argument --seeds"),
        (["--strategy", "vmap"], "--strategy: only with --seeds"),
        (["--seeds", "0", "--strategy", "vmap"], "vmap supports the agents only"),
        (["--vmap-blocks", "2"], "--vmap-blocks: only with --seeds"),
        (["--seeds", "0,1", "--vmap-blocks", "2"], "--vmap-blocks: only with --strategy vmap"),
        (["--seeds", "0,1", "--strategy", "vmap", "--vmap-blocks", "0"], "--vmap-blocks"),
    ],
)
def test_bad_seed_lists_exit_2_with_one_line(seeds, message, tmp_path, capsys):
    learner = "sac2q" if "vmap supports" in message else "sac"
    argv = ["train", learner, "--env", "Pendulum-v1", *seeds, "--out", str(tmp_path / "x")]
    try:
        code = main([*argv, "--no-progress"])
    except SystemExit as stop:
        code = stop.code
    assert code == 2
    assert message in _err_line(capsys)
