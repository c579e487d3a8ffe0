"""Batched evaluation equals evaluating the episodes one at a time."""

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.envs import make_env
from frugalrl.offline.evaluation import rollout_returns


def _policy(obs):
    return np.clip(obs[:, :1] * 0.7 - obs[:, 1:2], -1, 1)  # state feedback, batched


def _hopper_policy(obs):
    return np.repeat(_policy(obs), 3, axis=1)


def test_matches_sequential_episodes_with_discounting():
    roll = rollout_returns(_hopper_policy, "Hopper-v5", 3, seed=5, gamma=0.9)
    for i in range(3):
        env = make_env("Hopper-v5")
        obs, _ = env.reset(seed=5 + i)
        np.testing.assert_allclose(roll.first_obs[i], obs, rtol=1e-6)
        ret = disc = 0.0
        t, done = 0, False
        while not done:
            a = _hopper_policy(obs[None].astype(np.float32))[0]
            obs, r, term, trunc, _ = env.step(a)
            ret, disc, t = ret + r, disc + 0.9**t * r, t + 1
            done = term or trunc
        assert roll.lengths[i] == t
        assert roll.returns[i] == pytest.approx(ret, rel=1e-6)
        assert roll.discounted[i] == pytest.approx(disc, rel=1e-6)


def test_bad_arguments_are_named():
    with pytest.raises(InputError, match="episodes"):
        rollout_returns(_hopper_policy, "Hopper-v5", 0)
    with pytest.raises(InputError, match="gamma"):
        rollout_returns(_hopper_policy, "Hopper-v5", 1, gamma=1.5)
    with pytest.raises(InputError, match="policy"):
        rollout_returns(lambda o: np.zeros((len(o), 2)), "Hopper-v5", 2)
