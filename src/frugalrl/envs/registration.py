"""Environment ids that frugalrl itself registers with Gymnasium (the ``frugalrl/`` namespace).

Later chapters (DEEP's exploration tasks, DynE's environments, the offline benchmark)
add their environments here, one line each in :data:`FRUGALRL_ENVS`.
:func:`register_envs` is idempotent and runs when :mod:`frugalrl` is imported, so
``gymnasium.make("frugalrl/NAME-v0")`` works after ``import frugalrl``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

NAMESPACE = "frugalrl"


@dataclass(frozen=True)
class EnvEntry:
    """One environment frugalrl registers.

    Attributes:
      entry_point: ``"module:callable"`` creating the environment.
      max_episode_steps: time limit (episodes end with ``truncated=True``), or ``None``.
      summary: one line shown by ``frugalrl envs``.
      kwargs: keyword arguments passed to the entry point.
    """

    entry_point: str
    max_episode_steps: int | None = None
    summary: str = ""
    kwargs: Mapping[str, Any] = field(default_factory=dict)


FRUGALRL_ENVS: dict[str, EnvEntry] = {
    "frugalrl/GridWorld-v0": EnvEntry(
        "frugalrl.envs.gridworld:GridWorldEnv",
        max_episode_steps=100,
        summary="40x40 exploration grid-world, start lower-left, goal upper-right (App. 3.A)",
        kwargs={"size": 40, "max_episode_steps": 100},
    ),
    "frugalrl/PointMass-v0": EnvEntry(
        "frugalrl.envs.pointmass:PointMassEnv",
        max_episode_steps=100,
        summary="2-D point mass, qvel = action, frame skip 4, reward -||qpos|| (DynE)",
    ),
    "frugalrl/Hallway-v0": EnvEntry(
        "frugalrl.envs.hallway:HallwayEnv",
        max_episode_steps=1000,
        summary="4-long hallway, velocity-controlled sphere; kwargs task=... (§3.5.1, Fig 3.4)",
        kwargs={"task": "far-goal-with-distractor"},
    ),
    "frugalrl/HallwayDistractor-v0": EnvEntry(
        "frugalrl.envs.hallway:HallwayEnv",
        max_episode_steps=1000,
        summary="Hallway: 0.1 distractor near the start, 1.0 goal at the far end (Fig 3.4a)",
        kwargs={"task": "far-goal-with-distractor"},
    ),
    "frugalrl/HallwaySmallNearGoal-v0": EnvEntry(
        "frugalrl.envs.hallway:HallwayEnv",
        max_episode_steps=1000,
        summary="Hallway: a tiny 1.0 goal near the start, adversarial to DEEP (Fig 3.4b)",
        kwargs={"task": "small-near-goal"},
    ),
    "frugalrl/ReacherVertical-v0": EnvEntry(
        "frugalrl.envs.reacher:ReacherVerticalEnv",
        max_episode_steps=100,
        summary="vertical 2-link arm with gravity, reach a random target (DynE, App. 5.A)",
    ),
    "frugalrl/ReacherTurn-v0": EnvEntry(
        "frugalrl.envs.reacher:ReacherTurnEnv",
        max_episode_steps=100,
        summary="vertical 2-link arm turns a spinner to a random angle (DynE, App. 5.A)",
    ),
    "frugalrl/ReacherPush-v0": EnvEntry(
        "frugalrl.envs.reacher:ReacherPushEnv",
        max_episode_steps=100,
        summary="vertical 2-link arm pushes a box to a random goal (DynE, App. 5.A)",
    ),
    "frugalrl/Striker-v0": EnvEntry(
        "frugalrl.envs.seven_dof:StrikerEnv",
        max_episode_steps=100,
        summary="Pusher's 7-DoF arm with a flat paddle strikes a ball to a goal (App. 5.A)",
    ),
    "frugalrl/Thrower-v0": EnvEntry(
        "frugalrl.envs.seven_dof:ThrowerEnv",
        max_episode_steps=100,
        summary="Pusher's 7-DoF arm with a scoop throws a ball onto a goal (App. 5.A)",
    ),
    "frugalrl/BallInCupCatchExplore-v0": EnvEntry(
        "frugalrl.envs.dmc_explore:ExploreControlEnv",
        summary="DMC ball_in_cup-catch, ball starts below the cup (App. 3.D, Fig 3.5)",
        kwargs={"domain": "ball_in_cup", "task": "catch_explore"},
    ),
    "frugalrl/ReacherHardExplore-v0": EnvEntry(
        "frugalrl.envs.dmc_explore:ExploreControlEnv",
        summary="DMC reacher-hard, arm right, target left in a pi/2 cone (App. 3.D, Fig 3.5)",
        kwargs={"domain": "reacher", "task": "hard_explore"},
    ),
    "frugalrl/FingerTurnHardExplore-v0": EnvEntry(
        "frugalrl.envs.dmc_explore:ExploreControlEnv",
        summary="DMC finger-turn_hard, spinner down, target up (App. 3.D, Fig 3.5)",
        kwargs={"domain": "finger", "task": "turn_hard_explore"},
    ),
    "frugalrl/WalkerWalkExplore-v0": EnvEntry(
        "frugalrl.envs.dmc_explore:ExploreControlEnv",
        summary="DMC walker-walk, starts lying down, sparse speed reward (App. 3.D, Fig 3.5)",
        kwargs={"domain": "walker", "task": "walk_explore"},
    ),
}
"""``"frugalrl/NAME-vN" -> EnvEntry``, one line per environment a chapter adds."""


def register_envs() -> list[str]:
    """Register every :data:`FRUGALRL_ENVS` id with Gymnasium (idempotent).

    Returns:
      The frugalrl ids, sorted.
    """
    import gymnasium

    for env_id, entry in FRUGALRL_ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point=entry.entry_point,
                max_episode_steps=entry.max_episode_steps,
                kwargs=dict(entry.kwargs),
            )
    return sorted(FRUGALRL_ENVS)
