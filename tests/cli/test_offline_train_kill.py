"""``frugalrl offline train`` killed with SIGKILL at chosen moments, then rerun with the
same command: the agent, history and summary equal an uninterrupted run's.

The child kills itself just before the rename that completes the n-th write of a named
file (what a kill during that write leaves), or is killed from outside mid-training. A
training run has no checkpoint: the rerun trains again from the start, and must not
refuse the folder an interrupted run left ("already holds a trained agent").
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from frugalrl.cli.main import main
from frugalrl.offline import generate_random

CHILD = textwrap.dedent(
    """
    import os, signal, sys

    name, _, nth = os.environ.get("FRUGALRL_TEST_KILL_AT", "").partition("#")
    if name:
        real_replace, seen = os.replace, [0]

        def replace(src, dst, *args, **kwargs):
            if os.path.basename(os.fspath(dst)) == name:
                seen[0] += 1
                if seen[0] == int(nth or 1):
                    os.kill(os.getpid(), signal.SIGKILL)
            return real_replace(src, dst, *args, **kwargs)

        os.replace = replace

    from frugalrl.cli.main import main
    if __name__ == "__main__":
        raise SystemExit(main(sys.argv[1:]))
    """
)
TINY = ["--hidden", "8", "--batch-size", "16", "--bc-steps", "30", "--no-progress"]


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("data") / "pendulum-random.hdf5"
    generate_random("Pendulum-v1", 120, seed=0, path=path)
    return path


def _argv(data: Path, out: Path, *extra: str) -> list[str]:
    return ["offline", "train", "--data", str(data), "--algo", "bc", "--out", str(out),
            *TINY, *extra]  # fmt: skip


def _child(tmp_path: Path, argv: list[str], kill_at: str = "") -> subprocess.Popen[bytes]:
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    env = {
        **os.environ,
        "FRUGALRL_TEST_KILL_AT": kill_at,
        # the children share compiled programs (never results)
        "JAX_COMPILATION_CACHE_DIR": str(tmp_path.parent / "offline-kill-jax-cache"),
        "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
    }
    return subprocess.Popen(
        [sys.executable, str(script), *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )


def _wait_killed(child: subprocess.Popen[bytes], timeout: float = 300.0) -> None:
    _, err = child.communicate(timeout=timeout)
    assert child.returncode == -signal.SIGKILL, f"exit {child.returncode}: {err.decode()[-2000:]}"


def _outputs(out: Path) -> dict[str, object]:
    """What the run produced, without its wall time."""
    train = json.loads((out / "train.json").read_text())
    train.pop("wall_seconds")
    with np.load(out / "params.npz") as z:
        params = {k: z[k].tolist() for k in sorted(z.files)}
    return {
        "agent": json.loads((out / "agent.json").read_text()),
        "params": params,
        "history": (out / "history.jsonl").read_text(),
        "train": train,
    }


@pytest.fixture(scope="module")
def reference(data: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    out = tmp_path_factory.mktemp("clean") / "run"
    assert main(_argv(data, out)) == 0
    return _outputs(out)


MOMENTS = [
    "params.npz#1",  # the first file of the agent: only its temporary file is there
    "agent.json#1",  # params.npz written, agent.json not yet
    "train.json#1",  # the agent and its history written, the run's summary not yet
]


@pytest.mark.parametrize("moment", MOMENTS)
def test_killed_while_saving_the_same_command_finishes(moment, data, tmp_path, capsys, reference):
    out = tmp_path / "run"
    _wait_killed(_child(tmp_path, _argv(data, out), kill_at=moment))
    assert not (out / "train.json").exists()
    assert main(_argv(data, out)) == 0, capsys.readouterr().err  # no --force, nothing deleted
    capsys.readouterr()
    assert _outputs(out) == reference
    assert not list(out.glob(".*.tmp"))


def test_killed_while_replacing_an_agent_the_old_one_is_never_mixed_with_the_new(
    data, tmp_path, capsys, reference
):
    """``--force`` over a finished run, killed between the new params.npz and agent.json:
    the folder never holds the new parameters under the old agent.json, and the same
    command finishes the replacement."""
    out = tmp_path / "run"
    old = _argv(data, out, "--seed", "1")
    assert main(old) == 0
    (out / "eval.json").write_text("{}")  # an evaluation of the old agent
    new = _argv(data, out, "--force")
    _wait_killed(_child(tmp_path, new, kill_at="agent.json#1"))
    assert not (out / "agent.json").exists()  # no agent rather than a mixed one
    assert not (out / "eval.json").exists()  # nor the old agent's evaluation
    assert main(new) == 0
    capsys.readouterr()
    assert _outputs(out) == reference


def test_killed_mid_training_from_outside_the_same_command_finishes(
    data, tmp_path, capsys, reference
):
    out = tmp_path / "run"
    child = _child(tmp_path, _argv(data, out))
    assert child.stdout is not None
    line = child.stdout.readline()  # printed once the data is loaded, before training
    assert b"steps" in line, line
    time.sleep(0.05)
    os.kill(child.pid, signal.SIGKILL)
    _wait_killed(child)
    assert not (out / "agent.json").exists()  # killed before the agent was saved
    assert main(_argv(data, out)) == 0
    capsys.readouterr()
    assert _outputs(out) == reference
