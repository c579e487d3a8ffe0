"""Shared pieces of the grid-world exploration experiments (thesis Fig 3.2, 3.3, 3.7)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.agents import DDQNConfig
from frugalrl.agents.ddqn.losses import q_values_all
from frugalrl.envs.gridworld import GridWorldEnv, encode, state_index
from frugalrl.explore import DEEPConfig, TabularCounter, bbe, deep, plain


@dataclass(frozen=True)
class GridMethods:
    """Network sizes and schedules shared by the grid-world methods (App. 3.E)."""

    size: int = 40
    """Grid side."""
    hidden: tuple[int, ...] = (512, 512)
    """Hidden widths of the task and exploration Q networks (App. 3.E.2)."""
    task_lr: float = 1e-3
    """Task DDQN learning rate."""
    task_target_period: int = 50
    """Task DDQN hard target copy every this many updates (App. 3.E.2)."""
    task_updates: int = 1
    """Task DDQN updates per env step (the thesis does not say; every method gets the same)."""
    explore_updates: int = 10
    """Exploration Q updates per env step on the grid-world (App. 3.E)."""
    bbe_scale: float = 1.0
    """BBE bonus scale (§3.5.2.3)."""


def make_method(name: str, m: GridMethods) -> Any:
    """``"ddqn"``, ``"bbe"`` or ``"deep"`` around a DDQN task learner with tabular counts."""
    counter = TabularCounter(m.size * m.size, 4, state_index)
    tc = DDQNConfig(
        hidden=m.hidden,
        learning_rate=m.task_lr,
        warmup_steps=128,
        target_update_period=m.task_target_period,
        updates_per_step=m.task_updates,
    )
    if name == "ddqn":
        return plain("ddqn", config=tc)
    if name == "bbe":
        return bbe("ddqn", counter, config=tc, scale=m.bbe_scale)
    dc = DEEPConfig(hidden=m.hidden, updates_per_step=m.explore_updates, update_candidates=None)
    return deep("ddqn", counter, task_config=tc, config=dc)


def position(obs: Any) -> tuple[int, int]:
    """Cell of an observation (the distinct-state id)."""
    arr = np.asarray(obs)
    size = arr.shape[-1] // 2
    return int(np.argmax(arr[:size])), int(np.argmax(arr[size:]))


def panel_arrays(method: Any, state: Any, size: int, visits: dict, last: list) -> dict[str, Any]:
    """Fig 3.7's maps: visits, novelty reward, task value (max), novelty value (max), last path."""
    cells = [(x, y) for x in range(size) for y in range(size)]
    obs = jnp.asarray(np.stack([encode(c, size) for c in cells]))
    task = getattr(state, "task", getattr(state, "agent", state))
    tq = np.asarray(q_values_all(task.q, obs, task.config)).max(-1).reshape(size, size)
    v = np.zeros((size, size))
    for (x, y), n in visits.items():
        v[x, y] = n
    novelty = np.where(v > 0, np.minimum(1.0, (v + 1e-8) ** -0.5), 0.0)
    nv = np.zeros((size, size))
    if hasattr(state, "explore"):
        q = jax.vmap(
            lambda o: method.explore_values(
                state.explore.q, state.spec, jnp.broadcast_to(o, (4, o.shape[-1])), jnp.arange(4)
            )
        )(obs)
        nv = np.asarray(q).max(-1).reshape(size, size)
    path = np.zeros((size, size))
    for x, y in last:
        path[x, y] = 1.0
    mask = v > 0
    return {
        "visits": v,
        "novelty reward": novelty,
        "task value (max)": np.where(mask, tq, 0.0),
        "novelty value (max)": np.where(mask, nv, 0.0),
        "last trajectory": path,
    }


def save_panel(arrays: dict[str, Any], title: str, path: Path) -> Path:
    """One row of Fig 3.7 as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(arrays), figsize=(3 * len(arrays), 3))
    for ax, (name, arr) in zip(axes, arrays.items(), strict=True):
        ax.imshow(np.asarray(arr).T, origin="lower", cmap="viridis")
        ax.set_title(name, fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=60)
    plt.close(fig)
    return path


def env(size: int) -> GridWorldEnv:
    """The App. 3.A grid-world with 100-step episodes."""
    return GridWorldEnv(size=size, max_episode_steps=100)
