"""DynE model: loss pieces vs numpy, training on PointMass random data, bad input."""

from __future__ import annotations

from dataclasses import replace

import jax
import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit

from frugalrl.core.errors import InputError
from frugalrl.core.networks import mlp_apply
from frugalrl.dyne import (
    DynEConfig,
    collect_random_windows,
    dyne_loss,
    encode_actions,
    gaussian_nll_per_dim,
    init_dyne_params,
    kl_diag_gaussian_std_normal,
    predict_delta,
    train_dyne,
)
from frugalrl.envs.pointmass import PointMassEnv

TINY = DynEConfig(hidden=(32, 32), steps=800, learning_rate=1e-3, batch_size=64)


@pytest.fixture(scope="module")
def data():
    return collect_random_windows(TimeLimit(PointMassEnv(), 100), num_steps=1000, k=4, seed=0)


def test_gaussian_nll_matches_numpy():
    rng = np.random.default_rng(0)
    m, t = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    var = 0.7
    ref = np.mean(0.5 * np.log(2 * np.pi * var) + (t - m) ** 2 / (2 * var), axis=-1)
    np.testing.assert_allclose(gaussian_nll_per_dim(m, t, var), ref, rtol=1e-5)


def test_kl_matches_numpy():
    rng = np.random.default_rng(1)
    mu, lv = rng.normal(size=(4, 2)), rng.normal(size=(4, 2))
    var = np.exp(lv)
    ref = np.sum(0.5 * (var + mu**2 - 1 - lv), axis=-1)
    np.testing.assert_allclose(kl_diag_gaussian_std_normal(mu, lv), ref, rtol=1e-5)
    assert float(kl_diag_gaussian_std_normal(np.zeros(3), np.zeros(3))) == 0.0


def test_windows_are_consistent(data):
    assert data.actions.shape[1:] == (4, 2) and data.states.shape[1] == 4
    # 10 episodes of 100 steps -> 97 windows each; PointMass moves by 0.08 * a per step
    assert len(data) == 10 * 97
    step = 4 * 0.02
    np.testing.assert_allclose(
        data.next_states[:, :2] - data.states[:, :2],
        step * data.actions.sum(axis=1),
        atol=1e-5,
    )


@pytest.fixture(scope="module")
def trained(data):
    return train_dyne(data, jax.random.key(0), TINY)


def test_loss_terms_and_deterministic_ablation(data):
    cfg = DynEConfig(hidden=(8,), state_embed_dim=3)
    params = init_dyne_params(jax.random.key(0), 4, 2, 4, cfg)
    assert params["predictor"][0]["w"].shape[0] == 3 + 2
    s = np.ones((8, 4), np.float32)
    a = np.asarray(data.actions[:8])
    d = np.ones((8, 4), np.float32)
    loss_fn = jax.jit(dyne_loss, static_argnums=3)
    loss, parts = loss_fn(params, (s, a, d), jax.random.key(1), cfg)
    assert float(parts["kl_state"]) > 0 and float(parts["kl_action"]) > 0
    expected = parts["nll"] + cfg.kl_action * parts["kl_action"] + cfg.kl_state * parts["kl_state"]
    np.testing.assert_allclose(loss, expected, rtol=1e-6)
    det = DynEConfig(hidden=(8,), state_embed_dim=3, deterministic=True)
    l1, p1 = loss_fn(params, (s, a, d), jax.random.key(1), det)
    l2, _ = loss_fn(params, (s, a, d), jax.random.key(2), det)
    assert float(l1) == float(l2) == pytest.approx(float(p1["nll"]))


def test_training_reduces_loss_and_predicts(data, trained):
    model, losses = trained
    assert losses.shape == (TINY.steps,)
    assert losses[-100:].mean() < 0.8 * losses[:100].mean()
    # position change is a linear function of the actions: the model should get it roughly
    pred = predict_delta(model, data.states[:200], data.actions[:200])
    true = data.next_states[:200] - data.states[:200]
    err = np.mean((pred[:, :2] - true[:, :2]) ** 2)
    assert err < 0.3 * np.var(true[:, :2])
    mu, lv = encode_actions(model, data.actions[:5])
    assert mu.shape == lv.shape == (5, 2)


