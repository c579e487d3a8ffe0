"""Episode-budget runs of the online loop, with per-episode records (thesis ch. 3's curves).

:func:`run_online` trains any :class:`~frugalrl.loop.learner.Learner` (DEEP, BBE, SAC 2Q,
a plain agent) for a number of episodes on a Gymnasium env object, through the one loop
(:class:`~frugalrl.loop.online.OnlineLoop`, which gives the warm-up, keys and
evaluation), and returns per-episode arrays: training return, cumulative distinct states
visited, evaluation return (NaN where not evaluated). :func:`run_online_seeds` runs
several such runs, equal but for their seed, in lock-step in one process (a
:class:`~frugalrl.loop.seeds.SeedGroup`); each gives the numbers it gives alone.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.envs import env_spec
from frugalrl.loop.learner import Learner
from frugalrl.loop.online import OnlineLoop, WarmstartPolicy
from frugalrl.loop.seeds import SeedGroup


@dataclass
class OnlineResult:
    """What :func:`run_online` returns for one run (plus the learner's final state)."""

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


@dataclass(frozen=True)
class OnlineRun:
    """The settings of one episode-budget run (the arguments of :func:`run_online`)."""

    method: Learner
    """What learns: ``deep(...)``, ``bbe(...)``, ``plain(...)``, ``sac2q(...)``."""
    env: Any
    """A Gymnasium env; training episode ``k`` resets with ``episode_seed(seed, TRAIN, k)``
    (warm-start episodes first)."""
    episodes: int
    """Training episodes after the warm start."""
    seed: int
    """Run seed (keys, env seeds and the warm-start generator derive from it)."""
    warmstart_episodes: int = 0
    """Episodes acted by ``warmstart_policy`` first."""
    warmstart_policy: WarmstartPolicy | None = None
    """``(obs, numpy generator) -> action``."""
    eval_every: int = 0
    """Evaluate (one deterministic episode, DEEP: the task policy alone) every this many
    training episodes; 0 = never."""
    eval_env: Any = None
    """Env for evaluation (``env`` if ``None``)."""
    buffer_size: int = 100_000
    """Replay capacity."""
    state_id: Callable[[Any], Any] | None = None
    """``obs -> hashable`` for the distinct-state count (default: the bytes)."""
    train_during_warmstart: bool = False
    """Also run the method's updates during the warm start (default: the warm-start
    episodes only fill the replay and the counts)."""


class _Episodic:
    """One :class:`OnlineRun` on an :class:`OnlineLoop`, with its per-episode records."""

    def __init__(self, run: OnlineRun, progress: Callable[[int], None] | None = None) -> None:
        _check(run)
        self.run = run
        self.progress = progress
        self.counter = VisitCounter(run.state_id or _default_state_id)
        self.distinct: list[int] = []
        env = run.env
        config = {
            "learner": run.method.name,
            "env": getattr(getattr(env, "spec", None), "id", None) or type(env).__name__,
            "seed": int(run.seed),
            "episodes": run.episodes,
            "warmstart_episodes": run.warmstart_episodes,
            "train_during_warmstart": run.train_during_warmstart,
            "eval_every_episodes": run.eval_every,
            "eval_episodes": 1,
            "buffer_size": run.buffer_size,
        }
        self.loop = OnlineLoop(
            run.method,
            env_spec(env),
            env,
            run.eval_env if run.eval_env is not None else env,
            config,
            None,
            0,
            warmstart_policy=run.warmstart_policy,
            observers=[self.counter],
        )

    def on_episode(self, loop: OnlineLoop) -> None:
        """After each finished episode: the distinct-state count of a training one."""
        if loop.warm or loop.episodes[-1].get("warmstart"):
            return
        self.distinct.append(len(self.counter.visits))
        if self.progress is not None:
            self.progress(loop.training_episodes)

    def result(self) -> OnlineResult:
        """The records of the finished run."""
        loop = self.loop
        train = [e["return"] for e in loop.episodes if not e.get("warmstart")]
        evals = np.full(len(train), np.nan)
        for row in loop.evals:
            evals[int(row["episodes"]) - self.run.warmstart_episodes - 1] = row["eval_return"]
        return OnlineResult(
            np.asarray(train),
            np.asarray(self.distinct),
            evals,
            loop.state,
            self.counter.last_trajectory,
            self.counter.visits,
        )


def _check(run: OnlineRun) -> None:
    episodes, warm, every = run.episodes, run.warmstart_episodes, run.eval_every
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise InputError(f"episodes: must be a positive integer, got {episodes!r}")
    if not isinstance(warm, int) or isinstance(warm, bool) or warm < 0:
        raise InputError(f"warmstart_episodes: must be a non-negative integer, got {warm!r}")
    if warm and run.warmstart_policy is None:
        raise InputError("warmstart_policy: required when warmstart_episodes > 0")
    if not isinstance(every, int) or isinstance(every, bool) or every < 0:
        raise InputError(f"eval_every: must be a non-negative integer, got {every!r}")
    spec = env_spec(run.env)
    method = run.method
    if spec.discrete != method.discrete:
        raise InputError(
            f"env: {'discrete' if spec.discrete else 'continuous'} actions but the method's agent "
            f"is {'discrete' if method.discrete else 'continuous'}"
        )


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
) -> OnlineResult:
    """Train ``method`` online for ``episodes`` episodes (after the warm-start ones).

    The arguments but ``progress`` are those of :class:`OnlineRun` (see there);
    ``progress`` is called with the training episode number after each training episode.

    Returns:
      An :class:`OnlineResult`.

    Raises:
      InputError: bad counts, a warm start without a policy, or an env whose action
        space the method cannot act in.
    """
    run = OnlineRun(
        method,
        env,
        episodes,
        seed,
        warmstart_episodes,
        warmstart_policy,
        eval_every,
        eval_env,
        buffer_size,
        state_id,
        train_during_warmstart,
    )
    return run_online_run(run, progress)


