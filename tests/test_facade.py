"""The agent facade: frugalrl.SAC / TD3 / DDQN / DEEP / BBE / SAC2Q (train, predict, save,
resume)."""

import json

import gymnasium
import numpy as np
import pytest

import frugalrl
from frugalrl.core.errors import InputError
from frugalrl.loop import TIMING_KEYS, train

# Tiny networks, a short warm-up and small batches: every agent trains in seconds. The
# same SAC config everywhere lets the tests share its compiled programs.
SAC_TINY = {
    "actor_hidden": (16, 16),
    "critic_hidden": (16, 16),
    "warmup_steps": 50,
    "batch_size": 32,
}
TD3_TINY = {**SAC_TINY}
DDQN_TINY = {"hidden": (16, 16), "warmup_steps": 50, "batch_size": 32}
DEEP_TINY = {
    "hidden": (16, 16),
    "batch_size": 32,
    "update_candidates": 8,
    "behaviour_candidates": 8,
}
FAST = {"progress": False, "eval_episodes": 1}
OBS = np.random.default_rng(0).normal(size=(5, 3)).astype(np.float32)  # Pendulum states


def _reproducible(metrics):
    return {k: v for k, v in metrics.items() if k not in TIMING_KEYS}


@pytest.fixture(scope="module")
def sac():
    return frugalrl.SAC("Pendulum-v1", **SAC_TINY).learn(120, **FAST)


def test_top_level_names_load_lazily():
    assert frugalrl.SAC.__module__ == "frugalrl.facade"
    assert frugalrl.OfflineAgent is frugalrl.offline.OfflineAgent
    assert {"SAC", "TD3", "DDQN", "DEEP", "BBE", "OfflineAgent"} <= set(frugalrl.__all__)
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        frugalrl.Nope  # noqa: B018


def test_sac_predicts_numpy_in_the_envs_own_bounds(sac):
    assert sac.steps_done == 120 and sac.metrics["steps"] == 120
    one = sac.predict(OBS[0])
    assert one.shape == (1,) and one.dtype == np.float32
    batch = sac.predict(OBS)
    assert batch.shape == (5, 1) and batch.dtype == np.float32
    assert np.all(np.abs(batch) <= 2.0)  # Pendulum's torque bounds, not [-1, 1]
    np.testing.assert_allclose(batch[0], one, rtol=1e-5, atol=1e-6)  # a batch rounds alike
    assert np.array_equal(sac.predict(OBS), batch)  # deterministic: the same every call
    noisy = [sac.predict(OBS, deterministic=False) for _ in range(2)]
    assert not np.array_equal(noisy[0], noisy[1])  # fresh keys each call
    with pytest.raises(InputError, match=r"obs: expected shape \(3,\)"):
        sac.predict(np.zeros(4))


def test_save_load_predicts_identically_from_a_small_file(sac, tmp_path):
    path = sac.save(tmp_path / "policy.npz")
    loaded = frugalrl.SAC.load(path)
    assert np.array_equal(loaded.predict(OBS), sac.predict(OBS))
    assert np.array_equal(loaded.predict(OBS[1]), sac.predict(OBS[1]))
    folder = sac.save_checkpoint(tmp_path / "run")
    checkpoint = (folder / "checkpoint.npz").stat().st_size
    assert path.stat().st_size * 5 < checkpoint  # no critics, optimisers or replay
    with pytest.raises(InputError, match="loaded from a policy file"):
        loaded.learn(10)
    with pytest.raises(InputError, match="holds a SAC policy; use SAC.load"):
        frugalrl.TD3.load(path)
    (tmp_path / "junk.npz").write_bytes(b"not a policy")
    with pytest.raises(InputError, match="path: .* not a readable frugalrl policy file"):
        frugalrl.SAC.load(tmp_path / "junk.npz")


def test_learning_again_continues_the_run_exactly():
    # learn(70) then learn(50) ends where learn(120) ends: same state, same final evaluation
    twice = frugalrl.SAC("Pendulum-v1", **SAC_TINY).learn(70, **FAST).learn(50, **FAST)
    once = frugalrl.SAC("Pendulum-v1", **SAC_TINY).learn(120, **FAST)
    assert twice.steps_done == 120
    assert np.array_equal(twice.predict(OBS), once.predict(OBS))
    assert twice.metrics["eval_step"] == [70, 120] and once.metrics["eval_step"] == [120]
    assert twice.metrics["final_eval_return"] == once.metrics["final_eval_return"]
    assert twice.metrics["updates"] == once.metrics["updates"]
    with pytest.raises(InputError, match="seed: this agent's run has seed 0"):
        twice.learn(10, seed=1)
    with pytest.raises(InputError, match="resume: only the first learn call"):
        twice.learn(10, resume=True)


