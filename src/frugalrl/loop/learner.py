"""What the online loop needs from a learner, and the adapter that makes an agent one.

The loop (:class:`frugalrl.loop.online.OnlineLoop`) runs anything with this shape: plain
SAC/TD3/DDQN (through :class:`AgentLearner`), DEEP and BBE around them, SAC 2Q, and
through :class:`PlanLearner` learners that act with plans run open-loop and write their
own replay rows (DynE-TD3). The loop owns the environment, the replay buffer, the keys,
evaluation and checkpoints; the learner owns its state and decides, each env step,
whether and how to update.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol, runtime_checkable

import jax
import numpy as np

from frugalrl.core.replay import FieldReplay, ReplayBuffer
from frugalrl.core.types import EnvSpec

Array = jax.Array


class Learned(NamedTuple):
    """What one env step's :meth:`Learner.learn` returns."""

    state: Any
    """The learner's new state."""
    info: Any
    """Scalars of the last update (``{}`` when none ran)."""
    updates: int
    """Gradient steps taken (0 before the warm-up ends)."""


@runtime_checkable
class Learner(Protocol):
    """An online learner the loop can run.

    ``state`` is a JAX pytree (it is checkpointed leaf by leaf and restored into the
    structure :meth:`init` gives); every method is pure in it.
    """

    @property
    def name(self) -> str:
        """A short name (run configs, progress bars, error messages)."""
        ...

    @property
    def discrete(self) -> bool:
        """Whether it acts in a ``Discrete(n)`` space (else a ``[-1, 1]`` box)."""
        ...

    @property
    def random_steps(self) -> int:
        """Env steps the loop acts uniformly at random first (the warm-up)."""
        ...

    @property
    def buffer_size(self) -> int:
        """Replay capacity it expects (the loop caps it at the run's steps)."""
        ...

    def init(self, key: Array, spec: EnvSpec) -> Any:
        """The initial state for ``spec``."""
        ...

    def act(self, state: Any, obs: Any, key: Any, deterministic: bool = False) -> Any:
        """An action; ``deterministic=True`` is the policy that is evaluated."""
        ...

    def observe_transition(
        self, state: Any, obs: Any, action: Any, reward: float, key: Any
    ) -> tuple[Any, float]:
        """See one transition before it is stored; returns the reward to store."""
        ...

    def learn(
        self,
        state: Any,
        replay: ReplayBuffer,
        sample_key: Any,
        update_key: Any,
        *,
        step: int,
        episodes_done: int,
    ) -> Learned:
        """This env step's updates (none during the warm-up), sampled from ``replay``.

        ``step`` counts the env steps taken so far (this one included), ``episodes_done``
        the episodes finished before this step.
        """
        ...


Carry = dict[str, Any]
"""A :class:`PlanLearner`'s acting memory within one episode: numpy arrays by name."""


@runtime_checkable
class ReplayOwner(Protocol):
    """A learner that builds its own replay and writes its rows (uint8 frames, plan rows)
    instead of the loop's :class:`ReplayBuffer` of transitions."""

    def make_replay(self, spec: EnvSpec, capacity: int) -> FieldReplay:
        """The empty replay this learner samples from."""
        ...

    def store(
        self,
        replay: FieldReplay,
        carry: Carry,
        obs: Any,
        action: Any,
        reward: float,
        next_obs: Any,
        terminated: bool,
        truncated: bool,
    ) -> Carry:
        """See one transition; add the rows it completes to ``replay``; the new carry."""
        ...


@runtime_checkable
class PlanLearner(Learner, ReplayOwner, Protocol):
    """A learner whose acting carries memory within an episode and that writes its own
    replay rows: DynE-TD3 picks an embedded action at the start of each plan, runs its
    ``k`` decoded raw actions open-loop and stores the plan's steps (with targets that
    need all of its rewards) when the plan ends.

    The loop starts a carry with :meth:`start_episode` at every reset (training and
    evaluation alike), asks :meth:`act_in_plan` for each raw action, hands every
    transition to :meth:`store` instead of adding it to a :class:`ReplayBuffer`
    itself, and checkpoints the carry with the rest, so a resume mid-plan is exact.
    Actions are sent to the environment as they are (the learner keeps them in its
    action space's bounds; nothing is clipped to ``[-1, 1]``).
    """

    def start_episode(self, spec: EnvSpec) -> Carry:
        """The carry at an episode's first step."""
        ...

    def act_in_plan(
        self,
        state: Any,
        carry: Carry,
        obs: Any,
        key: Any,
        *,
        deterministic: bool,
        explore_randomly: bool,
    ) -> tuple[np.ndarray, Carry]:
        """The raw action of this step and the new carry (``carry`` is not modified).

        ``explore_randomly`` is true during the loop's random warm-up; a plan started
        then runs to its end.
        """
        ...


