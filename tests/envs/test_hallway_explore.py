"""The rescaled hallway: unit observations, the time limit, reward-free rewards."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.envs.hallway import HallwayEnv, observation_bounds
from frugalrl.envs.hallway_explore import unit_hallway


def test_observations_rescaled_and_time_limited():
    env = unit_hallway(4, length=1.2, frame_skip=2)
    assert isinstance(env.unwrapped, HallwayEnv)
    obs, _ = env.reset(seed=0)
    low, high = observation_bounds(1.2)
    x = float(env.unwrapped.data.qpos[0])
    np.testing.assert_allclose(obs[0], 2 * (x - low[0]) / (high[0] - low[0]) - 1, atol=1e-6)
    steps, done = 0, False
    while not done:
        obs, _, term, trunc, _ = env.step(np.ones(2, np.float32))
        assert np.all(np.abs(obs) <= 1.0 + 1e-6)
        steps, done = steps + 1, term or trunc
    assert steps == 4


def test_reward_free_gives_zero():
    env = unit_hallway(50, task="small-near-goal", length=1.2, reward_free=True)
    env.reset(seed=0)
    rewards = [env.step(np.array([-1.0, 0.0], np.float32))[1] for _ in range(50)]
    assert all(r == 0.0 for r in rewards)


def test_bad_episode_steps():
    with pytest.raises(InputError, match="^episode_steps"):
        unit_hallway(0)
