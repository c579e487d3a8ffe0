"""Deterministic evaluation of an agent: N episodes with fixed, seed-derived start states.

Episode ``j`` of every evaluation resets with the same seed ``episode_seed(seed, EVAL, j)``,
so successive evaluations of one run differ only by the policy (common random numbers
across the learning curve), and an evaluation after a resume sees the same start states
as the uninterrupted run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium
import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec
from frugalrl.loop.learner import Carry, Learner, PlanLearner

TRAIN = 1
"""Stream id of training episodes in :func:`episode_seed`."""
EVAL = 2
"""Stream id of evaluation episodes in :func:`episode_seed`."""


def episode_seed(seed: int, stream: int, episode: int) -> int:
    """The ``reset`` seed of one episode: a hash of ``(seed, stream, episode)``.

    Every episode's start state (and any randomness the environment draws from its
    ``np_random`` during the episode) is a function of this seed alone, which is what
    lets a resumed run rebuild the environment exactly.

    Args:
      seed: the run's seed.
      stream: :data:`TRAIN` or :data:`EVAL`.
      episode: episode index within the stream.

    Returns:
      A 32-bit seed for ``env.reset(seed=...)``.
    """
    return int(np.random.SeedSequence([int(seed), int(stream), int(episode)]).generate_state(1)[0])


def check_finite(obs: Any, reward: Any, *, step: int, env_id: str, what: str = "training") -> None:
    """Raise a clear error if an environment produced a non-finite observation or reward.

    Raises:
      InputError: naming the environment, the step and which value was non-finite.
    """
    if not np.all(np.isfinite(obs)):
        bad = np.flatnonzero(~np.isfinite(np.asarray(obs, np.float64)))
        raise InputError(
            f"env: {env_id} returned a non-finite observation at {what} step {step} "
            f"(entries {bad.tolist()[:5]})"
        )
    if not np.isfinite(reward):
        raise InputError(
            f"env: {env_id} returned a non-finite reward {reward!r} at {what} step {step}"
        )


@dataclass(frozen=True)
class EvalResult:
    """Returns and lengths of the evaluation episodes.

    Attributes:
      returns: ``(N,)`` undiscounted episode returns.
      lengths: ``(N,)`` episode lengths.
    """

    returns: np.ndarray
    lengths: np.ndarray

    def summary(self) -> dict[str, float]:
        """Mean, std, min and max of the returns and the mean length."""
        r = self.returns
        return {
            "eval_return": float(np.mean(r)),
            "eval_return_std": float(np.std(r)),
            "eval_return_min": float(np.min(r)),
            "eval_return_max": float(np.max(r)),
            "eval_length": float(np.mean(self.lengths)),
        }


def evaluate(
    act: Callable[[Any, np.ndarray], Any],
    params: Any,
    env: gymnasium.Env,  # type: ignore[type-arg]
    *,
    episodes: int,
    seed: int,
    env_id: str = "env",
    max_episode_steps: int = 100_000,
    on_reset: Callable[[], None] | None = None,
    clip: bool = True,
) -> EvalResult:
    """Run ``episodes`` deterministic episodes and collect their returns.

    Args:
      act: ``(params, obs) -> action``, the deterministic policy (e.g.
        ``lambda s, o: agent.act(s, o, key, True)``).
      params: what ``act`` reads (the agent state).
      env: an environment from :func:`frugalrl.envs.make_env` (not the training one).
      episodes: number of episodes ``N >= 1``.
      seed: the run's seed; episode ``j`` resets with ``episode_seed(seed, EVAL, j)``.
      env_id: name used in error messages.
      max_episode_steps: an episode that reaches it without ending is cut there.
      on_reset: called after each episode's reset (a policy with memory starts afresh).
      clip: clip continuous actions to ``[-1, 1]`` (``False``: sent as they are).

    Returns:
      :class:`EvalResult`.

    Raises:
      InputError: ``episodes < 1`` or the environment produced a non-finite value.
    """
    if episodes < 1:
        raise InputError(f"eval_episodes: must be >= 1, got {episodes}")
    discrete = isinstance(env.action_space, gymnasium.spaces.Discrete)
    returns, lengths = [], []
    for j in range(episodes):
        obs, _ = env.reset(seed=episode_seed(seed, EVAL, j))
        if on_reset is not None:
            on_reset()
        total, length, done = 0.0, 0, False
        while not done and length < max_episode_steps:
            action = np.asarray(jax.device_get(act(params, obs)))
            env_action = int(action) if discrete else np.clip(action, -1.0, 1.0) if clip else action
            obs, reward, terminated, truncated, _ = env.step(env_action)
            length += 1
            check_finite(obs, reward, step=length, env_id=env_id, what=f"evaluation episode {j}")
            total += float(reward)
            done = bool(terminated or truncated)
        returns.append(total)
        lengths.append(length)
    return EvalResult(np.asarray(returns, np.float64), np.asarray(lengths, np.int64))


def evaluate_learner(
    learner: Learner,
    state: Any,
    env: Any,
    key: Any,
    spec: EnvSpec,
    *,
    episodes: int,
    seed: int,
    env_id: str = "env",
) -> EvalResult:
    """:func:`evaluate` of ``learner``'s deterministic policy; a
    :class:`PlanLearner` starts a fresh carry at every evaluation episode's reset."""
    if not isinstance(learner, PlanLearner):
        return evaluate(
            lambda s, o: learner.act(s, o, key, True),
            state,
            env,
            episodes=episodes,
            seed=seed,
            env_id=env_id,
        )
    plan = learner
    carry: list[Carry] = [plan.start_episode(spec)]

    def act_in_plan(s: Any, o: np.ndarray) -> Any:
        action, carry[0] = plan.act_in_plan(
            s, carry[0], o, key, deterministic=True, explore_randomly=False
        )
        return action

    def on_reset() -> None:
        carry[0] = plan.start_episode(spec)

    return evaluate(
        act_in_plan,
        state,
        env,
        episodes=episodes,
        seed=seed,
        env_id=env_id,
        on_reset=on_reset,
        clip=False,
    )
