"""A new exploration bonus is one function of the counts, used by BBE, DEEP and SAC 2Q."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.agents import SACConfig
from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec
from frugalrl.explore import DEEPConfig, KernelCounter, bbe, count_bonus, deep, sac2q

SPEC = EnvSpec(obs_dim=2, action_dim=1)
TINY = SACConfig(actor_hidden=(8,), critic_hidden=(8,), batch_size=8, warmup_steps=8)


def _counter():
    return KernelCounter((-1.0, -1.0), (1.0, 1.0), (-1.0,), (1.0,), capacity=32)


def inverse_count(counts):
    """A bonus of the MBIE-EB family: min(1, 1/N)."""
    return jnp.minimum(1.0, 1.0 / (jnp.maximum(counts, 0.0) + 1e-8))


def test_bbe_logs_the_given_bonus_of_the_count_before_the_visit():
    default = bbe("sac", _counter(), config=TINY)
    custom = bbe("sac", _counter(), config=TINY, bonus=inverse_count)
    s_d, s_c = default.init(jax.random.PRNGKey(0), SPEC), custom.init(jax.random.PRNGKey(0), SPEC)
    obs, act = np.zeros(2, np.float32), np.zeros(1, np.float32)
    logged_d, logged_c = [], []
    for i in range(4):  # the same pair: counts before the visits 0, 1, 2, 3
        s_d, r_d = default.observe_transition(s_d, obs, act, 0.5, jax.random.PRNGKey(i))
        s_c, r_c = custom.observe_transition(s_c, obs, act, 0.5, jax.random.PRNGKey(i))
        logged_d.append(r_d - 0.5)
        logged_c.append(r_c - 0.5)
    np.testing.assert_allclose(logged_d, [1.0, 1.0, 2**-0.5, 3**-0.5], rtol=1e-5)
    np.testing.assert_allclose(logged_c, [1.0, 1.0, 1 / 2, 1 / 3], rtol=1e-5)


def test_deep_and_sac2q_compute_their_bonuses_with_the_given_function():
    seen = []

    def recorded(counts):
        seen.append(counts.shape)  # runs while the update is traced
        return count_bonus(counts)

    small = DEEPConfig(hidden=(8,), batch_size=8, warmup_steps=8, updates_per_step=1)
    method = deep("sac", _counter(), task_config=TINY, config=small, bonus=recorded)
    state = method.init(jax.random.PRNGKey(0), SPEC)
    from frugalrl.core.replay import ReplayBuffer

    replay = ReplayBuffer.for_spec(SPEC, 64)
    rng = np.random.default_rng(0)
    for i in range(16):
        o, a = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 1)
        state, r = method.observe_transition(state, o, a, 0.0, jax.random.PRNGKey(i))
        replay.add(o, a, r, rng.uniform(-1, 1, 2), 0.0, 0.0)
    keys = jax.random.split(jax.random.PRNGKey(1))
    learned = method.learn(state, replay, *keys, step=16, episodes_done=1)
    assert learned.updates == TINY.updates_per_step and seen == [(small.batch_size,)]
    zero = sac2q(_counter(), config=TINY, buffer_size=8, bonus=lambda n: jnp.zeros_like(n))
    s = zero.init(jax.random.PRNGKey(0), SPEC)
    s, _ = zero.observe_transition(s, np.zeros(2), np.zeros(1), 0.0, jax.random.PRNGKey(0))
    assert float(s.bonuses[0]) == 0.0  # the default would log 1 for an unseen pair


@pytest.mark.parametrize("make", [bbe, sac2q, deep])
def test_a_bonus_that_is_not_a_function_is_refused(make):
    args = ("sac", _counter()) if make is not sac2q else (_counter(),)
    with pytest.raises(InputError, match="^bonus"):
        make(*args, bonus=0.5)
