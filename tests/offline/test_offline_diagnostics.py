"""Diagnostics: Monte-Carlo Q from restored MuJoCo states, KL estimate, error statistics."""

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import (
    PolicyConfig,
    collect,
    kl_to_behaviour,
    load_d4rl,
    monte_carlo_q,
    policy_init,
    q_errors,
    write_d4rl,
)


def test_monte_carlo_q_replays_the_logged_returns(tmp_path):
    """With a deterministic policy and MuJoCo's deterministic dynamics, restoring a logged
    state and following the same policy reproduces the logged discounted return."""

    def zero(obs, key=None):
        return np.zeros(1, np.float32)

    ds = collect("InvertedPendulum-v5", zero, 60, seed=0)
    assert ds.extras["infos/qpos"].shape[0] == 60
    back = load_d4rl(write_d4rl(tmp_path / "ip.hdf5", ds))  # D4RL's infos/ arrays round-trip
    np.testing.assert_array_equal(back.extras["infos/qvel"], ds.extras["infos/qvel"])
    end = int(ds.episode_ends[0])
    assert ds.terminals[end - 1]  # the pole falls: the first episode ends in a terminal
    picks = [0, end // 2, end - 1]
    gamma = 0.9
    ref = [sum(gamma**t * ds.rewards[i + t] for t in range(end - i)) for i in picks]
    mc = monte_carlo_q("InvertedPendulum-v5", zero, ds.extras["infos/qpos"][picks],
                       ds.extras["infos/qvel"][picks], ds.actions[picks], rollouts=2,
                       gamma=gamma, horizon=200)  # fmt: skip
    np.testing.assert_allclose(mc, ref, rtol=1e-6)
    with pytest.raises(InputError, match="qpos"):
        monte_carlo_q("InvertedPendulum-v5", zero, ds.extras["infos/qpos"][:2],
                      ds.extras["infos/qvel"][:1], ds.actions[:2])  # fmt: skip


def test_kl_of_a_policy_with_itself_is_zero_and_positive_otherwise():
    cfg = PolicyConfig(hidden=(8,))
    p1 = policy_init(jax.random.PRNGKey(0), 2, 1, cfg)
    p2 = policy_init(jax.random.PRNGKey(1), 2, 1, cfg)
    obs = jax.random.normal(jax.random.PRNGKey(2), (64, 2))
    assert float(kl_to_behaviour(jax.random.PRNGKey(3), p1, p1, obs, cfg)) == pytest.approx(
        0.0, abs=1e-6
    )
    assert float(kl_to_behaviour(jax.random.PRNGKey(3), p1, p2, obs, cfg, n_samples=50)) > 0


def test_q_errors():
    out = q_errors(np.array([1.0, 3.0, 2.0]), np.array([1.0, 1.0, 3.0]), bins=4)
    assert out["mse"] == pytest.approx(5 / 3) and out["fraction_over"] == pytest.approx(1 / 3)
    assert sum(out["hist_counts"]) == 3
    with pytest.raises(InputError, match="q_pred"):
        q_errors(np.zeros(2), np.zeros(3))
