"""Seed groups: N seeds of one learner trained in lock-step in one process.

A :class:`SeedGroup` holds one :class:`~frugalrl.loop.online.OnlineLoop` per seed (its
own environment, evaluation environment, replay buffer, keys, run directory) and steps
them together: every group step is one env step of every seed still running. On a CPU
one small learner leaves the machine idle between its jitted calls; N of them fill the
gaps. Two interchangeable strategies run the learners:

``"calls"``
    Each seed's own jitted calls in turn: first every seed's act is dispatched, then
    seed by seed the env step (which waits for that seed's action only), the store and
    the update (not waited for), so one seed's update runs while the next seed's
    environment steps. Every seed executes exactly the operations of a single-seed run,
    so **seed s of a group gives bit-identical numbers to a single-seed run of seed s**
    (every metric but the timings ``wall_s``/``env_steps_per_s``).
``"vmap"``
    One ``jax.vmap``-ped act and one ``jax.vmap``-ped ``update_many`` over a leading
    seed axis of the stacked learner states (agents only: SAC, TD3, DDQN through
    :class:`~frugalrl.loop.learner.AgentLearner`). Keys, batches and environment
    episodes are those of the single-seed runs, but XLA may order a batched reduction
    differently, so the numbers agree with the single-seed run's within float
    rounding, which the env feedback then carries on: **``VMAP_RTOL``** (1e-3 relative,
    on the evaluation returns and the last losses of a few hundred learning steps of a
    2x32 SAC on Pendulum-v1) bounds the difference the tests accept; reruns of the
    same group are bit-identical.

    The seeds may be cut into ``blocks`` contiguous blocks, each with its own vmapped
    programs: a block's update is dispatched without waiting, so with a second core it
    can run while the next block's environments step. The default is one block: at 2x64
    the second block's calls cost more than the overlap gains (measured 1.8-2.0x one
    seed against 2.0-2.3x with one block, 8 seeds); at 2x256 on two cores 2 blocks gave
    1.26x (SAC) and 1.02x (TD3) against one block's 1.11x and 0.89x.
``"auto"``
    ``"vmap"`` when every learner is the same agent and config, on an accelerator or, on
    the CPU, when the agent's widest hidden layer is at most :data:`VMAP_MAX_CPU_WIDTH`
    (its per-call overhead is what vmapping saves); ``"calls"`` otherwise.

The strategy is not part of any run's config: a group's seed folders are single-seed
run folders (``train(..., seed=s, out=DIR/seed<s>)`` would resume one of them).
Checkpoints are taken by every seed at the same steps; after a kill the seeds resume
from their own checkpoints, which may be one checkpoint apart when the kill fell between
two seeds' saves ("calls" steps them apart until the group is done; "vmap" first brings
the ones behind up to the others with single-seed steps, bit-exact only for "calls").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache, partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.core.types import Transition
from frugalrl.loop import outputs
from frugalrl.loop.learner import AgentLearner
from frugalrl.loop.online import OnlineLoop

STRATEGIES = ("auto", "calls", "vmap")
"""The values of ``strategy``."""
MAX_GROUP = 64
"""The most seeds in one group."""
VMAP_MAX_CPU_WIDTH = 128
"""On the CPU, ``"auto"`` vmaps agents whose widest hidden layer is at most this wide:
measured on HalfCheetah-v5 with 8 seeds, vmap gave 2.0-2.3x one seed's env-steps/s at
2x64 (calls 0.96-1.18x) and 0.6-1.1x at 2x256 (calls 0.94-1.12x)."""
VMAP_RTOL = 1e-3
"""Relative tolerance within which a ``"vmap"`` seed's metrics match its single-seed run
(tested on a few hundred learning steps of a tiny SAC on Pendulum-v1)."""


def resolve_strategy(strategy: str, loops: Sequence[OnlineLoop]) -> str:
    """``"calls"`` or ``"vmap"`` for ``strategy`` (``"auto"``: see the module doc).

    Raises:
      InputError: an unknown strategy, or ``"vmap"`` with a learner that is not an agent
        (or seeds of different agents or configs, or warm-start episodes).
    """
    if strategy not in STRATEGIES:
        raise InputError(f"strategy: must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    why = _no_vmap(loops)
    if strategy == "auto":
        if why is not None:
            return "calls"
        if jax.default_backend() != "cpu":
            return "vmap"
        agent = loops[0].learner
        assert isinstance(agent, AgentLearner)  # _no_vmap found every learner an agent
        return "vmap" if widest_layer(agent.config) <= VMAP_MAX_CPU_WIDTH else "calls"
    if strategy == "vmap" and why is not None:
        raise InputError(f"--strategy: vmap {why}; use calls")
    return strategy


def widest_layer(config: Any) -> int:
    """The widest hidden layer of an agent config (``actor_hidden``, ``critic_hidden``,
    ``hidden``; 0 when it has none)."""
    names = ("actor_hidden", "critic_hidden", "hidden")
    return max((int(w) for n in names for w in (getattr(config, n, None) or ())), default=0)


def resolve_blocks(blocks: int | None) -> int:
    """The number of vmapped blocks ``"vmap"`` interleaves (``None``: see the module doc).

    Raises:
      InputError: ``blocks`` is not a positive integer.
    """
    if blocks is None:
        return 1
    if isinstance(blocks, bool) or not isinstance(blocks, int) or blocks < 1:
        raise InputError(f"blocks: must be a positive integer, got {blocks!r}")
    return blocks


def _no_vmap(loops: Sequence[OnlineLoop]) -> str | None:
    first = loops[0].learner
    if not isinstance(first, AgentLearner):
        return agents_only(first.name)
    for loop in loops:
        other = loop.learner
        if not isinstance(other, AgentLearner) or other.agent is not first.agent:
            return "needs every seed to run the same agent"
        if other.config != first.config:
            return "needs every seed to run the same agent config"
        if loop.warmstart_episodes:
            return "does not run warm-start episodes"
    return None


def agents_only(name: str) -> str:
    """Why ``"vmap"`` refuses the learner ``name``."""
    return f"supports the agents only (sac, td3, ddqn), not {name}"


@cache
def _vmapped(act: Any, update_many: Any) -> tuple[Any, Any]:
    """The agent's act and ``update_many`` vmapped over a leading seed axis, jitted (the
    stacked state donated); one pair per agent, compiled once per group size."""
    v_act = jax.jit(jax.vmap(lambda s, o, k: act(s, o, k, False)))
    v_update = jax.jit(jax.vmap(update_many), donate_argnums=0)
    return v_act, v_update


@partial(jax.jit, static_argnums=1)
def _draw_many(keys: jax.Array, shape: tuple[int, ...], sizes: jax.Array) -> jax.Array:
    """Every seed's replay indices in one call: row ``i`` is exactly what
    ``ReplayBuffer.sample_many(keys[i], *shape)`` draws from a buffer of ``sizes[i]``
    (``jax.random`` gives each key the same bits under ``vmap``)."""

    def draw(key: jax.Array, size: jax.Array) -> jax.Array:
        return jax.random.randint(key, shape, 0, size, dtype=np.int32)

    return jax.vmap(draw)(keys, sizes)


@jax.jit
def _stack(trees: list[Any]) -> Any:
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


@partial(jax.jit, static_argnums=1)
def _unstack(tree: Any, n: int) -> list[Any]:
    return [jax.tree.map(lambda x, i=i: x[i], tree) for i in range(n)]


@dataclass
class _Stack:
    """One vmapped block of a group: its loops and their stacked learner states."""

    loops: list[OnlineLoop]
    state: Any
    info: Any = None  # the last update's stacked info, until handed to the loops


def _split(loops: list[OnlineLoop], blocks: int) -> list[list[OnlineLoop]]:
    """``loops`` in ``min(blocks, len(loops))`` contiguous blocks, sizes within one."""
    k = min(blocks, len(loops))
    cuts = [round(i * len(loops) / k) for i in range(k + 1)]
    return [loops[cuts[i] : cuts[i + 1]] for i in range(k)]


class SeedGroup:
    """N online loops (one per seed) stepped in lock-step; see the module doc.

    Args:
      loops: one :class:`OnlineLoop` per seed, built (and restored, to resume) by the
        caller; each writes its own run directory.
      strategy: ``"calls"``, ``"vmap"`` or ``"auto"``.
      blocks: ``"vmap"`` only: the seeds are cut into this many contiguous blocks, each
        vmapped on its own (default :func:`resolve_blocks`).

    Raises:
      InputError: no loops, more than :data:`MAX_GROUP`, two loops of one seed, or a
        strategy that cannot run them (:func:`resolve_strategy`).
    """

    def __init__(
        self, loops: Sequence[OnlineLoop], strategy: str = "auto", blocks: int | None = None
    ) -> None:
        self.loops = list(loops)
        if not self.loops:
            raise InputError("seeds: give at least one seed")
        if len(self.loops) > MAX_GROUP:
            raise InputError(f"seeds: at most {MAX_GROUP} seeds in one group")
        seeds = [loop.seed for loop in self.loops]
        if len(set(seeds)) != len(seeds):
            raise InputError(f"seeds: each seed once, got {seeds}")
        self.strategy = resolve_strategy(strategy, self.loops)
        self.blocks = resolve_blocks(blocks)
        self._stacks: list[_Stack] = []  # "vmap": the running loops' states, per block

    @property
    def t(self) -> int:
        """Env steps taken by the whole group."""
        return sum(loop.t for loop in self.loops)

    @property
    def progress(self) -> int:
        """The group's progress: the sum of its loops' (steps or training episodes)."""
        return sum(loop.progress for loop in self.loops)

    def running(self) -> list[OnlineLoop]:
        """The loops whose budget is not spent."""
        return [loop for loop in self.loops if not loop.finished]

    # -- one group step --------------------------------------------------------------
    def step_calls(self, loops: Sequence[OnlineLoop]) -> list[bool]:
        """One env step of each of ``loops``, each learner's jitted calls in turn."""
        actions = [loop.act_phase() for loop in loops]  # every act dispatched first
        ended = []
        for loop, action in zip(loops, actions, strict=True):
            ended.append(loop.env_phase(action))  # waits for this seed's action only
            loop.learn_phase()  # dispatched, not waited for
        return ended

    def step_vmap(self, loops: Sequence[OnlineLoop]) -> list[bool]:
        """One env step of each of ``loops`` (all at the same step): per block of seeds,
        one vmapped act and one vmapped update. As in :meth:`step_calls`, every block's
        act is dispatched first, then block by block the env steps and the update (not
        waited for), so one block's update runs while the next block's envs step."""
        parts = _split(list(loops), self.blocks)
        if [stack.loops for stack in self._stacks] != parts:
            self._restack(parts)
        actions = [self._act_stack(stack) for stack in self._stacks]
        return [
            e
            for stack, acted in zip(self._stacks, actions, strict=True)
            for e in self._learn_stack(stack, acted)
        ]

    def _act_stack(self, stack: _Stack) -> Any:
        loops = stack.loops
        first = loops[0]
        learner = first.learner
        assert isinstance(learner, AgentLearner)
        for loop in loops:
            loop.prepare_step()
        if not first.policy_acts:
            return [loop.act_phase() for loop in loops]
        v_act, _ = _vmapped(learner.agent.act, learner.agent.update_many)
        obs = np.stack([np.asarray(loop.obs, np.float32) for loop in loops])
        keys = np.stack([loop.keys(loop.t)[0] for loop in loops])
        return v_act(stack.state, obs, keys)  # dispatched, not waited for

    def _learn_stack(self, stack: _Stack, acted: Any) -> list[bool]:
        loops = stack.loops
        learner = loops[0].learner
        assert isinstance(learner, AgentLearner)
        actions = acted if isinstance(acted, list) else np.asarray(acted)
        ended = [loop.env_phase(a) for loop, a in zip(loops, actions, strict=True)]
        go = {loop.learns and learner.ready(loop.buffer, loop.t) for loop in loops}
        if len(go) != 1:
            raise RuntimeError("seed group: the seeds went out of step (internal error)")
        if go.pop():
            _, v_update = _vmapped(learner.agent.act, learner.agent.update_many)
            u, b = int(learner.config.updates_per_step), int(learner.config.batch_size)
            sample_keys = np.stack([loop.pending_keys[0] for loop in loops])
            sizes = np.asarray([len(loop.buffer) for loop in loops], np.int32)
            idx = np.asarray(_draw_many(sample_keys, (u, b), sizes))  # = each sample_many's
            batches = [loop.buffer.gather(i) for loop, i in zip(loops, idx, strict=True)]
            batch = Transition(*(np.stack(field) for field in zip(*batches, strict=True)))
            update_keys = np.stack([loop.pending_keys[1] for loop in loops])
            stack.state, stack.info = v_update(stack.state, batch, update_keys)
            for loop in loops:
                loop.record_updates(u, None)  # the info is handed over by _sync
        return ended

    def _restack(self, parts: list[list[OnlineLoop]]) -> None:
        self._sync()
        self._stacks = [_Stack(part, _stack([loop.state for loop in part])) for part in parts]

    def _sync(self) -> None:
        """Hand the stacked states (and last infos) back to their loops."""
        for stack in self._stacks:
            states = _unstack(stack.state, len(stack.loops))
            info = None if stack.info is None else jax.device_get(stack.info)
            for i, loop in enumerate(stack.loops):
                loop.state = states[i]
                if info is not None:
                    loop.record_updates(0, {k: v[i] for k, v in info.items()})
            stack.info = None

    # -- the run ---------------------------------------------------------------------
    def run(
        self,
        *,
        progress: bool = False,
        tensorboard: bool = True,
        on_episode: Callable[[OnlineLoop], None] | None = None,
    ) -> list[dict[str, Any]]:
        """Run every seed until its budget is spent; returns each seed's metrics (as
        :meth:`OnlineLoop.run`, in the order of the loops).

        ``on_episode`` is called with a seed's loop after each of its finished episodes.
        The progress bar counts the env steps of the whole group (total env-steps/s), or
        its finished training episodes where the seeds have episode budgets.
        """
        loops = self.loops
        total = sum(
            loop.steps if loop.steps is not None else int(loop.max_episodes or 0) for loop in loops
        )
        first = loops[0]
        title = str(first.run_cfg.get("agent") or first.run_cfg.get("learner") or "train")
        bar = outputs.ProgressBar(
            total, self.progress, enabled=progress, title=f"{title} x{len(loops)} {self.strategy}"
        )
        for loop in loops:
            loop.start_clock(tensorboard)
        try:
            while running := self.running():
                if self.strategy == "vmap":
                    behind = [loop for loop in running if loop.t < max(r.t for r in running)]
                    if behind:  # resumed from checkpoints of different steps: catch up
                        self._sync()
                        self._stacks = []
                        stepped, ended = behind, [loop.step() for loop in behind]
                    else:
                        stepped, ended = running, self.step_vmap(running)
                    if any(loop.needs_state(e) for loop, e in zip(stepped, ended, strict=True)):
                        self._sync()
                else:
                    stepped, ended = running, self.step_calls(running)
                bar.advance(self.progress)
                for loop, e in zip(stepped, ended, strict=True):
                    loop.after_step(e, bar, on_episode)
            self._sync()
            for loop in loops:
                loop.stop_clock()
        finally:
            bar.close()
            for loop in loops:
                loop.close_writer()
        return [loop.finish() for loop in loops]
