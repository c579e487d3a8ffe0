"""The Reacher family (thesis App. 5.A, Fig 5.7): one 2-link arm, three tasks.

A 2-link planar arm whose plane is VERTICAL (the x-z plane) with gravity ``-9.81 z``:
base at ``(0, 0.25)``, links of 0.2 m, fingertip 0.21 m past the elbow, hinges about
``-y`` (a positive angle turns the link from +x towards +z), shoulder unlimited, elbow
in ``[-3, 3]`` rad, joint armature 1 and damping 1, two torque motors of gear 200 with
controls in ``[-1, 1]``. Physics: RK4, ``timestep`` 0.01 s, ``frame_skip`` 2; frugalrl
registers each task with a 100-step time limit (no termination). A floor at z = 0 and
two 45-degree walls bound the arena. :func:`reacher_mjcf` builds the model: the same
arm, target marker and arena for every task plus the task's own bodies.

Tasks (``a`` is the clipped action; distances are Euclidean in the x-z plane, measured
AFTER the step):

- ``ReacherVertical``: move the tip to a target ``(x, z) ~ U(-.2, .2) x U(.05, .45)``;
  reward ``-||tip - target|| - ||a||^2``.
  Observation (10): ``cos q, sin q`` (2+2, arm joints), target ``(x, z)``, arm ``qvel``,
  ``tip - target`` ``(x, z)``.
- ``ReacherTurn``: turn a free spinner (hinge at ``(.35, .25)``, damping 3, friction
  loss 0.1) so that its tip (0.14 m from the hinge) is near a target on the radius-0.15
  circle around the hinge, at an angle ``~ U(-pi, pi)``; reward
  ``-10 ||spinner tip - target|| - 0.5 ||a||^2``.
  Observation (11): ``cos q, sin q`` (arm), target ``(x, z)``, ``qvel`` (arm and
  spinner), spinner tip ``(x, z)`` (the spinner angle itself grows without bound).
- ``ReacherPush``: push a box (half-size 0.04, free in the plane: slides x and z and a
  hinge about y) to a goal on the floor at ``x ~ U(-.2, .2)``, height 0.04 (the box
  centre when it rests on the floor); reward
  ``-10 ||box - goal|| - 0.5 ||tip - box|| - ||a||^2``.
  Observation (14): ``cos q, sin q`` (arm), box ``(x, z, angle)``, goal ``(x, z)``,
  ``qvel`` (arm and box).

Every reset draws the arm angles (shoulder ``U(-pi, pi)``, elbow ``U(-3, 3)``), arm
velocities ``U(-.005, .005)``, the task's object and target, and redraws (up to 1000
times) while anything touches. ``info`` holds ``tip``, ``target``, ``qpos``, ``qvel``.
Departures from the authors' environments: distances are measured after the step
(theirs before it), the observation uses in-plane coordinates only (theirs kept a zero
y component), the push goal sits at box-centre height so that zero distance is
reachable, and the box starts level and at rest just above the floor.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError
from frugalrl.core.extras import needs_extra

with needs_extra("mujoco", what=__name__):
    import mujoco

BASE = np.array([0.0, 0.25])
"""Shoulder position ``(x, z)``."""
LINK = 0.2
"""Length of each link."""
TIP = 0.21
"""Fingertip distance from the elbow."""
SPINNER = np.array([0.35, 0.25])
"""ReacherTurn's spinner hinge ``(x, z)``."""
SPINNER_TIP = 0.14
"""Distance of the spinner's tip from its hinge."""
TURN_RADIUS = 0.15
"""Radius of ReacherTurn's target circle."""
BOX = 0.04
"""Half-size of ReacherPush's box."""

