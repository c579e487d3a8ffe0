"""Bonus-based exploration (BBE, thesis Alg. 1, §3.2.2) and the plain-agent baseline.

BBE adds ``scale * R+(s, a)`` to the reward *when the transition is collected* (the
count before the visit is added, Alg. 1 lines 4-7) and trains one agent on the sum;
the thesis sweeps ``scale`` in ``{1e-2, 1e-1, 1, 10}`` and uses 1. :class:`Plain` is the
wrapped agent alone, with the same loop interface.

Both expose ``init(key, spec)``, ``observe_transition(state, obs, action, reward, key) ->
(state, logged_reward)``, ``train(state, replay, key)`` (the agent's updates of one env
step after its warm-up) and ``act(state, obs, key, deterministic)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from frugalrl.core.errors import InputError
from frugalrl.core.replay import ReplayBuffer
from frugalrl.core.types import EnvSpec
from frugalrl.explore.bonuses import count_bonus

Array = jax.Array

BBE_SCALES = (1e-2, 1e-1, 1.0, 10.0)
"""The bonus scales the thesis sweeps (§3.5.2.3); 1 was best overall."""


def _resolve(agent: Any, config: Any) -> tuple[Any, Any]:
    from frugalrl.agents import get_agent

    agent = get_agent(agent) if isinstance(agent, str) else agent
    return agent, agent.preset("default") if config is None else config


@dataclass(frozen=True, eq=False)
class Plain:
    """An agent alone (no exploration bonus), with the exploration loop's interface."""

    agent: Any
    """The :class:`frugalrl.agents.Agent`."""
    config: Any
    """Its config."""
    name = "plain"

    @property
    def discrete(self) -> bool:
        """Whether the agent is discrete."""
        return bool(self.agent.discrete)

    @property
    def random_steps(self) -> int:
        """Env steps acted uniformly at random at the start (the agent's ``warmup_steps``)."""
        return int(self.config.warmup_steps)

    def init(self, key: Array, spec: EnvSpec) -> Any:
        """The agent's initial state."""
        return self.agent.init(key, spec, self.config)

    def act(self, state: Any, obs: Array, key: Array, deterministic: bool = False) -> Array:
        """The agent's action."""
        return self.agent.act(state, obs, key, deterministic)

    def observe_transition(
        self, state: Any, obs: Any, action: Any, reward: float, key: Array
    ) -> tuple[Any, float]:
        """Nothing to count; the logged reward is the task reward."""
        return state, reward

    def train(
        self, state: Any, replay: ReplayBuffer, key: Array, episodes_done: int = 0
    ) -> tuple[Any, Any]:
        """``updates_per_step`` fused agent steps once the replay holds its warm-up."""
        c = self.config
        if len(replay) < max(c.warmup_steps, c.batch_size):
            return state, {}
        k1, k2 = jax.random.split(key)
        return self.agent.update_many(
            state, replay.sample_many(k1, c.updates_per_step, c.batch_size), k2
        )


class BBEState(struct.PyTreeNode):
    """BBE's state: the agent's and the counter's."""

    agent: Any
    """Agent state."""
    counts: Any
    """Counter state."""


@dataclass(frozen=True, eq=False)
class BBE:
    """An agent trained on ``r + scale * R+(s, a)`` logged at collection (Alg. 1)."""

    agent: Any
    """The :class:`frugalrl.agents.Agent`."""
    config: Any
    """Its config."""
    counter: Any
    """A :class:`KernelCounter` or :class:`TabularCounter`."""
    scale: float = 1.0
    """Bonus scale (§3.5.2.3: 1)."""
    name = "bbe"

    @property
    def discrete(self) -> bool:
        """Whether the agent is discrete."""
        return bool(self.agent.discrete)

    @property
    def random_steps(self) -> int:
        """Env steps acted uniformly at random at the start (the agent's ``warmup_steps``)."""
        return int(self.config.warmup_steps)

    def init(self, key: Array, spec: EnvSpec) -> BBEState:
        """Agent state and empty counts."""
        return BBEState(self.agent.init(key, spec, self.config), self.counter.init())

    def act(self, state: BBEState, obs: Array, key: Array, deterministic: bool = False) -> Array:
        """The agent's action."""
        return self.agent.act(state.agent, obs, key, deterministic)

    @partial(jax.jit, static_argnums=0)
    def _observe(self, counts: Any, obs: Array, action: Array, key: Array) -> tuple[Any, Array]:
        n = self.counter.pairs(counts, obs[None], jnp.asarray(action)[None])[0]
        return self.counter.insert(counts, obs, action, key), count_bonus(n)

    def observe_transition(
        self, state: BBEState, obs: Any, action: Any, reward: float, key: Array
    ) -> tuple[BBEState, float]:
        """Bonus from the count *before* this visit, then count it (Alg. 1 lines 5-7)."""
        counts, bonus = self._observe(
            state.counts, jnp.asarray(obs, jnp.float32), jnp.asarray(action), key
        )
        return state.replace(counts=counts), float(reward) + self.scale * float(bonus)

    def train(
        self, state: BBEState, replay: ReplayBuffer, key: Array, episodes_done: int = 0
    ) -> tuple[Any, Any]:
        """The agent's updates on the logged (bonus-augmented) rewards."""
        c = self.config
        if len(replay) < max(c.warmup_steps, c.batch_size):
            return state, {}
        k1, k2 = jax.random.split(key)
        batch = replay.sample_many(k1, c.updates_per_step, c.batch_size)
        agent_state, info = self.agent.update_many(state.agent, batch, k2)
        return state.replace(agent=agent_state), info


def bbe(agent: Any, counter: Any, *, config: Any = None, scale: float = 1.0) -> BBE:
    """Wrap an agent with bonus-based exploration (Alg. 1).

    Args:
      agent: a :class:`frugalrl.agents.Agent` or its name.
      counter: a :class:`KernelCounter` or :class:`TabularCounter`.
      config: the agent's config (``default`` preset if ``None``).
      scale: bonus scale ``> 0``.

    Returns:
      A :class:`BBE`.
    """
    if not scale > 0:
        raise InputError(f"scale: must be positive, got {scale!r}")
    agent, config = _resolve(agent, config)
    return BBE(agent, config, counter, float(scale))


def plain(agent: Any, *, config: Any = None) -> Plain:
    """The agent alone, with the exploration loop's interface."""
    agent, config = _resolve(agent, config)
    return Plain(agent, config)
