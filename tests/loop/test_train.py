"""The training loop: determinism, exact resume, run directory, bad input."""

import csv
import importlib
import json

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces

from frugalrl.core.errors import InputError
from frugalrl.loop import TIMING_KEYS, load_checkpoint, load_trained_agent, train

train_mod = importlib.import_module("frugalrl.loop.train")

STEPS = 500


def _reproducible(metrics):
    return {k: v for k, v in metrics.items() if k not in TIMING_KEYS}


def _run(tiny, out=None, **kw):
    args = {
        "steps": STEPS,
        "seed": 3,
        "eval_every": 250,
        "eval_episodes": 2,
        "out": out,
        **kw,
    }
    return train("sac", tiny("sac"), "Pendulum-v1", **args)


def test_sac_run_writes_the_run_directory_and_is_deterministic(tiny, tmp_path):
    out = tmp_path / "run"
    m = _run(tiny, out, checkpoint_every=200)
    assert m["steps"] == STEPS and m["episodes"] == STEPS // 200  # Pendulum: 200-step episodes
    assert m["eval_step"] == [250, 500]
    assert m["updates"] == STEPS - 100 + 1  # one update per step from the warm-up's last step
    assert np.isfinite(m["final_eval_return"]) and np.isfinite(m["train/critic_loss"])
    for name in ("config.json", "metrics.csv", "episodes.csv", "checkpoint.npz", "summary.json"):
        assert (out / name).is_file(), name
    assert (out / "plots" / "learning_curve.png").stat().st_size > 1000
    assert "learning_curve.png" in (out / "report.md").read_text()
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    assert [int(r["step"]) for r in rows] == [250, 500]
    assert float(rows[-1]["eval_return"]) == m["final_eval_return"]
    episodes = list(csv.DictReader((out / "episodes.csv").open()))
    assert [int(e["length"]) for e in episodes] == [200, 200]
    run = json.loads((out / "config.json").read_text())["run"]
    assert run["agent"] == "sac" and run["env"] == "Pendulum-v1" and run["seed"] == 3
    # same seed, same numbers (no run directory this time)
    assert _reproducible(_run(tiny)) == _reproducible(m)
    # a different seed gives different numbers
    assert _run(tiny, seed=4)["eval_return"] != m["eval_return"]
    # the final checkpoint holds the trained agent
    agent, config, state = load_trained_agent(out)
    assert config == tiny("sac") and int(state.step) == m["updates"]


def test_resume_after_a_crash_mid_episode_is_exact(tiny, tmp_path, monkeypatch):
    reference = _run(tiny)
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
        _run(tiny, out, checkpoint_every=150)  # checkpoints at 150 and 300: mid-episode
    monkeypatch.setattr(train_mod.ckpt, "save_checkpoint", real_save)
    saved = load_checkpoint(out / "checkpoint.npz")
    assert saved.meta["t"] == 300 and len(saved.arrays["ep_actions"]) == 100
    resumed = _run(tiny, out, checkpoint_every=150, resume=True)
    assert _reproducible(resumed) == _reproducible(reference)
    # resuming a finished run returns its result without training again
    assert _reproducible(_run(tiny, out, checkpoint_every=150, resume=True)) == _reproducible(
        reference
    )


def test_ddqn_on_cartpole_runs_with_discrete_actions(tiny):
    m = train(
        "ddqn", tiny("ddqn"), "CartPole-v1", steps=300, seed=0, eval_every=300, eval_episodes=2
    )
    assert m["steps"] == 300 and m["episodes"] >= 1 and m["eval_return"][0] >= 1.0


def test_td3_runs_and_updates_per_step_are_fused(tiny):
    m = train(
        "td3",
        tiny("td3", updates_per_step=3),
        "Pendulum-v1",
        steps=200,
        seed=0,
        eval_every=200,
        eval_episodes=1,
    )
    assert m["updates"] == 3 * (200 - 100 + 1)


@pytest.mark.parametrize(("agent", "env_id"), [("sac", "CartPole-v1"), ("ddqn", "Pendulum-v1")])
def test_agent_action_space_mismatch(agent, env_id, tiny):
    with pytest.raises(InputError, match="agent:.*needs"):
        train(agent, tiny(agent), env_id, steps=10)


def test_bad_counts_and_presets(tiny):
    with pytest.raises(InputError, match="steps"):
        train("sac", tiny("sac"), "Pendulum-v1", steps=0)
    with pytest.raises(InputError, match="--preset.*deep-paper"):
        train("sac", None, "Pendulum-v1", steps=10, preset="nope")
    with pytest.raises(InputError, match="out"):
        train("sac", tiny("sac"), "Pendulum-v1", steps=10, checkpoint_every=5)


