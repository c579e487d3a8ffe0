"""The one online loop: act, step, observe, store, learn; evaluate; checkpoint; resume exactly.

It runs any :class:`frugalrl.loop.learner.Learner`: SAC/TD3/DDQN (through
:class:`~frugalrl.loop.learner.AgentLearner`), DEEP, BBE, SAC 2Q; a
:class:`~frugalrl.loop.learner.ReplayOwner` (pixel TD3) brings its own replay and rows,
a :class:`~frugalrl.loop.learner.PlanLearner` (DynE-TD3) its acting carry and
unclipped actions as well (see those protocols). One environment step
``t`` (0-based):

1. action: from the warm-start policy during warm-start episodes; uniform random for
   ``t < learner.random_steps`` (drawn from the step's JAX key); else
   ``learner.act(state, obs, key, deterministic=False)``; continuous actions are clipped
   to ``[-1, 1]``;
2. ``env.step``; a non-finite observation or reward stops the run with an error naming
   the step; ``learner.observe_transition`` sees the transition (counts) and returns the
   reward to store (BBE's bonus-augmented one); the transition goes to the replay with
   ``terminated`` and ``truncated`` kept apart (a time-limit end still bootstraps);
3. ``learner.learn``: the step's updates (the learner gates its own warm-up);
4. every ``eval_every`` steps (and at the last step), or every ``eval_every_episodes``
   training episodes: deterministic evaluation over ``eval_episodes`` episodes on a
   separate environment; one row of ``metrics.csv``; none before step ``eval_from``
   (the run key; :func:`frugalrl.loop.train` sets it to the warm-up's end) except at
   the last step;
5. every ``checkpoint_every`` steps: an atomic checkpoint.

The budget is ``steps`` env steps, or ``episodes`` training episodes (after
``warmstart_episodes`` acted by a given policy, whose steps count towards the random
warm-up), whichever ends first.

**Randomness is a function of (seed, counters) only**, which is what makes resume exact:
the keys of step ``t`` are ``split(fold_in(fold_in(PRNGKey(seed), 1), t), 3)`` (act,
sample, update) and its observe key is ``fold_in(fold_in(PRNGKey(seed), 3), t)``; the
warm-start policy's numpy generator at step ``t`` is seeded with ``(seed, t)``; training
episode ``k`` resets with ``episode_seed(seed, TRAIN, k)`` and evaluation episode ``j``
with ``episode_seed(seed, EVAL, j)``. A checkpoint (at any step, mid-episode included)
stores the learner state (parameters, targets, optimiser states, counts, counters), the
replay buffer, the loop counters, the metric rows so far and the actions taken since
the current episode's reset. Resuming re-creates the environment, resets it with the
episode's seed and replays those actions, then checks that the observation reached is
bit-identical to the one saved (a non-deterministic environment is reported, not
silently resumed). From there every input of every step is the same as in the
uninterrupted run, so the final metrics are exactly equal (same machine, same versions).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import jax
import numpy as np

from frugalrl.core.distributions import uniform_action
from frugalrl.core.errors import InputError
from frugalrl.core.io import atomic_write_json, to_jsonable
from frugalrl.core.replay import ReplayBuffer
from frugalrl.core.types import EnvSpec
from frugalrl.loop import checkpoint as ckpt
from frugalrl.loop import outputs
from frugalrl.loop.evaluate import TRAIN, check_finite, episode_seed, evaluate_learner
from frugalrl.loop.keys import StepKeys
from frugalrl.loop.learner import Carry, Learner, PlanLearner, ReplayOwner

SUMMARY_FILE = "summary.json"
CARRY_PREFIX = "carry."
"""Checkpoint arrays of a :class:`PlanLearner`'s carry are named ``carry.<name>``."""

WarmstartPolicy = Callable[[Any, np.random.Generator], Any]
"""``(obs, numpy generator) -> action`` of the warm-start episodes."""


