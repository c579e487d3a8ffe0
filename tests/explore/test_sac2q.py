"""SAC 2Q (App. 3.F): logged bonuses, the summed actor objective, the loop, bad input."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.agents import SACConfig
from frugalrl.agents.sac.losses import actor_loss
from frugalrl.core.errors import InputError
from frugalrl.core.replay import ReplayBuffer
from frugalrl.core.types import EnvSpec
from frugalrl.envs.pointmass import PointMassEnv
from frugalrl.explore import SAC2Q, KernelCounter, sac2q
from frugalrl.explore.sac2q import sum_q_actor_loss
from frugalrl.loop import run_online

SPEC = EnvSpec(obs_dim=2, action_dim=2)
TINY = SACConfig(
    actor_hidden=(8,), critic_hidden=(8,), batch_size=8, warmup_steps=16, buffer_size=64
)


def _counter() -> KernelCounter:
    return KernelCounter((-1.0, -1.0), (1.0, 1.0), (-1.0, -1.0), (1.0, 1.0), capacity=32)


def test_bonus_is_logged_from_the_count_before_the_visit():
    method = sac2q(_counter(), config=TINY, buffer_size=4)
    state = method.init(jax.random.PRNGKey(0), SPEC)
    obs, act = np.zeros(2, np.float32), np.zeros(2, np.float32)
    logged = []
    for i in range(5):
        state, r = method.observe_transition(state, obs, act, 0.25, jax.random.PRNGKey(i))
        logged.append(r)
    # the replay keeps the task reward
    assert logged == [0.25] * 5
    # counts before visits 1..5 of the same pair: 0, 1, 2, 3, 4 -> min(1, N^-1/2);
    # the 5th bonus overwrites ring slot 0 (ring of 4 = the replay's capacity)
    expected = [1 / np.sqrt(4), 1.0, 1 / np.sqrt(2), 1 / np.sqrt(3)]
    np.testing.assert_allclose(np.asarray(state.bonuses), expected, rtol=1e-5)
    assert int(state.inserted) == 5


def test_actor_objective_adds_the_exploration_value():
    method = sac2q(_counter(), config=TINY, scale=0.5)
    state = method.init(jax.random.PRNGKey(1), SPEC)
    obs = jax.random.normal(jax.random.PRNGKey(2), (16, 2))
    noise = jax.random.normal(jax.random.PRNGKey(3), (16, 2))
    alpha = jnp.asarray(0.2)
    # an exploration critic whose output is the constant 3 (zero last layer, bias 3)
    const = [dict(layer) for layer in state.explore_critic]
    const[-1] = {"w": jnp.zeros_like(const[-1]["w"]), "b": jnp.full_like(const[-1]["b"], 3.0)}
    sac = state.sac
    base, _ = actor_loss(sac.actor, sac.critic, alpha, obs, noise, TINY)
    both, info = sum_q_actor_loss(sac.actor, sac.critic, const, alpha, obs, noise, TINY, 0.5)
    assert float(both) == pytest.approx(float(base) - 0.5 * 3.0, abs=1e-5)
    assert float(info["explore_value"]) == pytest.approx(3.0)


def test_runs_in_the_loop_and_trains_both_critics():
    method = sac2q(KernelCounter.from_spaces(_box(4), _box(2)), config=TINY, buffer_size=200)
    from gymnasium.wrappers import TimeLimit

    env = TimeLimit(PointMassEnv(), 20)
    before = method.init(jax.random.PRNGKey(0), EnvSpec(obs_dim=4, action_dim=2))
    res = run_online(method, env, episodes=2, seed=0, eval_every=1, buffer_size=200)
    assert isinstance(method, SAC2Q) and np.all(np.isfinite(res.eval_return))
    steps = sum(res.visits.values()) - 2  # every step's state and the 2 start states
    assert steps > 16 and int(res.state.inserted) == steps
    assert int(res.state.sac.step) == steps - 16 + 1
    changed = jax.tree.map(
        lambda a, b: bool(jnp.any(a != b)), res.state.explore_critic, before.explore_critic
    )
    assert any(jax.tree.leaves(changed))
    b = np.asarray(res.state.bonuses)[:steps]
    assert np.all((b > 0) & (b <= 1)) and np.all(np.asarray(res.state.bonuses)[steps:] == 0)


def _box(n: int):
    from gymnasium import spaces

    return spaces.Box(-3.0, 3.0, shape=(n,))


def test_bad_input():
    with pytest.raises(InputError, match="^scale"):
        sac2q(_counter(), scale=0.0)
    with pytest.raises(InputError, match="^buffer_size"):
        sac2q(_counter(), buffer_size=0)
    with pytest.raises(InputError, match="^config"):
        sac2q(_counter(), config="sac")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="^counter"):
        sac2q(object())
    method = sac2q(_counter(), config=TINY, buffer_size=8)
    with pytest.raises(InputError, match="^spec"):
        method.init(jax.random.PRNGKey(0), EnvSpec(obs_dim=2, num_actions=3))
    state = method.init(jax.random.PRNGKey(0), SPEC)
    keys = jax.random.split(jax.random.PRNGKey(0))
    # a smaller replay is fine until its slots wrap, then the bonus ring no longer lines up
    small, seen = ReplayBuffer.for_spec(SPEC, 4), state
    for i in range(5):
        seen, r = method.observe_transition(seen, np.zeros(2), np.zeros(2), 0.0, keys[0])
        small.add(np.zeros(2), np.zeros(2), r, np.zeros(2), 0.0, 0.0)
        if i == 3:
            assert method.learn(seen, small, *keys, step=4).updates == 0  # still warming up
    with pytest.raises(InputError, match="^replay: capacity"):
        method.learn(seen, small, *keys, step=5)
    replay = ReplayBuffer.for_spec(SPEC, 8)
    replay.add(np.zeros(2), np.zeros(2), 0.0, np.zeros(2), 0.0, 0.0)  # not observed
    with pytest.raises(InputError, match="^replay: holds"):
        method.learn(state, replay, *keys, step=1)
