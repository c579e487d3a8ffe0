"""``frugalrl train``: killed before its first checkpoint, rerun with the same command;
two processes on one run folder (the second is refused with the holder's PID)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import gymnasium
from gymnasium.envs.classic_control.cartpole import CartPoleEnv
from gymnasium.wrappers import TimeLimit

from frugalrl.cli.main import main
from frugalrl.loop import TIMING_KEYS
from frugalrl.runner import rundir

ENV = "FrugalTestSlowCartPole-v0"
CHILD = textwrap.dedent(
    """
    import sys, time
    import gymnasium
    from gymnasium.envs.classic_control.cartpole import CartPoleEnv
    from gymnasium.wrappers import TimeLimit

    class Slow(gymnasium.Wrapper):
        # a pause per step so the parent can act mid-run; the numbers are unchanged
        def step(self, action):
            time.sleep({delay})
            return self.env.step(action)

    gymnasium.register("{env}", entry_point=lambda: Slow(TimeLimit(CartPoleEnv(), 500)))
    from frugalrl.cli.main import main
    raise SystemExit(main(sys.argv[1:]))
    """
)


def _make_here() -> gymnasium.Env:
    return TimeLimit(CartPoleEnv(), 500)


def _register_here():
    if ENV not in gymnasium.registry:  # same dynamics as the child's, without the pause
        gymnasium.register(ENV, entry_point=_make_here)  # type: ignore[arg-type]


def _argv(out, steps, *extra):
    return ["train", "ddqn", "--env", ENV, "--steps", str(steps), "--eval-every", str(steps),
            "--eval-episodes", "1", "--checkpoint-every", "0", "--out", str(out),
            "--no-progress", *extra]  # fmt: skip


def _child(tmp_path, argv, delay):
    script = tmp_path / "child.py"
    script.write_text(CHILD.format(delay=delay, env=ENV))
    return subprocess.Popen(
        [sys.executable, str(script), *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )


def _wait_for(condition, child, timeout=180.0):
    end = time.monotonic() + timeout
    while not condition():
        if child.poll() is not None:
            raise AssertionError(f"child ended early: {child.stderr.read().decode()[-2000:]}")
        if time.monotonic() > end:
            child.kill()
            raise AssertionError("timed out waiting for the child")
        time.sleep(0.01)


def _kill(child):
    os.kill(child.pid, signal.SIGKILL)
    child.wait(timeout=60)
    child.stderr.close()


def _metrics(out):
    metrics = json.loads((out / "summary.json").read_text())["metrics"]
    return {k: v for k, v in metrics.items() if k not in TIMING_KEYS}


def test_killed_before_its_first_checkpoint_the_same_command_restarts(tmp_path, capsys):
    _register_here()
    killed, clean = tmp_path / "killed", tmp_path / "clean"
    # DDQN warms up for 1000 random steps, so 300 steps train nothing: seconds
    child = _child(tmp_path, _argv(killed, 300), delay=0.005)
    _wait_for(lambda: (killed / "config.json").is_file(), child)
    _kill(child)
    assert not (killed / "checkpoint.npz").exists()  # killed before the only checkpoint
    assert main(_argv(killed, 300)) == 0  # the same command, no --resume, nothing deleted
    assert main(_argv(clean, 300)) == 0
    assert _metrics(killed) == _metrics(clean)
    # --resume of a run with a config.json and no checkpoint also starts it from step 0,
    # and cleans the temp file a kill left (the lock is held while it does)
    again = tmp_path / "again"
    again.mkdir()
    (again / "config.json").write_bytes((killed / "config.json").read_bytes())
    (again / ".checkpoint.npz.x1y2.tmp").write_bytes(b"torn")
    assert main(_argv(again, 300, "--resume")) == 0
    assert _metrics(again) == _metrics(clean)
    assert not list(again.glob(".*.tmp"))
    # killed while writing config.json itself: only a temp file is there
    torn = tmp_path / "torn"
    torn.mkdir()
    (torn / ".config.json.a1b2.tmp").write_bytes(b'{"kind": "tr')
    assert main(_argv(torn, 300)) == 0
    assert _metrics(torn) == _metrics(clean)
    capsys.readouterr()


def test_a_second_process_on_a_run_folder_is_refused_with_the_holders_pid(tmp_path, capsys):
    _register_here()
    out = tmp_path / "run"
    child = _child(tmp_path, _argv(out, 100_000), delay=0.002)
    try:
        lock = out / rundir.LOCK_FILE
        _wait_for(lambda: lock.is_file() and lock.read_text().strip() == str(child.pid), child)
        _wait_for(lambda: (out / "config.json").is_file(), child)
        stray = out / ".checkpoint.npz.live.tmp"  # as if the holder were writing it
        stray.write_bytes(b"partial")
        for extra in (["--resume"], []):
            assert main(_argv(out, 100_000, *extra)) == 2
            err = capsys.readouterr().err
            assert f"is in use by process {child.pid}" in err and "--out" in err, err
            assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
        assert stray.read_bytes() == b"partial"  # the refused process touched nothing
    finally:
        _kill(child)
    with rundir.locked(out):  # the kernel dropped the dead holder's lock
        pass