def test_checkpoint_resume_continues_as_the_original(sac, tmp_path):
    folder = sac.save_checkpoint(tmp_path / "run")
    resumed = frugalrl.SAC.resume(folder)
    assert resumed.steps_done == sac.steps_done
    assert np.array_equal(resumed.predict(OBS), sac.predict(OBS))
    # two resumed copies continue the same way, each in its own folder
    copy = frugalrl.SAC.resume(sac.save_checkpoint(tmp_path / "copy"))
    resumed.learn(30, **FAST)
    copy.learn(30, **FAST)
    assert np.array_equal(resumed.predict(OBS), copy.predict(OBS))
    assert not np.array_equal(resumed.predict(OBS), sac.predict(OBS))  # it trained on
    run = json.loads((folder / "config.json").read_text())["run"]
    assert run["steps"] == sac.steps_done + 30  # its folder records the longer budget
    with pytest.raises(InputError, match="holds a sac run, not td3"):
        frugalrl.TD3.resume(folder)


def test_learn_out_writes_the_run_folder_train_writes(tmp_path):
    agent = frugalrl.SAC("Pendulum-v1", **SAC_TINY)
    agent.learn(100, out=tmp_path / "facade", seed=2, eval_every=50, **FAST)
    m = train(
        "sac", None, "Pendulum-v1", steps=100, seed=2, out=tmp_path / "train",
        eval_every=50, eval_episodes=1, overrides=SAC_TINY, tensorboard=False,
    )  # fmt: skip
    assert _reproducible(agent.metrics) == _reproducible(m)
    facade_run = json.loads((tmp_path / "facade" / "config.json").read_text())
    train_run = json.loads((tmp_path / "train" / "config.json").read_text())
    assert facade_run == train_run
    # a second call keeps writing there; its config records the longer budget
    agent.learn(20, **FAST)
    run = json.loads((tmp_path / "facade" / "config.json").read_text())["run"]
    assert run["steps"] == 120
    with pytest.raises(InputError, match="out: this agent's run writes into"):
        agent.learn(10, out=tmp_path / "elsewhere")


def test_an_env_object_gives_the_numbers_of_its_id():
    env = gymnasium.make("Pendulum-v1")
    by_object = frugalrl.SAC(env, **SAC_TINY).learn(80, seed=5, **FAST)
    by_id = frugalrl.SAC("Pendulum-v1", **SAC_TINY).learn(80, seed=5, **FAST)
    assert _reproducible(by_object.metrics) == _reproducible(by_id.metrics)
    assert np.array_equal(by_object.predict(OBS), by_id.predict(OBS))
    obs, _ = env.reset(seed=0)  # still the caller's, open, in its own action bounds
    assert env.action_space.contains(by_object.predict(obs))


