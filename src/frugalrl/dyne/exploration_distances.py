"""How far uniform random exploration gets, raw or DynE actions (thesis §5.5.1, Fig 5.3, 5.12).

:func:`exploration_distances` runs episodes of a uniform random policy, either a raw
action every step or a DynE action every k steps (decoded by a
:class:`~frugalrl.dyne.DynEActionWrapper` and run open-loop), and records after every step
how far the state is from the episode's start.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from frugalrl.core.errors import InputError

POLICIES = ("raw", "dyne")
"""The random policies :func:`exploration_distances` knows."""


def exploration_distances(
    env: Any, policy: str, *, episodes: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Distances from the start after every step of uniform random exploration.

    Args:
      env: an environment with 2-D actions in ``[-1, 1]`` whose ``info`` holds ``qpos``
        (and, optionally, ``tip``); for ``policy="dyne"`` a
        :class:`~frugalrl.dyne.DynEActionWrapper` around it.
      policy: ``"raw"`` (a uniform raw action every step) or ``"dyne"`` (a uniform DynE
        action, decoded into k raw actions run open-loop).
      episodes: episodes to run (each until it ends); episode ``e`` resets with seed
        ``seed * 1000 + e``.
      seed: seed of the resets and of the actions.

    Returns:
      Per step, the distance ``||qpos_t[:2] - qpos_0[:2]||`` and the distance of ``tip``
      from its start (0 where the env reports no tip).

    Raises:
      InputError: unknown ``policy``.
    """
    if policy not in POLICIES:
        raise InputError(f"policy: must be one of {POLICIES}, got {policy!r}")
    rng = np.random.default_rng(seed + 1000)
    dist, tip_dist = [], []
    for ep in range(episodes):
        _, info = env.reset(seed=seed * 1000 + ep)
        q0 = np.asarray(info["qpos"][:2])
        tip0 = np.asarray(info.get("tip", q0))
        done = False
        while not done:
            if policy == "raw":
                plan, inner = [rng.uniform(-1, 1, 2)], env
            else:
                plan, inner = env.plan(rng.uniform(-1, 1, 2).astype(np.float32)), env.env
            for a in plan:
                _, _, term, trunc, info = inner.step(a)
                dist.append(np.linalg.norm(info["qpos"][:2] - q0))
                tip_dist.append(np.linalg.norm(np.asarray(info.get("tip", q0)) - tip0))
                if term or trunc:
                    break
            done = bool(term or trunc)
    return np.asarray(dist), np.asarray(tip_dist)
