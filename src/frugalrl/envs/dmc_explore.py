"""DeepMind Control Suite "explore" tasks (thesis §3.5.2.2, App. 3.D).

The four benchmark tasks of chapter 3 with the accommodations that make them solvable
without directed exploration removed: small reset distributions and sparse rewards.
Each variant subclasses the *installed* dm_control task class and changes only its
initial-state distribution and, where stated, its reward:

======================================  ==================================================
``ball_in_cup-catch_explore``           ball ``x ~ U(-.1, .1)``, ``z ~ U(.2, .3)`` (below the
                                        cup, collision-free); reward unchanged (sparse).
``reacher-hard_explore``                target angle ``U(1.25 pi, 1.75 pi)`` (on the left),
                                        radius ``U(.05, .20)``; both arm joints
                                        ``U(-pi/4, pi/4)`` (extended to the right); sparse
                                        reward unchanged.
``finger-turn_hard_explore``            target angle ``U(-pi/4, pi/4)`` (upward quadrant);
                                        proximal ``pi + U(-pi/4, pi/4)``, distal
                                        ``U(-pi/4, pi/4)``, hinge ``pi + U(-pi/4, pi/4)``
                                        (spinner pointing down), redrawn until
                                        collision-free; reward ``dist_to_target <= 0``
                                        (the installed ``turn_hard`` already uses it).
``walker-walk_explore``                 the original random joints, then 200 physics steps
                                        (20 env steps) with zero control so the walker lies
                                        on the floor; move reward a step ``vx >= 1``, reward
                                        ``stand * (5 move + 1) / 6``.
======================================  ==================================================

Every random draw comes from the task's own ``numpy.random.RandomState`` (``task.random``),
so ``load_explore(..., seed=s)`` and ``env.reset(seed=s)`` (shimmy reseeds that state)
are reproducible.

Note on the finger (documented departure risk): the proximal joint of dm_control's finger
is limited to ±110°, so "pointing away from the spinner" (``pi ± pi/4``, App. 3.D) is
outside its range; the reset places it there as the authors' code does, and MuJoCo's soft joint
limit pushes it back into range during the first env steps.

Observation bounds for DEEP's count keys (eq. 3.7):
:data:`OBS_BOUNDS` holds per-dimension bounds of the flat observations of the 4 original
tasks and their explore variants. They were **estimated from random rollouts** by
:func:`estimate_obs_bounds` (uniform random actions, 5 full 1000-step episodes of the
original task and 5 of its explore variant, seeds 0-4, per-dimension min/max widened by
10% of the range on each side, rounded outwards to 3 decimals). A task and its explore
variant share the same bounds: same model, same state space, so the count keys are
normalised identically.

Gymnasium ids (flat float64 observations; ``make_env`` adds float32 and ``[-1, 1]``
actions): ``frugalrl/BallInCupCatchExplore-v0``, ``frugalrl/ReacherHardExplore-v0``,
``frugalrl/FingerTurnHardExplore-v0``, ``frugalrl/WalkerWalkExplore-v0``; through
``make_env`` also ``"dmc:ball_in_cup-catch_explore"`` etc.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from frugalrl.core.errors import InputError
from frugalrl.core.extras import needs_extra
from frugalrl.envs._dmc import EXPLORE_SUFFIX, EXPLORE_TASKS, headless_gl
from frugalrl.envs._dmc import GYM_IDS as GYM_IDS  # re-exported: defined without dm_control
from frugalrl.envs._dmc import ORIGINAL_OF as ORIGINAL_OF
from frugalrl.envs._dmc import explore_ids as explore_ids

# never renders unless asked: no GLFW probe, nothing left behind
with headless_gl({}), needs_extra("dmc", what=__name__):
    from dm_control.rl import control
    from dm_control.suite import ball_in_cup, base, finger, reacher, walker
    from dm_control.suite.utils import randomizers
    from shimmy.dm_control_compatibility import DmControlCompatibilityV0
    from shimmy.utils.dm_env import dm_spec2gym_space

DEFAULT_EPISODE_STEPS = 1000
"""Every task here runs 1000 control steps per episode by default (as the originals)."""
WALKER_FALL_STEPS = 200
"""Physics steps the explore walker falls for before the episode starts (App. 3.D)."""
QUARTER = math.pi / 4


class BallInCupExplore(ball_in_cup.BallInCup):
    """Ball-in-cup explore: the ball starts hanging below the cup (App. 3.D)."""

    def initialize_episode(self, physics: Any) -> None:
        """Collision-free ball position with ``x ~ U(-.1, .1)``, ``z ~ U(.2, .3)``."""
        penetrating = True
        while penetrating:
            physics.named.data.qpos["ball_x"] = self.random.uniform(-0.1, 0.1)
            physics.named.data.qpos["ball_z"] = self.random.uniform(0.2, 0.3)
            physics.after_reset()
            penetrating = physics.data.ncon > 0
        base.Task.initialize_episode(self, physics)


class ReacherExplore(reacher.Reacher):
    """Reacher explore: arm extended to the right, target on the left in a pi/2 cone."""

    def initialize_episode(self, physics: Any) -> None:
        """Arm joints ``U(-pi/4, pi/4)``; target angle ``U(1.25 pi, 1.75 pi)``, radius
        ``U(.05, .20)`` (dm_control's convention ``x = r sin(angle)``, ``y = r cos(angle)``)."""
        physics.named.model.geom_size["target", 0] = self._target_size
        physics.named.data.qpos["shoulder"] = self.random.uniform(-QUARTER, QUARTER)
        physics.named.data.qpos["wrist"] = self.random.uniform(-QUARTER, QUARTER)
        angle = self.random.uniform(1.25 * math.pi, 1.75 * math.pi)
        radius = self.random.uniform(0.05, 0.20)
        physics.named.model.geom_pos["target", "x"] = radius * np.sin(angle)
        physics.named.model.geom_pos["target", "y"] = radius * np.cos(angle)
        base.Task.initialize_episode(self, physics)


class FingerTurnExplore(finger.Turn):
    """Finger turn explore: finger pointing away from the spinner, spinner pointing down,
    target in the upward quadrant; reward ``dist_to_target <= 0`` (App. 3.D)."""

    max_attempts = 1000
    """Collision-free redraws of the joints before giving up (as dm_control)."""

    def initialize_episode(self, physics: Any) -> None:
        """Target angle ``U(-pi/4, pi/4)``; proximal ``pi + U(-pi/4, pi/4)``, distal
        ``U(-pi/4, pi/4)``, hinge ``pi + U(-pi/4, pi/4)``, redrawn until no contact."""
        target_angle = self.random.uniform(-QUARTER, QUARTER)
        hinge_x, hinge_z = physics.named.data.xanchor["hinge", ["x", "z"]]
        radius = physics.named.model.geom_size["cap1"].sum()
        physics.named.model.site_pos["target", ["x", "z"]] = (
            hinge_x + radius * np.sin(target_angle),
            hinge_z + radius * np.cos(target_angle),
        )
        physics.named.model.site_size["target", 0] = self._target_radius
        qpos = physics.named.data.qpos
        for _ in range(self.max_attempts):
            qpos["proximal"] = math.pi + self.random.uniform(-QUARTER, QUARTER)
            qpos["distal"] = self.random.uniform(-QUARTER, QUARTER)
            qpos["hinge"] = math.pi + self.random.uniform(-QUARTER, QUARTER)
            physics.after_reset()
            if physics.data.ncon == 0:
                break
        else:  # pragma: no cover - the region is collision-free almost everywhere
            raise RuntimeError(f"no collision-free finger state in {self.max_attempts} draws")
        base.Task.initialize_episode(self, physics)

    def get_reward(self, physics: Any) -> float:
        """1 when the spinner's tip is inside the target, else 0."""
        return float(physics.dist_to_target() <= 0)


class WalkerExplore(walker.PlanarWalker):
    """Walker walk explore: starts lying on the floor; sparse speed reward (App. 3.D)."""

    fall_steps = WALKER_FALL_STEPS
    """Physics steps with zero control after the random joint draw."""

    def initialize_episode(self, physics: Any) -> None:
        """The original random joints, then ``fall_steps`` physics steps with zero control."""
        randomizers.randomize_limited_and_rotational_joints(physics, self.random)
        physics.after_reset()
        physics.set_control(np.zeros(physics.model.nu))
        for _ in range(self.fall_steps):
            physics.step()
        base.Task.initialize_episode(self, physics)

    def get_reward(self, physics: Any) -> float:
        """``stand * (5 move + 1) / 6`` with ``move = 1[vx >= move_speed]``."""
        from dm_control.utils import rewards

        standing = rewards.tolerance(
            physics.torso_height(),
            bounds=(walker._STAND_HEIGHT, float("inf")),
            margin=walker._STAND_HEIGHT / 2,
        )
        upright = (1 + physics.torso_upright()) / 2
        stand = (3 * standing + upright) / 4
        move = float(physics.horizontal_velocity() >= self._move_speed)
        return float(stand * (5 * move + 1) / 6)


def _ball_in_cup(seed: Any) -> tuple[Any, Any, float]:
    physics = ball_in_cup.Physics.from_xml_string(*ball_in_cup.get_model_and_assets())
    return physics, BallInCupExplore(random=seed), ball_in_cup._CONTROL_TIMESTEP


def _reacher(seed: Any) -> tuple[Any, Any, float | None]:
    physics = reacher.Physics.from_xml_string(*reacher.get_model_and_assets())
    return physics, ReacherExplore(target_size=reacher._SMALL_TARGET, random=seed), None


def _finger(seed: Any) -> tuple[Any, Any, float]:
    physics = finger.Physics.from_xml_string(*finger.get_model_and_assets())
    task = FingerTurnExplore(target_radius=finger._HARD_TARGET_SIZE, random=seed)
    return physics, task, finger._CONTROL_TIMESTEP


def _walker(seed: Any) -> tuple[Any, Any, float]:
    physics = walker.Physics.from_xml_string(*walker.get_model_and_assets())
    task = WalkerExplore(move_speed=walker._WALK_SPEED, random=seed)
    return physics, task, walker._CONTROL_TIMESTEP


_BUILDERS = {
    ("ball_in_cup", "catch_explore"): _ball_in_cup,
    ("reacher", "hard_explore"): _reacher,
    ("finger", "turn_hard_explore"): _finger,
    ("walker", "walk_explore"): _walker,
}


def _check_steps(episode_steps: Any) -> int:
    if (
        not isinstance(episode_steps, (int, np.integer))
        or isinstance(episode_steps, bool)
        or episode_steps < 1
    ):
        raise InputError(f"episode_steps: must be an integer >= 1, got {episode_steps!r}")
    return int(episode_steps)


def load_explore(
    domain: str,
    task: str,
    seed: int | None = None,
    *,
    episode_steps: int = DEFAULT_EPISODE_STEPS,
    environment_kwargs: dict[str, Any] | None = None,
) -> control.Environment:
    """An explore variant as a dm_env (``dm_control.rl.control.Environment``).

    Args:
      domain: ``"ball_in_cup"``, ``"reacher"``, ``"finger"`` or ``"walker"``.
      task: ``"catch_explore"``, ``"hard_explore"``, ``"turn_hard_explore"`` or
        ``"walk_explore"`` (the matching one).
      seed: seed of the task's ``RandomState`` (all reset randomness); ``None`` = fresh.
      episode_steps: control steps per episode (1000, as the original tasks).
      environment_kwargs: extra keyword arguments of ``control.Environment``.

    Returns:
      The environment.

    Raises:
      InputError: unknown ``(domain, task)`` or a bad ``episode_steps``.
    """
    key = (domain, task)
    if key not in _BUILDERS:
        known = ", ".join(f"{d}-{t}" for d, t in EXPLORE_TASKS)
        raise InputError(f"task: unknown explore task {domain!r}-{task!r}; known: {known}")
    steps = _check_steps(episode_steps)
    if seed is not None and (not isinstance(seed, (int, np.integer)) or isinstance(seed, bool)):
        raise InputError(f"seed: must be an integer or None, got {seed!r}")
    physics, task_obj, control_timestep = _BUILDERS[key](None if seed is None else int(seed))
    dt = control_timestep if control_timestep is not None else physics.timestep()
    kwargs = dict(environment_kwargs or {})
    if control_timestep is not None:
        kwargs.setdefault("control_timestep", control_timestep)
    # Half a step of slack so float rounding of time_limit / dt never adds a step.
    return control.Environment(physics, task_obj, time_limit=(steps - 0.5) * dt, **kwargs)


class ExploreControlEnv(DmControlCompatibilityV0):
    """A Gymnasium env of an explore variant with one flat observation vector.

    shimmy's ``DmControlCompatibilityV0`` around :func:`load_explore`, observations
    flattened in the order ``gymnasium.wrappers.FlattenObservation`` uses for the original
    task (so the original and explore layouts, and :data:`OBS_BOUNDS`, agree).
    ``reset(seed=s)`` reseeds the task's ``RandomState``.
    """

    def __init__(
        self,
        domain: str,
        task: str,
        episode_steps: int = DEFAULT_EPISODE_STEPS,
        render_mode: str | None = None,
        render_kwargs: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(
            load_explore(domain, task, episode_steps=episode_steps),
            render_mode=render_mode,
            render_kwargs=render_kwargs,
        )
        EzPickle.__init__(self, domain, task, episode_steps, render_mode, render_kwargs)
        self.domain, self.task_name = domain, task
        self._dict_space: spaces.Space[Any] = dm_spec2gym_space(self._env.observation_spec())
        self.observation_space = spaces.flatten_space(self._dict_space)

    def _flat(self, obs: Any) -> np.ndarray:
        return np.asarray(spaces.flatten(self._dict_space, obs))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset (``seed`` reseeds the task's RandomState); flat observation."""
        obs, info = super().reset(seed=seed, options=options)
        return self._flat(obs), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control step; flat observation."""
        obs, reward, terminated, truncated, info = super().step(action)
        return self._flat(obs), float(reward), bool(terminated), bool(truncated), info


def control_env(domain: str, task: str, *, episode_steps: int = DEFAULT_EPISODE_STEPS) -> Any:
    """A Gymnasium env of an original or explore control task, flat observations.

    The original tasks go through dm_control's ``suite.load``, the explore ones through
    :func:`load_explore`; both are wrapped by shimmy and flattened identically.
    ``make_env`` adds float32 observations and ``[-1, 1]`` actions on top.

    Args:
      domain: DeepMind Control domain.
      task: task name (``"..._explore"`` for a variant).
      episode_steps: control steps per episode.

    Returns:
      The Gymnasium env (its ``reset(seed=...)`` reseeds the task).
    """
    steps = _check_steps(episode_steps)
    if (domain, task) in _BUILDERS:
        return ExploreControlEnv(domain, task, episode_steps=steps)
    from dm_control import suite
    from gymnasium.wrappers import FlattenObservation

    if (domain, task) not in set(suite.ALL_TASKS):
        raise InputError(f"task: unknown DeepMind Control task {domain!r}-{task!r}")
    dm = suite.load(domain, task)
    if steps != DEFAULT_EPISODE_STEPS:
        limit = (steps - 0.5) * dm.control_timestep()
        dm = suite.load(domain, task, environment_kwargs={"time_limit": limit})
    return FlattenObservation(DmControlCompatibilityV0(dm))


def estimate_obs_bounds(
    domain: str,
    task: str,
    *,
    episodes: int = 5,
    seed: int = 0,
    episode_steps: int = DEFAULT_EPISODE_STEPS,
    margin: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension observation bounds of a task and its explore variant from random rollouts.

    Runs ``episodes`` episodes of uniform random actions (seeds ``seed .. seed+episodes-1``
    for the resets and the actions) on the original task *and* on its explore variant,
    takes the per-dimension min and max of every observation, and widens each side by
    ``margin * (max - min)`` (a constant dimension gets ``±1``). This is how
    :data:`OBS_BOUNDS` was made (``episodes=5, seed=0, margin=0.1``, then rounded
    outwards to 3 decimals).

    Args:
      domain: the domain (``"ball_in_cup"``, ...).
      task: the original task or its explore variant (both are always rolled out).
      episodes: episodes per variant.
      seed: first seed.
      episode_steps: control steps per episode.
      margin: relative widening of each side.

    Returns:
      ``(low, high)`` float64 arrays of the flat observation's length.
    """
    if not isinstance(episodes, int) or episodes < 1:
        raise InputError(f"episodes: must be an integer >= 1, got {episodes!r}")
    if not margin >= 0:
        raise InputError(f"margin: must be >= 0, got {margin!r}")
    base_task = task.removesuffix(EXPLORE_SUFFIX)
    if (domain, base_task + EXPLORE_SUFFIX) not in _BUILDERS:
        known = ", ".join(f"{d}-{t.removesuffix(EXPLORE_SUFFIX)}" for d, t in EXPLORE_TASKS)
        raise InputError(f"task: no explore variant for {domain!r}-{task!r}; known: {known}")
    lows, highs = [], []
    for name in (base_task, base_task + EXPLORE_SUFFIX):
        env = control_env(domain, name, episode_steps=episode_steps)
        act = env.action_space
        for ep in range(episodes):
            rng = np.random.default_rng(seed + ep)
            obs, _ = env.reset(seed=seed + ep)
            seen = [obs]
            done = False
            while not done:
                a = rng.uniform(act.low, act.high).astype(act.dtype)
                obs, _, terminated, truncated, _ = env.step(a)
                seen.append(obs)
                done = terminated or truncated
            arr = np.asarray(seen, np.float64)
            lows.append(arr.min(0))
            highs.append(arr.max(0))
        env.close()
    low, high = np.min(lows, 0), np.max(highs, 0)
    width = high - low
    pad = np.where(width > 1e-9, margin * width, 1.0)
    return low - pad, high + pad


# Made by estimate_obs_bounds(domain, task, episodes=5, seed=0, margin=0.1) with dm_control
# 1.0.52 / MuJoCo 3.x, rounded outwards to 3 decimals (see the module docstring).
_BOUNDS_TABLE: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "ball_in_cup-catch": (
        (-0.15, -0.197, -0.373, -0.238, -1.946, -2.065, -1.963, -2.988),
        (0.15, 0.104, 0.388, 0.49, 1.978, 1.885, 2.042, 2.251),
    ),
    "reacher-hard": (
        (-2.548, -3.454, -0.421, -0.419, -4.198, -6.348),
        (6.979, 3.272, 0.271, 0.462, 4.102, 6.473),
    ),
    "finger-turn_hard": (
        (
            -0.053,
            -2.626,
            -2.414,
            -0.156,
            -0.156,
            -0.08,
            -0.153,
            -0.681,
            -0.681,
            -33.073,
            -10.574,
            -21.494,
        ),
        (0.256, 4.044, 2.47, 0.149, 0.156, 0.103, 0.156, 7.484, 7.484, 17.273, 13.014, 12.908),
    ),
    "walker-walk": (
        (
            -0.075,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -1.2,
            -4.248,
            -3.414,
            -25.056,
            -49.106,
            -32.975,
            -49.071,
            -47.538,
            -32.093,
            -51.51,
        ),
        (
            1.427,
            1.2,
            1.2,
            1.2,
            1.2,
            1.2,
            1.2,
            1.2,
            1.2,
            1.2,
            1.2,
            1.2,
            1.2,
            1.2,
            1.2,
            3.224,
            3.36,
            20.554,
            42.175,
            42.087,
            50.675,
            39.079,
            46.404,
            50.44,
        ),
    ),
}

OBS_BOUNDS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {}
"""``"dmc:DOMAIN-TASK" -> (low, high)`` per flat observation dimension, for the 4 original
tasks and their explore variants (a task and its variant share one entry's values)."""

for (_d, _t), (_do, _to) in ORIGINAL_OF.items():
    if f"{_d}-{_to}" in _BOUNDS_TABLE:
        OBS_BOUNDS[f"dmc:{_d}-{_to}"] = _BOUNDS_TABLE[f"{_d}-{_to}"]
        OBS_BOUNDS[f"dmc:{_d}-{_t}"] = _BOUNDS_TABLE[f"{_d}-{_to}"]


def obs_bounds(env_id: str) -> tuple[np.ndarray, np.ndarray]:
    """The :data:`OBS_BOUNDS` of ``"dmc:DOMAIN-TASK"`` (or its ``frugalrl/`` Gymnasium id).

    Raises:
      InputError: a task without stored bounds.
    """
    for key, gid in GYM_IDS.items():
        if env_id == gid:
            env_id = f"dmc:{key[0]}-{key[1]}"
    if env_id not in OBS_BOUNDS:
        raise InputError(f"env: no observation bounds for {env_id!r}; known: {sorted(OBS_BOUNDS)}")
    low, high = OBS_BOUNDS[env_id]
    return np.asarray(low, np.float64), np.asarray(high, np.float64)
