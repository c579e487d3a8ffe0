"""Gymnasium wrappers that record what a behaviour visited, for exploration measures.

- :class:`ObservationRecorder`: every observation of every episode (for coverage, see
  :mod:`frugalrl.explore.coverage`);
- :class:`HallwayRecorder`: per episode of a :class:`frugalrl.envs.hallway.HallwayEnv`,
  the largest step reward and the farthest ``x`` of the sphere;
- :func:`first_episode_reaching`: the first episode whose record reaches a threshold.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np


class ObservationRecorder(gymnasium.Wrapper):  # type: ignore[type-arg]
    """Keeps every observation of every episode (reset and step), one list per episode."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self.episodes: list[list[np.ndarray]] = []

    def reset(self, **kwargs: Any) -> Any:
        """Start a new episode record."""
        obs, info = self.env.reset(**kwargs)
        self.episodes.append([np.array(obs, np.float64)])
        return obs, info

    def step(self, action: Any) -> Any:
        """Step and record the new observation."""
        out = self.env.step(action)
        self.episodes[-1].append(np.array(out[0], np.float64))
        return out


class HallwayRecorder(gymnasium.Wrapper):  # type: ignore[type-arg]
    """Records each episode's largest step reward and farthest ``x`` (hallway position).

    The position is read from the unwrapped hallway's physics (``qpos[0]``, hallway units),
    so it is unaffected by observation wrappers between it and this recorder.
    """

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self.max_reward: list[float] = []
        self.max_x: list[float] = []
        self._hallway: Any = env.unwrapped

    def reset(self, **kwargs: Any) -> Any:
        """Start a new record."""
        out = self.env.reset(**kwargs)
        self.max_reward.append(0.0)
        self.max_x.append(float(self._hallway.data.qpos[0]))
        return out

    def step(self, action: Any) -> Any:
        """Step and update the current record."""
        out = self.env.step(action)
        self.max_reward[-1] = max(self.max_reward[-1], float(out[1]))
        self.max_x[-1] = max(self.max_x[-1], float(self._hallway.data.qpos[0]))
        return out


def first_episode_reaching(values: Any, threshold: float) -> int:
    """1-based index of the first episode whose value is ``>= threshold``; ``len + 1`` if none.

    Args:
      values: one value per episode (e.g. :attr:`HallwayRecorder.max_reward`).
      threshold: the level to reach.

    Returns:
      The episode number, or ``len(values) + 1`` when no episode reaches it.
    """
    hits = np.flatnonzero(np.asarray(values, float) >= threshold)
    return int(hits[0]) + 1 if hits.size else len(values) + 1