class Observer(Protocol):
    """Sees every observation of the training episodes (e.g. to count distinct states).

    Observers are the caller's: the loop does not checkpoint them, so after a resume an
    observer sees only the steps taken by this process.
    """

    def reset(self, obs: Any, *, warm: bool) -> None:
        """The first observation of an episode."""
        ...

    def step(self, next_obs: Any, *, done: bool, warm: bool) -> None:
        """The observation reached by one step; ``done`` ends the episode."""
        ...


def config_hash(run: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of a run config."""
    return hashlib.sha256(json.dumps(to_jsonable(run), sort_keys=True).encode()).hexdigest()


def env_action(action: np.ndarray, discrete: bool) -> Any:
    """What ``env.step`` gets: an ``int``, or the action clipped to ``[-1, 1]``."""
    return int(action) if discrete else np.clip(action, -1.0, 1.0).astype(np.float32)


def _budget(run: Mapping[str, Any], name: str) -> int | None:
    value = run.get(name)
    return None if value is None else int(value)


class OnlineLoop:
    """The mutable edge of an online run (envs, replay, counters); see the module doc.

    Args:
      learner: what learns (:class:`~frugalrl.loop.learner.Learner`).
      spec: the environment's spaces.
      env, eval_env: training and evaluation environments (Gymnasium API).
      run: the run config: ``seed``, ``env`` (a name for messages), ``eval_episodes`` and
        the budget and schedule keys ``steps``, ``episodes``, ``eval_every``,
        ``eval_every_episodes``, ``warmstart_episodes``, ``train_during_warmstart``,
        ``buffer_size``, ``stop_at_return``, ``eval_from`` (absent: unlimited / never / off / the
        learner's). Its hash is stored in every checkpoint.
      root: run directory (``None``: nothing is written).
      checkpoint_every: checkpoint every this many steps (0: only at the end).
      on_evaluate: called after each evaluation with ``(loop, row)``.
      warmstart_policy: acts in the ``warmstart_episodes`` first episodes.
      observers: see every training observation (not checkpointed).
    """

    def __init__(
        self,
        learner: Learner,
        spec: EnvSpec,
        env: Any,
        eval_env: Any,
        run: dict[str, Any],
        root: Path | None,
        checkpoint_every: int,
        on_evaluate: Callable[[OnlineLoop, dict[str, Any]], None] | None = None,
        *,
        warmstart_policy: WarmstartPolicy | None = None,
        observers: Sequence[Observer] = (),
    ) -> None:
        self.learner, self.spec = learner, spec
        self.env, self.eval_env, self.run_cfg, self.root = env, eval_env, run, root
        self.seed = int(run["seed"])
        self.steps = _budget(run, "steps")
        self.max_episodes = _budget(run, "episodes")
        if self.steps is None and self.max_episodes is None:
            raise InputError("steps: give a budget of steps or of episodes")
        self.warmstart_episodes = int(run.get("warmstart_episodes", 0))
        if self.warmstart_episodes and warmstart_policy is None:
            raise InputError("warmstart_policy: required when warmstart_episodes > 0")
        self.warmstart_policy = warmstart_policy
        self.plan: PlanLearner | None = learner if isinstance(learner, PlanLearner) else None
        if self.plan is not None and self.warmstart_episodes:
            raise InputError(f"warmstart_episodes: {learner.name} plans its own actions")
        self.owner: ReplayOwner | None = learner if isinstance(learner, ReplayOwner) else None
        self.carry: Carry = {}
        self._action_dtype = np.dtype(np.int32 if spec.discrete else np.float32)
        self.train_during_warmstart = bool(run.get("train_during_warmstart", False))
        self.eval_every = int(run.get("eval_every", 0))
        self.eval_every_episodes = int(run.get("eval_every_episodes", 0))
        self.eval_from = int(run.get("eval_from", 0))
        self.env_id = str(run["env"])
        self.checkpoint_every = checkpoint_every
        self.on_evaluate = on_evaluate
        self.observers = list(observers)
        base = jax.random.PRNGKey(self.seed)
        self.keys = StepKeys(jax.random.fold_in(base, 1))
        self.observe_keys = StepKeys(jax.random.fold_in(base, 3), split=False)
        self.eval_key = jax.random.fold_in(base, 2)
        self.state = learner.init(jax.random.fold_in(base, 0), spec)
        size = int(run.get("buffer_size", learner.buffer_size))
        capacity = max(1, min(size, self.steps) if self.steps is not None else size)
        self.buffer: Any = (
            self.owner.make_replay(spec, capacity)
            if self.owner is not None
            else ReplayBuffer.for_spec(spec, capacity)
        )
        self.t = 0
        self.stopped = False
        self.episode = 0
        self.updates = 0
        self.ep_return = 0.0
        self.ep_actions: list[np.ndarray] = []
        self.episodes: list[dict[str, Any]] = []
        self.evals: list[dict[str, Any]] = []
        self.last_info: dict[str, float] = {}
        self.wall_s = 0.0
        self._info: Any = {}
        self._info_fresh = False
        self._reset_pending = False
        self._pending: tuple[bool, int, Any, Any] = (False, 0, None, None)
        self._writer: Any = None
        self._clock = time.perf_counter()
        self.obs = self._reset()

    # -- episodes --------------------------------------------------------------------
    @property
    def warm(self) -> bool:
        """Whether the current episode is a warm-start one."""
        return self.episode < self.warmstart_episodes

    @property
    def training_episodes(self) -> int:
        """Finished episodes after the warm start."""
        return max(0, self.episode - self.warmstart_episodes)

    def _reset(self) -> Any:
        obs, _ = self.env.reset(seed=episode_seed(self.seed, TRAIN, self.episode))
        self._reset_pending = False
        if self.plan is not None:
            self.carry = self.plan.start_episode(self.spec)
        for o in self.observers:
            o.reset(obs, warm=self.warm)
        return obs

    # -- checkpointing ---------------------------------------------------------------
    def _meta(self) -> dict[str, Any]:
        return {
            "config_hash": config_hash(self.run_cfg),
            "t": self.t,
            "stopped": self.stopped,
            "episode": self.episode,
            "updates": self.updates,
            "ep_return": self.ep_return,
            "episodes": self.episodes,
            "evals": self.evals,
            "last_info": self.last_info,
            "wall_s": self.wall_s,
            "reset_pending": self._reset_pending,
        }

    def save(self) -> None:
        """Write the checkpoint (atomic)."""
        assert self.root is not None
        shape = (len(self.ep_actions), *self.spec.action_shape)
        actions = (
            np.stack(self.ep_actions) if self.ep_actions else np.zeros(shape, np.float32)
        ).astype(self._action_dtype)
        carry = {CARRY_PREFIX + name: np.asarray(v) for name, v in self.carry.items()}
        ckpt.save_checkpoint(
            self.root / ckpt.CHECKPOINT_FILE,
            self.state,
            self.buffer.state_dict(),
            {"obs": self.obs, "ep_actions": actions, **carry},
            self._meta(),
        )

    def restore(self) -> None:
        """Load the checkpoint and rebuild the environment by replaying the episode."""
        assert self.root is not None
        path = self.root / ckpt.CHECKPOINT_FILE
        c = ckpt.load_checkpoint(path)
        m = c.meta
        if m.get("config_hash") != config_hash(self.run_cfg):
            raise InputError(
                f"--resume: the checkpoint in {self.root} was written by a different config"
            )
        try:
            self.state = ckpt.restore_agent_state(self.state, c.agent_leaves)
            self.buffer.load_state_dict(c.buffer)
            self.t, self.episode, self.updates = int(m["t"]), int(m["episode"]), int(m["updates"])
            self.stopped = bool(m.get("stopped", False))
            self.ep_return = float(m["ep_return"])
            self.episodes, self.evals = list(m["episodes"]), list(m["evals"])
            self.last_info = {k: float(v) for k, v in m["last_info"].items()}
            self.wall_s = float(m["wall_s"])
            actions = c.arrays["ep_actions"]
            too_far = self.steps is not None and self.t > self.steps
            if self.t < 0 or too_far or len(actions) > self.t:
                raise ValueError(f"step {self.t} and {len(actions)} episode actions")
        except InputError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise InputError(
                f"--resume: {path} is damaged ({ckpt.describe(err)}); cannot resume from it: "
                "delete it to restart the run from step 0, or choose another --out"
            ) from None
        if m.get("reset_pending"):  # saved at an episode's end: the next step resets
            self._reset_pending, self.ep_actions = True, []
            self.obs = c.arrays["obs"]
            return
        obs, _ = self.env.reset(seed=episode_seed(self.seed, TRAIN, self.episode))
        self.ep_actions = [a.copy() for a in actions]
        for action in self.ep_actions:
            obs, *_ = self.env.step(self._to_env(action))
        if not np.array_equal(obs, c.arrays["obs"]):
            raise InputError(
                f"--resume: {self.env_id} did not reproduce its state from the episode seed "
                "and actions (the environment is not deterministic); cannot resume exactly"
            )
        self.obs = obs
        if self.plan is not None:
            n = len(CARRY_PREFIX)
            self.carry = {k[n:]: v for k, v in c.arrays.items() if k.startswith(CARRY_PREFIX)}

    # -- the loop --------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """The step or episode budget spent, or an evaluation reached ``stop_at_return``."""
        if self.stopped or (self.steps is not None and self.t >= self.steps):
            return True
        return self.max_episodes is not None and self.training_episodes >= self.max_episodes

    def _act(self, key: np.ndarray) -> np.ndarray:
        if self.warm:
            assert self.warmstart_policy is not None
            rng = np.random.default_rng([self.seed, self.t])
            return np.asarray(self.warmstart_policy(self.obs, rng))
        if self.plan is not None:
            action, self.carry = self.plan.act_in_plan(
                self.state,
                self.carry,
                self.obs,
                key,
                deterministic=False,
                explore_randomly=self.t < self.learner.random_steps,
            )
            return action
        if self.t < self.learner.random_steps:
            return uniform_action(self.spec, key)
        return self.learner.act(self.state, self.obs, key, False)  # converted by env_phase

    def _to_env(self, action: Any) -> Any:
        if self.plan is not None:  # a plan learner's actions are in its env's bounds
            return np.asarray(action, np.float32)
        return env_action(np.asarray(action), self.spec.discrete)

    def step(self) -> bool:
        """One environment step and its updates; returns whether it ended an episode.

        The three phases :meth:`act_phase`, :meth:`env_phase` and :meth:`learn_phase` in
        turn (a seed group, :mod:`frugalrl.loop.seeds`, interleaves them over seeds).
        """
        done = self.env_phase(self.act_phase())
        self.learn_phase()
        return done

    @property
    def policy_acts(self) -> bool:
        """Whether this step's action comes from ``learner.act`` (not warm-start, not the
        random warm-up)."""
        return not self.warm and self.t >= self.learner.random_steps

    @property
    def learns(self) -> bool:
        """Whether this step calls ``learner.learn`` (decided before :meth:`env_phase`)."""
        return not self.warm or self.train_during_warmstart

    def act_phase(self) -> Any:
        """Step phase 1: :meth:`prepare_step`, then the action, possibly a device array
        still being computed (nothing here waits for it)."""
        self.prepare_step()
        return self._act(self.keys(self.t)[0])

    def prepare_step(self) -> None:
        """Reset the environment if the last step ended an episode (idempotent)."""
        if self._reset_pending:  # an episode ended: the next starts with this step
            self.obs = self._reset()

    @property
    def pending_keys(self) -> tuple[Any, Any]:
        """The sample and update keys of the step :meth:`env_phase` just took."""
        return self._pending[2], self._pending[3]

    def env_phase(self, action: Any) -> bool:
        """Step phase 2: ``env.step(action)``, observe, store, count; returns whether the
        episode ended. :meth:`learn_phase` must follow (it uses this step's keys)."""
        _, k_sample, k_update = self.keys(self.t)
        warm, episodes_done = self.warm, self.episode
        self._pending = (warm, episodes_done, k_sample, k_update)
        to_env = self._to_env(action)
        next_obs, reward, terminated, truncated, _ = self.env.step(to_env)
        check_finite(next_obs, reward, step=self.t, env_id=self.env_id)
        stored = np.asarray(to_env, self._action_dtype)
        self.state, stored_reward = self.learner.observe_transition(
            self.state, self.obs, stored, float(reward), self.observe_keys(self.t)
        )
        if self.owner is not None:
            self.carry = self.owner.store(
                self.buffer,
                self.carry,
                self.obs,
                stored,
                stored_reward,
                next_obs,
                bool(terminated),
                bool(truncated),
            )
        else:
            self.buffer.add(self.obs, stored, stored_reward, next_obs, terminated, truncated)
        self.ep_actions.append(stored)
        self.ep_return += float(reward)
        self.t += 1
        done = bool(terminated or truncated)
        for o in self.observers:
            o.step(next_obs, done=done, warm=warm)
        if done:
            self.episodes.append(
                {
                    "episode": self.episode,
                    "step": self.t,
                    "return": self.ep_return,
                    "length": len(self.ep_actions),
                    **({"warmstart": True} if warm else {}),
                }
            )
            self.episode += 1
            self.ep_return, self.ep_actions = 0.0, []
            self._reset_pending = True  # reset when the next episode's first step comes
        self.obs = next_obs
        return done

    def learn_phase(self) -> None:
        """Step phase 3: the step's updates (``learner.learn``), not waited for."""
        warm, episodes_done, k_sample, k_update = self._pending
        if not warm or self.train_during_warmstart:
            learned = self.learner.learn(
                self.state,
                self.buffer,
                k_sample,
                k_update,
                step=self.t,
                episodes_done=episodes_done,
            )
            self.state = learned.state
            if learned.updates:
                self.record_updates(learned.updates, learned.info)

    def record_updates(self, updates: int, info: Any) -> None:
        """Count ``updates`` gradient steps whose last info is ``info`` (read lazily)."""
        self.updates += updates
        self._info = info
        self._info_fresh = True

    def _due_evaluation(self, ended_episode: bool) -> bool:
        if self.t < self.eval_from and self.t != self.steps:
            return False  # the warm-up: the run's last step is evaluated all the same
        if self.eval_every and (self.t % self.eval_every == 0 or self.t == self.steps):
            return True
        n = self.training_episodes  # 0 after a warm-start episode
        return bool(
            ended_episode and self.eval_every_episodes and n and n % self.eval_every_episodes == 0
        )

    def evaluate(self) -> dict[str, Any]:
        """Evaluate the deterministic policy now; the row is appended to :attr:`evals`."""
        result = evaluate_learner(
            self.learner,
            self.state,
            self.eval_env,
            self.eval_key,
            self.spec,
            episodes=int(self.run_cfg["eval_episodes"]),
            seed=self.seed,
            env_id=self.env_id,
        )
        if self._info_fresh:
            self.last_info = {k: float(v) for k, v in jax.device_get(self._info).items()}
            self._info_fresh = False
        last_eval = self.evals[-1]["step"] if self.evals else 0
        recent = [e["return"] for e in self.episodes if e["step"] > last_eval]
        row = {
            "step": self.t,
            "episodes": self.episode,
            "updates": self.updates,
            **result.summary(),
            "train_return": float(np.mean(recent)) if recent else math.nan,
            **{f"train/{k}": v for k, v in sorted(self.last_info.items())},
        }
        self.evals.append(row)
        return row

    def run(
        self,
        *,
        progress: bool,
        tensorboard: bool,
        on_episode: Callable[[OnlineLoop], None] | None = None,
    ) -> dict[str, Any]:
        """Run until the budget is spent, evaluating and checkpointing on the way.

        ``on_episode`` is called after each finished episode (after its evaluation).
        """
        total = self.steps if self.steps is not None else int(self.max_episodes or 0)
        title = str(self.run_cfg.get("agent") or self.run_cfg.get("learner") or self.learner.name)
        bar = outputs.ProgressBar(total, self.progress, enabled=progress, title=title)
        self.start_clock(tensorboard)
        try:
            while not self.finished:
                ended = self.step()
                bar.advance(self.progress)
                self.after_step(ended, bar, on_episode)
            self.stop_clock()
        finally:
            bar.close()
            self.close_writer()
        return self.finish()

    @property
    def progress(self) -> int:
        """Steps taken (a step budget) or training episodes finished (an episode budget)."""
        return self.t if self.steps is not None else self.training_episodes

    def start_clock(self, tensorboard: bool) -> None:
        """Before the first step of :meth:`run`: open TensorBoard, start the wall clock."""
        use_tb = tensorboard and self.root is not None
        self._writer = outputs.tensorboard_writer(self.root) if use_tb and self.root else None
        self._clock = time.perf_counter()

    def stop_clock(self) -> None:
        """After the last step: count the wall time since the last checkpoint."""
        self.wall_s += time.perf_counter() - self._clock

    def close_writer(self) -> None:
        """Close TensorBoard (if open)."""
        if getattr(self, "_writer", None) is not None:
            self._writer.close()
            self._writer = None

    def needs_state(self, ended: bool) -> bool:
        """Whether :meth:`after_step` reads :attr:`state` now (an evaluation or a
        checkpoint is due)."""
        at_checkpoint = self.checkpoint_every and self.t % self.checkpoint_every == 0
        saves = self.root is not None and bool(at_checkpoint or self.finished)
        return self._due_evaluation(ended) or saves

    def after_step(
        self,
        ended: bool,
        bar: outputs.ProgressBar | None = None,
        on_episode: Callable[[OnlineLoop], None] | None = None,
    ) -> None:
        """After :meth:`step`: the evaluation and the checkpoint due at this step."""
        if self._due_evaluation(ended):
            row = self.evaluate()
            if self.on_evaluate is not None:
                self.on_evaluate(self, row)
            if bar is not None:
                bar.set_eval(row["eval_return"])
            if self.root is not None:
                outputs.write_tables(self.root, self.evals, self.episodes)
            if self._writer is not None:
                outputs.log_tensorboard(self._writer, row)
            stop_at = self.run_cfg.get("stop_at_return")
            if stop_at is not None and row["eval_return"] >= float(stop_at):
                self.stopped = True
        if ended and self._writer is not None:
            outputs.log_tensorboard_episode(self._writer, self.episodes[-1])
        if ended and on_episode is not None:
            on_episode(self)
        at_checkpoint = self.checkpoint_every and self.t % self.checkpoint_every == 0
        if self.root is not None and (at_checkpoint or self.finished):
            now = time.perf_counter()
            self.wall_s += now - self._clock
            self._clock = now
            self.save()

    def finish(self) -> dict[str, Any]:
        """The run's metrics; with a run directory, ``summary.json`` and the report."""
        metrics = self.metrics()
        if self.root is not None:
            atomic_write_json(self.root / SUMMARY_FILE, {"metrics": metrics})
            outputs.write_report(self.root, self.run_cfg, self.evals, self.episodes, metrics)
        return metrics

    def metrics(self) -> dict[str, Any]:
        """The flat result of the run (see :func:`frugalrl.loop.train`)."""
        evals = self.evals
        returns = [e["eval_return"] for e in evals]
        last_train = [e["return"] for e in self.episodes[-10:]]
        return {
            "steps": self.t,
            "stopped_early": self.stopped,
            "episodes": self.episode,
            "updates": self.updates,
            "final_eval_return": returns[-1] if returns else math.nan,
            "best_eval_return": max(returns) if returns else math.nan,
            "final_train_return": float(np.mean(last_train)) if last_train else math.nan,
            "eval_step": [e["step"] for e in evals],
            "eval_return": returns,
            "eval_return_std": [e["eval_return_std"] for e in evals],
            **{f"train/{k}": v for k, v in sorted(self.last_info.items())},
            "wall_s": self.wall_s,
            "env_steps_per_s": self.t / self.wall_s if self.wall_s > 0 else math.nan,
        }
