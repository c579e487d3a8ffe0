"""OBP-shaped estimator API: OBP's argument names and (N, K, 1) shapes, Python floats,
bootstrap intervals; each against a brute-force NumPy reference."""

import jax
import numpy as np
import pytest

from frugalrl.bandits import (
    ConfidenceInterval,
    dm_value,
    dr_value,
    estimate_interval,
    estimate_policy_value,
    in_sample_value,
    ips_value,
    snips_value,
    true_value,
)
from frugalrl.core.errors import InputError

# The hand-computed case of test_estimators.py: w = [0.4, 2.0, 2.0].
R = np.array([1.0, 0.0, 2.0])
A = np.array([0, 1, 1])
P = np.array([0.5, 0.25, 0.5])
PI = np.array([[0.2, 0.8], [0.5, 0.5], [0.0, 1.0]])
Q = np.array([[1.0, 0.0], [0.5, 1.0], [0.0, 3.0]])
HAND = {"ipw": 4.4 / 3, "snipw": 1.0, "dm": 3.95 / 3, "dr": -0.05 / 3}


def _np_value(kind, r, a, p, pi, q):
    """Brute force, one round at a time, in float64."""
    n = len(r)
    w = [pi[i, a[i]] / p[i] for i in range(n)]
    dm_i = [sum(pi[i, k] * q[i, k] for k in range(pi.shape[1])) for i in range(n)]
    if kind == "ipw":
        return sum(r[i] * w[i] for i in range(n)) / n
    if kind == "snipw":
        return sum(r[i] * w[i] for i in range(n)) / sum(w)
    if kind == "dm":
        return sum(dm_i) / n
    return sum(dm_i[i] + w[i] * (r[i] - q[i, a[i]]) for i in range(n)) / n


def _problem(n, k=4, seed=0):
    rng = np.random.default_rng(seed)
    beta = rng.dirichlet(np.ones(k), n)
    a = np.array([rng.choice(k, p=b) for b in beta])
    p = beta[np.arange(n), a]
    pi = rng.dirichlet(np.ones(k), n)
    q = rng.uniform(0, 1, (n, k))
    r = rng.binomial(1, q[np.arange(n), a]).astype(float)
    q_hat = np.clip(q + rng.normal(0, 0.1, (n, k)), 0, 1)
    return r, a, p, pi, q_hat


def _obp(r, a, p, pi, q):
    return {
        "reward": r,
        "action": a,
        "pscore": p,
        "action_dist": pi[:, :, None],
        "estimated_rewards_by_reg_model": q[:, :, None],
    }


@pytest.mark.parametrize("kind", ["ipw", "snipw", "dm", "dr"])
def test_estimate_policy_value_is_a_float_matching_hand_and_brute_force(kind):
    value = estimate_policy_value(kind, **_obp(R, A, P, PI, Q))
    assert type(value) is float
    assert value == pytest.approx(HAND[kind], rel=1e-5, abs=1e-7)
    assert _np_value(kind, R, A, P, PI, Q) == pytest.approx(HAND[kind], rel=1e-12, abs=1e-12)
    case = _problem(60, seed=1)
    assert estimate_policy_value(kind, **_obp(*case)) == pytest.approx(
        _np_value(kind, *case), rel=1e-5
    )


def test_ips_and_snips_are_aliases():
    kw = _obp(R, A, P, PI, Q)
    assert estimate_policy_value("ips", **kw) == estimate_policy_value("ipw", **kw)
    assert estimate_policy_value("snips", **kw) == estimate_policy_value("snipw", **kw)


def test_value_functions_take_obp_names_and_shapes():
    r, a, p, pi, q = _problem(40, seed=2)
    obp = {"reward": r, "action": a, "pscore": p, "action_dist": pi[:, :, None]}
    for f in (ips_value, snips_value):
        assert float(f(**obp)) == pytest.approx(float(f(r, a, p, pi)), rel=1e-6)
        assert float(f(r, a, p, pi[:, :, None])) == pytest.approx(float(f(r, a, p, pi)), rel=1e-6)
    q3 = q[:, :, None]
    assert float(dr_value(**obp, estimated_rewards_by_reg_model=q3)) == pytest.approx(
        float(dr_value(r, a, p, pi, q)), rel=1e-6
    )
    assert float(dm_value(action_dist=pi[:, :, None], estimated_rewards_by_reg_model=q3)) == (
        pytest.approx(float(dm_value(pi, q)), rel=1e-6)
    )
    # names can be mixed, one per input
    assert float(ips_value(r, a, pscore=p, action_dist=pi)) == pytest.approx(
        float(ips_value(r, a, p, pi)), rel=1e-6
    )
    truth = float(true_value(pi, q))
    assert float(true_value(action_dist=pi[:, :, None], expected_reward=q3)) == pytest.approx(truth)
    assert float(in_sample_value(pi[:, :, None], q)) == pytest.approx(truth)


def test_obp_names_under_jit_match_eager():
    r, a, p, pi, q = _problem(30, seed=3)
    kw = _obp(r, a, p, pi, q)
    logged = {k: kw[k] for k in ("reward", "action", "pscore", "action_dist")}
    for f in (ips_value, snips_value):
        assert float(jax.jit(f)(**logged)) == pytest.approx(float(f(**logged)), rel=1e-6)
    assert float(jax.jit(dr_value)(**kw)) == pytest.approx(float(dr_value(**kw)), rel=1e-6)


