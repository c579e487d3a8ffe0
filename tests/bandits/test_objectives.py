"""Training objectives on hand-computed minibatches; Definition 6.1 on the thesis's cases."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.bandits import (
    dm_loss,
    dr_loss,
    dr_objective_coefficients,
    dr_objective_stable,
    full_feedback_loss,
    ips_loss,
    ips_objective_coefficients,
    linear_policy_objective_stable,
    policy_objective_stable,
    value_objective_stable,
)
from frugalrl.core.errors import InputError

PROBS = np.array([[0.25, 0.75], [0.5, 0.5]])
LOGP = jnp.log(jnp.asarray(PROBS))
A = jnp.array([1, 0])
R = jnp.array([1.0, 2.0])
P = jnp.array([0.5, 0.25])


def test_full_feedback_loss():
    r_full = jnp.array([[1.0, 2.0], [0.0, 4.0]])
    # -(mean(0.25 + 1.5, 2.0)) = -3.75/2
    assert float(full_feedback_loss(LOGP, r_full)) == pytest.approx(-1.875, rel=1e-6)


def test_ips_loss_with_baseline():
    # f = (r - b)/p ; pi(a|x) = 0.75, 0.5
    assert float(ips_loss(LOGP, A, R, P)) == pytest.approx(-(2 * 0.75 + 8 * 0.5) / 2, rel=1e-6)
    b = -0.1
    want = -((1.1 / 0.5) * 0.75 + (2.1 / 0.25) * 0.5) / 2
    assert float(ips_loss(LOGP, A, R, P, b)) == pytest.approx(want, rel=1e-6)


def test_dm_loss():
    q = jnp.array([[0.0, 3.0], [1.0, 5.0]])
    # (3-1)^2 and (1-2)^2 -> mean 2.5
    assert float(dm_loss(q, A, R)) == pytest.approx(2.5, rel=1e-6)


def test_dr_loss_hand_computed_and_jit():
    q = jnp.array([[0.0, 3.0], [1.0, 5.0]])
    dm = np.array([0.25 * 0 + 0.75 * 3, 0.5 * 1 + 0.5 * 5])
    corr = np.array([0.75 / 0.5 * (1 - 3), 0.5 / 0.25 * (2 - 1)])
    want = -np.mean(dm + corr)
    assert float(dr_loss(LOGP, A, R, P, q)) == pytest.approx(want, rel=1e-6)
    assert float(jax.jit(dr_loss)(LOGP, A, R, P, q)) == pytest.approx(want, rel=1e-6)


def _brute_force_stable(coeffs, steps=200):
    """Search the 2- or 3-action simplex for a pi optimal for every logged action."""
    k = coeffs.shape[0]
    grid = np.linspace(0, 1, steps + 1)
    pts = [np.array(p) for p in itertools.product(grid, repeat=k - 1) if sum(p) <= 1 + 1e-12]
    pts = np.array([np.append(p, 1 - p.sum()) for p in pts])
    vals = pts @ coeffs.T  # (points, K): objective when action a is logged
    best = vals.max(axis=0)
    return bool(np.any(np.all(vals >= best - 1e-9, axis=1)))


@pytest.mark.parametrize(
    "r, p, b, stable",
    [
        ([1.0, 0.0], [0.5, 0.5], 0.0, True),  # one positive f (classification-like) -> stable
        ([1.0, 0.5], [0.5, 0.5], 0.0, False),  # case 2: two positive f -> unstable
        ([-1.0, -0.5], [0.5, 0.5], 0.0, False),  # case 1: all negative -> unstable
        ([1.0, 0.0], [0.5, 0.5], -0.1, False),  # "unstable" baseline of §6.6.2: 1.1, 0.1
        ([1.0, 0.0], [0.5, 0.5], 0.1, True),  # "stable" baseline: 0.9, -0.1
        ([1.0, 0.0, 0.0], [0.2, 0.3, 0.5], 0.1, True),
        ([1.0, 0.0, 0.0], [0.2, 0.3, 0.5], -0.1, False),
    ],
)
def test_policy_objective_stability_lemma_6_3(r, p, b, stable):
    assert policy_objective_stable(r, p, b) is stable
    assert _brute_force_stable(ips_objective_coefficients(r, p, b)) is stable


def test_dr_counterexample_lemma_6_12():
    q = [0.0, -0.5]  # exact Q of Lemma 6.12
    p = [0.5, 0.5]
    c = dr_objective_coefficients([0.0, 1.0], p, q)
    np.testing.assert_allclose(c, [[0.0, -0.5], [0.0, 2.5]])  # eq. 6.43 and 6.44
    assert dr_objective_stable([0.0, 1.0], p, q) is False  # r = (0, 1): unstable
    assert dr_objective_stable([0.0, -2.0], p, q) is True  # r = (0, -2): stable
    assert _brute_force_stable(c) is False


def test_value_objective_stable_lemma_6_2():
    assert value_objective_stable([1.0, 0.5]) is True
    assert value_objective_stable([-3.0, 2.0, 7.0]) is True


def test_linear_stability_ties():
    # f = (1, 0): action 2 logged -> zero objective, any pi optimal -> stable
    assert linear_policy_objective_stable(np.diag([1.0, 0.0])) is True
    assert linear_policy_objective_stable(np.diag([-1.0, 0.0])) is True  # mass on action 2
    assert _brute_force_stable(np.diag([-1.0, 0.0])) is True


def test_stability_bad_input():
    with pytest.raises(InputError, match="propensities"):
        policy_objective_stable([1.0, 0.0], [0.0, 1.0])
    with pytest.raises(InputError, match="rewards"):
        policy_objective_stable([1.0], [1.0])
    with pytest.raises(InputError, match="rewards"):
        value_objective_stable([np.nan, 1.0])
    with pytest.raises(InputError, match="coefficients"):
        linear_policy_objective_stable(np.zeros((2, 3)))
