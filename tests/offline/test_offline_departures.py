"""Selectable departures from the authors' code: reverse KL's Q samples, time-out steps."""

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import (
    make_config,
    make_dataset,
    policy_init,
    policy_log_prob,
    q_apply,
    q_init,
)
from frugalrl.offline.bc import policy_sample
from frugalrl.offline.drivers import device_data, fit, policy_loss, step_config


def _nets(cfg):
    pi = policy_init(jax.random.PRNGKey(0), 2, 1, cfg.policy)
    beta = policy_init(jax.random.PRNGKey(1), 2, 1, cfg.policy)
    q = q_init(jax.random.PRNGKey(2), 2, 1, cfg.q)
    obs = jax.random.normal(jax.random.PRNGKey(3), (16, 2))
    return pi, beta, q, {"obs": obs}


def _by_hand(cfg, pi, beta, q, obs, k_kl, k_q=None):
    a = policy_sample(k_kl, pi, obs, cfg.policy, n=cfg.n_samples)
    kl = np.mean(
        policy_log_prob(pi, obs, a, cfg.policy) - policy_log_prob(beta, obs, a, cfg.policy)
    )
    a_q = a if k_q is None else policy_sample(k_q, pi, obs, cfg.policy)
    return float(np.mean(q_apply(q, obs, a_q))), float(kl)


def test_revkl_q_shares_the_kl_samples_by_default():
    cfg = make_config("onestep-revkl", hidden=(8,), alpha=0.5)
    assert cfg.revkl_q == "shared"
    pi, beta, q, batch = _nets(cfg)
    key = jax.random.PRNGKey(7)
    loss, info = policy_loss(pi, batch, key, step_config(cfg), q, beta, 0.5)
    q_ref, kl_ref = _by_hand(cfg, pi, beta, q, batch["obs"], key)
    np.testing.assert_allclose(info["q_pi"], q_ref, rtol=1e-5)
    np.testing.assert_allclose(info["kl"], kl_ref, rtol=1e-5)
    np.testing.assert_allclose(loss, -q_ref + 0.5 * kl_ref, rtol=1e-5)


def test_revkl_q_single_uses_one_separate_sample():
    cfg = make_config("onestep-revkl", hidden=(8,), alpha=0.5, revkl_q="single")
    pi, beta, q, batch = _nets(cfg)
    key = jax.random.PRNGKey(7)
    loss, info = policy_loss(pi, batch, key, step_config(cfg), q, beta, 0.5)
    k_kl, k_q = jax.random.split(key)
    q_ref, kl_ref = _by_hand(cfg, pi, beta, q, batch["obs"], k_kl, k_q)
    np.testing.assert_allclose(info["q_pi"], q_ref, rtol=1e-5)
    np.testing.assert_allclose(info["kl"], kl_ref, rtol=1e-5)
    np.testing.assert_allclose(loss, -q_ref + 0.5 * kl_ref, rtol=1e-5)
    shared, _ = _by_hand(cfg, pi, beta, q, batch["obs"], k_kl)
    assert abs(q_ref - shared) > 1e-6  # a different estimate of E_pi Q


def _episode_data():
    # two episodes: steps 0-2 end in a terminal, steps 3-5 are cut off by a time-out
    obs = np.arange(6, dtype=np.float32)[:, None]
    act = np.linspace(-0.5, 0.5, 6, dtype=np.float32)[:, None]
    rew = np.array([0, 0, 1, 0, 0, 2], np.float32)
    term = np.array([0, 0, 1, 0, 0, 0], bool)
    tout = np.array([0, 0, 0, 0, 0, 1], bool)
    return make_dataset(obs, act, rew, term, tout, next_observations=obs + 1)


def test_time_outs_are_kept_by_default_and_dropped_on_request():
    ds = _episode_data()
    assert make_config("onestep-revkl").drop_timeouts is False
    kept = device_data(ds)
    np.testing.assert_array_equal(kept["bc_idx"], np.arange(6))  # BC and policy steps
    np.testing.assert_array_equal(kept["pi_idx"], np.arange(6))  # next state known
    np.testing.assert_array_equal(kept["sarsa_idx"], [0, 1, 2, 3, 4])  # no next action
    dropped = device_data(ds, drop_timeouts=True)
    for name in ("bc_idx", "pi_idx", "sarsa_idx"):
        np.testing.assert_array_equal(dropped[name], [0, 1, 2, 3, 4])
    only_timeouts = make_dataset(ds.observations[:2], ds.actions[:2], ds.rewards[:2],
                                 np.zeros(2, bool), np.ones(2, bool))  # fmt: skip
    with pytest.raises(InputError, match="drop_timeouts"):
        device_data(only_timeouts, drop_timeouts=True)


def test_fit_runs_with_the_authors_choices():
    ds = _episode_data()
    cfg = make_config("iterative-revkl", hidden=(8,), batch_size=8, bc_steps=10, q_steps=10,
                      pi_steps=10, log_every=10, revkl_q="single", drop_timeouts=True)  # fmt: skip
    result = fit(jax.random.PRNGKey(0), ds, cfg)
    losses = [v for h in result.history for k, v in h.items() if k not in ("phase", "step")]
    assert losses and np.all(np.isfinite(losses))
    assert {h["phase"] for h in result.history} == {"bc", "q_beta", "iterative"}


@pytest.mark.parametrize(
    ("override", "match"),
    [({"revkl_q": "one"}, "revkl_q"), ({"drop_timeouts": "yes"}, "drop_timeouts")],
)
def test_bad_departure_options_name_the_argument(override, match):
    with pytest.raises(InputError, match=match):
        make_config("onestep-revkl", **override)