def test_inputs_not_modified():
    kw = _obp(*_problem(20, seed=4))
    before = {k: v.copy() for k, v in kw.items()}
    for kind in ("ipw", "snipw", "dm", "dr"):
        estimate_policy_value(kind, **kw)
    estimate_interval("dr", **kw, key=0, n_bootstrap=20)
    for k, v in kw.items():
        np.testing.assert_array_equal(v, before[k])


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"action_dist": PI[:, :, None].repeat(2, axis=2)}, r"^action_dist: .*2 slots"),
        ({"action_dist": PI[:, 0]}, r"^action_dist: expected shape \(N, K\)"),
        ({"action_dist": PI * 2}, r"^action_dist: row 0 sums to 2"),
        ({"pscore": np.array([0.5, 0.0, 0.5])}, r"^pscore: value 0.0 at index 1"),
        ({"pscore": P[:2]}, r"^pscore: length 2"),
        ({"action": np.array([0, 2, 1])}, r"^action: value 2 at index 1"),
        ({"action": np.array([[0, 1, 1]])}, r"^action: expected shape \(N,\)"),
        ({"reward": R[:2]}, r"^reward: length 2 does not match action_dist N=3"),
        ({"reward": np.array([1.0, np.nan, 0.0])}, r"^reward: contains NaN"),
        ({"estimated_rewards_by_reg_model": Q[:2, :, None]}, r"^estimated_rewards_by_reg_model"),
    ],
)
def test_bad_inputs_name_the_obp_argument(change, match):
    kw = {**_obp(R, A, P, PI, Q), **change}
    with pytest.raises(InputError, match=match):
        estimate_policy_value("dr", **kw)
    with pytest.raises(InputError, match=match):
        estimate_interval("dr", **kw, key=0, n_bootstrap=10)


def test_missing_twice_given_and_unknown_names():
    with pytest.raises(InputError, match=r"^pscore: missing"):
        estimate_policy_value("ipw", reward=R, action=A, action_dist=PI)
    with pytest.raises(InputError, match=r"^estimated_rewards_by_reg_model: missing"):
        estimate_policy_value("dm", action_dist=PI)
    with pytest.raises(InputError, match=r"^reward: given together with rewards"):
        ips_value(R, A, P, PI, reward=R)
    with pytest.raises(InputError, match=r"^target_probs: missing"):
        snips_value(R, A, P)
    with pytest.raises(InputError, match=r"^estimator: expected one of"):
        estimate_policy_value("switch-dr", **_obp(R, A, P, PI, Q))  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"alpha": 0.0}, "alpha"),
        ({"alpha": 1.5}, "alpha"),
        ({"n_bootstrap": 1}, "n_bootstrap"),
        ({"n_bootstrap": 2.5}, "n_bootstrap"),
        ({"key": "seed"}, "key"),
        ({"key": True}, "key"),
    ],
)
def test_bad_interval_settings_name_the_argument(kwargs, match):
    kw = {"key": 0, **kwargs}
    with pytest.raises(InputError, match=rf"^{match}:"):
        estimate_interval("ipw", **_obp(R, A, P, PI, Q), **kw)


@pytest.mark.parametrize("kind", ["ipw", "snipw", "dm", "dr"])
def test_bootstrap_interval_matches_brute_force_and_contains_the_estimate(kind):
    n, b, alpha = 40, 200, 0.1
    case = _problem(n, seed=5)
    ci = estimate_interval(kind, **_obp(*case), key=7, alpha=alpha, n_bootstrap=b)
    assert isinstance(ci, ConfidenceInterval)
    assert (ci.alpha, ci.n_bootstrap) == (alpha, b)
    assert ci.mean == pytest.approx(_np_value(kind, *case), rel=1e-5)
    assert ci.low <= ci.mean <= ci.high and ci.low < ci.high
    # the documented resampling: replicate i uses randint(split(key, B)[i], (N,), 0, N)
    keys = jax.random.split(jax.random.PRNGKey(7), b)
    reps = []
    for k in keys:
        idx = np.asarray(jax.random.randint(k, (n,), 0, n))
        r, a, p, pi, q = (x[idx] for x in case)
        reps.append(_np_value(kind, r, a, p, pi, q))
    low, high = np.quantile(reps, [alpha / 2, 1 - alpha / 2])
    assert ci.low == pytest.approx(low, rel=1e-4, abs=1e-6)
    assert ci.high == pytest.approx(high, rel=1e-4, abs=1e-6)


def test_bootstrap_is_reproducible_and_shrinks_with_n():
    kw = _obp(*_problem(100, seed=6))
    first = estimate_interval("snipw", **kw, key=3, n_bootstrap=300)
    assert estimate_interval("snipw", **kw, key=3, n_bootstrap=300) == first
    assert estimate_interval("snipw", **kw, key=jax.random.PRNGKey(3), n_bootstrap=300) == first
    other = estimate_interval("snipw", **kw, key=4, n_bootstrap=300)
    assert (other.low, other.high) != (first.low, first.high)
    assert other.mean == first.mean  # the point estimate does not depend on the key
    widths = {}
    for n in (100, 2500):
        ci = estimate_interval("ipw", **_obp(*_problem(n, seed=8)), key=0, n_bootstrap=300)
        widths[n] = ci.high - ci.low
    # width ∝ 1/sqrt(N): 25 times the data, about a fifth of the width
    assert widths[2500] < widths[100] / 3
