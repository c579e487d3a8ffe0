"""The Hallway as exploration experiments run it: observations rescaled to ``[-1, 1]^2``,
episodes of a fixed length, optionally reward-free (the pure-exploration setting of
thesis Fig 3.3 on the continuous task of §3.5.1)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.wrappers import RescaleObservation, TimeLimit, TransformReward

from frugalrl.core.errors import InputError
from frugalrl.envs.hallway import HallwayEnv


def unit_hallway(
    episode_steps: int,
    task: str = "far-goal-with-distractor",
    length: float = 4.0,
    frame_skip: int = 1,
    goal_radius: float | None = None,
    reward_free: bool = False,
) -> Any:
    """A :class:`frugalrl.envs.hallway.HallwayEnv` with its observation rescaled from the
    hallway's bounds to ``[-1, 1]^2`` (so kernel counts and networks see unit ranges),
    every reward replaced by 0 when ``reward_free``, and ``episode_steps``-step episodes.

    Args:
      episode_steps: steps per episode (``TimeLimit``).
      task, length, frame_skip, goal_radius: the hallway (see ``HallwayEnv``).
      reward_free: replace every reward by 0.

    Returns:
      The wrapped env (``env.unwrapped`` is the ``HallwayEnv``).

    Raises:
      InputError: ``episode_steps`` is not a positive integer (or a bad hallway argument).
    """
    if not isinstance(episode_steps, int) or isinstance(episode_steps, bool) or episode_steps < 1:
        raise InputError(f"episode_steps: must be an integer >= 1, got {episode_steps!r}")
    base = HallwayEnv(task=task, length=length, frame_skip=frame_skip, goal_radius=goal_radius)
    one = np.ones(2, np.float32)
    env: Any = RescaleObservation(base, -one, one)
    if reward_free:
        env = TransformReward(env, lambda r: 0.0)
    return TimeLimit(env, episode_steps)
