"""Offline improvement operators as values: the registry, each operator's policy loss and
action rule against numpy, and a new operator defined here, registered and run end to end."""

from dataclasses import replace
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import (
    ALGOS,
    OPERATORS,
    SWEEPS,
    LossContext,
    OfflineAgent,
    OfflineConfig,
    Operator,
    PolicyConfig,
    fit,
    get_operator,
    make_config,
    make_dataset,
    policy_init,
    policy_log_prob,
    q_apply,
    q_init,
    register_operator,
    unregister_operator,
)
from frugalrl.offline.bc import policy_sample
from frugalrl.offline.drivers import act, policy_loss, step_config
from frugalrl.offline.fqe import QConfig

# --- numpy references ------------------------------------------------------------------


def _np_mlp(params, x):
    x = np.asarray(x, np.float64)
    for layer in params[:-1]:
        x = np.maximum(x @ np.asarray(layer["w"], np.float64) + np.asarray(layer["b"]), 0.0)
    return x @ np.asarray(params[-1]["w"], np.float64) + np.asarray(params[-1]["b"])


def _np_head(params, obs, cfg):
    out = _np_mlp(params, obs)
    d = out.shape[-1] // 2
    lo, hi = cfg.log_std_min, cfg.log_std_max
    return np.tanh(out[..., :d]), lo + 0.5 * (hi - lo) * (np.tanh(out[..., d:]) + 1.0)


def _np_log_prob(params, obs, a, cfg):
    """Diagonal Gaussian log-density (``dist="normal"``), summed over action dims."""
    mu, log_std = _np_head(params, obs, cfg)
    z = (np.asarray(a, np.float64) - mu) / np.exp(log_std)
    return np.sum(-0.5 * z**2 - log_std - 0.5 * np.log(2 * np.pi), axis=-1)


def _np_sample(params, obs, cfg, eps):
    mu, log_std = _np_head(params, obs, cfg)
    return mu + np.exp(log_std) * np.asarray(eps, np.float64)


def _np_q(params, obs, a):
    a = np.asarray(a, np.float64)
    obs = np.broadcast_to(np.asarray(obs, np.float64), a.shape[:-1] + obs.shape[-1:])
    return _np_mlp(params, np.concatenate([obs, a], axis=-1))[..., 0]


# --- a new operator: Q-filtered behaviour cloning ----------------------------------------


def qfbc_loss(params, batch, key, ctx: LossContext, strength):
    """Imitate the logged actions whose advantage ``Q(s, a) - V_hat(s)`` exceeds the
    margin ``strength`` (``V_hat`` = mean Q over ``n_samples`` samples of beta_hat)."""
    obs, a = batch["obs"], batch["act"]
    a_b = policy_sample(key, ctx.beta, obs, ctx.policy, n=ctx.n_samples)
    adv = q_apply(ctx.q, obs, a) - jnp.mean(q_apply(ctx.q, obs, a_b), axis=0)
    keep = jax.lax.stop_gradient((adv > strength).astype(jnp.float32))
    lp = policy_log_prob(params, obs, a, ctx.policy)
    return -jnp.sum(keep * lp) / jnp.maximum(jnp.sum(keep), 1.0), {"kept": jnp.mean(keep)}


QFBC = Operator(
    "qfbc", "Q-filtered BC: imitate the logged actions of positive advantage",
    policy_loss=qfbc_loss, hyper="margin", default=0.0, sweep=(-0.1, 0.0, 0.1), lower=None,
)  # fmt: skip


@pytest.fixture
def qfbc():
    register_operator(QFBC)
    try:
        yield QFBC
    finally:
        unregister_operator("qfbc")


def _bandit_data(n=256, seed=0):
    """One-step episodes: reward -(a - 0.5)^2, behaviour uniform on [-1, 1]."""
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, 2)).astype(np.float32)
    a = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
    return make_dataset(obs, a, -((a[:, 0] - 0.5) ** 2), np.ones(n, bool), np.zeros(n, bool))


