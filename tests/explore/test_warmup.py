"""Warm-up of the exploration loop: uniform random actions first, in every learner.

The agents' configs say warm-up is uniform random actions (``warmup_steps``); the
exploration loop must act that way for plain agents, BBE, DEEP and SAC 2Q alike, and
only then with the method's policy. DEEP's ``warmup="authors"`` schedule acts uniformly
while the replay holds fewer than 128 steps and starts the task agent's updates at the
end of the first episode.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit

from frugalrl.agents import DDQNConfig, SACConfig
from frugalrl.core.errors import InputError
from frugalrl.envs.gridworld import GridWorldEnv, state_index
from frugalrl.envs.pointmass import PointMassEnv
from frugalrl.explore import (
    DEEPConfig,
    KernelCounter,
    TabularCounter,
    bbe,
    deep,
    plain,
    sac2q,
)
from frugalrl.loop import run_online

WARMUP = 400
BIG_BATCH = 2048  # larger than any run below: no update is ever due, only acting compiles
SAC = SACConfig(
    actor_hidden=(8,), critic_hidden=(8,), batch_size=BIG_BATCH, warmup_steps=WARMUP,
    buffer_size=1000,
)  # fmt: skip
DDQN = DDQNConfig(hidden=(8,), batch_size=BIG_BATCH, warmup_steps=WARMUP, buffer_size=1000)
SMALL_DEEP = DEEPConfig(
    hidden=(8,), batch_size=BIG_BATCH, update_candidates=4, behaviour_candidates=4
)


class RecordActions(gymnasium.Wrapper):  # type: ignore[type-arg]
    """Keeps every action the loop sends to the env."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self.actions: list[np.ndarray] = []

    def step(self, action: Any) -> Any:
        self.actions.append(np.array(action, copy=True))
        return self.env.step(action)


class CountPolicyCalls:
    """Delegates to a method and counts its stochastic (behaviour) ``act`` calls."""

    def __init__(self, method: Any) -> None:
        self._method = method
        self.behaviour_calls = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self._method, name)

    def act(self, state: Any, obs: Any, key: Any, deterministic: bool = False) -> Any:
        if not deterministic:
            self.behaviour_calls += 1
        return self._method.act(state, obs, key, deterministic)


def _box(n: int) -> Any:
    return gymnasium.spaces.Box(-3.0, 3.0, shape=(n,))


def _continuous_methods() -> dict[str, Any]:
    counter = KernelCounter.from_spaces(_box(4), _box(2), capacity=64)
    return {
        "sac": plain("sac", config=SAC),
        "sac+bbe": bbe("sac", counter, config=SAC),
        "sac+deep": deep("sac", counter, task_config=SAC, config=SMALL_DEEP),
        "sac2q": sac2q(counter, config=SAC, buffer_size=1000),
    }


def _discrete_methods() -> dict[str, Any]:
    counter = TabularCounter(25, 4, state_index)
    return {
        "ddqn": plain("ddqn", config=DDQN),
        "ddqn+bbe": bbe("ddqn", counter, config=DDQN),
        "ddqn+deep": deep("ddqn", counter, task_config=DDQN, config=SMALL_DEEP),
    }


@pytest.mark.parametrize("name", list(_continuous_methods()))
def test_continuous_warmup_is_uniform_then_the_policy_acts(name):
    method = CountPolicyCalls(_continuous_methods()[name])
    env = RecordActions(TimeLimit(PointMassEnv(), 50))
    run_online(method, env, episodes=10, seed=3, buffer_size=1000)
    actions = np.stack(env.actions)
    assert actions.shape == (500, 2)
    warm = actions[:WARMUP]
    # Uniform on [-1, 1]: mean 0, std 1/sqrt(3) = 0.577 (400 draws: the mean's std is 0.029).
    assert np.all(np.abs(warm.mean(axis=0)) < 0.1)
    assert np.all(np.abs(warm.std(axis=0) - 1 / np.sqrt(3)) < 0.05)
    assert np.all(warm.min(axis=0) < -0.95) and np.all(warm.max(axis=0) > 0.95)
    # The policy is asked for exactly the steps after the warm-up.
    assert method.behaviour_calls == 500 - WARMUP


@pytest.mark.parametrize("name", list(_discrete_methods()))
def test_discrete_warmup_is_uniform_then_the_policy_acts(name):
    method = CountPolicyCalls(_discrete_methods()[name])
    env = RecordActions(GridWorldEnv(size=5, max_episode_steps=50))
    run_online(method, env, episodes=10, seed=3, buffer_size=1000)
    actions = np.asarray(env.actions[:WARMUP], np.int64)
    counts = np.bincount(actions, minlength=4)
    # 400 uniform draws over 4 actions: 100 each, std 8.7.
    assert counts.shape == (4,) and np.all(np.abs(counts - 100) < 40)
    assert method.behaviour_calls == 500 - WARMUP


def test_deep_authors_schedule_warms_up_on_the_replay_and_the_first_episode():
    counter = KernelCounter.from_spaces(_box(4), _box(2), capacity=64)
    config = DEEPConfig(hidden=(8,), batch_size=8, warmup_steps=30, warmup="authors")
    task = SACConfig(
        actor_hidden=(8,), critic_hidden=(8,), batch_size=8, warmup_steps=WARMUP,
        buffer_size=1000,
    )  # fmt: skip
    method = CountPolicyCalls(deep("sac", counter, task_config=task, config=config))
    assert method.random_steps == 30  # not the task agent's 400
    env = RecordActions(TimeLimit(PointMassEnv(), 20))
    res = run_online(method, env, episodes=3, seed=0, buffer_size=1000)
    assert method.behaviour_calls == 60 - 30
    # Task SAC updates from the end of the first episode: one per step of episodes 2-3,
    # although the replay never reaches the task agent's own warm-up of 400.
    assert int(res.state.task.step) == 40
    default = deep("sac", counter, task_config=task, config=SMALL_DEEP)
    assert default.config.warmup == "agent" and default.random_steps == WARMUP


def test_bad_warmup_schedule():
    with pytest.raises(InputError, match="config.warmup"):
        DEEPConfig(warmup="later")
