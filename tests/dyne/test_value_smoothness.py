"""Value smoothness of state representations (§5.5.2, Fig 5.4): the k-NN measure and its
pieces on hand-computed examples, and the ReacherVertical rollouts and Monte-Carlo values."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.dyne import (
    active_dims,
    collect_reacher_states,
    final_distance,
    knn_value_variance,
    linear_r2,
    neighbours,
    reacher_policy_values,
    standardise,
    td3_state_values,
    tsne_2d,
)

# five states on a line and alternating values: the hand-computed example below
X5 = np.array([[0.0], [1.0], [3.0], [7.0], [15.0]])
V5 = np.array([0.0, 1.0, 0.0, 1.0, 0.0])


def test_neighbours_on_five_points_by_hand():
    # 0: 1 (d 1), 2 (d 3); 1: 0 (1), 2 (2); 2: 1 (2), 0 (3); 3: 2 (4), 1 (6); 4: 3 (8), 2 (12)
    want = [[1, 2], [0, 2], [1, 0], [2, 1], [3, 2]]
    np.testing.assert_array_equal(neighbours(X5, 2), want)
    with pytest.raises(InputError, match="^knn"):
        neighbours(X5, 5)


def test_knn_value_variance_on_five_points_by_hand():
    # neighbour values {1,0} {0,0} {1,0} {0,1} {1,0}: variances 1/4, 0, 1/4, 1/4, 1/4 -> mean
    # 1/5; all values: mean 2/5, variance 2/5 * 3/5 = 6/25; ratio (1/5) / (6/25) = 5/6
    assert knn_value_variance(X5, V5, 2, scale=False) == pytest.approx(5 / 6, abs=1e-12)
    # z-scoring one dimension is affine: same neighbours, same ratio
    assert knn_value_variance(X5, V5, 2) == pytest.approx(5 / 6, abs=1e-12)
    # a single neighbour has no spread
    assert knn_value_variance(X5, V5, 1) == 0.0
    assert np.isnan(knn_value_variance(X5, np.ones(5), 2))
    with pytest.raises(InputError, match="^values"):
        knn_value_variance(X5, V5[:4], 2)


def test_knn_value_variance_matches_brute_force():
    rng = np.random.default_rng(3)
    x, v = rng.normal(size=(40, 3)), rng.normal(size=40)
    z = (x - x.mean(0)) / x.std(0)
    dist = ((z[:, None] - z[None]) ** 2).sum(-1) + np.diag(np.full(40, np.inf))
    near = np.argsort(dist, axis=1)[:, :4]
    want = v[near].var(1).mean() / v.var()
    assert knn_value_variance(x, v, 4) == pytest.approx(want, rel=1e-12)


def test_standardise_and_active_dims_by_hand():
    np.testing.assert_allclose(standardise([[1.0, 5.0], [3.0, 5.0]]), [[-1.0, 0.0], [1.0, 0.0]])
    # variances 1, 1e-4, 0.25: only the first and last exceed 0.01
    z = np.array([[-1.0, -0.01, 0.5], [1.0, 0.01, -0.5]])
    np.testing.assert_array_equal(active_dims(z, 0.01), [0, 2])
    np.testing.assert_array_equal(active_dims(z, 10.0), [0, 1, 2])  # none active: keep all


def test_linear_r2_by_hand():
    # least squares y = 0.6 x + 0.1: residuals .01 + .09 + .09 + .01 = 0.2 of a total 2
    x, y = np.array([[0.0], [1.0], [2.0], [3.0]]), np.array([0.0, 1.0, 1.0, 2.0])
    assert linear_r2(x, y) == pytest.approx(0.9)
    assert np.isnan(linear_r2(x, np.ones(4)))


def test_final_distance_by_hand():
    obs = np.zeros((4, 10))
    obs[:, 8:10] = [[1, 1], [3, 4], [0, 0], [6, 8]]
    data = {"obs": obs, "t": np.array([0, 1, 0, 1]), "policy": np.array([1, 1, 1, 1])}
    assert final_distance(data) == pytest.approx(7.5)  # (5 + 10) / 2
    assert np.isnan(final_distance(data | {"policy": np.zeros(4)}))


def _untrained_td3():
    from frugalrl.agents.td3 import init
    from frugalrl.dyne import DYNE_TD3_PRESETS
    from frugalrl.envs import env_spec, make_env

    env = make_env("frugalrl/ReacherVertical-v0")
    spec = env_spec(env)
    env.close()
    return init(jax.random.key(0), spec, DYNE_TD3_PRESETS["quick"])


def test_rollouts_and_their_exact_monte_carlo_values():
    from frugalrl.envs import make_env

    state = _untrained_td3()
    env = make_env("frugalrl/ReacherVertical-v0")
    try:
        data = collect_reacher_states(
            env, state, policy_episodes=1, random_episodes=1, behaviour_noise=0.0, seed=3,
            pixels=False,
        )  # fmt: skip
    finally:
        env.close()
    assert data["obs"].shape == (200, 10) and data["qpos"].shape == (200, 2)
    assert data["policy"].sum() == 100 and "frames" not in data
    pol = {k: v[:100] for k, v in data.items()}
    # noise-free, the policy restarted from each state takes the recorded action
    np.testing.assert_allclose(reacher_policy_values(state, pol, 1, chunk=40), pol["reward"],
                               atol=1e-6)  # fmt: skip
    gamma, r = state.config.gamma, pol["reward"]
    want = r[:-2] + gamma * r[1:-1] + gamma**2 * r[2:]
    np.testing.assert_allclose(reacher_policy_values(state, pol, 3)[:-2], want, atol=1e-6)
    with pytest.raises(InputError, match="^horizon"):
        reacher_policy_values(state, pol, 0)
    # the critic's value is the smaller of the two Q heads at the policy's action
    from frugalrl.agents.common import critic_values
    from frugalrl.agents.td3.losses import policy

    o = jax.numpy.asarray(data["obs"][:5])
    q = critic_values(state.critic, o, policy(state.actor, o, state.config),
                      state.config.activation)  # fmt: skip
    np.testing.assert_allclose(td3_state_values(state, data["obs"][:5]), np.min(q, 0), rtol=1e-6)


def test_tsne_2d_is_seeded():
    x = np.random.default_rng(0).normal(size=(30, 4))
    a = tsne_2d(x, seed=1, iterations=250)
    assert a.shape == (30, 2)
    np.testing.assert_array_equal(a, tsne_2d(x, seed=1, iterations=250))
