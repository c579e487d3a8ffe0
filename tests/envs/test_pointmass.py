"""PointMass : qvel = ctrl, frame skip 4, reward -||qpos||, check_env."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from frugalrl.core.errors import InputError
from frugalrl.envs.pointmass import PointMassEnv


def test_check_env():
    check_env(PointMassEnv(), skip_render_check=True)


def test_dynamics_and_reward():
    env = PointMassEnv(init_range=0.0)
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs, np.zeros(4, np.float32))
    obs, r, term, trunc, info = env.step(np.array([1.0, -0.5]))
    np.testing.assert_allclose(obs, [0.08, -0.04, 1.0, -0.5], atol=1e-6)
    assert r == pytest.approx(-np.hypot(0.08, 0.04), rel=1e-6)
    assert not term and not trunc
    obs, *_ = env.step(np.array([3.0, 0.0]))  # clipped to 1
    np.testing.assert_allclose(obs[:2], [0.16, -0.04], atol=1e-6)


def test_reset_is_seeded_and_in_range():
    env = PointMassEnv(init_range=0.5)
    a, _ = env.reset(seed=5)
    b, _ = env.reset(seed=5)
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a[:2]) <= 0.5)


def test_bad_input():
    with pytest.raises(InputError, match="frame_skip"):
        PointMassEnv(frame_skip=0)
    env = PointMassEnv()
    env.reset(seed=0)
    with pytest.raises(InputError, match="action"):
        env.step(np.zeros(3))
    with pytest.raises(InputError, match="action"):
        env.step(np.array([np.nan, 0.0]))