def test_bad_input(data, trained):
    model, _ = trained
    with pytest.raises(InputError, match="k"):
        collect_random_windows(PointMassEnv(), num_steps=10, k=0)
    with pytest.raises(InputError, match="k"):
        init_dyne_params(jax.random.key(0), 4, 2, 0, TINY)
    with pytest.raises(InputError, match="actions"):
        encode_actions(model, np.zeros((3, 5, 2)))  # wrong length
    with pytest.raises(InputError, match="actions"):
        encode_actions(model, np.zeros((3, 4, 3)))  # wrong dimension
    with pytest.raises(InputError, match="states"):
        predict_delta(model, np.zeros((3, 5)), np.zeros((3, 4, 2)))
    with pytest.raises(InputError, match="kl_action"):
        train_dyne(data, jax.random.key(0), DynEConfig(kl_action=-1.0))


@pytest.fixture(scope="module")
def conditioned_models(data):
    """Briefly trained models with and without the state as a predictor input."""
    cfg = DynEConfig(hidden=(16,), steps=50, learning_rate=1e-3, batch_size=32)
    on, _ = train_dyne(data, jax.random.key(3), cfg)
    off, _ = train_dyne(data, jax.random.key(3), replace(cfg, condition_on_state=False))
    return on, off


def _two_states(data):
    rng = np.random.default_rng(5)
    s1 = np.asarray(data.states[:16])
    s2 = s1 + rng.normal(scale=3.0, size=s1.shape).astype(np.float32)
    return s1, s2, np.asarray(data.actions[:16])


def test_action_only_predictor_ignores_the_state(data, conditioned_models):
    _, off = conditioned_models
    s1, s2, a = _two_states(data)
    np.testing.assert_array_equal(predict_delta(off, s1, a), predict_delta(off, s2, a))
    # the training loss too: same actions and targets, two different states
    cfg = replace(off.config, deterministic=True)
    d = np.zeros((16, 4), np.float32)
    l1, _ = dyne_loss(off.params, (s1, a, d), jax.random.key(0), cfg)
    l2, _ = dyne_loss(off.params, (s2, a, d), jax.random.key(0), cfg)
    assert float(l1) == float(l2)


def test_conditioned_predictor_depends_on_the_state(data, conditioned_models):
    on, _ = conditioned_models
    s1, s2, a = _two_states(data)
    assert np.abs(predict_delta(on, s1, a) - predict_delta(on, s2, a)).max() > 1e-3
    cfg = replace(on.config, deterministic=True)
    d = np.zeros((16, 4), np.float32)
    l1, _ = dyne_loss(on.params, (s1, a, d), jax.random.key(0), cfg)
    l2, _ = dyne_loss(on.params, (s2, a, d), jax.random.key(0), cfg)
    assert float(l1) != float(l2)


def test_default_conditions_on_the_whitened_state(data, conditioned_models):
    on, _ = conditioned_models
    assert DynEConfig().condition_on_state is True
    assert on.config.condition_on_state is True
    # the default predictor is f([whitened s, mu_a]), as before the option existed
    s, _, a = _two_states(data)
    mu_a, _ = encode_actions(on, a)
    sw = (s - on.state_mean) / on.state_std
    x = np.concatenate([sw, mu_a], axis=-1)
    out = np.asarray(mlp_apply(on.params["predictor"], x, on.config.activation))
    np.testing.assert_allclose(
        predict_delta(on, s, a), out * on.delta_std + on.delta_mean, rtol=1e-5, atol=1e-6
    )
    # same input widths either way: the action-only predictor sees a zero state
    p_on = init_dyne_params(jax.random.key(0), 4, 2, 4, DynEConfig(hidden=(8,)))
    p_off = init_dyne_params(
        jax.random.key(0), 4, 2, 4, DynEConfig(hidden=(8,), condition_on_state=False)
    )
    assert p_on["predictor"][0]["w"].shape == p_off["predictor"][0]["w"].shape == (4 + 2, 8)


def test_condition_on_state_is_validated(data):
    with pytest.raises(InputError, match="condition_on_state"):
        train_dyne(data, jax.random.key(0), DynEConfig(condition_on_state="no"))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="condition_on_state"):
        init_dyne_params(
            jax.random.key(0), 4, 2, 4, DynEConfig(condition_on_state=False, state_embed_dim=3)
        )