class _Plain(gymnasium.Env):
    """A deterministic env of Pendulum's sizes with no registered id."""

    observation_space = gymnasium.spaces.Box(-10.0, 10.0, (3,), np.float32)
    action_space = gymnasium.spaces.Box(-2.0, 2.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.x = 0, self.np_random.normal(size=3).astype(np.float32)
        return self.x.copy(), {}

    def step(self, action):
        self.t += 1
        self.x = np.clip(0.9 * self.x + 0.1 * float(action[0]), -10, 10).astype(np.float32)
        return self.x.copy(), -float(np.sum(self.x**2)), False, self.t >= 40, {}


def test_a_run_on_an_env_object_resumes_with_the_env_given_again(tmp_path):
    agent = frugalrl.SAC(_Plain(), **SAC_TINY).learn(60, out=tmp_path / "run", **FAST)
    with pytest.raises(InputError, match="trained on '_Plain'.*pass the environment as env"):
        frugalrl.SAC.resume(tmp_path / "run")
    resumed = frugalrl.SAC.resume(tmp_path / "run", env=_Plain())
    assert np.array_equal(resumed.predict(OBS), agent.predict(OBS))


def test_td3_trains_predicts_and_reloads(tmp_path):
    agent = frugalrl.TD3("Pendulum-v1", **TD3_TINY).learn(100, **FAST)
    assert agent.predict(OBS[0]).shape == (1,) and agent.predict(OBS).shape == (5, 1)
    loaded = frugalrl.TD3.load(agent.save(tmp_path / "td3.npz"))
    assert np.array_equal(loaded.predict(OBS), agent.predict(OBS))


def test_ddqn_on_cartpole_predicts_integer_actions(tmp_path):
    agent = frugalrl.DDQN("CartPole-v1", **DDQN_TINY).learn(100, **FAST)
    obs = np.random.default_rng(1).normal(size=(6, 4)).astype(np.float32) * 0.05
    one, batch = agent.predict(obs[0]), agent.predict(obs)
    assert one.shape == () and one.dtype == np.int64 and int(one) in (0, 1)
    assert batch.shape == (6,) and batch.dtype == np.int64
    loaded = frugalrl.DDQN.load(agent.save(tmp_path / "ddqn.npz"))
    assert np.array_equal(loaded.predict(obs), batch)
    assert agent.predict(obs, deterministic=False).shape == (6,)


def test_deep_trains_and_predicts_its_task_policy(tmp_path):
    agent = frugalrl.DEEP(
        "Pendulum-v1", task="sac", explore_preset="fast", explore=DEEP_TINY, **SAC_TINY
    ).learn(100, **FAST)
    assert agent.predict(OBS).shape == (5, 1) and agent.predict(OBS[0]).dtype == np.float32
    loaded = frugalrl.DEEP.load(agent.save(tmp_path / "deep.npz"))
    assert np.array_equal(loaded.predict(OBS), agent.predict(OBS))
    resumed = frugalrl.DEEP.resume(agent.save_checkpoint(tmp_path / "run"))
    assert np.array_equal(resumed.predict(OBS), agent.predict(OBS))


def test_bbe_trains_and_reloads(tmp_path):
    agent = frugalrl.BBE("Pendulum-v1", task="sac", bonus_scale=0.5, **SAC_TINY)
    agent.learn(100, **FAST)
    assert agent.predict(OBS).shape == (5, 1)
    loaded = frugalrl.BBE.load(agent.save(tmp_path / "bbe.npz"))
    assert np.array_equal(loaded.predict(OBS), agent.predict(OBS))
    resumed = frugalrl.BBE.resume(agent.save_checkpoint(tmp_path / "run"))
    assert np.array_equal(resumed.predict(OBS), agent.predict(OBS))


def test_sac2q_trains_predicts_its_sac_policy_and_reloads(tmp_path):
    agent = frugalrl.SAC2Q("Pendulum-v1", bonus_scale=0.5, **SAC_TINY).learn(100, **FAST)
    assert agent.predict(OBS).shape == (5, 1)
    loaded = frugalrl.SAC2Q.load(agent.save(tmp_path / "sac2q.npz"))
    assert np.array_equal(loaded.predict(OBS), agent.predict(OBS))
    resumed = frugalrl.SAC2Q.resume(agent.save_checkpoint(tmp_path / "run"))
    assert np.array_equal(resumed.predict(OBS), agent.predict(OBS))
    with pytest.raises(InputError, match="not sac2q"):
        frugalrl.SAC2Q.resume(frugalrl.SAC("Pendulum-v1", **SAC_TINY).learn(60, **FAST)
                              .save_checkpoint(tmp_path / "sac-run"))  # fmt: skip


def test_bad_arguments_are_clear_input_errors():
    with pytest.raises(InputError, match="actor_hiden: SAC has no hyperparameter .*actor_hidden"):
        frugalrl.SAC("Pendulum-v1", actor_hiden=(8,))
    with pytest.raises(InputError, match=r"^actor_hidden: must be tuple"):
        frugalrl.SAC("Pendulum-v1", actor_hidden=8)
    with pytest.raises(InputError, match="^preset: sac has no preset 'nope'"):
        frugalrl.SAC("Pendulum-v1", preset="nope")
    with pytest.raises(InputError, match="agent: sac needs continuous"):
        frugalrl.SAC("CartPole-v1")
    with pytest.raises(InputError, match="env: unknown environment id 'Pendulm-v1'"):
        frugalrl.SAC("Pendulm-v1")
    with pytest.raises(InputError, match="task: DEEP wraps sac or ddqn, got 'td3'"):
        frugalrl.DEEP("Pendulum-v1", task="td3")
    with pytest.raises(InputError, match="rhoo: DEEP has no hyperparameter"):
        frugalrl.DEEP("Pendulum-v1", explore={"rhoo": 1})
    with pytest.raises(InputError, match="hiden: DDQN has no hyperparameter .*hidden"):
        frugalrl.BBE("CartPole-v1", task="ddqn", hiden=(8,))
    agent = frugalrl.SAC("Pendulum-v1", **SAC_TINY)
    with pytest.raises(InputError, match="has not been trained"):
        agent.predict(OBS)
    with pytest.raises(InputError, match="total_steps: must be an integer >= 1"):
        agent.learn(0)
    with pytest.raises(InputError, match="resume: give the run folder"):
        agent.learn(10, resume=True)
    overrides = {"actor_hidden": [16, 16]}
    frugalrl.SAC("Pendulum-v1", **overrides)
    assert overrides == {"actor_hidden": [16, 16]}  # what the caller passed is untouched
