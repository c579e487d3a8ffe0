"""``frugalrl offline train | evaluate`` smoke runs on tiny generated HDF5 files."""

import argparse
import importlib
import json

import pytest

from frugalrl.cli import offline_cmd
from frugalrl.offline import generate_random, load_d4rl, write_minari

cli_main = importlib.import_module("frugalrl.cli.main")


def run(argv, monkeypatch):
    """``frugalrl ARGV`` with the offline commands registered (whether or not main has them)."""
    orig = cli_main.build_parser

    def build():
        parser = orig()
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction) and "offline" not in action.choices:
                offline_cmd.register(action)
        return parser

    monkeypatch.setattr(cli_main, "build_parser", build)
    return cli_main.main(argv)


TINY = ["--hidden", "16,16", "--batch-size", "32", "--bc-steps", "50", "--q-steps", "50",
        "--steps", "20", "--no-progress"]  # fmt: skip


@pytest.fixture(scope="module")
def d4rl_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "pendulum-random.hdf5"
    generate_random("Pendulum-v1", 240, seed=0, path=path)
    return path


def test_train_on_d4rl_file_then_evaluate(d4rl_file, tmp_path, monkeypatch, capsys):
    before = d4rl_file.read_bytes()
    out = tmp_path / "run"
    code = run(["offline", "train", "--data", str(d4rl_file), "--algo", "onestep-revkl",
                "--alpha", "0.3", "--out", str(out), *TINY], monkeypatch)  # fmt: skip
    assert code == 0
    assert d4rl_file.read_bytes() == before  # nothing written into the user's file
    assert {"agent.json", "params.npz", "history.jsonl", "train.json"} <= {
        p.name for p in out.iterdir()
    }
    meta = json.loads((out / "agent.json").read_text())
    assert meta["config"]["alpha"] == 0.3 and meta["config"]["pi_steps"] == 20
    rows = [json.loads(line) for line in (out / "history.jsonl").read_text().splitlines()]
    assert rows[-1]["phase"] == "pi" and rows[-1]["step"] == 20
    evaluate = ["offline", "evaluate", "--run", str(out), "--env", "Pendulum-v1", "--episodes", "1"]
    code = run(evaluate, monkeypatch)
    assert code == 0
    result = json.loads((out / "eval.json").read_text())
    assert len(result["returns"]) == 1 and result["mean_return"] < 0  # Pendulum rewards are <= 0
    assert "Pendulum-v1: mean return" in capsys.readouterr().out
    # an agent already in --out is not silently replaced
    train_bc = ["offline", "train", "--data", str(d4rl_file), "--algo", "bc", "--out", str(out)]
    again = run([*train_bc, *TINY], monkeypatch)
    assert again == 2
    # an environment whose spaces differ from the data's
    bad = run(["offline", "evaluate", "--run", str(out), "--env", "MountainCarContinuous-v0",
               "--episodes", "1"], monkeypatch)  # fmt: skip
    assert bad == 2
    assert "obs_dim" in capsys.readouterr().err


def test_train_on_minari_file(d4rl_file, tmp_path, monkeypatch):
    minari = write_minari(tmp_path / "main_data.hdf5", load_d4rl(d4rl_file))
    out = tmp_path / "bc"
    argv = ["offline", "train", "--data", str(minari), "--algo", "bc", "--out", str(out), *TINY]
    code = run(argv, monkeypatch)
    assert code == 0
    train = json.loads((out / "train.json").read_text())
    assert train["dataset_metadata"]["format"] == "minari" and train["steps"] == 240


def test_train_refuses_an_env_that_does_not_fit_before_training(d4rl_file, tmp_path, monkeypatch,
                                                                 capsys):  # fmt: skip
    out = tmp_path / "never"
    argv = ["offline", "train", "--data", str(d4rl_file), "--algo", "bc", "--out", str(out)]
    assert run([*argv, "--env", "Hopper-v5", *TINY], monkeypatch) == 2
    err = capsys.readouterr().err
    assert "--env: Hopper-v5 has obs_dim 11" in err and "obs_dim 3, act_dim 1" in err
    assert not (out / "agent.json").exists()
    assert run([*argv, "--env", "NoSuchEnv-v9", *TINY], monkeypatch) == 2
    assert "--env:" in capsys.readouterr().err
    assert run([*argv, "--env", "Pendulum-v1", *TINY], monkeypatch) == 0


def test_bad_inputs_exit_2_with_one_line(tmp_path, monkeypatch, capsys):
    junk = tmp_path / "junk.hdf5"
    junk.write_text("hello")
    assert run(["offline", "train", "--data", str(junk), "--algo", "bc", *TINY], monkeypatch) == 2
    err = capsys.readouterr().err
    assert "not a readable HDF5 file" in err and "Traceback" not in err
    assert (
        run(["offline", "evaluate", "--run", str(tmp_path), "--env", "Pendulum-v1"], monkeypatch)
        == 2
    )
    assert "run:" in capsys.readouterr().err
    argv = ["offline", "train", "--data", str(junk), "--algo", "onestep-revkl", "--alpha", "-1"]
    assert run(argv, monkeypatch) == 2
    assert "--alpha: must be positive" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        run(["offline", "train", "--data", str(junk), "--algo", "nope"], monkeypatch)
    assert exc.value.code == 2


def test_generate_random_and_medium(tmp_path, monkeypatch, capsys):
    out = tmp_path / "gen"
    argv = ["offline", "generate", "--env", "Pendulum-v1", "--kinds", "random,medium",
            "--sac-steps", "200", "--steps", "300", "--eval-episodes", "1",
            "--out", str(out)]  # fmt: skip
    assert run(argv, monkeypatch) == 0
    printed = capsys.readouterr().out
    assert "reference returns: random" in printed and "expert" in printed
    medium = load_d4rl(out / "medium.hdf5")
    assert medium.size == 300 and medium.metadata["policy"] == "sac-medium"
    assert medium.metadata["sac_steps"] == 200
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["files"]) == {"random", "medium"}
    assert run(argv, monkeypatch) == 0  # the second time, both kinds come from the cache
    assert printed.count("(cached)") == 0 and capsys.readouterr().out.count("(cached)") == 2


@pytest.mark.parametrize(
    ("args", "word"),
    [
        (["--env", "Pendulum-v1", "--kinds", "random,bogus"], "bogus"),
        (["--env", "Nope-v0", "--kinds", "random"], "Nope-v0"),
        (["--env", "CartPole-v1", "--kinds", "random"], "discrete"),
        (["--env", "Pendulum-v1", "--kinds", "random", "--steps", "1"], "--steps"),
        (["--env", "Pendulum-v1", "--kinds", "random", "--eval-episodes", "0"], "--eval-episodes"),
    ],
)
def test_generate_bad_input(args, word, tmp_path, monkeypatch, capsys):
    code = run(["offline", "generate", *args, "--out", str(tmp_path / "x")], monkeypatch)
    err = capsys.readouterr().err
    assert code == 2 and word in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x" / "random.hdf5").exists()
