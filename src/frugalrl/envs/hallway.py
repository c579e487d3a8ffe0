"""Hallway: a velocity-controlled sphere in a long narrow room (thesis §3.5.1, Fig 3.4).

A MuJoCo sphere on two slide joints (x along the hallway, y across it) in a plane without
gravity or contacts. Each step sets ``qvel = clip(action, -1, 1) / gain`` and advances
``frame_skip`` physics steps; the walls are hard: the position is clipped to the room
``[-L/2, L/2] x [-W/2, W/2]`` after the step (MuJoCo's soft joint limits alone let the
sphere sink a little into a wall). Every episode starts at rest at ``x = -L/2 + 0.1,
y = 0``; the observation is the position ``(x, y)`` (float32). The episode never
terminates; frugalrl registers it with a 1000-step time limit (the authors' 20 s at a
0.02 s control step).

Rewards are Gaussian tolerances around goal points (the dm_control ``tolerance`` with
``bounds=(0, r)``, ``margin=r``, ``sigmoid="gaussian"``): ``tol(d, r) = 1`` for ``d <= r``
and ``0.1 ** ((d - r) / r) ** 2`` beyond (0.1 at ``d = 2r``). The reward is
``sum_g scale_g * tol(|pos - g|, r_g)`` over the task's goals. Tasks (``task=``):

* ``far-goal-with-distractor`` (Fig 3.4a): the goal (scale 1, radius 0.05) at
  ``x = L/2 - 0.2`` and a distractor (scale 0.1, radius 0.1) near the start at
  ``x = -L/4`` (the authors' code put it at -1.0 in a 4-long hallway).
* ``small-near-goal`` (Fig 3.4b): a very small goal (scale 1, radius 0.01) close to the
  start, ``0.1 L`` from it at ``x = -0.4 L + 0.1`` (-1.5 in the authors' 4-long hallway),
  easy to hit by a random walk but a poor target for uniform coverage; as in the
  authors' code (their ``inverse_distractor`` task) the far end keeps a 0.1-scale goal of
  radius 0.1 at ``x = L/2 - 0.2``.

``HallwayEnv.obs_low`` / ``obs_high`` (also the observation space's bounds) are the
per-task observation bounds DEEP's kernel counter normalises with (eq. 3.7; the authors
used ``[-L/2, L/2] x [-0.1, 0.1]``): :func:`observation_bounds` gives them without making
an env.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError
from frugalrl.core.extras import needs_extra

with needs_extra("mujoco", what=__name__):
    import mujoco

TASKS = ("far-goal-with-distractor", "small-near-goal")
"""The reward variants of Fig 3.4: (a) and (b)."""

MJCF = """
<mujoco model="hallway">
  <option timestep="{timestep}" gravity="0 0 0" integrator="Euler">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <geom name="floor" type="plane" size="{half_length} {half_width} 0.1"
          rgba="0.9 0.9 0.9 1" contype="0" conaffinity="0"/>
    <body name="sphere" pos="0 0 0.01">
      <joint name="x" type="slide" axis="1 0 0" limited="true"
             range="-{half_length} {half_length}" damping="0" armature="0"/>
      <joint name="y" type="slide" axis="0 1 0" limited="true"
             range="-{half_width} {half_width}" damping="0" armature="0"/>
      <geom name="sphere" type="sphere" size="0.01" mass="0.3" rgba="0.2 0.4 0.9 1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""
"""The model; sizes and timestep are filled in. No contacts, no damping, no gravity."""


@dataclass(frozen=True)
class Goal:
    """One rewarding point of the hallway."""

    x: float
    """Position along the hallway (``y = 0``)."""
    radius: float
    """Radius ``r`` of the tolerance (reward ``scale`` within ``r``)."""
    scale: float
    """Largest reward it gives."""


def tolerance(distance: Any, radius: float) -> np.ndarray:
    """dm_control's Gaussian ``tolerance(d, bounds=(0, r), margin=r)``: 1 inside, 0.1 at 2r.

    Args:
      distance: distances ``d >= 0`` (any shape).
      radius: ``r > 0``.

    Returns:
      ``1`` where ``d <= r``, else ``0.1 ** ((d - r) / r) ** 2``.
    """
    excess = np.maximum(np.asarray(distance, np.float64) - radius, 0.0) / radius
    return np.power(0.1, excess**2)


def task_goals(task: str, length: float) -> tuple[Goal, ...]:
    """The goals of ``task`` in a hallway of length ``length`` (see the module docstring).

    Raises:
      InputError: unknown task.
    """
    half = length / 2.0
    if task == "far-goal-with-distractor":
        return (Goal(half - 0.2, 0.05, 1.0), Goal(-length / 4.0, 0.1, 0.1))
    if task == "small-near-goal":
        return (Goal(-0.4 * length + 0.1, 0.01, 1.0), Goal(half - 0.2, 0.1, 0.1))
    raise InputError(f"task: unknown hallway task {task!r}; choose from {list(TASKS)}")


