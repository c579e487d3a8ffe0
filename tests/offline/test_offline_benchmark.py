"""The offline benchmark of one dataset and seed: the shared fit and one policy's
measurements, against the functions they compose."""

from dataclasses import replace

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import collect, fit, kl_to_behaviour, make_config, make_dataset
from frugalrl.offline.benchmark import DiagnosisPlan, fit_and_measure, fit_shared
from frugalrl.offline.diagnostics import behaviour_heldout, tracked_pairs
from frugalrl.offline.evaluation import evaluate_fit, first_step_q_errors
from frugalrl.offline.scores import mean_score

ENV = "InvertedPendulum-v5"
TINY = dict(hidden=(8,), batch_size=16, log_every=3, bc_steps=6, q_steps=6, pi_steps=10)


@pytest.fixture(scope="module")
def data():
    return collect(ENV, lambda o, k: np.zeros(1, np.float32), 40, seed=0)


def _leaves_equal(a, b):
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_fit_shared_draws_from_the_seed(data):
    base_cfg = make_config("onestep-easybcq", M=4, **TINY)
    shared = fit_shared(data, ENV, base_cfg, 2, ref_min=1.0, ref_max=9.0, kl_states=12,
                        mc_pairs=3, heldout_steps=48)  # fmt: skip
    key = jax.random.PRNGKey(2)
    base = fit(key, data, base_cfg)
    _leaves_equal(shared.base.beta, base.beta)
    _leaves_equal(shared.base.q_beta, base.q_beta)
    rng = np.random.default_rng(2)  # the KL states first, then the pairs
    np.testing.assert_array_equal(
        np.asarray(shared.kl_obs), data.observations[rng.choice(data.size, 12, replace=False)]
    )
    pairs = tracked_pairs(data, rng.choice(data.size, 3, replace=False))
    np.testing.assert_array_equal(shared.pairs.qpos, pairs.qpos)
    heldout = behaviour_heldout(jax.random.fold_in(key, 5000), ENV, base.beta, base_cfg.policy,
                                48, seed=52_000)  # fmt: skip
    np.testing.assert_array_equal(shared.heldout.observations, heldout.observations)
    assert (shared.eval_seed, shared.ref_min, shared.ref_max) == (30_000, 1.0, 9.0)
    bare = fit_shared(data, ENV, base_cfg, 2, ref_min=1.0, ref_max=9.0, kl_states=1000)
    assert bare.pairs is None and bare.heldout is None and bare.kl_obs.shape[0] == data.size


def test_fit_shared_refuses_bad_input(data):
    cfg = make_config("bc", **TINY)
    refs = dict(ref_min=0.0, ref_max=1.0)
    for bad, name in ((dict(kl_states=0), "kl_states"), (dict(mc_pairs=-1), "mc_pairs"),
                      (dict(heldout_steps=0), "heldout_steps")):  # fmt: skip
        with pytest.raises(InputError, match=name):
            fit_shared(data, ENV, cfg, 0, **refs, **bad)
    rng = np.random.default_rng(0)
    no_states = make_dataset(rng.normal(size=(20, 4)).astype(np.float32),
                             rng.uniform(-1, 1, (20, 1)).astype(np.float32), np.zeros(20),
                             np.zeros(20, bool), np.zeros(20, bool))  # fmt: skip
    with pytest.raises(InputError, match="MuJoCo states"):
        fit_shared(no_states, ENV, cfg, 0, **refs, mc_pairs=2)


def test_fit_and_measure_composes_fit_evaluation_and_kl(data):
    shared = fit_shared(data, ENV, make_config("onestep-easybcq", M=4, **TINY), 1,
                        ref_min=0.0, ref_max=50.0, kl_states=10)  # fmt: skip
    cfg = make_config("onestep-revkl", alpha=1.0, **TINY)
    got = fit_and_measure(shared, cfg, 3, episodes=2, curve_every=4)
    result = fit(shared.key, data, cfg, warm_start=shared.base)
    roll = evaluate_fit(result, cfg, ENV, 2, key=jax.random.fold_in(shared.key, 1003),
                        seed=shared.eval_seed)  # fmt: skip
    assert got["return"] == float(roll.returns.mean())
    assert got["score"] == mean_score(roll.returns, ref_min=0.0, ref_max=50.0)
    assert got["q_minus_mc"] == first_step_q_errors(result.q, roll).tolist()
    kl = kl_to_behaviour(jax.random.fold_in(shared.key, 2003), result.policy, result.beta,
                         shared.kl_obs, cfg.policy)  # fmt: skip
    assert got["kl"] == float(kl)
    # chunks of 3 steps end at 3, 6, 9, 10: the curve passes 4 by 6 and 8 by 9, then the end
    assert got["curve_steps"] == [6.0, 9.0, 10.0] and got["curve_score"][-1] == got["score"]
    assert "diag_steps" not in got and "d4rl_score" not in got  # no D4RL reference
    bc = fit_and_measure(shared, make_config("bc", **TINY), 0, episodes=2, curve_every=4,
                         diagnosis=DiagnosisPlan(every=4))  # fmt: skip
    assert set(bc) == {"return", "score"}  # no Q, no policy of its own


def test_fit_and_measure_diagnoses_with_a_plan(data):
    shared = fit_shared(data, ENV, make_config("onestep-easybcq", M=4, **TINY), 0,
                        ref_min=0.0, ref_max=50.0, kl_states=10, mc_pairs=2,
                        heldout_steps=48)  # fmt: skip
    cfg = make_config("iterative-revkl", alpha=1.0, **TINY)
    plan = DiagnosisPlan(every=4, rollouts=1, horizon=5, heldout_q_steps=3)

    def measure(diagnosis):
        return fit_and_measure(shared, cfg, 1, episodes=1, curve_every=100, diagnosis=diagnosis)

    final_only = measure(replace(plan, heldout_final=True))
    assert final_only["diag_steps"] == [6.0, 9.0, 10.0] and final_only["curve_steps"] == [10.0]
    assert final_only["kl_curve"][-1] == final_only["kl"]
    assert len(final_only["heldout_q_errors"]) == 2 and "heldout_mse_curve" not in final_only
    curve = measure(replace(plan, heldout_curve=True))
    assert len(curve["heldout_mse_curve"]) == 3
    assert curve["heldout_mse"] == pytest.approx(curve["heldout_mse_curve"][-1])
    assert curve["heldout_q_errors"] == final_only["heldout_q_errors"]  # same keys, same fits
    plain = measure(plan)
    assert "heldout_q_errors" not in plain and plain["train_q_errors"] == curve["train_q_errors"]
    assert plain["score"] == curve["score"]  # diagnosing draws no key of the policy's own
    with pytest.raises(InputError, match="every"):
        DiagnosisPlan(every=0)
    with pytest.raises(InputError, match="rollouts"):
        DiagnosisPlan(every=1, rollouts=0)


def test_has_d4rl_reference_is_task_family_without_the_error():
    from frugalrl.offline.scores import has_d4rl_reference, task_family

    assert has_d4rl_reference("Hopper-v5") and has_d4rl_reference("mujoco/walker2d/expert-v0")
    assert task_family("halfcheetah-medium-v2") == "halfcheetah"
    assert not has_d4rl_reference(ENV)
    with pytest.raises(InputError, match="env"):
        task_family(ENV)
