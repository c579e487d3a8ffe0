"""``fit(..., warm_start=...)``: reusing beta_hat and Q^beta equals training them again."""

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import fit, make_config, make_dataset

TINY = dict(hidden=(16, 16), batch_size=32, log_every=50, bc_steps=100, q_steps=100, pi_steps=50)


def _data(n=256, seed=0):
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, 2)).astype(np.float32)
    act = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
    terminals = np.zeros(n, bool)
    terminals[9::10] = True  # 10-step episodes, so the TD targets bootstrap
    return make_dataset(obs[:, :2], act, -np.abs(act[:, 0]), terminals, np.zeros(n, bool))


def _leaves(tree):
    return [np.asarray(x) for x in jax.tree.leaves(tree)]


@pytest.mark.parametrize(
    ("algo", "strength"),
    [("onestep-revkl", {"alpha": 0.3}), ("iterative-expweight", {"temperature": 3.0})],
)
def test_warm_start_reproduces_a_fresh_fit(algo, strength):
    ds, key = _data(), jax.random.PRNGKey(3)
    first = fit(key, ds, make_config("onestep-revkl", **TINY))
    cfg = make_config(algo, **TINY, **strength)
    fresh = fit(key, ds, cfg)
    warm = fit(key, ds, cfg, warm_start=first)
    for a, b in zip(_leaves(fresh.policy), _leaves(warm.policy), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    for a, b in zip(_leaves(fresh.q), _leaves(warm.q), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    assert {h["phase"] for h in warm.history}.isdisjoint({"bc", "q_beta"})
    # and the strength matters: another alpha gives another policy
    other = fit(key, ds, make_config(algo, **TINY, **{k: v * 10 for k, v in strength.items()}),
                warm_start=first)  # fmt: skip
    assert not np.allclose(_leaves(other.policy)[0], _leaves(warm.policy)[0])


def test_warm_start_rejects_bc_results_and_other_shapes():
    ds, key = _data(), jax.random.PRNGKey(0)
    bc = fit(key, ds, make_config("bc", **TINY))
    with pytest.raises(InputError, match="warm_start"):
        fit(key, ds, make_config("onestep-revkl", **TINY), warm_start=bc)
    wide = {**TINY, "hidden": (8, 8)}
    with pytest.raises(InputError, match="warm_start.beta"):
        fit(key, ds, make_config("onestep-revkl", **wide), warm_start=bc)


@pytest.mark.parametrize(
    ("algo", "steps"),
    [("onestep-revkl", [50, 100]), ("multistep-revkl", [20, 40, 60, 80, 100]),
     ("iterative-revkl", [50, 100])],
)  # fmt: skip
def test_policy_checkpoints_follow_the_policy_steps(algo, steps):
    ds, key = _data(), jax.random.PRNGKey(1)
    seen = []
    cfg = make_config(algo, **{**TINY, "pi_steps": 100, "multi_q_steps": 20})
    result = fit(key, ds, cfg, policy_checkpoint=lambda done, params: seen.append((done, params)))
    assert [d for d, _ in seen] == steps
    for a, b in zip(_leaves(seen[-1][1]), _leaves(result.policy), strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.allclose(_leaves(seen[0][1])[0], _leaves(result.policy)[0])
