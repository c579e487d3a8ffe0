"""The grid-world study: exact DP against brute force, and the two claims at a small scale."""

import itertools

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline.tabular import (
    NUM_ACTIONS,
    GridData,
    GridWorld,
    behaviour,
    collect_grid_data,
    evaluate_dp,
    evaluate_exact,
    offline_policy_iteration,
    optimal_policy,
    policy_return,
    regularized_improvement,
    uniform_policy,
)


def _brute_force_q(mdp, pi, reward, horizon):
    """Sum over every action sequence of length ``horizon`` (truncated discounted return)."""
    nxt = mdp.next_state()
    q = np.zeros((mdp.num_states, NUM_ACTIONS))
    for s0 in range(mdp.num_states):
        for a0 in range(NUM_ACTIONS):
            total = 0.0
            for seq in itertools.product(range(NUM_ACTIONS), repeat=horizon - 1):
                s, prob, ret = nxt[s0, a0], 1.0, reward[s0, a0]
                for t, a in enumerate(seq, start=1):
                    prob *= pi[s, a]
                    ret += mdp.gamma**t * reward[s, a]
                    s = nxt[s, a]
                total += prob * ret
            q[s0, a0] = total
    return q


def test_exact_and_dp_evaluation_match_brute_force():
    mdp = GridWorld(size=3, gamma=0.5)
    rng = np.random.default_rng(0)
    pi = rng.dirichlet(np.ones(NUM_ACTIONS), size=mdp.num_states)
    reward = rng.normal(size=(mdp.num_states, NUM_ACTIONS))
    horizon = 7
    brute = _brute_force_q(mdp, pi, reward, horizon)
    tail = mdp.gamma**horizon / (1 - mdp.gamma) * np.abs(reward).max()
    np.testing.assert_allclose(evaluate_exact(mdp, pi, reward), brute, atol=tail)
    np.testing.assert_allclose(evaluate_dp(mdp, pi, reward, sweeps=horizon - 1), brute, atol=1e-10)
    np.testing.assert_allclose(
        evaluate_dp(mdp, pi, reward, 200), evaluate_exact(mdp, pi, reward), atol=1e-10
    )


def test_grid_world_layout_and_optimal_policy():
    mdp = GridWorld()
    r = mdp.mean_reward()[:, 0].reshape(15, 15)
    assert r[0, 14] == 1.0 and r[0, 0] == -0.5 and r[14, 7] == -0.5 and r[7, 7] == 0.0
    pi_star = optimal_policy(mdp)
    assert policy_return(mdp, pi_star) > policy_return(mdp, uniform_policy(mdp))
    # from the centre, the optimal policy heads up or right towards the good corner
    centre = 7 * 15 + 7
    assert pi_star[centre, 0] + pi_star[centre, 3] == pytest.approx(1.0)


def test_improvement_is_beta_times_exp_q_over_alpha():
    beta = np.array([[0.5, 0.5, 0.0, 0.0], [0.25, 0.25, 0.25, 0.25]])
    q = np.array([[0.0, 0.1, 5.0, 0.0], [0.0, 0.0, 0.0, 0.2]])
    pi = regularized_improvement(beta, q, alpha=0.1)
    ref = beta * np.exp(q / 0.1)
    np.testing.assert_allclose(pi, ref / ref.sum(1, keepdims=True))
    assert pi[0, 2] == 0.0  # never leaves the support of beta_hat
    with pytest.raises(InputError, match="alpha"):
        regularized_improvement(beta, q, alpha=0.0)


def test_empirical_estimates():
    data = GridData(counts=np.array([[2.0, 0, 0, 2.0], [0, 0, 0, 0]]),
                    reward_sums=np.array([[1.0, 0, 0, -3.0], [0, 0, 0, 0]]))  # fmt: skip
    np.testing.assert_allclose(data.r_hat()[0], [0.5, 0, 0, -1.5])
    np.testing.assert_allclose(data.beta_hat(), [[0.5, 0, 0, 0.5], [0.25] * 4])


def test_collection_counts_every_step():
    mdp = GridWorld()
    data = collect_grid_data(mdp, uniform_policy(mdp), np.random.default_rng(0), 7, 11)
    assert data.counts.sum() == 77


def test_both_claims_at_a_small_scale():
    """Full 15x15 world and 100 x 100 data as in the thesis, 6 datasets per behaviour."""
    mdp = GridWorld()
    out = {}
    for kind in ("optimal", "worst"):
        beta = behaviour(mdp, kind)
        runs = [
            offline_policy_iteration(
                mdp, collect_grid_data(mdp, beta, np.random.default_rng([s, 7])), alpha=0.1, steps=5
            ).returns
            for s in range(6)
        ]
        out[kind] = np.mean(runs, axis=0)
    assert out["optimal"][1] > out["optimal"][-1]  # Fig 7.4: one-step beats multi-step
    assert out["worst"][-1] > out["worst"][1]  # Fig 7.7: multi-step beats one-step
    assert out["optimal"][1] > out["optimal"][0]  # one step improves on beta_hat
