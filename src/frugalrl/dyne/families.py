"""The task families of the DynE experiments (thesis App. 5.A) and their Gymnasium ids.

An action space is trained on a family's first (simplest) task and transferred to the
others: the Reacher family (ReacherVertical, ReacherTurn, ReacherPush; a 2-link arm) and
the 7-DoF family (Pusher, Striker, Thrower).
"""

from __future__ import annotations

from frugalrl.core.errors import InputError

TASK_IDS: dict[str, str] = {
    "ReacherVertical": "frugalrl/ReacherVertical-v0",
    "ReacherTurn": "frugalrl/ReacherTurn-v0",
    "ReacherPush": "frugalrl/ReacherPush-v0",
    "Pusher": "Pusher-v5",
    "Striker": "frugalrl/Striker-v0",
    "Thrower": "frugalrl/Thrower-v0",
}
"""Task name -> the Gymnasium id it runs on."""

FAMILIES: dict[str, tuple[str, ...]] = {
    "reacher": ("ReacherVertical", "ReacherTurn", "ReacherPush"),
    "7dof": ("Pusher", "Striker", "Thrower"),
}
"""Family -> its tasks, the source (simplest) task first (App. 5.A)."""


def family_of(task: str) -> str:
    """The family a task belongs to.

    Raises:
      InputError: unknown task.
    """
    for family, tasks in FAMILIES.items():
        if task in tasks:
            return family
    raise InputError(f"task: unknown task {task!r}; known: {tuple(TASK_IDS)}")
