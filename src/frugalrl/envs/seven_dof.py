"""Striker and Thrower (thesis App. 5.A, Fig 5.8): the 7-DoF family beyond Pusher.

Gymnasium still ships ``Pusher-v5`` but no longer Striker or Thrower. Both are built
here from the INSTALLED Pusher model (``pusher_v5.xml`` inside the gymnasium package)
with MuJoCo's model-editing API :class:`mujoco.MjSpec`: the spec is loaded, Pusher's
puck and goal bodies are deleted, the C-shaped end effector is replaced, and each
task's ball and goal are added. The 7-DoF arm itself (links, joints, damping, armature,
actuators with controls in ``[-2, 2]``, timestep 0.01, Euler) is untouched, so the
robot's dynamics are the same across the family (App. 5.A). Each env step is
``frame_skip`` = 5 physics steps; frugalrl registers both with a 100-step time limit.
Observation (23, both): arm ``qpos`` (7), arm ``qvel`` (7), end-effector position (3),
ball position (3), goal position (3).

- **Striker** (:func:`striker_spec`): a flat paddle (a 0.2 x 0.1 m plate facing along
  the wrist's x axis) hits a ball (radius 0.05, free to slide in the table plane) so
  that it reaches a goal; the ball starts at ``(0.5, -0.175)``, the goal at
  ``x ~ U(.15, .7), y ~ U(.1, 1.0)`` at least 0.17 from the ball; gravity off, as in
  Pusher. Reward (old Gym semantics) ``3 r_dist + 0.5 r_near - 0.1 ||a||^2`` with
  ``r_dist = -min_t ||ball - goal||`` (closest approach so far) and ``r_near =
  -||ball - tip||`` until the tip first comes within 0.1 of the ball, then ``-||ball -
  strike point||``. Initial arm state: zero angles, velocities ``U(-.1, .1)``.
- **Thrower** (:func:`thrower_spec`): a small scoop (a 0.1 m square tray with 3 cm
  walls) holds a ball (radius 0.03, free joint); gravity is on for the ball while the
  arm bodies are gravity-compensated (``gravcomp = 1``) so the arm moves exactly as
  Pusher's does. The goal is on the table at ``(0.45, -0.05) + U(-.3, .3)^2``. Reward
  ``-||ball_xy - goal_xy|| - 0.002 ||a||^2`` where, once the ball first drops below
  z = -0.25 (it has landed), the landing point replaces the ball's current position.
  Initial arm state: zero angles, velocities ``U(-.005, .005)``, ball resting in the
  scoop.

Departures from the old Gym files (which are not used): the goals are mocap markers
(Striker's goal has no orientation), rewards are measured after the step (Gym's were
before it), and the geometry of paddle, scoop and ball is our own.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError
from frugalrl.core.extras import needs_extra

with needs_extra("mujoco", what=__name__):
    import mujoco

ARM_BODIES = (
    "r_shoulder_pan_link",
    "r_shoulder_lift_link",
    "r_upper_arm_roll_link",
    "r_upper_arm_link",
    "r_elbow_flex_link",
    "r_forearm_roll_link",
    "r_forearm_link",
    "r_wrist_flex_link",
    "r_wrist_roll_link",
    "tips_arm",
)
"""The Pusher arm's bodies (kept as they are)."""
TABLE_Z = -0.325
"""Height of the table plane."""
STRIKER_BALL = np.array([0.5, -0.175])
"""Striker's ball start ``(x, y)``."""
STRIKER_RADIUS = 0.05
"""Striker's ball radius."""
STRIKE_THRESHOLD = 0.1
"""Tip-ball distance that counts as the strike."""
THROWER_RADIUS = 0.03
"""Thrower's ball radius."""
THROWER_GOAL = np.array([0.45, -0.05])
"""Centre of Thrower's goal region ``(x, y)``."""
LANDED_Z = -0.25
"""Thrower's ball has landed once its centre first drops below this height."""


def pusher_xml_path() -> Path:
    """The installed Gymnasium ``pusher_v5.xml``."""
    path = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "pusher_v5.xml"
    if not path.is_file():
        raise InputError(f"gymnasium: {path} is missing; Striker/Thrower need its Pusher model")
    return path


def _arm_spec() -> mujoco.MjSpec:
    """Pusher's spec without its puck, goal and C-shaped end effector."""
    spec = mujoco.MjSpec.from_file(str(pusher_xml_path()))
    spec.delete(spec.body("object"))
    spec.delete(spec.body("goal"))
    wrist = spec.body("r_wrist_roll_link")
    for geom in list(wrist.geoms):
        spec.delete(geom)
    for geom in list(spec.body("tips_arm").geoms):
        spec.delete(geom)
    return spec


def _add_goal(spec: mujoco.MjSpec, radius: float) -> None:
    goal = spec.worldbody.add_body(name="goal", mocap=True, pos=[0.0, 0.0, TABLE_Z + 0.001])
    goal.add_geom(
        name="goal",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[radius, 0.001, 0.0],
        rgba=[1.0, 0.0, 0.0, 1.0],
        contype=0,
        conaffinity=0,
    )


