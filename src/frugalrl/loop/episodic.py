"""Episode-budget runs of the online loop, with per-episode records (thesis ch. 3's curves).

:func:`run_online` trains any :class:`~frugalrl.loop.learner.Learner` (DEEP, BBE, SAC 2Q,
a plain agent) for a number of episodes on a Gymnasium env object, through the one loop
(:class:`~frugalrl.loop.online.OnlineLoop`, which gives the warm-up, keys and
evaluation), and returns per-episode arrays: training return, cumulative distinct states
visited, evaluation return (NaN where not evaluated).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.envs import env_spec
from frugalrl.loop.learner import Learner
from frugalrl.loop.online import OnlineLoop, WarmstartPolicy


@dataclass
class RunResult:
    """What :func:`run_online` returns (plus the learner's final state)."""

    train_return: np.ndarray
    """``(E,)`` undiscounted task return of each training episode."""
    distinct_states: np.ndarray
    """``(E,)`` cumulative number of distinct states visited after each episode."""
    eval_return: np.ndarray
    """``(E,)`` evaluation return after each episode (NaN where not evaluated)."""
    state: Any
    """The learner's final state."""
    last_trajectory: list[Any] = field(default_factory=list)
    """State ids of the last training episode."""
    visits: dict[Any, int] = field(default_factory=dict)
    """State id -> number of visits (warm-start episodes included)."""


def _default_state_id(obs: Any) -> Any:
    return np.asarray(obs).tobytes()


class VisitCounter:
    """An :class:`~frugalrl.loop.online.Observer` counting visits per state id."""

    def __init__(self, state_id: Callable[[Any], Any]) -> None:
        self.state_id = state_id
        self.visits: dict[Any, int] = {}
        self.trajectory: list[Any] = []
        self.last_trajectory: list[Any] = []

    def _visit(self, obs: Any) -> None:
        s = self.state_id(obs)
        self.visits[s] = self.visits.get(s, 0) + 1
        self.trajectory.append(s)

    def reset(self, obs: Any, *, warm: bool) -> None:
        """Start an episode's trajectory at ``obs``."""
        self.trajectory = []
        self._visit(obs)

    def step(self, next_obs: Any, *, done: bool, warm: bool) -> None:
        """Count the state reached; a training episode's end keeps its trajectory."""
        self._visit(next_obs)
        if done and not warm:
            self.last_trajectory = self.trajectory


def run_online(
    method: Learner,
    env: Any,
    *,
    episodes: int,
    seed: int,
    warmstart_episodes: int = 0,
    warmstart_policy: WarmstartPolicy | None = None,
    eval_every: int = 0,
    eval_env: Any = None,
    buffer_size: int = 100_000,
    state_id: Callable[[Any], Any] | None = None,
    progress: Callable[[int], None] | None = None,
    train_during_warmstart: bool = False,
) -> RunResult:
    """Train ``method`` online for ``episodes`` episodes (after the warm-start ones).

    Args:
      method: a :class:`~frugalrl.loop.learner.Learner` (``deep(...)``, ``bbe(...)``,
        ``plain(...)``, ``sac2q(...)``).
      env: a Gymnasium env; training episode ``k`` resets with
        ``episode_seed(seed, TRAIN, k)`` (warm-start episodes first).
      episodes: training episodes after the warm start.
      seed: run seed (keys, env seeds and the warm-start generator derive from it).
      warmstart_episodes: episodes acted by ``warmstart_policy`` first.
      warmstart_policy: ``(obs, numpy generator) -> action``.
      eval_every: evaluate (one deterministic episode, DEEP: the task policy alone) every
        this many training episodes; 0 = never.
      eval_env: env for evaluation (``env`` if ``None``).
      buffer_size: replay capacity.
      state_id: ``obs -> hashable`` for the distinct-state count (default: the bytes).
      progress: called with the training episode number after each training episode.
      train_during_warmstart: also run the method's updates during the warm start
        (default: the warm-start episodes only fill the replay and the counts).

    Returns:
      A :class:`RunResult`.

    Raises:
      InputError: bad counts, a warm start without a policy, or an env whose action
        space the method cannot act in.
    """
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise InputError(f"episodes: must be a positive integer, got {episodes!r}")
    if not isinstance(warmstart_episodes, int) or warmstart_episodes < 0:
        raise InputError(
            f"warmstart_episodes: must be a non-negative integer, got {warmstart_episodes!r}"
        )
    if warmstart_episodes and warmstart_policy is None:
        raise InputError("warmstart_policy: required when warmstart_episodes > 0")
    if not isinstance(eval_every, int) or eval_every < 0:
        raise InputError(f"eval_every: must be a non-negative integer, got {eval_every!r}")
    spec = env_spec(env)
    if spec.discrete != method.discrete:
        raise InputError(
            f"env: {'discrete' if spec.discrete else 'continuous'} actions but the method's agent "
            f"is {'discrete' if method.discrete else 'continuous'}"
        )
    run = {
        "learner": method.name,
        "env": getattr(getattr(env, "spec", None), "id", None) or type(env).__name__,
        "seed": int(seed),
        "episodes": episodes,
        "warmstart_episodes": warmstart_episodes,
        "train_during_warmstart": train_during_warmstart,
        "eval_every_episodes": eval_every,
        "eval_episodes": 1,
        "buffer_size": buffer_size,
    }
    counter = VisitCounter(state_id or _default_state_id)
    loop = OnlineLoop(
        method,
        spec,
        env,
        eval_env if eval_env is not None else env,
        run,
        None,
        0,
        warmstart_policy=warmstart_policy,
        observers=[counter],
    )
    distinct: list[int] = []

    def on_episode(lp: OnlineLoop) -> None:
        if lp.warm or lp.episodes[-1].get("warmstart"):
            return
        distinct.append(len(counter.visits))
        if progress is not None:
            progress(lp.training_episodes)

    loop.run(progress=False, tensorboard=False, on_episode=on_episode)
    train = [e["return"] for e in loop.episodes if not e.get("warmstart")]
    evals = np.full(len(train), np.nan)
    for row in loop.evals:
        evals[int(row["episodes"]) - warmstart_episodes - 1] = row["eval_return"]
    return RunResult(
        np.asarray(train),
        np.asarray(distinct),
        evals,
        loop.state,
        counter.last_trajectory,
        counter.visits,
    )


def evaluate_episode(method: Learner, state: Any, env: Any, key: jax.Array, *, seed: int) -> float:
    """Return of one deterministic episode reset with ``seed`` (DEEP: the task policy alone)."""
    obs, _ = env.reset(seed=seed)
    done, ret = False, 0.0
    discrete = method.discrete
    while not done:
        key, k = jax.random.split(key)
        action = np.asarray(method.act(state, np.asarray(obs, np.float32), k, True))
        obs, reward, terminated, truncated, _ = env.step(int(action) if discrete else action)
        ret += float(reward)
        done = bool(terminated or truncated)
    return ret
