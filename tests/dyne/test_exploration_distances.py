"""Distances of uniform random exploration from the start (§5.5.1), against a hand-run walk."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.dyne.exploration_distances import exploration_distances


class _Walk:
    """A point that moves by each action; 3 steps per episode; tip = twice the position."""

    def reset(self, seed=None):
        self.pos, self.t = np.array([float(seed), 0.0]), 0
        return self.pos, {"qpos": self.pos.copy(), "tip": 2 * self.pos}

    def step(self, a):
        self.pos, self.t = self.pos + a, self.t + 1
        return self.pos, 0.0, False, self.t == 3, {"qpos": self.pos.copy(), "tip": 2 * self.pos}


class _PlanWalk(_Walk):
    """A DynE-like wrapper: each 'DynE action' is the same raw action twice."""

    def __init__(self):
        self.env = _Walk()

    def reset(self, seed=None):
        return self.env.reset(seed)

    def plan(self, z):
        return [z, z]


def test_raw_distances_replay_the_random_walk():
    dist, tip = exploration_distances(_Walk(), "raw", episodes=2, seed=4)
    rng = np.random.default_rng(4 + 1000)
    want = []
    for _ in range(2):
        pos = np.zeros(2)
        for _ in range(3):
            pos = pos + rng.uniform(-1, 1, 2)
            want.append(np.linalg.norm(pos))
    np.testing.assert_allclose(dist, want)
    np.testing.assert_allclose(tip, 2 * np.asarray(want))


def test_dyne_plans_run_open_loop_until_the_episode_ends():
    dist, _ = exploration_distances(_PlanWalk(), "dyne", episodes=1, seed=0)
    z = np.random.default_rng(1000).uniform(-1, 1, (2, 2)).astype(np.float32)
    # 3 steps: the first plan whole, the second cut by the time limit
    want = [np.linalg.norm(z[0]), np.linalg.norm(2 * z[0]), np.linalg.norm(2 * z[0] + z[1])]
    np.testing.assert_allclose(dist, want, rtol=1e-6)
    with pytest.raises(InputError, match="^policy"):
        exploration_distances(_Walk(), "greedy", episodes=1, seed=0)