TINY = dict(hidden=(16, 16), batch_size=32, log_every=50, bc_steps=200, q_steps=300,
            pi_steps=100, multi_q_steps=50)  # fmt: skip


# --- the registry ------------------------------------------------------------------------


def test_builtin_operators_give_the_same_algorithms_and_sweeps():
    assert list(OPERATORS)[:4] == ["bc", "easybcq", "revkl", "expweight"]
    assert list(ALGOS.items()) == [  # the table (and its order) before operators were values
        ("bc", ("bc", "bc")),
        ("onestep-easybcq", ("onestep", "easybcq")),
        ("onestep-revkl", ("onestep", "revkl")),
        ("onestep-expweight", ("onestep", "expweight")),
        ("multistep-revkl", ("multistep", "revkl")),
        ("multistep-expweight", ("multistep", "expweight")),
        ("iterative-revkl", ("iterative", "revkl")),
        ("iterative-expweight", ("iterative", "expweight")),
    ]
    assert dict(SWEEPS) == {
        "revkl": ("alpha", (0.03, 0.1, 0.3, 1.0, 3.0, 10.0)),
        "easybcq": ("M", (2, 5, 10, 20, 50, 100)),
        "expweight": ("temperature", (0.1, 0.3, 1.0, 3.0, 10.0, 30.0)),
    }
    cfg = OfflineConfig()
    # the config fields' defaults are the operators' defaults, read through the operator
    assert (cfg.alpha, cfg.M, cfg.temperature) == (1.0, 10, 1.0)
    assert cfg.op is get_operator("revkl") and cfg.hyper_value == 1.0
    assert make_config("onestep-easybcq", M=3).hyper_value == 3
    assert make_config("onestep-expweight", temperature=3.0).hyper_value == 3.0
    assert make_config("bc").hyper_value is None
    assert [get_operator(n).improves for n in OPERATORS][:4] == [False, False, True, True]


def test_unknown_operators_and_algos_name_the_argument_with_close_matches():
    with pytest.raises(InputError, match=r"operator: unknown operator 'revk' \(did you mean revkl"):
        get_operator("revk")
    with pytest.raises(InputError, match="^operator: .*expweight"):
        OfflineConfig(operator="expweigth")
    with pytest.raises(InputError, match=r"algo: .*did you mean onestep-revkl"):
        make_config("onestep-revk")
    with pytest.raises(InputError, match="operator: easybcq goes with the onestep driver only"):
        OfflineConfig(driver="iterative", operator="easybcq")
    with pytest.raises(InputError, match="operator: bc goes with the bc driver"):
        OfflineConfig(driver="onestep", operator="bc")
    with pytest.raises(InputError, match="operator: revkl goes with"):
        OfflineConfig(driver="bc", operator="revkl")
    with pytest.raises(InputError, match="M: must be an integer"):
        make_config("onestep-easybcq", M=2.5)


def test_operator_definitions_are_checked():
    with pytest.raises(InputError, match="name"):
        Operator("Bad-Name", "x")
    with pytest.raises(InputError, match="drivers: .*trains no policy"):
        Operator("nopolicy", "x", drivers=("onestep", "iterative"))
    with pytest.raises(InputError, match="drivers"):
        Operator("typo", "x", policy_loss=qfbc_loss, drivers=("onestpe",))
    with pytest.raises(InputError, match="default"):
        Operator("nodefault", "x", policy_loss=qfbc_loss, hyper="beta")
    with pytest.raises(InputError, match="beta: must be > 0"):
        Operator("neg", "x", policy_loss=qfbc_loss, hyper="beta", default=1.0, sweep=(-1.0,))
    with pytest.raises(InputError, match="hyper"):
        Operator("nohyper", "x", policy_loss=qfbc_loss, sweep=(1.0,))
    with pytest.raises(InputError, match="op: the name 'revkl' is registered already"):
        register_operator(replace(get_operator("revkl"), summary="another"))
    with pytest.raises(InputError, match="built-in"):
        unregister_operator("revkl")
    with pytest.raises(InputError, match="op: expected an Operator"):
        register_operator("revkl")  # type: ignore[arg-type]


