"""The 40x40 exploration grid-world of thesis App. 3.A (Figures 3.2, 3.3, 3.7).

Start in the lower-left cell ``(0, 0)``, one goal in the upper-right cell
``(size-1, size-1)``; actions 0 up (``y+1``), 1 right (``x+1``), 2 down, 3 left; moves into
the wall leave the agent in place. Reward 1 on every step that ends in the goal (the
episode does not terminate there, as in the authors' code), so an optimal 100-step
episode earns ``100 - 2 (size - 1) + 1`` on a 40x40 grid: 23. Episodes are cut after
``max_episode_steps`` = 100 steps (``truncated=True``).

Observation: ``one_hot(x, size) ++ one_hot(y, size)`` as float32 (the authors' rendering),
``info["position"] = (x, y)``. :func:`skilled_action` is the warm-start policy of Fig 3.2
(a step towards the goal, uniformly up or right, with probability ``1 - epsilon``).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError

MOVES = np.array([(0, 1), (1, 0), (0, -1), (-1, 0)], dtype=np.int64)
"""``(dx, dy)`` of actions up, right, down, left."""


def encode(position: Any, size: int) -> np.ndarray:
    """The observation of cell ``(x, y)``: ``one_hot(x) ++ one_hot(y)`` (float32)."""
    x, y = (int(v) for v in position)
    obs = np.zeros(2 * size, np.float32)
    obs[x] = 1.0
    obs[size + y] = 1.0
    return obs


def decode(obs: Any) -> tuple[int, int]:
    """The cell ``(x, y)`` of an observation (numpy)."""
    arr = np.asarray(obs)
    size = arr.shape[-1] // 2
    return int(np.argmax(arr[:size])), int(np.argmax(arr[size:]))


def state_index(obs: Any) -> Any:
    """Jittable cell index ``x * size + y`` of observations ``(..., 2 size)``."""
    obs = jnp.asarray(obs)
    size = obs.shape[-1] // 2
    return jnp.argmax(obs[..., :size], axis=-1) * size + jnp.argmax(obs[..., size:], axis=-1)


def skilled_action(obs: Any, rng: np.random.Generator, epsilon: float = 0.1) -> int:
    """Warm-start policy: uniformly up or right (both optimal); random with prob. ``epsilon``.

    Args:
      obs: the current observation.
      rng: numpy generator (environment-side randomness, outside JAX).
      epsilon: probability of a uniformly random action.

    Returns:
      An action in ``{0, 1, 2, 3}``.
    """
    x, y = decode(obs)
    size = np.asarray(obs).shape[-1] // 2
    if rng.random() < epsilon:
        return int(rng.integers(4))
    options = [a for a, ok in ((0, y < size - 1), (1, x < size - 1)) if ok] or [0, 1]
    return int(options[int(rng.integers(len(options)))])


class GridWorldEnv(gymnasium.Env):  # type: ignore[type-arg]
    """Deterministic ``size x size`` grid-world with one goal (thesis App. 3.A).

    Args:
      size: side of the grid (40 in the thesis).
      max_episode_steps: time limit (100 in the thesis).
    """

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(
        self, size: int = 40, max_episode_steps: int = 100, render_mode: str | None = None
    ) -> None:
        if not isinstance(size, int) or size < 2:
            raise InputError(f"size: must be an integer >= 2, got {size!r}")
        if not isinstance(max_episode_steps, int) or max_episode_steps < 1:
            raise InputError(
                f"max_episode_steps: must be a positive integer, got {max_episode_steps!r}"
            )
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self.size = size
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0.0, 1.0, (2 * size,), np.float32)
        self.action_space = spaces.Discrete(4)
        self.goal = (size - 1, size - 1)
        self._pos = (0, 0)
        self._t = 0

    @property
    def position(self) -> tuple[int, int]:
        """The agent's cell ``(x, y)``."""
        return self._pos

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start in the lower-left corner (the start state is deterministic)."""
        super().reset(seed=seed)
        self._pos = (0, 0)
        self._t = 0
        return encode(self._pos, self.size), {"position": self._pos}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Move one cell (walls block); reward 1 in the goal; truncate at the time limit."""
        a = int(action)
        if not 0 <= a < 4:
            raise InputError(f"action: must be in {{0, 1, 2, 3}}, got {action!r}")
        dx, dy = MOVES[a]
        x = min(max(self._pos[0] + int(dx), 0), self.size - 1)
        y = min(max(self._pos[1] + int(dy), 0), self.size - 1)
        self._pos = (x, y)
        self._t += 1
        reward = 1.0 if self._pos == self.goal else 0.0
        truncated = self._t >= self.max_episode_steps
        return encode(self._pos, self.size), reward, False, truncated, {"position": self._pos}

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """An RGB image of the grid (agent white, goal green) if ``render_mode="rgb_array"``."""
        if self.render_mode != "rgb_array":
            return None
        img = np.zeros((self.size, self.size, 3), np.uint8)
        img[self.size - 1 - self.goal[1], self.goal[0]] = (0, 200, 0)
        img[self.size - 1 - self._pos[1], self._pos[0]] = (255, 255, 255)
        return img
