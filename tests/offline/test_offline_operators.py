"""Improvement operators, FQE targets and the policy head on tiny problems vs numpy."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.offline import (
    PolicyConfig,
    easy_bcq_select,
    exp_weighted_loss,
    exp_weights,
    fqe_loss,
    make_dataset,
    policy_head,
    policy_init,
    policy_log_prob,
    q_apply,
    q_init,
    reverse_kl_loss,
    soft_update,
    td_target,
)
from frugalrl.offline.drivers import device_data, fqe_update, make_config, sample_batch
from frugalrl.offline.fqe import QConfig


def test_easy_bcq_picks_the_highest_q_candidate():
    rng = np.random.default_rng(0)
    cand = rng.uniform(-1, 1, (5, 3, 2)).astype(np.float32)
    q = rng.normal(size=(5, 3)).astype(np.float32)
    ref = np.stack([cand[np.argmax(q[:, b]), b] for b in range(3)])
    np.testing.assert_array_equal(easy_bcq_select(cand, q), ref)
    np.testing.assert_array_equal(jax.jit(easy_bcq_select)(cand, q), ref)


def test_reverse_kl_loss_matches_numpy():
    rng = np.random.default_rng(1)
    q, lp, lb = (rng.normal(size=(10, 4)).astype(np.float32) for _ in range(3))
    loss, info = reverse_kl_loss(q, lp, lb, 0.3)
    ref = np.mean(-q + 0.3 * (lp - lb))
    np.testing.assert_allclose(loss, ref, rtol=1e-5)
    np.testing.assert_allclose(info["kl"], np.mean(lp - lb), rtol=1e-5)


def test_exp_weights_clip_and_value_baseline():
    q_data = jnp.array([0.0, 1.0, 10.0])
    q_beta = jnp.array([[0.0, 0.5, 0.0], [0.0, 1.5, 0.0]])  # V_hat = [0, 1, 0]
    w = exp_weights(q_data, q_beta, tau=1.0, clip=100.0)
    np.testing.assert_allclose(w, [1.0, 1.0, 100.0], rtol=1e-6)  # exp(10) clipped at 100
    logp = jnp.array([-1.0, -2.0, -3.0])
    loss, _ = exp_weighted_loss(logp, w)
    np.testing.assert_allclose(loss, -(1 * -1 + 1 * -2 + 100 * -3) / 3, rtol=1e-6)
    # weights carry no gradient into Q
    g = jax.grad(lambda qd: jnp.sum(exp_weights(qd, q_beta, 1.0)))(q_data)
    np.testing.assert_array_equal(g, 0.0)


def test_reverse_kl_optimum_is_beta_times_exp_q_over_alpha():
    """With a discrete stand-in, minimising E_pi[-Q] + alpha KL(pi||beta) gives beta e^{Q/alpha}."""
    beta = jnp.array([0.5, 0.3, 0.2])
    q = jnp.array([0.0, 0.4, 0.1])
    alpha = 0.2

    def objective(logits):
        pi = jax.nn.softmax(logits)
        return jnp.sum(pi * (-q + alpha * (jnp.log(pi) - jnp.log(beta))))

    step = jax.grad(objective)
    logits = jax.lax.fori_loop(0, 3000, lambda _, x: x - 0.5 * step(x), jnp.zeros(3))
    ref = np.asarray(beta * jnp.exp(q / alpha))
    np.testing.assert_allclose(jax.nn.softmax(logits), ref / ref.sum(), atol=1e-4)


def test_td_target_terminals_do_not_bootstrap_timeouts_do():
    y = td_target(jnp.array([1.0, 1.0]), jnp.array([1.0, 0.0]), jnp.array([5.0, 5.0]), 0.9)
    np.testing.assert_allclose(y, [1.0, 1.0 + 0.9 * 5.0])


def _episode_data():
    # two episodes: steps 0-2 end in a terminal, steps 3-5 are cut off by a time-out
    obs = np.arange(6, dtype=np.float32)[:, None]
    act = np.linspace(-0.5, 0.5, 6, dtype=np.float32)[:, None]
    rew = np.array([0, 0, 1, 0, 0, 2], np.float32)
    term = np.array([0, 0, 1, 0, 0, 0], bool)
    tout = np.array([0, 0, 0, 0, 0, 1], bool)
    return obs, act, rew, term, tout


def test_dataset_masks_terminal_vs_timeout():
    obs, act, rew, term, tout = _episode_data()
    ds = make_dataset(obs, act, rew, term, tout)
    nxt, valid = ds.next_actions()
    np.testing.assert_array_equal(valid, [1, 1, 0, 1, 1, 0])
    np.testing.assert_array_equal(nxt[:2, 0], act[1:3, 0])
    # SARSA: the terminal step stays (no bootstrap needed), the time-out goes (no next action)
    np.testing.assert_array_equal(ds.td_mask(sarsa=True), [1, 1, 1, 1, 1, 0])
    # without next_observations the state after the time-out is unknown
    np.testing.assert_array_equal(ds.td_mask(sarsa=False), [1, 1, 1, 1, 1, 0])
    with_next = make_dataset(obs, act, rew, term, tout, next_observations=obs + 1)
    np.testing.assert_array_equal(with_next.td_mask(sarsa=False), [1, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(ds.episode_returns(), [1.0, 2.0])


def test_fqe_update_uses_logged_next_action_and_masks_terminals():
    obs, act, rew, term, tout = _episode_data()
    ds = make_dataset(obs, act, rew, term, tout)
    cfg = make_config("onestep-revkl", hidden=(8,), batch_size=4)
    data = device_data(ds)
    batch = sample_batch(jax.random.PRNGKey(0), data, "sarsa_idx", 64)
    idx = np.asarray(batch["obs"][:, 0]).astype(int)
    assert 5 not in idx  # the time-out step is never used for SARSA
    np.testing.assert_array_equal(batch["terminal"], (idx == 2).astype(np.float32))
    np.testing.assert_array_equal(
        batch["next_act"][:, 0], np.where(idx == 2, 0.0, act[np.minimum(idx + 1, 5), 0])
    )
    params = q_init(jax.random.PRNGKey(1), 1, 1, cfg.q)
    from frugalrl.offline.bc import adam, new_state

    st = new_state(params, adam(cfg.lr), target=True)
    new, info = fqe_update(st, batch, jax.random.PRNGKey(2), cfg, None)
    # numpy reference of the loss at the old parameters
    q_next = np.asarray(q_apply(params, batch["next_obs"], batch["next_act"]))
    y = np.asarray(batch["rew"]) + 0.99 * (1 - np.asarray(batch["terminal"])) * q_next
    q = np.asarray(q_apply(params, batch["obs"], batch["act"]))
    np.testing.assert_allclose(info["q_loss"], np.mean((q - y) ** 2), rtol=1e-5)
    assert int(new.step) == 1


def test_soft_target_update_every_two_steps():
    t = [{"w": jnp.zeros(2), "b": jnp.zeros(1)}]
    p = [{"w": jnp.ones(2), "b": jnp.ones(1)}]
    moved = soft_update(t, p, 0.005, jnp.array(True))
    kept = soft_update(t, p, 0.005, jnp.array(False))
    np.testing.assert_allclose(moved[0]["w"], 0.005)
    np.testing.assert_array_equal(kept[0]["w"], 0.0)
    assert QConfig().target_every == 2 and QConfig().tau == 0.005


def test_fqe_loss_is_mean_squared_error():
    params = q_init(jax.random.PRNGKey(0), 2, 1, QConfig(hidden=(4,)))
    obs, act = jnp.ones((3, 2)), jnp.zeros((3, 1))
    target = jnp.array([0.0, 1.0, 2.0])
    loss, _ = fqe_loss(params, obs, act, target)
    np.testing.assert_allclose(
        loss, np.mean((np.asarray(q_apply(params, obs, act)) - target) ** 2), rtol=1e-6
    )


@pytest.mark.parametrize("dist", ["truncnorm", "normal"])
def test_policy_head_ranges_and_log_prob(dist):
    cfg = PolicyConfig(hidden=(8,), dist=dist)
    params = policy_init(jax.random.PRNGKey(0), 3, 2, cfg)
    obs = 10.0 * jax.random.normal(jax.random.PRNGKey(1), (50, 3))
    mu, log_std = policy_head(params, obs, cfg)
    assert np.all(np.abs(mu) <= 1) and np.all(log_std >= -5) and np.all(log_std <= 0)
    lp = policy_log_prob(params, obs, jnp.zeros((50, 2)), cfg)
    assert lp.shape == (50,) and np.all(np.isfinite(lp))