def test_registering_adds_algorithms_sweeps_and_config_by_name(qfbc):
    assert get_operator("qfbc") is qfbc
    assert register_operator(qfbc) is qfbc  # the same value again: nothing changes
    assert {a for a, (_, op) in ALGOS.items() if op == "qfbc"} == {
        "onestep-qfbc", "multistep-qfbc", "iterative-qfbc"}  # fmt: skip
    assert SWEEPS["qfbc"] == ("margin", (-0.1, 0.0, 0.1))
    cfg = make_config("onestep-qfbc", margin=-0.05, **TINY)
    assert cfg.hypers == (("margin", -0.05),) and cfg.hyper_value == -0.05
    assert make_config("onestep-qfbc").hyper_value == 0.0  # the operator's default
    with pytest.raises(InputError, match="hypers: 'alpha' is not a hyperparameter of qfbc"):
        OfflineConfig(operator="qfbc", hypers=(("alpha", 1.0),))
    with pytest.raises(InputError, match="hypers: 'margin' is not a hyperparameter of revkl"):
        OfflineConfig(operator="revkl", hypers=(("margin", 1.0),))
    with pytest.raises(InputError, match="margin: must be finite"):
        make_config("onestep-qfbc", margin=float("nan"))
    with pytest.raises(InputError, match="margin: not an OfflineConfig field"):
        make_config("onestep-revkl", margin=0.1)
    # another operator of the same name needs replace=True
    other = replace(qfbc, summary="a second Q-filter")
    with pytest.raises(InputError, match="registered already"):
        register_operator(other)
    assert register_operator(other, replace=True) is other
    register_operator(qfbc, replace=True)


def test_unregistering_removes_the_algorithms():
    register_operator(QFBC)
    unregister_operator("qfbc")
    assert "qfbc" not in OPERATORS and "onestep-qfbc" not in ALGOS and "qfbc" not in SWEEPS
    with pytest.raises(InputError, match="algo: .*got 'onestep-qfbc'"):
        make_config("onestep-qfbc")
    with pytest.raises(InputError, match="operator: unknown operator 'qfbc'"):
        OfflineConfig(operator="qfbc")


# --- each operator's policy loss and action rule against numpy --------------------------


def _nets(n_samples=5, revkl_q="shared"):
    policy = PolicyConfig(hidden=(8,), dist="normal")
    q_cfg = QConfig(hidden=(8,))
    pi = policy_init(jax.random.PRNGKey(0), 2, 1, policy)
    beta = policy_init(jax.random.PRNGKey(1), 2, 1, policy)
    q = q_init(jax.random.PRNGKey(2), 2, 1, q_cfg)
    obs = jax.random.normal(jax.random.PRNGKey(3), (16, 2))
    act_ = jax.random.uniform(jax.random.PRNGKey(4), (16, 1), minval=-1, maxval=1)
    batch = {"obs": obs, "act": act_}
    ctx = LossContext(q, beta, policy, n_samples, 1.5, revkl_q)
    return pi, batch, ctx