def test_resume_errors(tiny, tmp_path):
    with pytest.raises(InputError, match="--resume: .* no training run"):
        _run(tiny, tmp_path / "nothing", resume=True)
    out = tmp_path / "run"
    _run(tiny, out, steps=120, eval_every=120)
    with pytest.raises(InputError, match="--out: .* already holds a training run"):
        _run(tiny, out, steps=120, eval_every=120)
    with pytest.raises(InputError, match=r"different config \(seed, steps differ\)"):
        _run(tiny, out, steps=130, eval_every=120, seed=9, resume=True)
    with pytest.raises(InputError, match="agent_config.batch_size"):
        train(
            "sac",
            tiny("sac", batch_size=16),
            "Pendulum-v1",
            steps=120,
            seed=3,
            eval_every=120,
            eval_episodes=2,
            out=out,
            resume=True,
        )
    (out / "checkpoint.npz").unlink()
    (out / "summary.json").unlink()
    # no checkpoint (as after a kill before the first one): the same command starts again
    again = _run(tiny, out, steps=120, eval_every=120, resume=True)
    assert again["steps"] == 120 and (out / "checkpoint.npz").is_file()
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "file.txt").write_text("x")
    with pytest.raises(InputError, match="not empty"):
        _run(tiny, tmp_path / "other")