def striker_spec() -> mujoco.MjSpec:
    """Pusher's arm with a flat paddle, a ball that slides on the table, and a goal."""
    spec = _arm_spec()
    wrist = spec.body("r_wrist_roll_link")
    wrist.add_geom(
        name="paddle_rod",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0.0, 0.0, 0.0, 0.1, 0.0, 0.0],
        size=[0.02, 0.0, 0.0],
        contype=1,
        conaffinity=1,
    )
    wrist.add_geom(
        name="paddle",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0.1, 0.0, 0.0],
        size=[0.01, 0.1, 0.05],
        rgba=[0.3, 0.3, 0.8, 1.0],
        contype=1,
        conaffinity=1,
    )
    spec.body("tips_arm").pos = [0.11, 0.0, 0.0]
    ball = spec.worldbody.add_body(name="ball", pos=[0.0, 0.0, TABLE_Z + STRIKER_RADIUS + 0.006])
    for axis, name in (([1.0, 0.0, 0.0], "ball_x"), ([0.0, 1.0, 0.0], "ball_y")):
        ball.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=axis,
            damping=0.1,
            limited=mujoco.mjtLimited.mjLIMITED_FALSE,
        )
    ball.add_geom(
        name="ball",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[STRIKER_RADIUS, 0.0, 0.0],
        rgba=[1.0, 1.0, 1.0, 1.0],
        contype=1,
        conaffinity=1,
    )
    _add_goal(spec, 0.08)
    return spec


def thrower_spec() -> mujoco.MjSpec:
    """Pusher's arm (gravity-compensated) with a scoop, a free ball, gravity and a goal."""
    spec = _arm_spec()
    spec.option.gravity = [0.0, 0.0, -9.81]
    for name in ARM_BODIES:
        spec.body(name).gravcomp = 1.0
    wrist = spec.body("r_wrist_roll_link")
    parts = [  # (name, pos, half-sizes): a tray and four low walls
        ("scoop_base", [0.1, 0.0, 0.0], [0.05, 0.05, 0.005]),
        ("scoop_front", [0.15, 0.0, 0.02], [0.005, 0.05, 0.02]),
        ("scoop_back", [0.05, 0.0, 0.02], [0.005, 0.05, 0.02]),
        ("scoop_left", [0.1, 0.05, 0.02], [0.05, 0.005, 0.02]),
        ("scoop_right", [0.1, -0.05, 0.02], [0.05, 0.005, 0.02]),
    ]
    wrist.add_geom(
        name="scoop_rod",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0.0, 0.0, 0.0, 0.05, 0.0, 0.0],
        size=[0.015, 0.0, 0.0],
        contype=1,
        conaffinity=1,
    )
    for name, pos, size in parts:
        wrist.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=pos,
            size=size,
            rgba=[0.3, 0.6, 0.3, 1.0],
            contype=1,
            conaffinity=1,
            friction=[0.8, 0.1, 0.1],
        )
    wrist.add_site(name="scoop", pos=[0.1, 0.0, 0.005 + THROWER_RADIUS + 0.001])
    ball = spec.worldbody.add_body(name="ball", pos=[0.0, 0.0, 0.5])
    ball.add_freejoint(name="ball")
    ball.add_geom(
        name="ball",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[THROWER_RADIUS, 0.0, 0.0],
        rgba=[1.0, 1.0, 1.0, 1.0],
        contype=1,
        conaffinity=1,
        condim=3,
    )
    _add_goal(spec, 0.08)
    return spec