@pytest.mark.parametrize("revkl_q", ["shared", "single"])
def test_reverse_kl_policy_loss_matches_numpy(revkl_q):
    pi, batch, ctx = _nets(revkl_q=revkl_q)
    key, alpha = jax.random.PRNGKey(7), 0.3
    loss, info = get_operator("revkl").policy_loss(pi, batch, key, ctx, jnp.float32(alpha))
    obs = np.asarray(batch["obs"])
    k_kl, k_q = jax.random.split(key) if revkl_q == "single" else (key, key)
    a = _np_sample(pi, obs, ctx.policy, jax.random.normal(k_kl, (5, 16, 1)))
    a_q = a if revkl_q == "shared" else _np_sample(
        pi, obs, ctx.policy, jax.random.normal(k_q, (1, 16, 1)))  # fmt: skip
    kl = np.mean(_np_log_prob(pi, obs, a, ctx.policy) - _np_log_prob(ctx.beta, obs, a, ctx.policy))
    q_pi = np.mean(_np_q(ctx.q, obs, a_q))
    np.testing.assert_allclose(loss, -q_pi + alpha * kl, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(info["kl"], kl, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(info["q_pi"], q_pi, rtol=1e-4, atol=1e-6)


def test_exp_weighted_policy_loss_matches_numpy():
    pi, batch, ctx = _nets()
    key, tau = jax.random.PRNGKey(8), 20.0  # large enough that some weights hit the clip
    loss, info = get_operator("expweight").policy_loss(pi, batch, key, ctx, jnp.float32(tau))
    obs, a = np.asarray(batch["obs"]), np.asarray(batch["act"])
    a_b = _np_sample(ctx.beta, obs, ctx.policy, jax.random.normal(key, (5, 16, 1)))
    v_hat = np.mean(_np_q(ctx.q, obs, a_b), axis=0)
    w = np.minimum(np.exp(tau * (_np_q(ctx.q, obs, a) - v_hat)), ctx.weight_clip)
    assert 0 < np.sum(w == ctx.weight_clip) < w.size
    ref = -np.mean(w * _np_log_prob(pi, obs, a, ctx.policy))
    np.testing.assert_allclose(loss, ref, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(info["weight_mean"], np.mean(w), rtol=1e-4)
    np.testing.assert_allclose(info["weight_max"], np.max(w), rtol=1e-4)


def test_new_operator_policy_loss_matches_numpy_and_goes_through_the_driver(qfbc):
    pi, batch, ctx = _nets()
    key, margin = jax.random.PRNGKey(9), 0.01
    loss, info = qfbc.policy_loss(pi, batch, key, ctx, jnp.float32(margin))
    obs, a = np.asarray(batch["obs"]), np.asarray(batch["act"])
    a_b = _np_sample(ctx.beta, obs, ctx.policy, jax.random.normal(key, (5, 16, 1)))
    keep = (_np_q(ctx.q, obs, a) - np.mean(_np_q(ctx.q, obs, a_b), axis=0)) > margin
    assert 0 < keep.sum() < keep.size
    ref = -np.sum(keep * _np_log_prob(pi, obs, a, ctx.policy)) / keep.sum()
    np.testing.assert_allclose(loss, ref, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(info["kept"], keep.mean(), rtol=1e-6)
    # the driver's policy_loss hands the same context to the operator
    cfg = replace(make_config("onestep-qfbc", margin=margin, hidden=(8,), n_samples=5,
                              weight_clip=1.5), policy=ctx.policy)  # fmt: skip
    got, _ = policy_loss(pi, batch, key, step_config(cfg), ctx.q, ctx.beta, jnp.float32(margin))
    np.testing.assert_array_equal(got, loss)


def test_operators_without_a_loss_act_with_beta_hat_and_q():
    """BC acts with the policy mean; Easy BCQ with the argmax of Q over M samples."""
    pi, batch, ctx = _nets()
    obs = batch["obs"]
    nets = type("Nets", (), {"beta": ctx.beta, "policy": pi, "q": ctx.q})()
    for name in ("bc", "easybcq"):
        assert get_operator(name).policy_loss is None
    mu, _ = _np_head(pi, np.asarray(obs), ctx.policy)
    got = get_operator("bc").act(nets, obs, jax.random.PRNGKey(0), None, ctx.policy, True)
    np.testing.assert_allclose(got, np.clip(mu, -1, 1), rtol=1e-5, atol=1e-6)
    key = jax.random.PRNGKey(5)
    got = get_operator("easybcq").act(nets, obs, key, 4, ctx.policy, True)
    cand = _np_sample(ctx.beta, np.asarray(obs), ctx.policy, jax.random.normal(key, (4, 16, 1)))
    best = np.argmax(_np_q(ctx.q, np.asarray(obs), cand), axis=0)
    np.testing.assert_allclose(got, cand[best, np.arange(16)], rtol=1e-5, atol=1e-6)
    assert get_operator("easybcq").random_act and not get_operator("revkl").random_act


# --- end to end through the drivers, the agent and the experiment ------------------------


@pytest.mark.parametrize("algo", ["onestep-qfbc", "multistep-qfbc", "iterative-qfbc"])
def test_new_operator_trains_through_every_driver(qfbc, algo):
    ds, key = _bandit_data(), jax.random.PRNGKey(0)
    cfg = make_config(algo, margin=0.0, **TINY)
    result = fit(key, ds, cfg)
    pi_rows = [h for h in result.history if h["phase"] not in ("bc", "q_beta")]
    assert pi_rows and all(0.0 < h["kept"] < 1.0 for h in pi_rows if "kept" in h)
    assert any("kept" in h for h in pi_rows)
    pairs = zip(jax.tree.leaves(result.policy), jax.tree.leaves(result.beta), strict=True)
    assert any(not np.allclose(a, b) for a, b in pairs)
    a = np.asarray(act(result, ds.observations[:8], cfg))
    assert a.shape == (8, 1) and np.all(np.abs(a) <= 1)
    # warm-starting from beta_hat and Q^beta gives the same policy as a fresh fit
    warm = fit(key, ds, cfg, warm_start=result)
    for x, y in zip(jax.tree.leaves(warm.policy), jax.tree.leaves(result.policy), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6)


def test_new_operator_improves_on_behaviour_and_round_trips(qfbc, tmp_path: Path):
    ds = _bandit_data(512)
    steps = dict(TINY, bc_steps=400, q_steps=600, pi_steps=300, batch_size=64)
    agent = OfflineAgent("onestep-qfbc", margin=0.0, **steps).fit(ds)
    obs = ds.observations[:64]
    a = agent.predict(obs)
    bc = OfflineAgent("bc", **steps).fit(ds).predict(obs)
    # imitating only the better half of a uniform behaviour heads for a = 0.5
    assert abs(float(np.mean(a)) - 0.5) < abs(float(np.mean(bc)) - 0.5)
    agent.save(tmp_path / "run")
    back = OfflineAgent.load(tmp_path / "run")
    assert back.config == agent.config and back.config.hypers == (("margin", 0.0),)
    np.testing.assert_array_equal(back.predict(obs), a)


def test_experiment_sweeps_a_registered_operator(qfbc):
    from frugalrl.experiments import offline_mujoco as exp
    from frugalrl.offline.sweep import SweepRun

    cfg = replace(exp.make_config("quick"), algos=("bc", "onestep-qfbc", "onestep-easybcq"))
    runs = cfg.runs("medium")
    bcq = [("onestep-easybcq", "M", float(v)) for v in cfg.sweeps["easybcq"]]
    assert runs == [("bc", None, None), *[("onestep-qfbc", "margin", v) for v in qfbc.sweep], *bcq]
    off = exp._offline_config(cfg, SweepRun("onestep-qfbc", "margin", 0.1))
    assert off.hyper_value == 0.1 and off.op.improves
    bcq = exp._offline_config(cfg, SweepRun("onestep-easybcq", "M", 10.0))
    assert bcq.M == 10 and isinstance(bcq.M, int) and not bcq.op.improves


def test_drivers_never_branch_on_operator_names():
    src = (Path(__file__).parents[2] / "src/frugalrl/offline/drivers.py").read_text()
    assert "operator ==" not in src and "operator in (" not in src
    for name in ("easybcq", "revkl", "expweight"):
        assert f'"{name}"' not in src, name