class _NaNAfter(gymnasium.Env):
    """Pendulum-like env whose observation becomes NaN at its 7th step."""

    observation_space = spaces.Box(-10.0, 10.0, (3,), np.float32)
    action_space = spaces.Box(-2.0, 2.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(3, np.float32), {}

    def step(self, action):
        self.t += 1
        obs = np.full(3, np.nan if self.t == 7 else 0.0, np.float32)
        return obs, 0.0, False, self.t >= 50, {}


_UNSEEDED = np.random.default_rng()  # deliberately not seeded by reset


class _Unseeded(_NaNAfter):
    """An env whose dynamics ignore the reset seed (global numpy randomness)."""

    def step(self, action):
        self.t += 1
        return _UNSEEDED.random(3).astype(np.float32), 0.0, False, self.t >= 50, {}


def test_non_finite_observation_names_the_step(tiny):
    gymnasium.register("FrugalTestNaN-v0", entry_point=_NaNAfter)
    with pytest.raises(InputError, match="non-finite observation at training step 6"):
        train("sac", tiny("sac"), "FrugalTestNaN-v0", steps=20, eval_every=20)


def test_resume_refuses_a_non_deterministic_env(tiny, tmp_path):
    gymnasium.register("FrugalTestUnseeded-v0", entry_point=_Unseeded)
    out = tmp_path / "run"
    kw = {"steps": 30, "eval_every": 30, "eval_episodes": 1, "out": out}
    train("sac", tiny("sac", warmup_steps=100), "FrugalTestUnseeded-v0", checkpoint_every=20, **kw)
    (out / "summary.json").unlink()  # pretend it was killed after the last checkpoint
    ckpt = load_checkpoint(out / "checkpoint.npz")
    assert ckpt.meta["t"] == 30
    with pytest.raises(InputError, match="not deterministic"):
        train(
            "sac",
            tiny("sac", warmup_steps=100),
            "FrugalTestUnseeded-v0",
            checkpoint_every=20,
            resume=True,
            **kw,
        )


def test_stop_at_return_stops_at_the_first_evaluation_reaching_it(tiny, tmp_path):
    full = _run(tiny)
    assert full["stopped_early"] is False and full["steps"] == STEPS
    # a bar every evaluation clears stops at the first one; the numbers up to it are unchanged
    low = min(full["eval_return"]) - 1.0
    out = tmp_path / "run"
    m = _run(tiny, out, stop_at_return=low)
    assert m["stopped_early"] is True and m["steps"] == 250 and m["eval_step"] == [250]
    assert m["eval_return"] == full["eval_return"][:1]
    assert json.loads((out / "config.json").read_text())["run"]["stop_at_return"] == low
    # a bar no evaluation clears runs every step
    high = max(full["eval_return"]) + 1.0
    assert _reproducible(_run(tiny, stop_at_return=high)) == _reproducible(full)
    with pytest.raises(InputError, match="stop_at_return"):
        _run(tiny, stop_at_return=float("nan"))


# -- env objects -------------------------------------------------------------------------


def _object_kw(out=None, **kw):
    return {"steps": 150, "seed": 3, "eval_every": 150, "eval_episodes": 1, "out": out, **kw}


def test_an_env_object_trains_as_its_id_does_and_is_not_closed(tiny, tmp_path):
    by_id = train("sac", tiny("sac"), "Pendulum-v1", **_object_kw(tmp_path / "id"))
    plain = train("sac", tiny("sac"), gymnasium.make("Pendulum-v1"), **_object_kw(tmp_path / "obj"))
    assert _reproducible(plain) == _reproducible(by_id)
    # the run records the env's registered id: the same config (and hash) as the id's run
    run_id = json.loads((tmp_path / "id" / "config.json").read_text())["run"]
    run_object = json.loads((tmp_path / "obj" / "config.json").read_text())["run"]
    assert run_object == run_id and run_object["env"] == "Pendulum-v1"
    env = _CloseCounter(gymnasium.make("Pendulum-v1"))
    wrapped = train("sac", tiny("sac"), env, **_object_kw(tmp_path / "wrapped"))
    assert _reproducible(wrapped) == _reproducible(by_id)
    assert env.closed == 0  # the caller's env: train closes only the copy it evaluated on
    # a wrapper or a changed make argument is part of the recorded env
    run_wrapped = json.loads((tmp_path / "wrapped" / "config.json").read_text())["run"]
    assert run_wrapped["env"] == "Pendulum-v1+_CloseCounter"
    assert train_mod.env_name(gymnasium.make("Pendulum-v1", g=5.0)) == "Pendulum-v1(g=5.0)"


def test_an_env_object_without_a_spec_is_named_by_its_class_and_resumes(
    tiny, tmp_path, monkeypatch
):
    config = tiny("sac", warmup_steps=20)
    reference = train("sac", config, _Plain(), **_object_kw())
    out = tmp_path / "run"
    kw = _object_kw(out, checkpoint_every=100)
    real_save = train_mod.ckpt.save_checkpoint

    def crash(*args, **kwargs):
        real_save(*args, **kwargs)
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(train_mod.ckpt, "save_checkpoint", crash)
    with pytest.raises(RuntimeError, match="simulated crash"):
        train("sac", config, _Plain(), **kw)  # killed at its step-100 checkpoint
    monkeypatch.setattr(train_mod.ckpt, "save_checkpoint", real_save)
    assert json.loads((out / "config.json").read_text())["run"]["env"] == "_Plain"
    saved = load_checkpoint(out / "checkpoint.npz")
    assert saved.meta["t"] == 100 and len(saved.arrays["ep_actions"]) == 40  # mid-episode
    # a new object of the same deterministic env: the episode is replayed, the run exact
    resumed = train("sac", config, _Plain(), resume=True, **kw)
    assert _reproducible(resumed) == _reproducible(reference)


def test_an_env_object_that_ignores_its_seed_is_refused_on_resume(tiny, tmp_path):
    out = tmp_path / "run"
    kw = {"steps": 30, "eval_every": 30, "eval_episodes": 1, "out": out, "checkpoint_every": 20}
    config = tiny("sac", warmup_steps=100)
    train("sac", config, _Unseeded(), **kw)
    (out / "summary.json").unlink()
    with pytest.raises(InputError, match="not deterministic"):
        train("sac", config, _Unseeded(), resume=True, **kw)


def test_env_object_errors_name_the_argument(tiny):
    with pytest.raises(InputError, match="env: must be an environment id or a gymnasium.Env"):
        train("sac", tiny("sac"), 42, steps=10)
    with pytest.raises(InputError, match="eval_env: an environment id makes its own"):
        train("sac", tiny("sac"), "Pendulum-v1", steps=10, eval_env=gymnasium.make("Pendulum-v1"))
    with pytest.raises(InputError, match="eval_env: must be a gymnasium.Env"):
        train("sac", tiny("sac"), gymnasium.make("Pendulum-v1"), steps=10, eval_env="x")
    with pytest.raises(InputError, match="env_id: a seed group"):
        train_mod.train_seeds("sac", tiny("sac"), gymnasium.make("Pendulum-v1"), steps=10)


def test_an_env_object_that_cannot_be_copied_needs_an_eval_env(tiny):
    env = _Uncopyable()
    with pytest.raises(InputError, match="eval_env: _Uncopyable cannot be copied"):
        train("sac", tiny("sac"), env, steps=10, eval_every=10, eval_episodes=1)
    m = train("sac", tiny("sac"), env, steps=10, eval_every=10, eval_episodes=1, eval_env=_Plain())
    assert m["steps"] == 10 and len(m["eval_return"]) == 1


class _CloseCounter(gymnasium.Wrapper):
    def __init__(self, env):
        super().__init__(env)
        self.closed = 0

    def close(self):
        self.closed += 1
        super().close()


class _Plain(gymnasium.Env):
    """A seeded, deterministic env with no registered spec and bounds other than [-1, 1]."""

    observation_space = spaces.Box(-10.0, 10.0, (3,), np.float32)
    action_space = spaces.Box(-2.0, 2.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        self.x = self.np_random.normal(size=3).astype(np.float32)
        return self.x.copy(), {}

    def step(self, action):
        self.t += 1
        a = float(np.asarray(action).reshape(()))
        assert -2.0 <= a <= 2.0  # rescaled from the agent's [-1, 1]
        self.x = np.clip(0.9 * self.x + 0.1 * a, -10, 10).astype(np.float32)
        return self.x.copy(), -float(np.sum(self.x**2)), False, self.t >= 60, {}


class _Uncopyable(_Plain):
    def __deepcopy__(self, memo):
        raise TypeError("holds a simulator handle")
