"""``gridworld-exploration``: pure exploration coverage on the 40x40 grid-world without
rewards (thesis Fig 3.3, §3.3).

Methods: uniform random actions; BBE (DDQN on the bonus logged at collection, Alg. 1);
fast-adapting (DEEP's exploration Q of §3.4.3: bonus recomputed at update time, 10
updates per step, optimism; with no task reward the task policy is uniform, so the
behaviour is the exploration policy). Claim (mean over seeds): distinct states visited
after N episodes order fast-adapting > BBE > uniform.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium
import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.experiments._gridworld_explore import GridMethods, env, make_method, position
from frugalrl.experiments._online import OnlineCell, run_group, run_prepared
from frugalrl.loop import Learned, OnlineResult, OnlineRun
from frugalrl.runner.evidence import compare, decide
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

METHODS = ("uniform", "bbe", "fast")


@dataclass(frozen=True, eq=False)
class Uniform:
    """Uniformly random actions (undirected exploration), a learner that learns nothing."""

    num_actions: int = 4
    """Number of actions."""
    name = "uniform"
    discrete = True
    random_steps = 0
    buffer_size = 1

    def init(self, key: jax.Array, spec: Any) -> jax.Array:
        """No learnable state."""
        return key

    def act(self, state: Any, obs: Any, key: jax.Array, deterministic: bool = False) -> Any:
        """A uniform action."""
        return jax.random.randint(key, (), 0, self.num_actions)

    def observe_transition(self, state: Any, obs: Any, action: Any, reward: float, key: Any):
        """Nothing to count."""
        return state, reward

    def learn(self, state: Any, replay: Any, sample_key: Any, update_key: Any, *, step: int,
              episodes_done: int = 0) -> Learned:  # fmt: skip
        """Nothing to learn."""
        return Learned(state, {}, 0)


@dataclass(frozen=True)
class ExplorationConfig:
    """Config of the coverage study (Fig 3.3)."""

    seeds: int = 2
    """Seeds per method."""
    episodes: int = 100
    """Episodes of 100 steps."""
    methods: GridMethods = field(default_factory=GridMethods)
    """Networks and schedules."""


def make_config(scale: str) -> ExplorationConfig:
    """Quick: 2 seeds x 12 episodes with 2x64 networks; standard: 8 seeds x 100 episodes
    with the thesis's 2x512; paper: 5 seeds x 100, 2x512.

    Standard is the paper setting (Fig 3.3's 100 episodes of 100 steps, App. 3.E.2's
    networks, 10 exploration updates per step) with 8 seeds instead of 5, for 95%
    intervals of the per-seed coverage differences. Timed cell (2x512, one loaded core):
    the fast-adapting method about 10 CPU-s per episode, BBE about 1.1, uniform well
    under 0.1; 8 x (1000 + 110 + 10) s ~ 2.5 CPU-hours, about 1.3 h on 2 workers.

    Raises:
      InputError: ``scale`` is not one of quick, standard, paper.
    """
    if scale == "quick":
        return ExplorationConfig(seeds=2, episodes=12, methods=GridMethods(hidden=(64, 64)))
    if scale == "standard":
        return ExplorationConfig(seeds=8, episodes=100, methods=GridMethods())
    if scale == "paper":
        return ExplorationConfig(seeds=5, episodes=100)
    raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")


def cells(config: ExplorationConfig) -> list[Cell]:
    """One cell per (method, seed)."""
    return [Cell(f"{m}-seed{s}", {"method": m}, s) for m in METHODS for s in range(config.seeds)]


def prepare(config: ExplorationConfig, cell: Cell, workdir: Path) -> OnlineCell:
    """Explore the reward-free grid-world; the distinct states after each episode."""
    name = str(cell.params["method"])
    method = (
        Uniform()
        if name == "uniform"
        else make_method("deep" if name == "fast" else "bbe", config.methods)
    )
    reward_free = gymnasium.wrappers.TransformReward(env(config.methods.size), lambda r: 0.0)
    run = OnlineRun(method, reward_free, config.episodes, cell.seed, state_id=position)

    def finish(res: OnlineResult) -> Metrics:
        return {
            "method": name,
            "distinct_states": res.distinct_states,
            "final_distinct_states": float(res.distinct_states[-1]),
        }

    return OnlineCell(run, finish)


def run_cell(config: ExplorationConfig, cell: Cell, workdir: Path) -> Metrics:
    """Explore the reward-free grid-world; record the distinct states after each episode."""
    return run_prepared(prepare(config, cell, workdir))


def run_seed_group(
    config: ExplorationConfig, cells: Sequence[Cell], workdirs: Sequence[Path]
) -> list[Metrics]:
    """Cells of one method, their seeds explored in lock-step in this process; each
    cell's metrics are those :func:`run_cell` gives it."""
    return run_group([prepare(config, c, w) for c, w in zip(cells, workdirs, strict=True)])


def per_seed(metrics: dict[str, Metrics], method: str) -> dict[int, float]:
    """``{seed: final distinct states}`` of one method (the seed read off the cell id)."""
    return {
        int(cid.rsplit("-seed", 1)[1]): float(m["final_distinct_states"])
        for cid, m in metrics.items()
        if m.get("method") == method
    }


def claims(config: ExplorationConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 3.3's ordering of the final coverage, decided by the 95% bootstrap intervals of
    the per-seed differences fast - BBE and BBE - uniform."""
    cov = {}
    for m in METHODS:
        vals = [v["final_distinct_states"] for v in metrics.values() if v.get("method") == m]
        cov[m] = float(np.mean(vals)) if vals else float("nan")
    by = {m: per_seed(metrics, m) for m in METHODS}
    seeds = sorted(set(by["uniform"]) & set(by["bbe"]) & set(by["fast"]))
    u, b, f = (np.asarray([by[m][s] for s in seeds], np.float64) for m in METHODS)
    decisive, why, intervals = decide(
        [compare("fast_minus_bbe_states", f, b), compare("bbe_minus_uniform_states", b, u)]
    )
    return [
        Claim(
            "coverage-ordering",
            f"Fig 3.3: after {config.episodes} episodes, coverage orders "
            "fast-adapting > BBE > uniform.",
            bool(cov["fast"] > cov["bbe"] > cov["uniform"]),
            {**{f"distinct_states_{m}": v for m, v in cov.items()}, **intervals},
            decisive=decisive,
            why=why,
            thesis="Fig 3.3 (curves, no numbers in the text): BBE covers the 40x40 grid much "
            "faster than uniform actions, BBE with fast adaptation faster still",
        )
    ]


def plots(config: ExplorationConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Fig 3.3: distinct states visited vs episode (mean over seeds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 3.2))
    for m in METHODS:
        runs = [
            np.asarray(v["distinct_states"], float)
            for v in metrics.values()
            if v.get("method") == m
        ]
        if runs:
            ds = np.mean(runs, 0)
            ax.plot(np.arange(1, len(ds) + 1), ds, label=m)
    ax.set_xlabel("episode")
    ax.set_ylabel("distinct states visited")
    ax.legend()
    fig.tight_layout()
    path = outdir / "gridworld_exploration.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return [path]


EXPERIMENT = Experiment(
    name="gridworld-exploration",
    summary="Fig 3.3: pure-exploration coverage, fast-adapting vs BBE vs uniform.",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
    run_seed_group=run_seed_group,
)
