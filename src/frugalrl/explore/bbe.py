"""Bonus-based exploration (BBE, thesis Alg. 1, §3.2.2) and the plain-agent baseline.

BBE adds ``scale * R+(s, a)`` to the reward *when the transition is collected* (the
count before the visit is added, Alg. 1 lines 4-7) and trains one agent on the sum;
the thesis sweeps ``scale`` in ``{1e-2, 1e-1, 1, 10}`` and uses 1. :func:`plain` is the
wrapped agent alone. Both are :class:`frugalrl.loop.learner.Learner` s of the online loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, partial
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from frugalrl.core.errors import InputError
from frugalrl.core.replay import ReplayBuffer
from frugalrl.core.types import EnvSpec
from frugalrl.explore.bonuses import Bonus, count_bonus
from frugalrl.loop.learner import AgentLearner, Learned

Array = jax.Array

BBE_SCALES = (1e-2, 1e-1, 1.0, 10.0)
"""The bonus scales the thesis sweeps (§3.5.2.3); 1 was best overall."""


def _resolve(agent: Any, config: Any) -> tuple[Any, Any]:
    from frugalrl.agents import get_agent

    agent = get_agent(agent) if isinstance(agent, str) else agent
    return agent, agent.preset("default") if config is None else config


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
    bonus: Bonus = count_bonus
    """Counts to novelty rewards (eq. 3.1, clipped: ``min(1, N^-1/2)``)."""
    name = "bbe"

    @cached_property
    def plain(self) -> AgentLearner:
        """The wrapped agent as a learner: BBE acts, warms up and updates as it does,
        on the bonus-augmented rewards."""
        return AgentLearner(self.agent, self.config)

    @property
    def discrete(self) -> bool:
        """Whether the agent is discrete."""
        return self.plain.discrete

    @property
    def random_steps(self) -> int:
        """Env steps acted uniformly at random at the start (the agent's ``warmup_steps``)."""
        return self.plain.random_steps

    @property
    def buffer_size(self) -> int:
        """The agent's ``buffer_size``."""
        return self.plain.buffer_size

    def init(self, key: Array, spec: EnvSpec) -> BBEState:
        """Agent state and empty counts."""
        return BBEState(self.agent.init(key, spec, self.config), self.counter.init())

    def act(self, state: BBEState, obs: Array, key: Array, deterministic: bool = False) -> Array:
        """The agent's action."""
        return self.agent.act(state.agent, obs, key, deterministic)

    @partial(jax.jit, static_argnums=0)
    def _observe(self, counts: Any, obs: Array, action: Array, key: Array) -> tuple[Any, Array]:
        n = self.counter.pairs(counts, obs[None], jnp.asarray(action)[None])[0]
        return self.counter.insert(counts, obs, action, key), self.bonus(n)

    def observe_transition(
        self, state: BBEState, obs: Any, action: Any, reward: float, key: Array
    ) -> tuple[BBEState, float]:
        """Bonus from the count *before* this visit, then count it (Alg. 1 lines 5-7)."""
        counts, bonus = self._observe(
            state.counts, jnp.asarray(obs, jnp.float32), jnp.asarray(action), key
        )
        return state.replace(counts=counts), float(reward) + self.scale * float(bonus)

    def learn(
        self,
        state: BBEState,
        replay: ReplayBuffer,
        sample_key: Array,
        update_key: Array,
        *,
        step: int,
        episodes_done: int = 0,
    ) -> Learned:
        """The agent's updates on the logged (bonus-augmented) rewards."""
        learned = self.plain.learn(state.agent, replay, sample_key, update_key, step=step)
        return learned._replace(state=state.replace(agent=learned.state))


def bbe(
    agent: Any,
    counter: Any,
    *,
    config: Any = None,
    scale: float = 1.0,
    bonus: Bonus = count_bonus,
) -> BBE:
    """Wrap an agent with bonus-based exploration (Alg. 1).

    Args:
      agent: a :class:`frugalrl.agents.Agent` or its name.
      counter: a :class:`KernelCounter` or :class:`TabularCounter`.
      config: the agent's config (``default`` preset if ``None``).
      scale: bonus scale ``> 0``.
      bonus: counts to novelty rewards (:class:`~frugalrl.explore.bonuses.Bonus`; the
        thesis's ``min(1, N^-1/2)`` by default).

    Returns:
      A :class:`BBE`.
    """
    if not scale > 0:
        raise InputError(f"scale: must be positive, got {scale!r}")
    if not callable(bonus):
        raise InputError(f"bonus: expected a function of the counts, got {bonus!r}")
    agent, config = _resolve(agent, config)
    return BBE(agent, config, counter, float(scale), bonus)


def plain(agent: Any, *, config: Any = None) -> AgentLearner:
    """The agent alone, as a learner of the online loop (the no-bonus baseline)."""
    agent, config = _resolve(agent, config)
    return AgentLearner(agent, config)
