"""The twin critics' batched pass (``apply_ensemble``, broadcast input) against two
separate critics and against the shared-input vmap it replaced; one SAC and one TD3
update with it against the same update traced with the old path."""

from unittest import mock

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.agents import SACConfig, TD3Config, common
from frugalrl.agents import sac as sac_agent
from frugalrl.agents import td3 as td3_agent
from frugalrl.agents.common import apply_ensemble, apply_ensemble_shared, init_ensemble
from frugalrl.core.networks import mlp_apply
from frugalrl.core.types import EnvSpec, Transition

SPEC = EnvSpec(obs_dim=17, action_dim=6)  # HalfCheetah's shapes


def _members(params, n):
    return [jax.tree.map(lambda p, j=j: p[j], params) for j in range(n)]


@pytest.mark.parametrize("shape", [(256, 23), (23,), (3, 5, 23)])
def test_batched_critics_equal_separate_critics(shape):
    params = init_ensemble(jax.random.key(0), (23, 64, 64, 1), 2)
    x = jax.random.normal(jax.random.key(1), shape)
    batched = jax.jit(apply_ensemble)(params, x)
    separate = jnp.stack([mlp_apply(m, x)[..., 0] for m in _members(params, 2)])
    shared = jax.jit(apply_ensemble_shared)(params, x)
    assert batched.shape == (2, *shape[:-1])
    scale = float(jnp.max(jnp.abs(separate)))
    np.testing.assert_allclose(batched, separate, rtol=5e-6, atol=5e-6 * scale)
    np.testing.assert_allclose(batched, shared, rtol=5e-6, atol=5e-6 * scale)


def test_batched_critic_gradients_equal_separate_critics():
    params = init_ensemble(jax.random.key(0), (23, 64, 64, 1), 2)
    x = jax.random.normal(jax.random.key(1), (128, 23))
    w = jax.random.normal(jax.random.key(2), (2, 128))

    def batched(p, x):
        return jnp.sum(w * apply_ensemble(p, x))

    def separate(p, x):
        return sum(jnp.sum(w[j] * mlp_apply(m, x)[:, 0]) for j, m in enumerate(_members(p, 2)))

    gb = jax.jit(jax.grad(batched, argnums=(0, 1)))(params, x)
    gs = jax.jit(jax.grad(separate, argnums=(0, 1)))(params, x)
    for a, b in zip(jax.tree.leaves(gb), jax.tree.leaves(gs), strict=True):
        np.testing.assert_allclose(a, b, rtol=5e-6, atol=5e-6 * float(jnp.max(jnp.abs(b))))


def test_batched_critics_vmap_over_seeds():
    params = jax.vmap(lambda k: init_ensemble(k, (23, 32, 1), 2))(
        jax.random.split(jax.random.key(0), 3)
    )
    x = jax.random.normal(jax.random.key(1), (5, 23))
    out = jax.vmap(lambda p: apply_ensemble(p, x))(params)
    ref = jax.vmap(lambda p: apply_ensemble_shared(p, x))(params)
    assert out.shape == (3, 2, 5)
    np.testing.assert_allclose(out, ref, rtol=5e-6, atol=1e-6)


def _batch(b=256):
    rng = np.random.default_rng(0)
    return Transition(
        obs=rng.normal(size=(b, 17)).astype(np.float32),
        action=rng.uniform(-1, 1, size=(b, 6)).astype(np.float32),
        reward=rng.normal(size=b).astype(np.float32),
        next_obs=rng.normal(size=(b, 17)).astype(np.float32),
        terminated=(rng.uniform(size=b) < 0.1).astype(np.float32),
        truncated=np.zeros(b, np.float32),
    )


@pytest.mark.parametrize(
    ("agent", "config"),
    [
        (sac_agent, SACConfig(actor_hidden=(64, 64), critic_hidden=(64, 64))),
        (td3_agent, TD3Config(actor_hidden=(64, 64), critic_hidden=(64, 64), policy_delay=1)),
    ],
    ids=["sac", "td3"],
)
def test_update_equals_reference_update(agent, config):
    """One update equals the update traced with the shared-input critics (the old path)."""
    key = jax.random.key(3)
    state = agent.init(jax.random.key(0), SPEC, config)
    state = state.replace(target_critic=jax.tree.map(lambda p: 0.9 * p, state.critic))
    batch = _batch(config.batch_size)
    copy = jax.tree.map(lambda x: jnp.array(x, copy=True), state)
    new, new_info = jax.jit(agent.update_step)(state, batch, key)
    with mock.patch.object(common, "apply_ensemble", apply_ensemble_shared):
        ref, ref_info = jax.jit(agent.update_step)(copy, batch, key)
    # the change of one Adam step is ~lr per parameter: compare it, relative to lr
    lr = config.critic_lr
    for a, b in zip(jax.tree.leaves(new), jax.tree.leaves(ref), strict=True):
        if jnp.issubdtype(jnp.asarray(a).dtype, jnp.floating):
            np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-3 * lr)
        else:
            np.testing.assert_array_equal(a, b)
    assert not np.allclose(new.critic[1]["w"], state.critic[1]["w"])  # an update happened
    for name, value in new_info.items():
        np.testing.assert_allclose(value, ref_info[name], rtol=1e-5, atol=1e-6)
