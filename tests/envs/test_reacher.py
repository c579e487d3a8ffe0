"""Reacher family (App. 5.A): check_env, rewards at hand-set states, resets, gravity."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import frugalrl  # noqa: F401  (registers the frugalrl/ ids)
from frugalrl.core.errors import InputError
from frugalrl.envs.reacher import (
    BOX,
    SPINNER,
    SPINNER_TIP,
    TURN_RADIUS,
    ReacherPushEnv,
    ReacherTurnEnv,
    ReacherVerticalEnv,
    arm_tip,
    reacher_mjcf,
)

ENVS = [ReacherVerticalEnv, ReacherTurnEnv, ReacherPushEnv]


@pytest.mark.parametrize("cls", ENVS)
def test_check_env(cls):
    env = cls()
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (cls.obs_dim,)


@pytest.mark.parametrize("name", ["ReacherVertical", "ReacherTurn", "ReacherPush"])
def test_registered_with_time_limit(name):
    env = gymnasium.make(f"frugalrl/{name}-v0")
    env.reset(seed=0)
    steps, trunc = 0, False
    while not trunc:
        *_, term, trunc, _ = env.step(np.zeros(2, np.float32))
        assert not term
        steps += 1
    assert steps == 100


def test_vertical_reward_at_hand_set_state():
    env = ReacherVerticalEnv()
    env.reset(seed=0)
    env.set_target((0.1, 0.3))
    env.set_state([0.3, -0.7], [0.0, 0.0])
    tip = arm_tip(0.3, -0.7)
    np.testing.assert_allclose(env.tip(), tip, atol=1e-9)
    a = np.array([0.5, -0.2])
    expected = -np.hypot(tip[0] - 0.1, tip[1] - 0.3) - 0.29
    assert env.reward(a) == pytest.approx(expected, rel=1e-9)
    obs = env._obs()
    np.testing.assert_allclose(obs[:4], [np.cos(0.3), np.cos(-0.7), np.sin(0.3), np.sin(-0.7)])
    np.testing.assert_allclose(obs[8:], tip - [0.1, 0.3], atol=1e-6)
    # the step's reward is the formula at the state after the step, action clipped
    _, r, _, _, info = env.step(np.array([2.0, 0.0]))
    want = -np.linalg.norm(info["tip"] - info["target"]) - 1.0
    assert r == pytest.approx(want, rel=1e-9)


def test_turn_reward_at_hand_set_state():
    env = ReacherTurnEnv()
    env.reset(seed=0)
    env.set_target(SPINNER + np.array([TURN_RADIUS, 0.0]))
    env.set_state([0.0, 0.0, 0.0], np.zeros(3))  # spinner tip straight up
    np.testing.assert_allclose(env.spinner_tip(), SPINNER + np.array([0.0, SPINNER_TIP]), atol=1e-9)
    dist = np.hypot(TURN_RADIUS, SPINNER_TIP)
    assert env.reward(np.array([1.0, 1.0])) == pytest.approx(-10 * dist - 1.0, rel=1e-9)
    env.set_state([0.0, 0.0, -np.pi / 2], np.zeros(3))  # hinge about -y: up -> +x at -pi/2
    np.testing.assert_allclose(env.spinner_tip(), SPINNER + np.array([SPINNER_TIP, 0.0]), atol=1e-9)
    assert env.reward(np.zeros(2)) == pytest.approx(-10 * (TURN_RADIUS - SPINNER_TIP))


def test_push_reward_at_hand_set_state():
    env = ReacherPushEnv()
    env.reset(seed=0)
    env.set_target((0.15, BOX))
    env.set_state([1.0, 0.5, -0.1, 0.2, 0.0], np.zeros(5))
    tip = arm_tip(1.0, 0.5)
    box = np.array([-0.1, 0.2])
    a = np.array([0.1, 0.3])
    expected = -10 * np.linalg.norm(box - [0.15, BOX]) - 0.5 * np.linalg.norm(tip - box) - 0.1
    assert env.reward(a) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("cls", ENVS)
def test_reset_randomised_within_ranges_and_seeded(cls):
    env = cls()
    first, _ = env.reset(seed=3)
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(first, again)
    targets, arms = [], []
    for s in range(30):
        _, info = env.reset(seed=s)
        targets.append(info["target"])
        arms.append(info["qpos"][:2])
        assert env.data.ncon == 0
        assert np.all(np.abs(info["qvel"][:2]) <= 0.005)
    targets, arms = np.array(targets), np.array(arms)
    assert np.all(np.abs(arms[:, 0]) <= np.pi) and np.all(np.abs(arms[:, 1]) <= 3.0)
    assert np.std(arms, axis=0).min() > 0.3  # angles really vary
    if cls is ReacherVerticalEnv:
        assert np.all(np.abs(targets[:, 0]) <= 0.2)
        assert np.all(np.abs(targets[:, 1] - 0.25) <= 0.2)
        assert targets.std(0).min() > 0.05
    elif cls is ReacherTurnEnv:
        np.testing.assert_allclose(np.linalg.norm(targets - SPINNER, axis=1), TURN_RADIUS)
        assert targets.std(0).min() > 0.05
    else:
        assert np.all(np.abs(targets[:, 0]) <= 0.2) and targets[:, 0].std() > 0.05
        np.testing.assert_allclose(targets[:, 1], BOX)
        box_x = [env.reset(seed=s)[1]["qpos"][2] for s in range(10)]
        assert np.all(np.abs(box_x) <= 0.2)


def test_gravity_pulls_the_arm_down():
    env = ReacherVerticalEnv()
    env.reset(seed=0)
    env.set_state([0.0, 0.0], [0.0, 0.0])  # arm horizontal, at rest
    for _ in range(25):
        _, _, _, _, info = env.step(np.zeros(2))
    assert info["tip"][1] < 0.25 - 0.05  # the tip has fallen
    assert info["qvel"][0] < 0.0
    # without gravity the same arm stays put
    env.model.opt.gravity[:] = 0.0
    env.set_state([0.0, 0.0], [0.0, 0.0])
    for _ in range(25):
        _, _, _, _, info = env.step(np.zeros(2))
    np.testing.assert_allclose(info["tip"], arm_tip(0.0, 0.0), atol=1e-9)


def test_bad_input():
    with pytest.raises(InputError, match="task"):
        reacher_mjcf("spin")
    with pytest.raises(InputError, match="frame_skip"):
        ReacherVerticalEnv(frame_skip=0)
    env = ReacherVerticalEnv()
    env.reset(seed=0)
    with pytest.raises(InputError, match="action"):
        env.step(np.zeros(3))
    with pytest.raises(InputError, match="action"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(InputError, match="qpos"):
        env.set_state(np.zeros(3), np.zeros(2))
