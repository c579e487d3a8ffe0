import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from frugalrl.agents import SAC_PRESETS, SACConfig, TD3Config, get_agent
from frugalrl.agents.sac import act, init, update, update_many
from frugalrl.agents.sac.losses import (
    actor_loss,
    critic_loss,
    critic_target,
    policy_outputs,
    soft_td_target,
    temperature_loss,
)
from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec, Transition

SPEC = EnvSpec(obs_dim=2, action_dim=2)
CFG = SACConfig(
    batch_size=64,
    actor_hidden=(32, 32),
    critic_hidden=(32, 32),
    actor_lr=3e-3,
    critic_lr=3e-3,
    temperature_lr=3e-3,
    init_temperature=0.1,
    log_std_min=-5.0,
    log_std_mode="tanh",
)
U = 4


def np_mlp(params, x):
    for layer in params[:-1]:
        x = np.maximum(x @ np.asarray(layer["w"]) + np.asarray(layer["b"]), 0.0)
    return x @ np.asarray(params[-1]["w"]) + np.asarray(params[-1]["b"])


def np_policy(actor, obs, eps, config):
    out = np_mlp(actor, obs)
    mean, raw = np.split(out, 2, axis=-1)
    lo, hi = config.log_std_min, config.log_std_max
    log_std = lo + 0.5 * (hi - lo) * (np.tanh(raw) + 1)
    u = mean + np.exp(log_std) * eps
    log_prob = stats.norm.logpdf(u, mean, np.exp(log_std)).sum(-1)
    log_prob -= np.log(1 - np.tanh(u.astype(np.float64)) ** 2).sum(-1)
    return np.tanh(u), log_prob


def np_critics(critic, obs, action):
    x = np.concatenate([obs, action], -1)
    members = [jax.tree.map(lambda p, j=j: p[j], critic) for j in range(2)]
    return np.stack([np_mlp(m, x)[:, 0] for m in members])


def _batch(rng, b=6, terminated=None, truncated=None):
    return Transition(
        obs=rng.normal(size=(b, 2)).astype(np.float32),
        action=rng.uniform(-1, 1, size=(b, 2)).astype(np.float32),
        reward=rng.normal(size=b).astype(np.float32),
        next_obs=rng.normal(size=(b, 2)).astype(np.float32),
        terminated=(rng.uniform(size=b) < 0.3 if terminated is None else terminated).astype(
            np.float32
        ),
        truncated=(np.zeros(b) if truncated is None else truncated).astype(np.float32),
    )


@pytest.fixture(scope="module")
def state():
    s = init(jax.random.key(0), SPEC, CFG)
    # make the target critics differ from the online ones
    return s.replace(target_critic=jax.tree.map(lambda p: 0.9 * p, s.critic))


def test_soft_td_target_by_hand():
    y = soft_td_target(
        reward=jnp.array([1.0, 2.0]),
        terminated=jnp.array([0.0, 1.0]),
        next_q=jnp.array([[3.0, 5.0], [4.0, 1.0]]),
        next_log_prob=jnp.array([-1.0, 0.5]),
        alpha=0.2,
        gamma=0.9,
    )
    np.testing.assert_allclose(y, [1.0 + 0.9 * (3.0 + 0.2), 2.0], rtol=1e-6)


def test_critic_loss_matches_numpy(state):
    batch = _batch(np.random.default_rng(0))
    noise = np.random.default_rng(5).normal(size=(6, 2)).astype(np.float32)
    alpha = 0.3
    loss, info = jax.jit(critic_loss, static_argnums=6)(
        state.critic, state.target_critic, state.actor, alpha, batch, noise, CFG
    )
    next_a, next_lp = np_policy(state.actor, batch.next_obs, noise, CFG)
    next_q = np_critics(state.target_critic, batch.next_obs, next_a).min(0)
    y = batch.reward + 0.99 * (1 - batch.terminated) * (next_q - alpha * next_lp)
    q = np_critics(state.critic, batch.obs, batch.action)
    expected = ((q - y) ** 2).mean(-1).sum()
    np.testing.assert_allclose(loss, expected, rtol=1e-4)
    np.testing.assert_allclose(info["target_mean"], y.mean(), rtol=1e-4, atol=1e-5)


