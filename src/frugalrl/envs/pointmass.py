"""PointMass: a 2-D point whose velocity is the action (thesis Fig 5.10, 5.12).

A MuJoCo body on two slide joints (x, y) in a plane without gravity. Each step sets
``qvel = clip(action, -1, 1)`` and advances ``frame_skip`` = 4 physics steps of
``timestep`` seconds, so (Euler integration, nothing else acts on the body) the position
moves by exactly ``frame_skip * timestep * action``. Reward ``-||qpos||`` (distance to the
origin after the step); the episode never terminates and frugalrl registers it with a
100-step time limit. Observation ``[qpos, qvel]`` (float32, 4 values); ``info["qpos"]`` is
the position. The initial position is uniform in ``[-init_range, init_range]^2``, the
initial velocity zero.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError
from frugalrl.core.extras import needs_extra

with needs_extra("mujoco", what=__name__):
    import mujoco

MJCF = """
<mujoco model="pointmass">
  <option timestep="{timestep}" gravity="0 0 0" integrator="Euler"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.9 0.9 0.9 1" contype="0"
          conaffinity="0"/>
    <body name="point" pos="0 0 0.02">
      <joint name="x" type="slide" axis="1 0 0" damping="0" armature="0"/>
      <joint name="y" type="slide" axis="0 1 0" damping="0" armature="0"/>
      <geom name="point" type="sphere" size="0.02" mass="1" rgba="0.2 0.4 0.9 1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""
"""The model; ``{timestep}`` is filled in. No contacts, no damping, no gravity."""


class PointMassEnv(gymnasium.Env):  # type: ignore[type-arg]
    """2-D point mass with velocity control (``qvel = ctrl``), frame skip 4.

    Args:
      frame_skip: physics steps per environment step (4).
      timestep: physics timestep in seconds.
      init_range: half-width of the uniform initial position box.
      render_mode: ``None`` or ``"rgb_array"`` (64x64 frames, top-down camera).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        frame_skip: int = 4,
        timestep: float = 0.02,
        init_range: float = 0.5,
        render_mode: str | None = None,
    ) -> None:
        if int(frame_skip) != frame_skip or frame_skip < 1:
            raise InputError(f"frame_skip: must be a positive integer, got {frame_skip!r}")
        if not timestep > 0:
            raise InputError(f"timestep: must be positive, got {timestep!r}")
        if not init_range >= 0:
            raise InputError(f"init_range: must be >= 0, got {init_range!r}")
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self.frame_skip = int(frame_skip)
        self.timestep = float(timestep)
        self.init_range = float(init_range)
        self.render_mode = render_mode
        self.model = mujoco.MjModel.from_xml_string(MJCF.format(timestep=self.timestep))
        self.data = mujoco.MjData(self.model)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32)
        self._renderer: Any = None

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.data.qpos, self.data.qvel]).astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at a uniform position in the init box, at rest."""
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        r = self.init_range
        self.data.qpos[:] = self.np_random.uniform(-r, r, size=2) if r > 0 else 0.0
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        return self._obs(), {"qpos": self.data.qpos.copy()}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Set ``qvel = clip(action)``, advance ``frame_skip`` physics steps.

        Returns:
          ``(obs, -||qpos||, False, False, {"qpos": qpos})``.
        """
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise InputError(f"action: expected shape (2,), got {np.shape(action)}")
        if not np.all(np.isfinite(a)):
            raise InputError("action: contains NaN or inf")
        self.data.qvel[:] = np.clip(a, -1.0, 1.0)
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        qpos = self.data.qpos.copy()
        reward = -float(np.linalg.norm(qpos))
        return self._obs(), reward, False, False, {"qpos": qpos}

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """A 64x64 RGB frame from above (``render_mode="rgb_array"`` only)."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, 64, 64)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = (0.0, 0.0, 0.0)
        cam.distance, cam.elevation, cam.azimuth = 3.0, -90.0, 90.0
        self._renderer.update_scene(self.data, camera=cam)
        return np.asarray(self._renderer.render())

    def close(self) -> None:
        """Free the renderer, if one was made."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
