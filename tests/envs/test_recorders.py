"""Recorders: what they keep matches the steps taken; the first-episode rule."""

from __future__ import annotations

import numpy as np
from gymnasium.wrappers import TimeLimit

from frugalrl.envs.hallway import HallwayEnv
from frugalrl.envs.recorders import HallwayRecorder, ObservationRecorder, first_episode_reaching


def test_observation_recorder_keeps_every_observation():
    env = ObservationRecorder(TimeLimit(HallwayEnv(length=1.2, frame_skip=2), 3))
    seen = []
    for ep in range(2):
        obs, _ = env.reset(seed=ep)
        seen.append([obs])
        done = False
        while not done:
            obs, _, term, trunc, _ = env.step(np.ones(2, np.float32))
            seen[-1].append(obs)
            done = term or trunc
    assert [len(e) for e in env.episodes] == [4, 4]
    for rec, want in zip(env.episodes, seen, strict=True):
        np.testing.assert_array_equal(np.asarray(rec), np.asarray(want, np.float64))


def test_hallway_recorder_max_reward_and_x():
    env = HallwayRecorder(TimeLimit(HallwayEnv(length=1.2, frame_skip=2), 5))
    env.reset(seed=0)
    xs, rewards = [float(env.unwrapped.data.qpos[0])], [0.0]
    for _ in range(5):
        _, r, *_ = env.step(np.array([1.0, 0.0], np.float32))
        xs.append(float(env.unwrapped.data.qpos[0]))
        rewards.append(float(r))
    assert env.max_x == [max(xs)] and env.max_reward == [max(rewards)]
    assert max(xs) > xs[0]  # pushed towards +x


def test_first_episode_reaching():
    assert first_episode_reaching([0.0, 0.2, 0.6, 0.9], 0.5) == 3
    assert first_episode_reaching([0.5], 0.5) == 1
    assert first_episode_reaching([0.1, 0.2], 0.5) == 3
    assert first_episode_reaching([], 0.5) == 1
