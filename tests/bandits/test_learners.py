"""Learners: vmapped population == members trained alone; objectives behave as §6.2.3 says."""

import jax
import numpy as np
import pytest

from frugalrl.bandits import (
    LearnerConfig,
    SyntheticConfig,
    make_synthetic_problem,
    population_probs,
    resample_actions,
    stack_datasets,
    train,
    train_dr,
)
from frugalrl.core.errors import InputError

SMALL = SyntheticConfig(num_train=20, num_test=30, context_dim=3)


def _data(num=2):
    prob = make_synthetic_problem(jax.random.PRNGKey(0), SMALL)
    sets = [resample_actions(prob.train, k) for k in jax.random.split(jax.random.PRNGKey(1), num)]
    data = stack_datasets(sets)
    test = {
        "x": np.stack([prob.test.contexts] * num),
        "q_true": np.stack([prob.test.expected_rewards] * num),
    }
    return prob, data, test


def _cfg(objective, epochs=10, **kw):
    return LearnerConfig(
        objective=objective, hidden=(32,), epochs=epochs, curve_points=2, batch_size=5, **kw
    )


def _member(d, i):
    return {k: v[i : i + 1] for k, v in d.items()}


@pytest.mark.parametrize("objective", ["ips"])
def test_vmapped_equals_alone(objective):
    _, data, test = _data()
    cfg = _cfg(objective)
    keys = jax.random.split(jax.random.PRNGKey(3), 2)
    both = train(keys, data, cfg, test)
    for i in range(2):
        alone = train(keys[i : i + 1], _member(data, i), cfg, _member(test, i))
        for a, b in zip(
            jax.tree_util.tree_leaves(both.params),
            jax.tree_util.tree_leaves(alone.params),
            strict=True,
        ):
            np.testing.assert_allclose(np.asarray(a)[i], np.asarray(b)[0], rtol=2e-4, atol=2e-5)
        np.testing.assert_allclose(
            both.curves["test_value"][i], alone.curves["test_value"][0], rtol=1e-4
        )


def test_value_learner_interpolates_and_greedy_policy():
    prob, data, test = _data(1)
    cfg = LearnerConfig(
        objective="dm", hidden=(64,), epochs=100, curve_points=4, batch_size=5, learning_rate=0.02
    )
    res = train(jax.random.split(jax.random.PRNGKey(0), 1), data, cfg, test)
    assert res.curves["train_objective"][0, -1] < 1e-3  # squared error ≈ 0 (overparameterised)
    probs = population_probs(res.params, prob.test.contexts, cfg)
    assert set(np.unique(probs)) <= {0.0, 1.0}  # greedy one-hot (eq. 6.6)
    assert res.curves["test_value"][0, -1] > 0.5 * res.curves["test_optimal"][0, -1]
    np.testing.assert_array_equal(res.curve_epochs, [25, 50, 75, 100])


def test_policy_learner_overfits_logged_actions():
    # Rewards shifted positive: every (r - b)/p > 0, so IPS pushes π(a_i|x_i) -> 1 (Lemma 6.9).
    _, data, test = _data(1)
    data = dict(data)
    cfg = _cfg("ips", epochs=60, baseline=-10.0, learning_rate=0.05)
    res = train(jax.random.split(jax.random.PRNGKey(0), 1), data, cfg, test)
    probs = population_probs(res.params, data["x"][0], cfg)[0]
    imitation = probs[np.arange(probs.shape[0]), data["a"][0]]
    # the behaviour imitates with probability 1/2; SGD gets most (not all: saturated
    # softmax outputs stop moving) logged actions to probability ~1
    assert imitation.mean() > 0.75


def test_dr_crossfit_trains_a_policy():
    # Without cross-fitting DR reduces to the value-based learner (Lemma 6.11); with
    # two-fold cross-fitting q̂ comes from held-out halves and the policy is a softmax.
    prob, data, test = _data(1)
    cfg = _cfg("dr")
    res = train_dr(jax.random.split(jax.random.PRNGKey(0), 1), data, cfg, test, cross_fit=True)
    assert np.isfinite(res.curves["test_value"]).all()
    probs = population_probs(res.params, prob.test.contexts, cfg)
    np.testing.assert_allclose(probs.sum(-1), 1.0, rtol=1e-5)
    assert 0.0 < probs.min() and probs.max() < 1.0  # a softmax policy, not a greedy one


def test_train_bad_input():
    _, data, test = _data(1)
    keys = jax.random.split(jax.random.PRNGKey(0), 1)
    with pytest.raises(InputError, match="objective"):
        train(keys, data, LearnerConfig(objective="bogus"), test)
    with pytest.raises(InputError, match="curve_points"):
        train(keys, data, LearnerConfig(epochs=10, curve_points=3), test)
    with pytest.raises(InputError, match="q_hat"):
        train(keys, data, _cfg("dr"), test)
    with pytest.raises(InputError, match="keys"):
        train(jax.random.split(jax.random.PRNGKey(0), 2), data, _cfg("dm"), test)
