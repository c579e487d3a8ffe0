"""A small online loop for the exploration methods (DEEP, BBE, plain agents).

Per env step: act, step the env, let the method observe the transition (counts; BBE
returns the bonus-augmented reward it logs), add it to the replay, then the method's
updates for that step. The action is uniformly random for the method's first
``random_steps`` env steps (the agents' ``warmup_steps``, as in
:mod:`frugalrl.loop.train`), then the method's behaviour policy. Optional warm-start
episodes act with a given policy (Fig 3.2's 20 skilled episodes) and are observed and
logged like any other; their steps count towards the random warm-up. Evaluation
episodes act deterministically (DEEP: the task policy alone).

Returns per-episode numbers: training return, cumulative distinct states visited,
evaluation return (NaN where not evaluated).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import jax
import numpy as np

from frugalrl.core.distributions import uniform_action
from frugalrl.core.errors import InputError
from frugalrl.core.replay import ReplayBuffer
from frugalrl.core.types import EnvSpec
from frugalrl.explore.counts import check_finite


def spec_of(env: Any) -> EnvSpec:
    """The :class:`EnvSpec` of a Gymnasium env with a flat Box observation."""
    from gymnasium import spaces

    obs_dim = int(np.prod(env.observation_space.shape))
    if isinstance(env.action_space, spaces.Discrete):
        return EnvSpec(obs_dim=obs_dim, num_actions=int(env.action_space.n))
    return EnvSpec(obs_dim=obs_dim, action_dim=int(np.prod(env.action_space.shape)))


@dataclass
class RunResult:
    """What :func:`run_online` returns (plus the method's final state)."""

    train_return: np.ndarray
    """``(E,)`` undiscounted task return of each training episode."""
    distinct_states: np.ndarray
    """``(E,)`` cumulative number of distinct states visited after each episode."""
    eval_return: np.ndarray
    """``(E,)`` evaluation return after each episode (NaN where not evaluated)."""
    state: Any
    """The method's final state."""
    last_trajectory: list[Any] = field(default_factory=list)
    """State ids of the last training episode."""
    visits: dict[Any, int] = field(default_factory=dict)
    """State id -> number of visits."""


def _default_state_id(obs: Any) -> Any:
    return np.asarray(obs).tobytes()


def run_online(
    method: Any,
    env: Any,
    *,
    episodes: int,
    seed: int,
    warmstart_episodes: int = 0,
    warmstart_policy: Callable[[Any, np.random.Generator], Any] | None = None,
    eval_every: int = 0,
    eval_env: Any = None,
    buffer_size: int = 100_000,
    state_id: Callable[[Any], Any] | None = None,
    progress: Callable[[int], None] | None = None,
    train_during_warmstart: bool = False,
) -> RunResult:
    """Train ``method`` online for ``episodes`` episodes (after the warm-start ones).

    Args:
      method: a DEEP, BBE, Plain or SAC 2Q method: ``init``, ``act``,
        ``observe_transition``, ``train(state, replay, key, episodes_done=...)`` and
        ``random_steps`` (env steps acted uniformly at random first; 0 if absent).
      env: a Gymnasium env (reset with ``seed + episode``).
      episodes: training episodes after the warm start.
      seed: run seed (the JAX key and the env seeds derive from it).
      warmstart_episodes: episodes acted by ``warmstart_policy`` first.
      warmstart_policy: ``(obs, numpy rng) -> action``.
      eval_every: evaluate (one deterministic episode) every this many episodes; 0 = never.
      eval_env: env for evaluation (``env`` if ``None``).
      buffer_size: replay capacity.
      state_id: ``obs -> hashable`` for the distinct-state count (default: the bytes).
      progress: called with the episode number after each episode.
      train_during_warmstart: also run the method's updates during the warm start
        (default: the warm-start episodes only fill the replay and the counts).

    Returns:
      A :class:`RunResult`.
    """
    if not isinstance(episodes, int) or episodes < 1:
        raise InputError(f"episodes: must be a positive integer, got {episodes!r}")
    if warmstart_episodes and warmstart_policy is None:
        raise InputError("warmstart_policy: required when warmstart_episodes > 0")
    sid = state_id or _default_state_id
    spec = spec_of(env)
    if spec.discrete != method.discrete:
        raise InputError(
            f"env: {'discrete' if spec.discrete else 'continuous'} actions but the method's agent "
            f"is {'discrete' if method.discrete else 'continuous'}"
        )
    key = jax.random.PRNGKey(seed)
    key, k_init = jax.random.split(key)
    state = method.init(k_init, spec)
    replay = ReplayBuffer.for_spec(spec, buffer_size)
    rng = np.random.default_rng(seed)
    random_steps = int(getattr(method, "random_steps", 0))
    t = 0  # env steps so far, warm-start episodes included
    visits: dict[Any, int] = {}
    train_ret, distinct, eval_ret = [], [], []
    last: list[Any] = []
    total = warmstart_episodes + episodes
    for ep in range(total):
        obs, _ = env.reset(seed=seed * 100_003 + ep)
        warm = ep < warmstart_episodes
        done, ret, traj = False, 0.0, [sid(obs)]
        visits[traj[0]] = visits.get(traj[0], 0) + 1
        while not done:
            key, k_act, k_obs, k_train = jax.random.split(key, 4)
            if warm:
                assert warmstart_policy is not None
                action = warmstart_policy(obs, rng)
            elif t < random_steps:
                action = uniform_action(spec, k_act)
            else:
                action = np.asarray(method.act(state, np.asarray(obs, np.float32), k_act, False))
            env_action = int(action) if spec.discrete else action
            next_obs, reward, terminated, truncated, _ = env.step(env_action)
            check_finite(next_obs, "observation")
            state, logged = method.observe_transition(state, obs, action, float(reward), k_obs)
            replay.add(obs, action, logged, next_obs, float(terminated), float(truncated))
            t += 1
            if not warm or train_during_warmstart:
                state, _ = method.train(state, replay, k_train, episodes_done=ep)
            ret += float(reward)
            s = sid(next_obs)
            visits[s] = visits.get(s, 0) + 1
            traj.append(s)
            obs = next_obs
            done = bool(terminated or truncated)
        if warm:
            continue
        n = ep - warmstart_episodes + 1
        train_ret.append(ret)
        distinct.append(len(visits))
        last = traj
        if eval_every and n % eval_every == 0:
            key, k_eval = jax.random.split(key)
            eval_ret.append(evaluate(method, state, eval_env or env, k_eval, seed=seed + 7919 * n))
        else:
            eval_ret.append(float("nan"))
        if progress is not None:
            progress(n)
    return RunResult(
        np.asarray(train_ret), np.asarray(distinct), np.asarray(eval_ret), state, last, visits
    )


def evaluate(method: Any, state: Any, env: Any, key: jax.Array, *, seed: int) -> float:
    """Return of one deterministic episode (DEEP: the task policy alone)."""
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
