"""A training run killed with SIGKILL resumes to exactly the metrics of an uninterrupted run."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np

from frugalrl.loop import TIMING_KEYS, load_checkpoint

STEPS, CHECKPOINT_EVERY = 500, 150  # Pendulum episodes are 200 steps: checkpoints mid-episode

CHILD = textwrap.dedent(
    """
    import dataclasses, sys, time
    import gymnasium
    from gymnasium.wrappers import TimeLimit
    from frugalrl.agents import get_agent
    from frugalrl.loop import train

    class SlowPendulum(gymnasium.Wrapper):
        # 1 ms per step so the parent can kill the run before it ends; numbers unchanged
        def step(self, action):
            time.sleep(0.001)
            return self.env.step(action)

    def make():
        from gymnasium.envs.classic_control.pendulum import PendulumEnv
        return SlowPendulum(TimeLimit(PendulumEnv(), 200))

    gymnasium.register("FrugalTestSlowPendulum-v0", entry_point=make)
    base = get_agent("sac").presets["default"]
    config = dataclasses.replace(base, actor_hidden=(32, 32), critic_hidden=(32, 32),
                                 batch_size=32, warmup_steps=100, buffer_size=10_000)
    out, resume = sys.argv[1], sys.argv[2] == "resume"
    train("sac", config, "FrugalTestSlowPendulum-v0", steps={steps}, seed=11, out=out,
          eval_every=250, eval_episodes=1, checkpoint_every={every}, resume=resume)
    """
).format(steps=STEPS, every=CHECKPOINT_EVERY)


def _child(script, out, mode, cache):
    # a shared persistent compilation cache: the later processes load the compiled update
    env = {
        **os.environ,
        "JAX_COMPILATION_CACHE_DIR": str(cache),
        "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
    }
    return subprocess.Popen([sys.executable, str(script), str(out), mode], env=env)


def test_sigkill_then_resume_equals_uninterrupted(tmp_path):
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    killed, clean = tmp_path / "killed", tmp_path / "clean"
    cache = tmp_path / "jax-cache"
    proc = _child(script, killed, "fresh", cache)
    reference = _child(script, clean, "fresh", cache)  # the uninterrupted run, in parallel
    checkpoint = killed / "checkpoint.npz"
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / "summary.json").exists()  # killed before it finished
    t_killed = load_checkpoint(checkpoint).meta["t"]
    assert 0 < t_killed < STEPS

    resumed = _child(script, killed, "resume", cache)
    assert resumed.wait(timeout=180) == 0
    assert reference.wait(timeout=180) == 0
    a = json.loads((killed / "summary.json").read_text())["metrics"]
    b = json.loads((clean / "summary.json").read_text())["metrics"]
    for key in TIMING_KEYS:
        a.pop(key), b.pop(key)
    assert a == b
    assert a["steps"] == STEPS and len(a["eval_return"]) == 2
    assert (killed / "metrics.csv").read_text() == (clean / "metrics.csv").read_text()
    assert (killed / "episodes.csv").read_text() == (clean / "episodes.csv").read_text()
    final_a, final_b = load_checkpoint(checkpoint), load_checkpoint(clean / "checkpoint.npz")
    for x, y in zip(final_a.agent_leaves, final_b.agent_leaves, strict=True):
        np.testing.assert_array_equal(x, y)
    # a temporary file left by a kill mid-write is removed on resume
    assert not [p for p in killed.iterdir() if p.name.endswith(".tmp")]