_ARM = """
<mujoco model="reacher_{task}">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="{timestep}" gravity="0 0 -9.81" integrator="RK4"/>
  <default>
    <joint armature="1" damping="1"/>
    <geom rgba="0.7 0.5 0.3 1"/>
  </default>
  <worldbody>
    <light name="light" directional="true" diffuse=".6 .6 .6" pos="0 -0.5 1" dir="0 0.5 -1"
           castshadow="false"/>
    <geom name="floor" type="plane" pos="0 0 0" size=".4 .2 .1" rgba=".8 .8 .8 1"/>
    <geom name="wall1" type="plane" pos="-.682843 0 .282843" size=".4 .2 .1" zaxis="1 0 1"
          rgba=".8 .8 .8 1"/>
    <geom name="wall2" type="plane" pos=".682843 0 .282843" size=".4 .2 .1" zaxis="-1 0 1"
          rgba=".8 .8 .8 1"/>
    <geom name="background" type="plane" pos="0 .2 .5" size="1 .5 .1" zaxis="0 -1 0"
          rgba=".9 .9 .95 1" contype="0" conaffinity="0"/>
    <body name="link0" pos="{base_x} 0 {base_z}">
      <joint name="joint0" type="hinge" axis="0 -1 0"/>
      <geom name="link0" type="capsule" fromto="0 0 0 {link} 0 0" size=".02"/>
      <body name="link1" pos="{link} 0 0">
        <joint name="joint1" type="hinge" axis="0 -1 0" limited="true" range="-3 3"/>
        <geom name="link1" type="capsule" fromto="0 0 0 {link} 0 0" size=".02"/>
        <body name="fingertip" pos="{tip} 0 0">
          <geom name="fingertip" type="sphere" size=".02" rgba="0.9 0.2 0.6 1"/>
        </body>
      </body>
    </body>
    <body name="target" mocap="true" pos="0 0 0.3">
      <geom name="target" type="sphere" size=".04" rgba="0.9 0.1 0.1 0.8" contype="0"
            conaffinity="0"/>
    </body>
{extra}
  </worldbody>
  <actuator>
    <motor joint="joint0" ctrllimited="true" ctrlrange="-1 1" gear="200"/>
    <motor joint="joint1" ctrllimited="true" ctrlrange="-1 1" gear="200"/>
  </actuator>
</mujoco>
"""

_EXTRA = {
    "vertical": "",
    "turn": f"""
    <body name="spinner" pos="{SPINNER[0]} 0 {SPINNER[1]}">
      <joint name="hinge" type="hinge" axis="0 -1 0" damping="3" frictionloss=".1"/>
      <geom name="cap1" type="capsule" size=".04 .09" pos=".02 0 0"/>
      <geom name="cap2" type="capsule" size=".04 .09" pos="-.02 0 0"/>
      <site name="spinner_tip" type="sphere" size=".03" pos="0 0 {SPINNER_TIP}"
            rgba="0.5 0.5 0.5 1"/>
    </body>""",
    "push": f"""
    <body name="box" pos="0 0 0">
      <joint name="box_x" type="slide" axis="1 0 0" damping="0" armature="0"/>
      <joint name="box_z" type="slide" axis="0 0 1" damping="0" armature="0"/>
      <joint name="box_angle" type="hinge" axis="0 1 0" damping="0" armature="0"/>
      <geom name="box" type="box" size="{BOX} {BOX} {BOX}" rgba="0.55 0.35 0.15 1"/>
    </body>""",
}


def reacher_mjcf(task: str, timestep: float = 0.01) -> str:
    """The MJCF of one Reacher task: the shared arm and arena plus the task's bodies.

    Args:
      task: ``"vertical"``, ``"turn"`` or ``"push"``.
      timestep: physics timestep in seconds.
    """
    if task not in _EXTRA:
        raise InputError(f"task: must be one of {sorted(_EXTRA)}, got {task!r}")
    if not timestep > 0:
        raise InputError(f"timestep: must be positive, got {timestep!r}")
    return _ARM.format(
        task=task,
        timestep=timestep,
        base_x=BASE[0],
        base_z=BASE[1],
        link=LINK,
        tip=TIP,
        extra=_EXTRA[task],
    )


def arm_tip(q0: float, q1: float) -> np.ndarray:
    """Forward kinematics of the arm: fingertip ``(x, z)`` for joint angles ``(q0, q1)``."""
    return (
        BASE
        + LINK * np.array([np.cos(q0), np.sin(q0)])
        + TIP * np.array([np.cos(q0 + q1), np.sin(q0 + q1)])
    )