class ConfiguredLearner:
    """What a :class:`Learner` with an off-policy config (``warmup_steps``,
    ``buffer_size``) has in common: its warm-up and replay sizes are its config's, its
    actions are continuous unless it says otherwise, and it stores the task reward.

    A base for frozen dataclasses that have a ``config`` field and a :attr:`name`
    (:class:`AgentLearner`, DynE-TD3, pixel TD3).
    """

    config: Any
    """The hyperparameters (a frozen dataclass of the subclass)."""

    @property
    def discrete(self) -> bool:
        """``False``: continuous actions (a ``Box``)."""
        return False

    @property
    def random_steps(self) -> int:
        """The config's ``warmup_steps``."""
        return int(self.config.warmup_steps)

    @property
    def buffer_size(self) -> int:
        """The config's ``buffer_size``."""
        return int(self.config.buffer_size)

    def observe_transition(
        self, state: Any, obs: Any, action: Any, reward: float, key: Any
    ) -> tuple[Any, float]:
        """Nothing to count; the stored reward is the task reward."""
        return state, reward


class FusedUpdateLearner(ConfiguredLearner):
    """A :class:`ConfiguredLearner` that learns as an off-policy agent does: once
    :meth:`ready`, each env step runs ``updates_per_step`` gradient steps fused in one
    :meth:`update_many` call on a ``(U, B)`` batch sampled from its replay.

    A subclass gives :meth:`update_many` (:class:`AgentLearner`, pixel TD3).
    """

    def update_many(self, state: Any, batch: Any, key: Array) -> tuple[Any, Any]:
        """``U`` gradient steps on a ``(U, B)`` batch: the new state and the last step's
        scalars."""
        raise NotImplementedError(f"{type(self).__name__} gives no update_many")

    def ready(self, replay: FieldReplay, step: int) -> bool:
        """Whether the warm-up is over and the replay holds a batch (or is full)."""
        c = self.config
        return step >= int(c.warmup_steps) and len(replay) >= min(
            int(c.batch_size), replay.capacity
        )

    def learn(
        self,
        state: Any,
        replay: FieldReplay,
        sample_key: Array,
        update_key: Array,
        *,
        step: int,
        episodes_done: int = 0,
    ) -> Learned:
        """``updates_per_step`` fused :meth:`update_many` steps once :meth:`ready`."""
        if not self.ready(replay, step):
            return Learned(state, {}, 0)
        c = self.config
        u = int(c.updates_per_step)
        batch = replay.sample_many(sample_key, u, int(c.batch_size))
        new_state, info = self.update_many(state, batch, update_key)
        return Learned(new_state, info, u)


@dataclass(frozen=True, eq=False)
class AgentLearner(FusedUpdateLearner):
    """An off-policy agent (SAC, TD3, DDQN) as a :class:`Learner`.

    After its ``warmup_steps``, and once the replay holds a batch (or is full, for a run
    shorter than a batch), each env step runs ``updates_per_step`` gradient steps fused
    in one ``agent.update_many`` call on a ``(U, B)`` batch.
    """

    agent: Any
    """The :class:`frugalrl.agents.Agent`."""
    config: Any
    """Its config."""

    @property
    def name(self) -> str:
        """The agent's name (``sac``, ``td3``, ``ddqn``)."""
        return str(self.agent.name)

    @property
    def discrete(self) -> bool:
        """Whether the agent is discrete."""
        return bool(self.agent.discrete)

    def init(self, key: Array, spec: EnvSpec) -> Any:
        """The agent's initial state."""
        return self.agent.init(key, spec, self.config)

    def act(self, state: Any, obs: Array, key: Array, deterministic: bool = False) -> Array:
        """The agent's action."""
        return self.agent.act(state, obs, key, deterministic)

    def update_many(self, state: Any, batch: Any, key: Array) -> tuple[Any, Any]:
        """The agent's ``update_many``."""
        return self.agent.update_many(state, batch, key)