def observation_bounds(length: float = 4.0, width: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of the position observation: ``[-L/2, L/2] x [-W/2, W/2]`` (eq. 3.7)."""
    half = np.array([length / 2.0, width / 2.0], np.float32)
    return -half, half


class HallwayEnv(gymnasium.Env):  # type: ignore[type-arg]
    """The Hallway of thesis §3.5.1 (velocity control ``qvel = action / gain``).

    Args:
      task: ``"far-goal-with-distractor"`` or ``"small-near-goal"`` (:data:`TASKS`).
      length: hallway length ``L`` (authors: 4); needs ``L > 0.6`` so the goals fit.
      width: hallway width ``W`` (authors: 0.2).
      gain: velocity gain; ``qvel = clip(action, -1, 1) / gain`` (authors: 1).
      frame_skip: physics steps per environment step (authors: 1).
      timestep: physics timestep in seconds (authors: 0.02).
      goal_radius: radius of the task's 1.0-scale goal instead of the task's own (0.05 or
        0.01); the authors' final Fig 3.4a runs used a 0.2 far goal ("bigtarget").
      render_mode: ``None`` or ``"rgb_array"`` (64x64 frames from above).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        task: str = "far-goal-with-distractor",
        length: float = 4.0,
        width: float = 0.2,
        gain: float = 1.0,
        frame_skip: int = 1,
        timestep: float = 0.02,
        goal_radius: float | None = None,
        render_mode: str | None = None,
    ) -> None:
        if task not in TASKS:
            raise InputError(f"task: unknown hallway task {task!r}; choose from {list(TASKS)}")
        if not (np.isfinite(length) and length > 0.6):
            raise InputError(f"length: must be > 0.6, got {length!r}")
        if not (np.isfinite(width) and width > 0):
            raise InputError(f"width: must be positive, got {width!r}")
        if not (np.isfinite(gain) and gain > 0):
            raise InputError(f"gain: must be positive, got {gain!r}")
        if int(frame_skip) != frame_skip or frame_skip < 1:
            raise InputError(f"frame_skip: must be a positive integer, got {frame_skip!r}")
        if not (np.isfinite(timestep) and timestep > 0):
            raise InputError(f"timestep: must be positive, got {timestep!r}")
        if goal_radius is not None and not (np.isfinite(goal_radius) and goal_radius > 0):
            raise InputError(f"goal_radius: must be positive, got {goal_radius!r}")
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self.task = task
        self.length = float(length)
        self.width = float(width)
        self.gain = float(gain)
        self.frame_skip = int(frame_skip)
        self.timestep = float(timestep)
        self.render_mode = render_mode
        goals = task_goals(task, self.length)
        if goal_radius is not None:  # the first goal is the 1.0-scale one
            goals = (Goal(goals[0].x, float(goal_radius), goals[0].scale), *goals[1:])
        self.goals = goals
        self.obs_low, self.obs_high = observation_bounds(self.length, self.width)
        self.start = np.array([-self.length / 2.0 + 0.1, 0.0])
        self.model = mujoco.MjModel.from_xml_string(
            MJCF.format(
                timestep=self.timestep, half_length=self.length / 2.0, half_width=self.width / 2.0
            )
        )
        self.data = mujoco.MjData(self.model)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(self.obs_low, self.obs_high, dtype=np.float32)
        self._renderer: Any = None

    def reward_at(self, position: Any) -> float:
        """The task reward at a position ``(x, y)``."""
        p = np.asarray(position, np.float64).reshape(2)
        total = 0.0
        for g in self.goals:
            d = float(np.hypot(p[0] - g.x, p[1]))
            total += g.scale * float(tolerance(d, g.radius))
        return total

    def _obs(self) -> np.ndarray:
        return np.clip(self.data.qpos, self.obs_low, self.obs_high).astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at rest at ``(-L/2 + 0.1, 0)`` (deterministic; ``seed`` seeds ``np_random``)."""
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.start
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        return self._obs(), {"qpos": self.data.qpos.copy()}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Set ``qvel = clip(action) / gain``, advance ``frame_skip`` physics steps.

        Returns:
          ``(position, reward, False, False, {"qpos": position})``.

        Raises:
          InputError: the action is not 2 finite numbers.
        """
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise InputError(f"action: expected shape (2,), got {np.shape(action)}")
        if not np.all(np.isfinite(a)):
            raise InputError("action: contains NaN or inf")
        self.data.qvel[:] = np.clip(a, -1.0, 1.0) / self.gain
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        # hard walls: no penetration of the soft joint limits
        self.data.qpos[:] = np.clip(self.data.qpos, self.obs_low, self.obs_high)
        obs = self._obs()
        return obs, self.reward_at(obs), False, False, {"qpos": self.data.qpos.copy()}

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """A 64x64 RGB frame from above (``render_mode="rgb_array"`` only)."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, 64, 64)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = (0.0, 0.0, 0.0)
        cam.distance, cam.elevation, cam.azimuth = 1.2 * self.length, -90.0, 90.0
        self._renderer.update_scene(self.data, camera=cam)
        return np.asarray(self._renderer.render())

    def close(self) -> None:
        """Free the renderer, if one was made."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