def test_truncation_bootstraps_and_termination_does_not(state):
    # rows: (terminated, truncated) = (0,0), (0,1), (1,0), (1,1); same s' and r everywhere
    b = _batch(
        np.random.default_rng(1),
        4,
        terminated=np.array([0, 0, 1, 1]),
        truncated=np.array([0, 1, 0, 1]),
    )
    b = b._replace(next_obs=np.repeat(b.next_obs[:1], 4, 0), reward=np.full(4, 0.5, np.float32))
    noise = np.random.default_rng(6).normal(size=(4, 2)).astype(np.float32)
    target_critic = jax.tree.map(lambda p: p, state.target_critic)
    target_critic[-1]["b"] = target_critic[-1]["b"] + 3.0  # a clearly non-zero V(s')
    y = np.asarray(
        jax.jit(critic_target, static_argnums=5)(target_critic, state.actor, 0.3, b, noise, CFG)
    )
    next_a, next_lp = np_policy(state.actor, b.next_obs, noise, CFG)
    soft_v = np_critics(target_critic, b.next_obs, next_a).min(0) - 0.3 * next_lp
    np.testing.assert_allclose(y[:2], 0.5 + 0.99 * soft_v[:2], rtol=1e-4)  # both bootstrap
    assert abs(y[1] - 0.5) > 1.0
    np.testing.assert_array_equal(y[2:], [0.5, 0.5])  # terminal: reward only