def run_online_run(run: OnlineRun, progress: Callable[[int], None] | None = None) -> OnlineResult:
    """:func:`run_online` of the settings ``run`` (``progress`` as there)."""
    episodic = _Episodic(run, progress)
    episodic.loop.run(progress=False, tensorboard=False, on_episode=episodic.on_episode)
    return episodic.result()


def _envs_of(run: OnlineRun) -> list[Any]:
    if run.eval_env is None or run.eval_env is run.env:
        return [run.env]
    return [run.env, run.eval_env]


def run_online_seeds(
    runs: Sequence[OnlineRun],
    *,
    strategy: str = "auto",
    progress: Sequence[Callable[[int], None] | None] = (),
) -> list[OnlineResult]:
    """Several runs in lock-step in one process (a :class:`~frugalrl.loop.seeds.SeedGroup`).

    Each run has its own envs, replay and keys; with the ``"calls"`` strategy (what
    ``"auto"`` picks for every learner but a narrow agent on the CPU, see
    :func:`~frugalrl.loop.seeds.resolve_strategy`) run ``i`` gives bit for bit what
    ``run_online`` gives it alone, while the learners' jitted calls of one seed overlap
    the env steps of the next.

    Args:
      runs: the runs, one seed each (each seed at most once; every env object its own).
      strategy: ``"auto"``, ``"calls"`` or ``"vmap"`` (:mod:`frugalrl.loop.seeds`).
      progress: per run (empty: none), called as :func:`run_online`'s ``progress``.

    Returns:
      One :class:`OnlineResult` per run, in order.

    Raises:
      InputError: no runs, a seed or env given twice, a ``progress`` of another length,
        or bad settings of a run.
    """
    runs = list(runs)
    if not runs:
        raise InputError("runs: give at least one run")
    envs = [id(e) for r in runs for e in _envs_of(r)]
    if len(set(envs)) != len(envs):
        raise InputError("runs: every run needs its own env and eval_env objects")
    if progress and len(progress) != len(runs):
        raise InputError(f"progress: one per run ({len(runs)}), got {len(progress)}")
    hooks = list(progress) or [None] * len(runs)
    episodics = [_Episodic(run, hook) for run, hook in zip(runs, hooks, strict=True)]
    by_loop = {id(e.loop): e for e in episodics}

    def on_episode(loop: OnlineLoop) -> None:
        by_loop[id(loop)].on_episode(loop)

    group = SeedGroup([e.loop for e in episodics], strategy)
    group.run(progress=False, tensorboard=False, on_episode=on_episode)
    return [e.result() for e in episodics]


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
