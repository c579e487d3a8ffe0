"""The App. 3.A grid-world: dynamics, rewards, time limit, warm-start policy, check_env."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from frugalrl.core.errors import InputError
from frugalrl.envs.gridworld import GridWorldEnv, decode, encode, skilled_action, state_index


def test_dynamics_walls_goal_and_time_limit():
    env = GridWorldEnv(size=4, max_episode_steps=10)
    obs, info = env.reset(seed=0)
    assert decode(obs) == (0, 0) == info["position"]
    obs, r, term, trunc, _ = env.step(2)  # down into the wall
    assert decode(obs) == (0, 0) and r == 0.0
    for a in (0, 0, 0, 1, 1):
        obs, r, term, trunc, _ = env.step(a)
    assert decode(obs) == (2, 3) and r == 0.0
    obs, r, term, trunc, _ = env.step(1)
    assert decode(obs) == (3, 3) and r == 1.0 and not term
    obs, r, term, trunc, _ = env.step(0)  # stays in the goal
    assert r == 1.0
    for _ in range(2):
        obs, r, term, trunc, _ = env.step(3)
    assert trunc and not term
    assert int(state_index(encode((2, 3), 4))) == 2 * 4 + 3
    with pytest.raises(InputError, match="action"):
        env.step(7)


def test_skilled_policy_reaches_goal_and_check_env():
    env = GridWorldEnv()
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(100):
        obs, r, *_ = env.step(skilled_action(obs, rng, epsilon=0.0))
        total += r
    assert total == 100 - 2 * 39 + 1
    check_env(GridWorldEnv(size=5), skip_render_check=True)
