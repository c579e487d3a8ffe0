"""``gridworld-warmstart``: DDQN vs BBE vs DEEP on the warm-started 40x40 grid-world
(thesis Fig 3.2, Fig 3.7, App. 3.A).

Each run first logs 20 episodes of a skilled policy (uniformly up/right, 10% random) into
the replay and the counts, then trains online. Claims (means over seeds):

- DEEP's task return rises as fast as DDQN's: the area under DEEP's evaluation-return
  curve is at least 80% of DDQN's;
- BBE's lags: its area is below both DDQN's and DEEP's;
- DEEP visits more distinct states than DDQN and than BBE.

Seed 0 of every method writes its Fig 3.7 panel (visits, novelty reward, task value,
novelty value, last trajectory) as ``panel-METHOD.png`` in its cell folder.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.envs.gridworld import skilled_action
from frugalrl.experiments._gridworld_explore import (
    GridMethods,
    env,
    make_method,
    panel_arrays,
    position,
    save_panel,
)
from frugalrl.experiments._online import OnlineCell, run_group, run_prepared
from frugalrl.loop import OnlineResult, OnlineRun
from frugalrl.runner.evidence import compare, decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

METHODS = ("ddqn", "bbe", "deep")


@dataclass(frozen=True)
class WarmstartConfig:
    """Config of the warm-start study (Fig 3.2)."""

    seeds: int = 2
    """Seeds per method."""
    episodes: int = 100
    """Training episodes after the warm start (Fig 3.7 shows episode 100)."""
    warmstart_episodes: int = 20
    """Skilled episodes logged first (Fig 3.2)."""
    eval_every: int = 2
    """Evaluate the task policy every this many episodes."""
    methods: GridMethods = field(default_factory=GridMethods)
    """Networks and schedules."""
    auc_ratio: float = 0.8
    """DEEP's return area must reach this fraction of DDQN's to count as 'as fast'."""


def make_config(scale: str) -> WarmstartConfig:
    """Quick: 2 seeds, 20 episodes, 2x64 networks, 4 task DDQN updates per env step (for
    every method); standard: 8 seeds, 100 episodes, the thesis's 2x512 networks and one
    task update per step; paper: 5 seeds, 100 episodes, 2x512, 1 task update per step.

    With one task update per step the task Q (target copied every 50 updates) has not
    carried the goal's value back to the start after 24 episodes, for DDQN and DEEP alike
    (both reach the goal from about episode 30 on); 4 updates per step bring that within
    the quick budget.

    Standard is the paper's App. 3.A setting (Fig 3.7 shows episode 100, by which DDQN
    and DEEP reach the goal from about episode 30 on) with 8 seeds instead of 5, so that
    the 95% intervals of the per-seed differences can separate the methods. Timed cell
    (2x512, pinned to one loaded core): DEEP about 10 CPU-s per episode (10 exploration
    updates per step dominate), DDQN and BBE about 1.1; 8 x (1000 + 2 x 110) s ~ 2.7
    CPU-hours, about 1.4 h on 2 workers.

    Raises:
      InputError: ``scale`` is not one of quick, standard, paper.
    """
    if scale == "quick":
        return WarmstartConfig(
            seeds=2,
            episodes=20,
            eval_every=2,
            methods=GridMethods(hidden=(64, 64), task_updates=4),
        )
    if scale == "standard":
        return WarmstartConfig(seeds=8, episodes=100, eval_every=2, methods=GridMethods())
    if scale == "paper":
        return WarmstartConfig(seeds=5, episodes=100)
    raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")


def cells(config: WarmstartConfig) -> list[Cell]:
    """One cell per (method, seed)."""
    return [Cell(f"{m}-seed{s}", {"method": m}, s) for m in METHODS for s in range(config.seeds)]


def prepare(config: WarmstartConfig, cell: Cell, workdir: Path) -> OnlineCell:
    """Warm start, train, evaluate; seed 0 writes its Fig 3.7 panel."""
    name = str(cell.params["method"])
    method = make_method(name, config.methods)
    run = OnlineRun(
        method,
        env(config.methods.size),
        episodes=config.episodes,
        seed=cell.seed,
        warmstart_episodes=config.warmstart_episodes,
        warmstart_policy=skilled_action,
        eval_every=config.eval_every,
        state_id=position,
    )

    def finish(res: OnlineResult) -> Metrics:
        if cell.seed == 0:
            arrays = panel_arrays(
                method, res.state, config.methods.size, res.visits, res.last_trajectory
            )
            save_panel(
                arrays, f"{name} after {config.episodes} episodes", workdir / f"panel-{name}.png"
            )
        ev = res.eval_return[~np.isnan(res.eval_return)]
        return {
            "method": name,
            "eval_return": ev,
            "eval_auc": float(np.mean(ev)),
            "final_eval_return": float(ev[-1]),
            "train_return": res.train_return,
            "distinct_states": res.distinct_states,
            "final_distinct_states": float(res.distinct_states[-1]),
        }

    return OnlineCell(run, finish)


def run_cell(config: WarmstartConfig, cell: Cell, workdir: Path) -> Metrics:
    """Warm start, train, evaluate; seed 0 writes its Fig 3.7 panel."""
    return run_prepared(prepare(config, cell, workdir))


def run_seed_group(
    config: WarmstartConfig, cells: Sequence[Cell], workdirs: Sequence[Path]
) -> list[Metrics]:
    """Cells of one method, their seeds trained in lock-step in this process; each
    cell's metrics are those :func:`run_cell` gives it."""
    return run_group([prepare(config, c, w) for c, w in zip(cells, workdirs, strict=True)])


