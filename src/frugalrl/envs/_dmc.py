"""What :mod:`frugalrl.envs.make` and :mod:`frugalrl.envs.dmc_explore` share about
DeepMind Control, importable without dm_control: the ``dmc:`` id prefix, the explore
variants' names and Gymnasium ids, and the guard that imports dm_control headless.

Both modules import from here (and re-export), so neither imports the other at import
time and listing the explore ids needs no dm_control.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

DMC_PREFIX = "dmc:"
EXPLORE_SUFFIX = "_explore"

EXPLORE_TASKS: tuple[tuple[str, str], ...] = (
    ("ball_in_cup", "catch_explore"),
    ("reacher", "hard_explore"),
    ("finger", "turn_hard_explore"),
    ("walker", "walk_explore"),
)
"""``(domain, task)`` of the four explore variants."""

ORIGINAL_OF: dict[tuple[str, str], tuple[str, str]] = {
    (d, t): (d, t.removesuffix(EXPLORE_SUFFIX)) for d, t in EXPLORE_TASKS
}
"""Explore variant -> the original task it modifies."""

GYM_IDS: dict[tuple[str, str], str] = {
    ("ball_in_cup", "catch_explore"): "frugalrl/BallInCupCatchExplore-v0",
    ("reacher", "hard_explore"): "frugalrl/ReacherHardExplore-v0",
    ("finger", "turn_hard_explore"): "frugalrl/FingerTurnHardExplore-v0",
    ("walker", "walk_explore"): "frugalrl/WalkerWalkExplore-v0",
}
"""Explore variant -> its registered Gymnasium id."""


def explore_ids() -> list[str]:
    """The explore variants as ``"dmc:DOMAIN-TASK"`` ids (sorted)."""
    return sorted(f"{DMC_PREFIX}{d}-{t}" for d, t in EXPLORE_TASKS)


@contextmanager
def headless_gl(kwargs: dict[str, Any]) -> Iterator[None]:
    """Import dm_control with its OpenGL probe off, without leaking the setting.

    dm_control picks an OpenGL backend once, on import; frugalrl never renders unless
    asked, so on a headless machine the (noisy, failing) GLFW probe is skipped by setting
    ``MUJOCO_GL=disable`` around the import. The variable is removed again afterwards so
    that worker processes started later (the runner spawns them) choose their own
    backend, e.g. EGL for pixel observations.
    """
    set_here = (
        "render_mode" not in kwargs
        and not os.environ.get("DISPLAY")
        and "MUJOCO_GL" not in os.environ
    )
    if set_here:
        os.environ["MUJOCO_GL"] = "disable"
    try:
        yield
    finally:
        if set_here:
            os.environ.pop("MUJOCO_GL", None)
