"""Hallway (thesis §3.5.1): check_env, start, velocity control, rewards, bad input."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import frugalrl  # noqa: F401  (registers the ids)
from frugalrl.core.errors import InputError
from frugalrl.envs.hallway import TASKS, HallwayEnv, observation_bounds, tolerance


@pytest.mark.parametrize("task", TASKS)
def test_check_env(task):
    check_env(HallwayEnv(task=task), skip_render_check=True)


def test_start_and_velocity_control():
    env = HallwayEnv(length=4.0, gain=2.0)
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs, [-1.9, 0.0], atol=1e-7)
    obs, r, term, trunc, _ = env.step(np.array([1.0, -0.5]))
    # qvel = action / gain for one 0.02 s step
    np.testing.assert_allclose(obs, [-1.9 + 0.01, -0.005], atol=1e-6)
    assert not term and not trunc
    obs, *_ = env.step(np.array([5.0, 0.0]))  # clipped to 1
    np.testing.assert_allclose(obs[0], -1.88, atol=1e-6)


def test_walls_are_hard():
    env = HallwayEnv(length=1.0)
    env.reset(seed=0)
    for _ in range(100):
        obs, *_ = env.step(np.array([-1.0, 1.0]))
    np.testing.assert_allclose(obs, [-0.5, 0.1], atol=1e-7)
    assert env.observation_space.contains(obs)


def test_tolerance_values():
    np.testing.assert_allclose(tolerance([0.0, 0.05, 0.1, 0.15], 0.05), [1, 1, 0.1, 1e-4])


def test_distractor_task_rewards_at_hand_placed_positions():
    env = HallwayEnv(task="far-goal-with-distractor", length=4.0)
    assert env.reward_at([1.8, 0.0]) == pytest.approx(1.0)  # far goal, L/2 - 0.2
    assert env.reward_at([1.84, 0.03]) == pytest.approx(1.0)  # within radius 0.05
    assert env.reward_at([1.9, 0.0]) == pytest.approx(0.1)  # 2 radii away
    assert env.reward_at([-1.0, 0.0]) == pytest.approx(0.1)  # distractor at -L/4
    assert env.reward_at([-0.8, 0.0]) == pytest.approx(0.01)  # 0.1 * tol(2r)
    assert env.reward_at([-1.9, 0.0]) == pytest.approx(0.0, abs=1e-12)  # start
    assert env.reward_at([0.5, 0.0]) == pytest.approx(0.0, abs=1e-12)


def test_small_near_goal_rewards():
    env = HallwayEnv(task="small-near-goal", length=4.0)
    assert env.reward_at([-1.5, 0.0]) == pytest.approx(1.0)  # -3L/8, radius 0.01
    assert env.reward_at([-1.5, 0.02]) == pytest.approx(0.1)
    assert env.reward_at([-1.45, 0.0]) < 1e-10
    assert env.reward_at([1.8, 0.0]) == pytest.approx(0.1)  # far 0.1 goal
    assert env.reward_at([-1.9, 0.0]) == pytest.approx(0.0, abs=1e-12)


def test_goal_radius_override():
    env = HallwayEnv(task="far-goal-with-distractor", length=4.0, goal_radius=0.2)
    assert env.reward_at([1.6, 0.0]) == pytest.approx(1.0)  # within 0.2 of 1.8
    assert env.reward_at([-1.0, 0.0]) == pytest.approx(0.1)  # distractor unchanged
    with pytest.raises(InputError, match="^goal_radius"):
        HallwayEnv(goal_radius=-1.0)


def test_bounds_and_registered_ids():
    low, high = observation_bounds(4.0)
    np.testing.assert_allclose(low, [-2.0, -0.1])
    np.testing.assert_allclose(high, [2.0, 0.1])
    for env_id, task in [
        ("frugalrl/Hallway-v0", "far-goal-with-distractor"),
        ("frugalrl/HallwayDistractor-v0", "far-goal-with-distractor"),
        ("frugalrl/HallwaySmallNearGoal-v0", "small-near-goal"),
    ]:
        env = gymnasium.make(env_id)
        assert env.unwrapped.task == task
        assert env.spec.max_episode_steps == 1000
        np.testing.assert_allclose(env.observation_space.low, low)
    made = gymnasium.make("frugalrl/Hallway-v0", task="small-near-goal")
    assert made.unwrapped.task == "small-near-goal"


def test_bad_input():
    with pytest.raises(InputError, match="^task: unknown hallway task"):
        HallwayEnv(task="nope")
    with pytest.raises(InputError, match="^length"):
        HallwayEnv(length=0.5)
    with pytest.raises(InputError, match="^gain"):
        HallwayEnv(gain=0.0)
    env = HallwayEnv()
    env.reset(seed=0)
    with pytest.raises(InputError, match="^action"):
        env.step(np.zeros(3))
    with pytest.raises(InputError, match="^action"):
        env.step(np.array([np.nan, 0.0]))