def _mean(metrics: dict[str, Metrics], method: str, key: str) -> float:
    vals = [m[key] for m in metrics.values() if m.get("method") == method]
    return float(np.mean(vals)) if vals else float("nan")


def per_seed(metrics: dict[str, Metrics], method: str, key: str) -> dict[int, float]:
    """``{seed: metrics[key]}`` of one method's cells (the seed read off the cell id)."""
    return {
        int(cid.rsplit("-seed", 1)[1]): float(m[key])
        for cid, m in metrics.items()
        if m.get("method") == method
    }


def paired(metrics: dict[str, Metrics], key: str, *methods: str) -> list[np.ndarray]:
    """Per-seed ``key`` of each method on the seeds they all have, in seed order."""
    by = [per_seed(metrics, m, key) for m in methods]
    seeds = sorted(set.intersection(*(set(b) for b in by))) if by else []
    return [np.asarray([b[s] for s in seeds], np.float64) for b in by]


def claims(config: WarmstartConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """The three claims of Fig 3.2, from the mean over seeds; each is decided by the 95%
    bootstrap interval of its per-seed (paired) differences."""
    auc = {m: _mean(metrics, m, "eval_auc") for m in METHODS}
    states = {m: _mean(metrics, m, "final_distinct_states") for m in METHODS}
    ev = {f"eval_auc_{m}": v for m, v in auc.items()}
    sv = {f"distinct_states_{m}": v for m, v in states.items()}
    ddqn, bbe, deep = paired(metrics, "eval_auc", "ddqn", "bbe", "deep")
    fast = decide(
        [part("deep_auc_minus_ratio_ddqn_auc", deep - config.auc_ratio * ddqn, 0.0, True)]
    )
    lags = decide(
        [compare("ddqn_minus_bbe_auc", ddqn, bbe), compare("deep_minus_bbe_auc", deep, bbe)]
    )
    sddqn, sbbe, sdeep = paired(metrics, "final_distinct_states", "ddqn", "bbe", "deep")
    more = decide(
        [
            compare("deep_minus_ddqn_states", sdeep, sddqn),
            compare("deep_minus_bbe_states", sdeep, sbbe),
        ]
    )
    return [
        Claim(
            "deep-as-fast-as-ddqn",
            f"Fig 3.2a: DEEP's task return rises as fast as DDQN's (area >= "
            f"{config.auc_ratio:.0%} of DDQN's).",
            bool(auc["deep"] >= config.auc_ratio * auc["ddqn"]),
            {**ev, **fast[2]},
            decisive=fast[0],
            why=fast[1],
            thesis="Fig 3.2a (curves, no numbers in the text): DEEP learns the task policy "
            "just as rapidly as DDQN alone",
        ),
        Claim(
            "bbe-lags",
            "Fig 3.2a: BBE's task return lags DDQN's and DEEP's.",
            bool(auc["bbe"] < auc["ddqn"] and auc["bbe"] < auc["deep"]),
            {**ev, **lags[2]},
            decisive=lags[0],
            why=lags[1],
            thesis="Fig 3.2a (curves only): BBE's bias keeps its policy exploring; DDQN "
            "rapidly converges to the optimal policy",
        ),
        Claim(
            "deep-visits-more",
            "Fig 3.2b: DEEP visits more distinct states than DDQN and BBE.",
            bool(states["deep"] > states["ddqn"] and states["deep"] > states["bbe"]),
            {**sv, **more[2]},
            decisive=more[0],
            why=more[1],
            thesis="Fig 3.2b / Fig 3.7 (no numbers): DEEP explores far more than BBE; after "
            "100 episodes DDQN and BBE have visited a small fraction of the 1600 states, "
            "DEEP most of them",
        ),
    ]


def plots(config: WarmstartConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Fig 3.2: evaluation return and distinct states visited per method (mean over seeds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.2))
    for m in METHODS:
        runs = [v for v in metrics.values() if v.get("method") == m]
        if not runs:
            continue
        ev = np.mean([np.asarray(r["eval_return"], float) for r in runs], 0)
        a.plot(np.arange(1, len(ev) + 1) * config.eval_every, ev, label=m)
        ds = np.mean([np.asarray(r["distinct_states"], float) for r in runs], 0)
        b.plot(np.arange(1, len(ds) + 1), ds, label=m)
    a.set_xlabel("episode")
    a.set_ylabel("task return (evaluation)")
    b.set_xlabel("episode")
    b.set_ylabel("distinct states visited")
    a.legend()
    fig.tight_layout()
    path = outdir / "gridworld_warmstart.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return [path]


EXPERIMENT = Experiment(
    name="gridworld-warmstart",
    summary="Fig 3.2: warm-started grid-world, DDQN vs BBE vs DEEP (return, states visited).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
    run_seed_group=run_seed_group,
)
