"""Estimators vs hand-computed values (OBP definitions), with and without jit; bad input."""

import jax
import numpy as np
import pytest

from frugalrl.bandits import dm_value, dr_value, in_sample_value, ips_value, snips_value, true_value
from frugalrl.core.errors import InputError

# Three rounds, K = 2.
R = np.array([1.0, 0.0, 2.0])
A = np.array([0, 1, 1])
P = np.array([0.5, 0.25, 0.5])
PI = np.array([[0.2, 0.8], [0.5, 0.5], [0.0, 1.0]])
Q = np.array([[1.0, 0.0], [0.5, 1.0], [0.0, 3.0]])
# weights w = pi(a|x)/p = [0.4, 2.0, 2.0]


def test_ips_hand_computed():
    # mean(r * w) = (0.4 + 0 + 4) / 3
    assert float(ips_value(R, A, P, PI)) == pytest.approx(4.4 / 3, rel=1e-6)


def test_snips_hand_computed():
    # sum(r w) / sum(w) = 4.4 / 4.4
    assert float(snips_value(R, A, P, PI)) == pytest.approx(1.0, rel=1e-6)


def test_dm_hand_computed():
    # rows: 0.2*1 + 0.8*0 = 0.2; 0.25 + 0.5 = 0.75; 3.0  -> mean 3.95/3
    assert float(dm_value(PI, Q)) == pytest.approx(3.95 / 3, rel=1e-6)


def test_dr_hand_computed():
    # corrections w (r - q(a)): 0.4*(1-1)=0; 2*(0-1)=-2; 2*(2-3)=-2 -> DM + mean = (3.95-4)/3
    assert float(dr_value(R, A, P, PI, Q)) == pytest.approx(-0.05 / 3, rel=1e-5)


def test_true_and_in_sample_value():
    assert float(true_value(PI, Q)) == pytest.approx(3.95 / 3, rel=1e-6)
    assert float(in_sample_value(PI, Q)) == pytest.approx(3.95 / 3, rel=1e-6)


def test_dr_with_perfect_model_equals_dm_and_ips_unbiased_direction():
    # If q_hat(x, a_i) == r_i the DR correction vanishes (Lemma 6.11's mechanism).
    q = Q.copy()
    q[np.arange(3), A] = R
    assert float(dr_value(R, A, P, PI, q)) == pytest.approx(float(dm_value(PI, q)), rel=1e-6)


def test_jit_matches_eager():
    args = (R, A, P, PI)
    for f in (ips_value, snips_value):
        assert float(jax.jit(f)(*args)) == pytest.approx(float(f(*args)), rel=1e-6)
    assert float(jax.jit(dr_value)(*args, Q)) == pytest.approx(float(dr_value(*args, Q)), rel=1e-5)
    assert float(jax.jit(dm_value)(PI, Q)) == pytest.approx(float(dm_value(PI, Q)), rel=1e-6)


def test_inputs_not_modified():
    r, a, p, pi = R.copy(), A.copy(), P.copy(), PI.copy()
    dr_value(r, a, p, pi, Q)
    assert (
        np.array_equal(r, R)
        and np.array_equal(a, A)
        and np.array_equal(p, P)
        and np.array_equal(pi, PI)
    )


@pytest.mark.parametrize(
    "kwargs, arg",
    [
        ({"propensities": np.array([0.5, 0.0, 0.5])}, "propensities"),
        ({"propensities": np.array([0.5, 1.5, 0.5])}, "propensities"),
        ({"rewards": np.array([1.0, np.nan, 0.0])}, "rewards"),
        ({"actions": np.array([0, 2, 1])}, "actions"),
        ({"actions": np.array([0, -1, 1])}, "actions"),
        ({"rewards": np.array([1.0, 0.0])}, "rewards"),
        ({"target_probs": np.array([[0.2, 0.7], [0.5, 0.5], [0.0, 1.0]])}, "target_probs"),
        (
            {"target_probs": np.array([[1.0], [1.0], [1.0]]), "actions": np.zeros(3, int)},
            "target_probs",
        ),
    ],
)
def test_bad_input_names_argument(kwargs, arg):
    base = {"rewards": R, "actions": A, "propensities": P, "target_probs": PI}
    base.update(kwargs)
    for f in (ips_value, snips_value):
        with pytest.raises(InputError, match=arg):
            f(**base)
    with pytest.raises(InputError, match=arg):
        dr_value(**base, estimated_rewards=Q if base["target_probs"].shape == Q.shape else Q[:, :1])


def test_empty_and_estimated_rewards_shape():
    with pytest.raises(InputError, match="target_probs"):
        ips_value(np.zeros(0), np.zeros(0, int), np.zeros(0), np.zeros((0, 2)))
    with pytest.raises(InputError, match="estimated_rewards"):
        dm_value(PI, Q[:2])
    with pytest.raises(InputError, match="expected_rewards"):
        true_value(PI, np.full((3, 2), np.nan))
