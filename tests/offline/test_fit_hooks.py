"""Fit hooks and the per-policy helpers of the offline experiments: when a hook records,
what it records, and the evaluation, scoring and diagnosis pieces against references
computed by hand or from the functions they compose."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import act, collect, fit, make_config, make_dataset, q_apply
from frugalrl.offline.bc import policy_init, policy_sample
from frugalrl.offline.diagnostics import (
    behaviour_heldout,
    collect_batched,
    diagnose_policy,
    fit_q_pi,
    kl_to_behaviour,
    monte_carlo_q_batched,
    policy_sampler,
    summarize_diagnoses,
    tracked_pairs,
)
from frugalrl.offline.evaluation import (
    Rollouts,
    evaluate_fit,
    first_step_q_errors,
    rollout_returns,
)
from frugalrl.offline.fqe import q_init
from frugalrl.offline.hooks import EveryHook, chain_hooks, diagnosis_hook, score_hook
from frugalrl.offline.scores import mean_score

ENV = "InvertedPendulum-v5"
TINY = dict(hidden=(8,), batch_size=16, log_every=3, bc_steps=6, q_steps=6, pi_steps=10)


def _toy_dataset():
    rng = np.random.default_rng(0)
    n = 64
    obs = rng.normal(size=(n, 4)).astype(np.float32)
    acts = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
    terminals = np.zeros(n, bool)
    terminals[9::10] = True
    return make_dataset(obs, acts, -np.abs(acts[:, 0]), terminals, np.zeros(n, bool))


def test_every_hook_records_at_each_multiple_passed_and_stops_at_until():
    hook = EveryHook(4, lambda d, p, q: (d, p, q), until=10)
    for done in (2, 4, 6, 8, 10, 12):
        hook(done, f"pi{done}", f"q{done}")
    assert hook.rows == [(4, (4, "pi4", "q4")), (8, (8, "pi8", "q8"))]
    # chunks longer than `every`: one row per call that passes a multiple
    long = EveryHook(2, lambda d, p, q: d)
    for done in (5, 10, 11):
        long(done, None, None)
    assert long.rows == [(5, 5), (10, 10)]  # 11 // 2 == 10 // 2
    with pytest.raises(InputError, match="every"):
        EveryHook(0, lambda d, p, q: d)


def test_chain_hooks_calls_each_in_order():
    calls = []
    hook = chain_hooks(
        lambda d, p, q: calls.append(("a", d)), lambda d, p, q: calls.append(("b", d))
    )
    hook(3, None, None)
    hook(6, None, None)
    assert calls == [("a", 3), ("b", 3), ("a", 6), ("b", 6)]


def test_every_hook_in_fit_sees_the_chunk_ends():
    """log_every 3 and 10 policy steps: chunks end at 3, 6, 9, 10; every 4 passes 4 by 6
    and 8 by 9; 10 is the final policy (until)."""
    ds = _toy_dataset()
    cfg = make_config("iterative-revkl", **TINY)
    seen = []
    hook = EveryHook(4, lambda d, p, q: d, until=cfg.pi_steps)
    result = fit(jax.random.PRNGKey(0), ds, cfg,
                 critic_checkpoint=chain_hooks(hook, lambda d, p, q: seen.append(d)))  # fmt: skip
    assert seen == [3, 6, 9, 10] and hook.rows == [(6, 6), (9, 9)]
    # a hook does not change the fit
    plain = fit(jax.random.PRNGKey(0), ds, cfg)
    for a, b in zip(jax.tree.leaves(plain.policy), jax.tree.leaves(result.policy), strict=True):
        np.testing.assert_array_equal(a, b)


def test_mean_score_by_hand():
    assert mean_score([0.0, 10.0], ref_min=0.0, ref_max=20.0) == 25.0  # (0 + 50) / 2
    assert mean_score(np.array([-10.0]), ref_min=-10.0, ref_max=30.0) == 0.0
    with pytest.raises(InputError, match="ref_max"):
        mean_score([1.0], ref_min=1.0, ref_max=1.0)


def _constant_q(value):
    """Q params with every weight 0 and output bias ``value``: Q(s, a) = value."""
    params = q_init(jax.random.PRNGKey(0), 4, 1, make_config("onestep-revkl", hidden=(8,)).q)
    zero = jax.tree.map(jnp.zeros_like, params)
    zero[-1]["b"] = jnp.full_like(zero[-1]["b"], value)
    return zero


def test_first_step_q_errors_by_hand():
    q = _constant_q(3.0)
    roll = Rollouts(returns=np.zeros(2), discounted=np.array([1.0, 5.5]),
                    first_obs=np.zeros((2, 4), np.float32),
                    first_actions=np.zeros((2, 1), np.float32), lengths=np.ones(2))  # fmt: skip
    np.testing.assert_allclose(first_step_q_errors(q, roll), [2.0, -2.5])
    np.testing.assert_allclose(np.asarray(q_apply(q, jnp.ones((1, 4)), jnp.ones((1, 1)))), 3.0)


def test_summarize_diagnoses_by_hand():
    rows = [
        (4, {"kl": 0.5, "q_mc": np.array([1.0, 3.0]), "train": np.array([1.0, -1.0]),
             "heldout": np.array([2.0, 0.0])}),
        (10, {"kl": 0.25, "q_mc": np.array([2.0, 4.0]), "train": np.array([3.0, 1.0]),
              "heldout": np.array([0.0, -2.0])}),
    ]  # fmt: skip
    m = summarize_diagnoses(rows, curve=True)
    assert m["diag_steps"] == [4.0, 10.0] and m["kl_curve"] == [0.5, 0.25]
    assert m["mse_curve"] == [1.0, 5.0] and m["overest_curve"] == [0.0, 2.0]
    assert m["mc_q"] == 3.0 and m["train_q_errors"] == [3.0, 1.0]
    assert m["train_overest"] == 2.0 and m["train_mse"] == 5.0
    assert m["heldout_q_errors"] == [0.0, -2.0]
    assert m["heldout_overest"] == -1.0 and m["heldout_mse"] == 2.0
    assert m["heldout_mse_curve"] == [2.0, 2.0]
    no_curve = summarize_diagnoses(rows, curve=False)
    assert "heldout_mse_curve" not in no_curve and no_curve["heldout_mse"] == 2.0
    del rows[0][1]["heldout"]  # a checkpoint without one: no curve, the final one stays
    assert "heldout_mse_curve" not in summarize_diagnoses(rows, curve=True)
    del rows[1][1]["heldout"]
    assert "heldout_mse" not in summarize_diagnoses(rows, curve=True)


def test_policy_sampler_clips_the_policy_samples():
    cfg = make_config("onestep-revkl", hidden=(8,)).policy
    params = policy_init(jax.random.PRNGKey(1), 4, 1, cfg)
    obs = np.random.default_rng(0).normal(size=(5, 4)).astype(np.float32)
    k = jax.random.PRNGKey(2)
    got = policy_sampler(params, cfg)(obs, k)
    raw = np.asarray(policy_sample(k, params, jnp.asarray(obs), cfg))
    assert isinstance(got, np.ndarray)
    assert np.all(np.abs(got) <= 1.0)
    # one jitted call against the eager ops: XLA may fuse them differently (1 ulp on
    # some CPUs), so equal up to float32 rounding
    np.testing.assert_allclose(got, np.clip(raw, -1.0, 1.0), rtol=1e-6, atol=1e-6)


def test_tracked_pairs_and_behaviour_heldout():
    ds = collect(ENV, lambda o, k: np.zeros(1, np.float32), 30, seed=0)
    pairs = tracked_pairs(ds, np.array([3, 0, 7]))
    np.testing.assert_array_equal(np.asarray(pairs.obs), ds.observations[[3, 0, 7]])
    np.testing.assert_array_equal(pairs.actions, ds.actions[[3, 0, 7]])
    np.testing.assert_array_equal(pairs.qpos, ds.extras["infos/qpos"][[3, 0, 7]])
    np.testing.assert_array_equal(pairs.qvel, ds.extras["infos/qvel"][[3, 0, 7]])
    with pytest.raises(InputError, match="MuJoCo states"):
        tracked_pairs(_toy_dataset(), np.array([0]))
    cfg = make_config("onestep-revkl", hidden=(8,)).policy
    beta = policy_init(jax.random.PRNGKey(1), 4, 1, cfg)
    k = jax.random.PRNGKey(3)
    got = behaviour_heldout(k, ENV, beta, cfg, 20, seed=4)
    ref = collect_batched(ENV, policy_sampler(beta, cfg), 20, key=k, seed=4)
    np.testing.assert_array_equal(got.observations, ref.observations)
    np.testing.assert_array_equal(got.actions, ref.actions)
    assert got.metadata["policy"] == "beta_hat"


def test_evaluate_fit_and_score_hook_are_the_policy_mean_rollouts():
    ds = collect(ENV, lambda o, k: np.zeros(1, np.float32), 40, seed=0)
    cfg = make_config("onestep-revkl", **TINY)
    result = fit(jax.random.PRNGKey(0), ds, cfg)
    k = jax.random.PRNGKey(5)
    roll = evaluate_fit(result, cfg, ENV, 2, key=k, seed=7)
    ref = rollout_returns(lambda o: np.asarray(act(result, jnp.asarray(o), cfg, k)), ENV, 2, seed=7)
    np.testing.assert_array_equal(roll.returns, ref.returns)
    np.testing.assert_array_equal(roll.first_actions, ref.first_actions)
    hook = score_hook(4, cfg.pi_steps, beta=result.beta, cfg=cfg, env_id=ENV, episodes=2,
                      key=k, seed=7, ref_min=0.0, ref_max=100.0)  # fmt: skip
    hook(5, result.policy, result.q)
    assert hook.rows[0][0] == 5  # a score of 100 per 100 of return:
    assert hook.rows[0][1] == pytest.approx(float(np.mean(ref.returns)), rel=1e-12)


def test_diagnose_policy_composes_kl_monte_carlo_and_an_independent_q():
    ds = collect(ENV, lambda o, k: np.zeros(1, np.float32), 40, seed=0)
    cfg = make_config("iterative-revkl", **TINY)
    result = fit(jax.random.PRNGKey(0), ds, cfg)
    pairs = tracked_pairs(ds, np.array([1, 8]))
    kl_obs = jnp.asarray(ds.observations[:10])
    k = jax.random.PRNGKey(9)
    args = dict(env_id=ENV, beta_params=result.beta, cfg=cfg, kl_obs=kl_obs, pairs=pairs,
                rollouts=1, horizon=5, seed=3, heldout_steps=3)  # fmt: skip
    row = diagnose_policy(k, pi_params=result.policy, q_params=result.q, heldout=ds, **args)
    kl = kl_to_behaviour(jax.random.fold_in(k, 0), result.policy, result.beta, kl_obs, cfg.policy)
    q_mc = monte_carlo_q_batched(ENV, policy_sampler(result.policy, cfg.policy), pairs.qpos,
                                 pairs.qvel, pairs.actions, key=jax.random.fold_in(k, 1),
                                 rollouts=1, gamma=cfg.q.gamma, horizon=5, seed=3)  # fmt: skip
    q_ind = fit_q_pi(jax.random.fold_in(k, 2), ds, result.policy, cfg, 3)
    a = jnp.asarray(pairs.actions)
    assert row["kl"] == float(kl)
    np.testing.assert_array_equal(row["q_mc"], q_mc)
    np.testing.assert_array_equal(row["train"], np.asarray(q_apply(result.q, pairs.obs, a)) - q_mc)
    np.testing.assert_array_equal(row["heldout"], np.asarray(q_apply(q_ind, pairs.obs, a)) - q_mc)
    other = diagnose_policy(k, pi_params=result.policy, q_params=result.q,
                            kl_key=jax.random.PRNGKey(1), **args)  # fmt: skip
    assert "heldout" not in other and other["kl"] != row["kl"]
    # the hook: the row at `done` policy steps uses fold_in(key, done)
    hook = diagnosis_hook(k, 4, cfg.pi_steps, heldout=None, **args)
    hook(6, result.policy, result.q)
    want = diagnose_policy(jax.random.fold_in(k, 6), pi_params=result.policy, q_params=result.q,
                           **args)  # fmt: skip
    assert hook.rows[0][0] == 6 and hook.rows[0][1]["kl"] == want["kl"]
    np.testing.assert_array_equal(hook.rows[0][1]["train"], want["train"])