def test_actor_and_temperature_losses_match_numpy(state):
    obs = np.random.default_rng(2).normal(size=(6, 2)).astype(np.float32)
    noise = np.random.default_rng(7).normal(size=(6, 2)).astype(np.float32)
    loss, info = jax.jit(actor_loss, static_argnums=5)(
        state.actor, state.critic, 0.3, obs, noise, CFG
    )
    a, lp = np_policy(state.actor, obs, noise, CFG)
    expected = np.mean(0.3 * lp - np_critics(state.critic, obs, a).min(0))
    np.testing.assert_allclose(loss, expected, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(info["log_prob"], lp, rtol=1e-4, atol=1e-4)
    # J(alpha) = mean(-alpha (log pi + Hbar)), alpha = 0.5, Hbar = -2
    t_loss, t_info = temperature_loss(jnp.log(0.5), jnp.array([-1.0, 0.5]), -2.0)
    assert float(t_loss) == pytest.approx(-0.5 * np.mean([-3.0, -1.5]), rel=1e-6)
    grad = jax.grad(lambda la: temperature_loss(la, jnp.array([-1.0, 0.5]), -2.0)[0])(jnp.log(0.5))
    assert float(grad) == pytest.approx(1.125, rel=1e-5)  # entropy above target -> alpha falls


def test_update_many_equals_sequential_updates():
    rng = np.random.default_rng(3)
    batches = [_batch(rng, CFG.batch_size) for _ in range(U)]
    stacked = Transition(*(np.stack(x) for x in zip(*batches, strict=True)))
    key = jax.random.key(11)
    fused, fused_info = update_many(init(jax.random.key(0), SPEC, CFG), stacked, key)
    seq = init(jax.random.key(0), SPEC, CFG)
    infos = []
    for batch, k in zip(batches, jax.random.split(key, U), strict=True):
        seq, info = update(seq, batch, k)
        infos.append(info)
    assert int(fused.step) == int(seq.step) == U
    for a, b in zip(jax.tree.leaves(fused), jax.tree.leaves(seq), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    for name, value in fused_info.items():
        np.testing.assert_allclose(value, np.mean([i[name] for i in infos]), rtol=1e-5, atol=1e-6)
    assert not np.allclose(fused.target_critic[0]["w"], fused.critic[0]["w"])


def test_act_shapes_bounds_and_determinism(state):
    obs = np.array([0.3, -0.2], np.float32)
    a = act(state, obs, jax.random.key(0), False)
    assert a.shape == (2,) and np.all(np.abs(a) < 1)
    many = act(state, np.tile(obs, (5, 1)), jax.random.key(0), False)
    assert many.shape == (5, 2) and np.all(np.abs(many) < 1)
    assert not np.allclose(many[0], many[1])
    det1 = act(state, obs, jax.random.key(0), deterministic=True)
    det2 = act(state, obs, jax.random.key(1), deterministic=True)
    np.testing.assert_array_equal(det1, det2)
    mean, _ = policy_outputs(state.actor, obs, CFG)
    np.testing.assert_allclose(det1, np.tanh(mean), rtol=1e-6)


def test_presets_and_bad_input():
    paper = SAC_PRESETS["deep-paper"]
    assert paper.actor_hidden == paper.critic_hidden == (1024, 1024)
    assert (paper.actor_lr, paper.batch_size, paper.init_temperature) == (1e-4, 1024, 0.1)
    assert (paper.target_update_period, paper.tau, paper.log_std_min, paper.log_std_max) == (
        2,
        0.005,
        -5.0,
        2.0,
    )
    assert SAC_PRESETS["default"].critic_hidden == (256, 256)
    assert get_agent("sac").presets is SAC_PRESETS
    with pytest.raises(InputError, match="spec.*continuous"):
        init(jax.random.key(0), EnvSpec(obs_dim=2, num_actions=3), CFG)
    with pytest.raises(InputError, match="config"):
        init(jax.random.key(0), SPEC, TD3Config())
    with pytest.raises(InputError, match="config.tau"):
        SACConfig(tau=0.0)
    with pytest.raises(InputError, match="config.batch_size"):
        SACConfig(batch_size=0)
    with pytest.raises(InputError, match="config.log_std_mode"):
        SACConfig(log_std_mode="exp")


def test_bad_shapes_raise(state):
    bad = _batch(np.random.default_rng(0), CFG.batch_size)._replace(
        obs=np.zeros((CFG.batch_size, 3), np.float32)
    )
    with pytest.raises(InputError, match="batch.obs"):
        update(init(jax.random.key(0), SPEC, CFG), bad, jax.random.key(0))
    with pytest.raises(InputError, match="obs"):
        act(state, np.zeros(3, np.float32), jax.random.key(0), True)


def test_learns_one_step_bandit():
    # reward = -||a - 0.5||^2, every step terminal: the optimal mean action is 0.5 per dim
    rng = np.random.default_rng(0)
    n = 4096
    actions = rng.uniform(-1, 1, size=(n, 2)).astype(np.float32)
    data = Transition(
        obs=np.tile(np.array([1.0, 0.0], np.float32), (n, 1)),
        action=actions,
        reward=-((actions - 0.5) ** 2).sum(-1).astype(np.float32),
        next_obs=np.zeros((n, 2), np.float32),
        terminated=np.ones(n, np.float32),
        truncated=np.zeros(n, np.float32),
    )
    s = init(jax.random.key(1), SPEC, CFG)
    key = jax.random.key(2)
    for _ in range(75):
        key, k_idx, k_upd = jax.random.split(key, 3)
        idx = np.asarray(jax.random.randint(k_idx, (U, CFG.batch_size), 0, n))
        s, info = update_many(s, Transition(*(x[idx] for x in data)), k_upd)
    a = np.asarray(act(s, np.array([1.0, 0.0], np.float32), key, True))
    np.testing.assert_allclose(a, [0.5, 0.5], atol=0.15)  # observed error < 0.09
    assert float(info["alpha"]) < 0.1  # temperature adapted
