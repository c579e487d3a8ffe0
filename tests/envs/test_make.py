"""make_env: flat float32 observations, actions rescaled to [-1, 1], dmc ids, bad ids."""

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces

from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec
from frugalrl.envs import FRUGALRL_ENVS, EnvEntry, env_spec, make_env, register_envs


def test_pendulum_actions_are_rescaled_to_the_env_bounds():
    env = make_env("Pendulum-v1")
    raw = gymnasium.make("Pendulum-v1")  # torque bounds [-2, 2]
    assert env.action_space.low.tolist() == [-1.0] and env.action_space.high.tolist() == [1.0]
    obs, _ = env.reset(seed=3)
    raw_obs, _ = raw.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == (3,)
    np.testing.assert_array_equal(obs, raw_obs.astype(np.float32))
    for a in (1.0, -1.0, 0.5):  # a in [-1, 1] -> 2a in [-2, 2]
        obs, r, *_ = env.step(np.array([a], np.float32))
        raw_obs, raw_r, *_ = raw.step(np.array([2 * a], np.float32))
        np.testing.assert_allclose(obs, raw_obs, rtol=1e-6)
        assert r == pytest.approx(raw_r)
    assert env_spec(env) == EnvSpec(obs_dim=3, action_dim=1)


def test_discrete_envs_keep_discrete_actions_and_one_hot_discrete_observations():
    cart = make_env("CartPole-v1", seed=0)
    assert isinstance(cart.action_space, spaces.Discrete)
    assert env_spec(cart) == EnvSpec(obs_dim=4, num_actions=2)
    lake = make_env("FrozenLake-v1")
    obs, _ = lake.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (16,) and obs.sum() == 1.0 and obs[0] == 1.0
    assert env_spec(lake) == EnvSpec(obs_dim=16, num_actions=4)


def test_mujoco_v5():
    env = make_env("HalfCheetah-v5", seed=0)
    assert env_spec(env) == EnvSpec(obs_dim=17, action_dim=6)
    obs, *_ = env.step(np.ones(6, np.float32))
    assert obs.dtype == np.float32


def test_dm_control_task_through_shimmy_is_flat_and_seeded():
    def rollout(seed):
        env = make_env("dmc:cartpole-swingup")
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(3):
            obs, reward, terminated, truncated, _ = env.step(np.array([0.5], np.float32))
            out.append(obs)
        return env, np.stack(out)

    env, a = rollout(7)
    _, b = rollout(7)
    _, c = rollout(8)
    # position (3: cart x, cos, sin) + velocity (2), one float32 vector
    assert a.shape == (4, 5) and a.dtype == np.float32
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert env_spec(env) == EnvSpec(obs_dim=5, action_dim=1)
    assert env.action_space.low.tolist() == [-1.0]


@pytest.mark.parametrize(
    ("env_id", "hint"),
    [
        ("Pendulm-v1", "Pendulum-v1"),
        ("CartPole-v9", "CartPole-v1"),
        ("dmc:cartpole-swingp", "dmc:cartpole-swingup"),
        ("dmc:chetah-run", "dmc:cheetah-run"),
        ("dm_control/cheetah-run-v0", "dmc:cheetah-run"),
    ],
)
def test_unknown_ids_list_close_matches(env_id, hint):
    with pytest.raises(InputError, match="env:") as err:
        make_env(env_id)
    assert hint in str(err.value)


def test_empty_id_is_rejected():
    with pytest.raises(InputError, match="env:"):
        make_env("")


class _MultiDiscreteEnv(gymnasium.Env):
    observation_space = spaces.Box(-1.0, 1.0, (2,), np.float64)
    action_space = spaces.MultiDiscrete([2, 3])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2), {}

    def step(self, action):
        return np.zeros(2), 0.0, False, False, {}


def test_unsupported_action_space_is_an_input_error():
    gymnasium.register("FrugalTestMultiDiscrete-v0", entry_point=_MultiDiscreteEnv)
    env = make_env("FrugalTestMultiDiscrete-v0")
    with pytest.raises(InputError, match="unsupported action space"):
        env_spec(env)


def test_frugalrl_namespace_registration(monkeypatch):
    entry = EnvEntry(
        "gymnasium.envs.classic_control.pendulum:PendulumEnv", 50, "test pendulum", {"g": 9.0}
    )
    monkeypatch.setitem(FRUGALRL_ENVS, "frugalrl/TestPendulum-v0", entry)
    assert "frugalrl/TestPendulum-v0" in register_envs()
    register_envs()  # idempotent
    env = make_env("frugalrl/TestPendulum-v0", seed=0)
    assert env.unwrapped.g == 9.0
    assert env.spec.max_episode_steps == 50
    gymnasium.registry.pop("frugalrl/TestPendulum-v0")


def test_dm_control_import_does_not_leak_its_gl_setting_to_later_processes():
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    code = (
        "import os\n"
        "from frugalrl.envs import dmc_ids, make_env\n"
        "make_env('dmc:cartpole-swingup').close()\n"
        "make_env('dmc:ball_in_cup-catch_explore').close()\n"
        "dmc_ids()\n"
        "print(os.environ.get('MUJOCO_GL'))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, timeout=300)  # fmt: skip
    assert out.stdout.strip().splitlines()[-1] == "None"