class _ReacherEnv(gymnasium.Env):  # type: ignore[type-arg]
    """Shared arm, stepping, resets and rendering; subclasses add the task."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}
    task: ClassVar[str] = ""
    obs_dim: ClassVar[int] = 0

    def __init__(
        self,
        frame_skip: int = 2,
        timestep: float = 0.01,
        render_mode: str | None = None,
    ) -> None:
        if int(frame_skip) != frame_skip or frame_skip < 1:
            raise InputError(f"frame_skip: must be a positive integer, got {frame_skip!r}")
        if not timestep > 0:
            raise InputError(f"timestep: must be positive, got {timestep!r}")
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self.frame_skip = int(frame_skip)
        self.timestep = float(timestep)
        self.render_mode = render_mode
        self.model = mujoco.MjModel.from_xml_string(reacher_mjcf(self.task, self.timestep))
        self.data = mujoco.MjData(self.model)
        self._tip_id = self.model.body("fingertip").id
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(
            -np.inf, np.inf, shape=(self.obs_dim,), dtype=np.float32
        )
        self._renderer: Any = None

    # --- geometry -------------------------------------------------------------------
    def tip(self) -> np.ndarray:
        """The fingertip ``(x, z)`` in the current state."""
        return self.data.xpos[self._tip_id][[0, 2]].copy()

    def target(self) -> np.ndarray:
        """The target ``(x, z)``."""
        return self.data.mocap_pos[0][[0, 2]].copy()

    def set_target(self, xz: Any) -> None:
        """Move the target marker to ``(x, z)`` (the y coordinate stays 0)."""
        xz = np.asarray(xz, dtype=np.float64).reshape(-1)
        if xz.shape != (2,) or not np.all(np.isfinite(xz)):
            raise InputError(f"xz: expected 2 finite numbers, got {xz!r}")
        self.data.mocap_pos[0] = (xz[0], 0.0, xz[1])

    def set_state(self, qpos: Any, qvel: Any) -> None:
        """Set joint positions and velocities and recompute the derived quantities."""
        qpos = np.asarray(qpos, dtype=np.float64).reshape(-1)
        qvel = np.asarray(qvel, dtype=np.float64).reshape(-1)
        if qpos.shape != (self.model.nq,):
            raise InputError(f"qpos: expected shape ({self.model.nq},), got {qpos.shape}")
        if qvel.shape != (self.model.nv,):
            raise InputError(f"qvel: expected shape ({self.model.nv},), got {qvel.shape}")
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data)

    def joint_state(self) -> np.ndarray:
        """All joint angles and velocities ``[qpos, qvel]`` (DynE's state, App. 5.B)."""
        return np.concatenate([self.data.qpos, self.data.qvel]).astype(np.float32)

    # --- task hooks -----------------------------------------------------------------
    def _arm_obs(self) -> list[np.ndarray]:
        q = self.data.qpos[:2]
        return [np.cos(q), np.sin(q)]

    def _obs(self) -> np.ndarray:
        raise NotImplementedError

    def reward(self, action: Any) -> float:
        """The task reward in the current state for the (clipped) action ``action``."""
        raise NotImplementedError

    def _draw_task(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Draw the task's object state (in ``qpos``/``qvel``) and target."""
        raise NotImplementedError

    # --- gymnasium API --------------------------------------------------------------
    def _info(self) -> dict[str, Any]:
        return {
            "tip": self.tip(),
            "target": self.target(),
            "qpos": self.data.qpos.copy(),
            "qvel": self.data.qvel.copy(),
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Random arm state, object and target; redrawn while any contact exists."""
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        rng = self.np_random
        for _ in range(1000):
            qpos = np.zeros(self.model.nq)
            qvel = np.zeros(self.model.nv)
            qpos[0] = rng.uniform(-np.pi, np.pi)
            qpos[1] = rng.uniform(-3.0, 3.0)
            qvel[:2] = rng.uniform(-0.005, 0.005, size=2)
            self._draw_task(qpos, qvel)
            self.set_state(qpos, qvel)
            if self.data.ncon == 0:
                break
        return self._obs(), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply the clipped torques for ``frame_skip`` physics steps; reward afterwards."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise InputError(f"action: expected shape (2,), got {np.shape(action)}")
        if not np.all(np.isfinite(a)):
            raise InputError("action: contains NaN or inf")
        a = np.clip(a, -1.0, 1.0)
        self.data.ctrl[:] = a
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        return self._obs(), self.reward(a), False, False, self._info()

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """A 64x64 RGB frame from the front (``render_mode="rgb_array"`` only)."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, 64, 64)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = (0.0, 0.0, 0.28)
        cam.distance, cam.elevation, cam.azimuth = 1.2, 0.0, 90.0
        self._renderer.update_scene(self.data, camera=cam)
        return np.asarray(self._renderer.render())

    def close(self) -> None:
        """Free the renderer, if one was made."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class ReacherVerticalEnv(_ReacherEnv):
    """Reach a random target with the vertical 2-link arm (App. 5.A; the DynE source task).

    Args:
      frame_skip: physics steps per environment step (2).
      timestep: physics timestep in seconds (0.01).
      render_mode: ``None`` or ``"rgb_array"`` (64x64 frames).
    """

    task = "vertical"
    obs_dim = 10

    def _draw_task(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        rng = self.np_random
        self.set_target((rng.uniform(-0.2, 0.2), BASE[1] + rng.uniform(-0.2, 0.2)))

    def _obs(self) -> np.ndarray:
        target = self.target()
        parts = [*self._arm_obs(), target, self.data.qvel[:2], self.tip() - target]
        return np.concatenate(parts).astype(np.float32)

    def reward(self, action: Any) -> float:
        """``-||tip - target|| - ||a||^2``."""
        a = np.asarray(action, dtype=np.float64)
        return -float(np.linalg.norm(self.tip() - self.target())) - float(np.sum(a**2))


class ReacherTurnEnv(_ReacherEnv):
    """Turn a spinner so its tip reaches a random point on a circle (App. 5.A).

    Args:
      frame_skip: physics steps per environment step (2).
      timestep: physics timestep in seconds (0.01).
      render_mode: ``None`` or ``"rgb_array"`` (64x64 frames).
    """

    task = "turn"
    obs_dim = 11

    def spinner_tip(self) -> np.ndarray:
        """The spinner's tip ``(x, z)``."""
        return self.data.site("spinner_tip").xpos[[0, 2]].copy()

    def _draw_task(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        rng = self.np_random
        qpos[2] = rng.uniform(-np.pi, np.pi)
        angle = rng.uniform(-np.pi, np.pi)
        self.set_target(SPINNER + TURN_RADIUS * np.array([np.cos(angle), np.sin(angle)]))

    def _obs(self) -> np.ndarray:
        parts = [*self._arm_obs(), self.target(), self.data.qvel, self.spinner_tip()]
        return np.concatenate(parts).astype(np.float32)

    def reward(self, action: Any) -> float:
        """``-10 ||spinner tip - target|| - 0.5 ||a||^2``."""
        a = np.asarray(action, dtype=np.float64)
        dist = float(np.linalg.norm(self.spinner_tip() - self.target()))
        return -10.0 * dist - 0.5 * float(np.sum(a**2))


class ReacherPushEnv(_ReacherEnv):
    """Push a box along the floor onto a random goal (App. 5.A).

    Args:
      frame_skip: physics steps per environment step (2).
      timestep: physics timestep in seconds (0.01).
      render_mode: ``None`` or ``"rgb_array"`` (64x64 frames).
    """

    task = "push"
    obs_dim = 14

    def box(self) -> np.ndarray:
        """The box centre ``(x, z)``."""
        return self.data.qpos[2:4].copy()

    def _draw_task(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        rng = self.np_random
        qpos[2] = rng.uniform(-0.2, 0.2)
        qpos[3] = BOX + rng.uniform(0.005, 0.01)
        self.set_target((rng.uniform(-0.2, 0.2), BOX))

    def _obs(self) -> np.ndarray:
        parts = [*self._arm_obs(), self.data.qpos[2:5], self.target(), self.data.qvel]
        return np.concatenate(parts).astype(np.float32)

    def reward(self, action: Any) -> float:
        """``-10 ||box - goal|| - 0.5 ||tip - box|| - ||a||^2``."""
        a = np.asarray(action, dtype=np.float64)
        box = self.box()
        return (
            -10.0 * float(np.linalg.norm(box - self.target()))
            - 0.5 * float(np.linalg.norm(self.tip() - box))
            - float(np.sum(a**2))
        )