class _SevenDoFEnv(gymnasium.Env):  # type: ignore[type-arg]
    """Shared stepping, observation and rendering of Striker and Thrower."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    effector: ClassVar[str] = "tips_arm"

    def __init__(self, frame_skip: int = 5, render_mode: str | None = None) -> None:
        if int(frame_skip) != frame_skip or frame_skip < 1:
            raise InputError(f"frame_skip: must be a positive integer, got {frame_skip!r}")
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self.frame_skip = int(frame_skip)
        self.render_mode = render_mode
        self.model = self._spec().compile()
        self.data = mujoco.MjData(self.model)
        self._low, self._high = self.model.actuator_ctrlrange.T.copy()
        self.action_space = spaces.Box(
            self._low.astype(np.float32), self._high.astype(np.float32), dtype=np.float32
        )
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(23,), dtype=np.float32)
        self._renderer: Any = None

    def _spec(self) -> mujoco.MjSpec:
        raise NotImplementedError

    def body_pos(self, name: str) -> np.ndarray:
        """World position of a body (e.g. ``"tips_arm"``, ``"ball"``, ``"goal"``)."""
        return self.data.body(name).xpos.copy()

    def set_goal(self, xy: Any) -> None:
        """Move the goal marker to ``(x, y)`` on the table."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1)
        if xy.shape != (2,) or not np.all(np.isfinite(xy)):
            raise InputError(f"xy: expected 2 finite numbers, got {xy!r}")
        self.data.mocap_pos[0, :2] = xy

    def _obs(self) -> np.ndarray:
        parts = [
            self.data.qpos[:7],
            self.data.qvel[:7],
            self.body_pos(self.effector),
            self.body_pos("ball"),
            self.body_pos("goal"),
        ]
        return np.concatenate(parts).astype(np.float32)

    def _info(self) -> dict[str, Any]:
        return {
            "tip": self.body_pos(self.effector),
            "ball": self.body_pos("ball"),
            "goal": self.body_pos("goal"),
        }

    def _check_action(self, action: Any) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (7,):
            raise InputError(f"action: expected shape (7,), got {np.shape(action)}")
        if not np.all(np.isfinite(a)):
            raise InputError("action: contains NaN or inf")
        return np.clip(a, self._low, self._high)

    def _simulate(self, a: np.ndarray) -> None:
        self.data.ctrl[:] = a
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """A 64x64 RGB frame looking at the table (``render_mode="rgb_array"`` only)."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, 64, 64)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = (0.3, -0.1, -0.2)
        cam.distance, cam.elevation, cam.azimuth = 2.2, -35.0, 135.0
        self._renderer.update_scene(self.data, camera=cam)
        return np.asarray(self._renderer.render())

    def close(self) -> None:
        """Free the renderer, if one was made."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class StrikerEnv(_SevenDoFEnv):
    """Hit a ball with a flat paddle so that it rolls to the goal (App. 5.A, Fig 5.8b).

    Args:
      frame_skip: physics steps per environment step (5).
      render_mode: ``None`` or ``"rgb_array"`` (64x64 frames).
    """

    def __init__(self, frame_skip: int = 5, render_mode: str | None = None) -> None:
        super().__init__(frame_skip, render_mode)
        self._striked = False
        self._strike_pos = np.zeros(3)
        self._min_dist = np.inf

    def _spec(self) -> mujoco.MjSpec:
        return striker_spec()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Arm at zero angles with random velocities, ball at its start, random goal."""
        super().reset(seed=seed)
        rng = self.np_random
        mujoco.mj_resetData(self.model, self.data)
        while True:
            goal = np.array([rng.uniform(0.15, 0.7), rng.uniform(0.1, 1.0)])
            if np.linalg.norm(STRIKER_BALL - goal) > 0.17:
                break
        self.data.qpos[7:9] = STRIKER_BALL
        self.data.qvel[:7] = rng.uniform(-0.1, 0.1, size=7)
        self.set_goal(goal)
        mujoco.mj_forward(self.model, self.data)
        self._striked = False
        self._strike_pos = np.zeros(3)
        self._min_dist = float(np.linalg.norm(self.body_pos("ball") - self.body_pos("goal")))
        return self._obs(), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply the torques, then score: ``3 r_dist + 0.5 r_near - 0.1 ||a||^2``."""
        a = self._check_action(action)
        self._simulate(a)
        ball, tip, goal = self.body_pos("ball"), self.body_pos("tips_arm"), self.body_pos("goal")
        self._min_dist = min(self._min_dist, float(np.linalg.norm(ball - goal)))
        if not self._striked and np.linalg.norm(ball - tip) < STRIKE_THRESHOLD:
            self._striked = True
            self._strike_pos = tip
        near = -float(np.linalg.norm(ball - (self._strike_pos if self._striked else tip)))
        reward = 3.0 * -self._min_dist + 0.5 * near - 0.1 * float(np.sum(a**2))
        info = {**self._info(), "striked": self._striked, "min_dist": self._min_dist}
        return self._obs(), reward, False, False, info


class ThrowerEnv(_SevenDoFEnv):
    """Throw a ball from a scoop onto the goal (App. 5.A, Fig 5.8c).

    Args:
      frame_skip: physics steps per environment step (5).
      render_mode: ``None`` or ``"rgb_array"`` (64x64 frames).
    """

    effector = "r_wrist_roll_link"

    def __init__(self, frame_skip: int = 5, render_mode: str | None = None) -> None:
        super().__init__(frame_skip, render_mode)
        self._landed: np.ndarray | None = None

    def _spec(self) -> mujoco.MjSpec:
        return thrower_spec()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Arm at zero angles, ball resting in the scoop, random goal."""
        super().reset(seed=seed)
        rng = self.np_random
        mujoco.mj_resetData(self.model, self.data)
        self.data.qvel[:7] = rng.uniform(-0.005, 0.005, size=7)
        self.set_goal(THROWER_GOAL + rng.uniform(-0.3, 0.3, size=2))
        mujoco.mj_forward(self.model, self.data)
        self.data.qpos[7:10] = self.data.site("scoop").xpos
        self.data.qpos[10:14] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_forward(self.model, self.data)
        self._landed = None
        return self._obs(), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply the torques, then score ``-||ball_xy - goal_xy|| - 0.002 ||a||^2``."""
        a = self._check_action(action)
        self._simulate(a)
        ball, goal = self.body_pos("ball"), self.body_pos("goal")
        if self._landed is None and ball[2] < LANDED_Z:
            self._landed = ball
        where = ball if self._landed is None else self._landed
        reward = -float(np.linalg.norm(where[:2] - goal[:2])) - 0.002 * float(np.sum(a**2))
        info = {**self._info(), "landed": self._landed is not None}
        return self._obs(), reward, False, False, info
