"""``control-explore``: SAC, SAC + BBE and SAC + DEEP on DeepMind Control tasks and their
explore variants (thesis §3.5.2, Fig 3.5, 3.6, 3.8; App. 3.D-3.F).

Each cell trains one method on one task for ``episodes`` episodes with
:func:`frugalrl.loop.run_online`, evaluating the task policy (deterministic; DEEP: the
task policy alone) every ``eval_every`` episodes, and finally for ``final_eval_episodes``
episodes: their mean is the cell's **return after N episodes** (Fig 3.6). Curves and
final returns are averaged over seeds with 95% percentile-bootstrap intervals (Fig 3.5).

Methods: ``sac`` (no exploration bonus), ``sac_bbe`` (bonus scale 1, §3.5.2.3),
``sac_deep`` (DEEP around the same SAC); ``sac_2q`` (App. 3.F) joins when the module
``frugalrl.explore.sac2q`` is importable when the config is made. All use kernel
pseudo-counts on ``[s, a]`` with the per-task observation bounds of
:data:`frugalrl.envs.dmc_explore.OBS_BOUNDS` and the authors' duplicate tolerances
(0.9 ball_in_cup / reacher, 0.5 finger / walker).

Claims (on the tasks this run covers; the report names them):

- Fig 3.5/3.6, originals: SAC + DEEP performs as well as or better than SAC: on every
  original task run, DEEP's mean return after N episodes is at least the lower end of
  SAC's 95% bootstrap interval (with one seed: at least SAC's return);
- Fig 3.5/3.6, explore variants: SAC + DEEP beats SAC: on every explore task run, DEEP's
  mean return after N episodes is higher than SAC's;
- Fig 3.8 (only with ``sac_2q``): SAC 2Q is worse than SAC + BBE on every task run.

A task where both methods' returns are all exactly 0 carries no signal (evidence
``TASK/no_signal``) and is not counted; a claim with no counted task is NOT REPRODUCED
with ``tasks_tested = 0`` and says why.

Scales. ``paper``: the 4 originals and 4 explore variants, 8 seeds (Fig 3.5), 100
episodes of 1000 steps, SAC's ``deep-paper`` preset and
DEEP's ``paper`` preset, table of 2^15 entries. ``quick`` (about 35 s on two cores):
``walker-walk`` and its explore variant only, SAC / SAC + BBE / SAC + DEEP (no SAC 2Q),
two seeds, 8 episodes of 100 steps, 2x64 networks, table of 1024 entries. The walker is
the one domain whose reward is never exactly 0 (its ``stand`` term is dense on both
variants), so both claims are decided there. On the sparse tasks a barely trained policy
scores exactly 0 in most episodes (uniform random actions, 8 episodes of 200 steps: a
nonzero return in 1 on ball_in_cup-catch, 2 on reacher-hard, none on finger-turn_hard
and on the three sparse explore variants), so a quick run on them decides nothing (a
ball_in_cup quick run gave 0 everywhere). The quick scale thus tests the first
two claims on that one pair of tasks, after 800 steps, where neither agent has learned
yet: its verdicts compare barely trained policies over two seeds, not the thesis's result.
``standard`` (see :func:`make_config`): the ball_in_cup pair, SAC and SAC + DEEP, 8
seeds, 30 episodes of 1000 steps, a 2x256 task SAC, DEEP's ``fast`` preset, a table of
4096 entries.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.experiments._control_explore_claims import EXPLORE_TASKS, ORIGINAL_TASKS, claims
from frugalrl.experiments._control_explore_methods import SAC2Q_MODULE as SAC2Q_MODULE
from frugalrl.experiments._control_explore_methods import deep_config as deep_config
from frugalrl.experiments._control_explore_methods import make_method
from frugalrl.experiments._control_explore_methods import sac2q_available as sac2q_available
from frugalrl.experiments._control_explore_methods import sac_config as sac_config
from frugalrl.experiments._explore_plots import control_plots as plots
from frugalrl.experiments._online import OnlineCell, run_group, run_prepared
from frugalrl.loop import OnlineResult, OnlineRun, evaluate_episode
from frugalrl.runner.experiment import SCALES, Cell, Experiment, Metrics

BASE_METHODS = ("sac", "sac_bbe", "sac_deep")
"""The three methods of Fig 3.5/3.6."""


def _default_methods() -> tuple[str, ...]:
    return BASE_METHODS + (("sac_2q",) if sac2q_available() else ())


@dataclass(frozen=True)
class ControlExploreConfig:
    """Config of the Control Suite exploration benchmark (§3.5.2)."""

    seeds: int = 8
    """Seeds per (task, method) (Fig 3.5: 8)."""
    tasks: tuple[str, ...] = ORIGINAL_TASKS + EXPLORE_TASKS
    """``DOMAIN-TASK`` names (originals and ``..._explore`` variants)."""
    methods: tuple[str, ...] = field(default_factory=_default_methods)
    """Methods run (``sac_2q`` only if importable at config time)."""
    episodes: int = 100
    """Training episodes (Fig 3.6: return after 100 episodes)."""
    episode_steps: int = 1000
    """Control steps per episode (1000)."""
    eval_every: int = 5
    """Evaluate the task policy (one episode) every this many episodes (the curves)."""
    final_eval_episodes: int = 5
    """Evaluation episodes after training; their mean is the return after N episodes."""
    sac_preset: str = "deep-paper"
    """SAC preset of the task policy (the authors' task SAC)."""
    sac_overrides: dict[str, Any] = field(default_factory=dict)
    """Fields replacing the preset's (the quick scale's small networks)."""
    deep_preset: str = "paper"
    """DEEP preset of the exploration side (App. 3.C, 3.E)."""
    deep_overrides: dict[str, Any] = field(default_factory=dict)
    """Fields replacing the DEEP preset's."""
    bbe_scale: float = 1.0
    """BBE bonus scale (§3.5.2.3: 1 was best overall)."""
    count_capacity: int = 2**15
    """Kernel-count table size (App. 3.B.1)."""
    count_bandwidth_samples: int = 2**15
    """``n`` of the kernel bandwidth's rule of thumb (eq. 3.10): the paper table's size at
    every scale, so a smaller quick table keeps the paper's kernel width."""
    buffer_size: int = 1_000_000
    """Replay capacity."""
    n_boot: int = 1000
    """Bootstrap resamples for the 95% intervals."""

    def __post_init__(self) -> None:
        known = set(ORIGINAL_TASKS + EXPLORE_TASKS)
        for t in self.tasks:
            if t not in known:
                raise InputError(f"tasks: unknown task {t!r}; choose from {sorted(known)}")
        for m in self.methods:
            if m not in (*BASE_METHODS, "sac_2q"):
                raise InputError(f"methods: unknown method {m!r}")
        for name in ("seeds", "episodes", "episode_steps", "eval_every", "final_eval_episodes"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise InputError(f"{name}: must be an integer >= 1, got {v!r}")
        if self.episode_steps > 1000:
            raise InputError(
                f"episode_steps: the tasks end after 1000 steps, got {self.episode_steps!r}"
            )
        from frugalrl.agents.sac.config import SAC_PRESETS
        from frugalrl.explore import DEEP_PRESETS

        presets: tuple[tuple[str, str, Mapping[str, Any]], ...] = (
            ("sac_preset", self.sac_preset, SAC_PRESETS),
            ("deep_preset", self.deep_preset, DEEP_PRESETS),
        )
        for name, value, names in presets:
            if value not in names:
                raise InputError(f"{name}: unknown preset {value!r}; choose from {sorted(names)}")
        sac_config(self)  # a bad override is refused here, not in every cell
        deep_config(self)


QUICK_SAC = {
    "actor_hidden": (64, 64),
    "critic_hidden": (64, 64),
    "batch_size": 64,
    "warmup_steps": 128,
    "actor_lr": 1e-3,
    "critic_lr": 1e-3,
    "temperature_lr": 1e-3,
}
"""Quick-scale SAC: small networks, short warm-up, faster learning rates."""
QUICK_DEEP = {
    "hidden": (64, 64),
    "batch_size": 64,
    "update_candidates": 16,
    "behaviour_candidates": 32,
}
"""Quick-scale exploration Q: small network, fewer candidates (warm-up 128 as the paper)."""


STANDARD_SAC = {
    "actor_hidden": (256, 256),
    "critic_hidden": (256, 256),
    "batch_size": 256,
    "actor_lr": 3e-4,
    "critic_lr": 3e-4,
    "temperature_lr": 3e-4,
}
"""Standard-scale SAC: the ``deep-paper`` preset (5000 warm-up steps, alpha0 0.1, tau
0.005, target every 2 updates) with 2x256 networks, batch 256 and lr 3e-4."""


def make_config(scale: str) -> ControlExploreConfig:
    """Paper: 8 tasks x 8 seeds, 100 x 1000 steps, the authors' SAC; quick: the walker pair
    (dense reward, so the claims are decided), 2 seeds, 8 x 100 steps, small networks.

    Standard: ``ball_in_cup-catch`` and its explore variant, SAC and SAC + DEEP, 8 seeds
    (Fig 3.5's), 30 episodes of 1000 steps (Fig 3.6 reports 100), evaluation every 5
    episodes and 5 final evaluation episodes. Why these tasks: ball_in_cup is the cheapest
    domain (8-d observations, 2-d actions) and the one where a short budget already
    separates the methods if DEEP works: in a timed cell SAC on the original caught the ball
    in 4 of its first 10 trained episodes (returns 728-999 from episode 10 on, after the
    5000 warm-up steps), while on the explore variant DEEP's behaviour caught it in its
    first episode after the warm-up (return 163; 97.9 CPU-s for 7 episodes of this config;
    with 1000 warm-up steps in its 2nd and 3rd episodes, returns 24 and 206) and SAC's
    returned 0. SAC is the ``deep-paper`` preset (5000 warm-up steps, alpha0 0.1) with 2x256
    networks, batch 256 and lr 3e-4 (2x1024 with batch 1024 is ~64x the arithmetic per
    update); DEEP's ``fast`` preset (2x128 exploration Q, 16 / 32 candidates; the ``paper``
    Q costs ~0.2 s per step here); a 4096-entry table (App. 3.B.1: small tables, with many
    evictions, were practically indistinguishable from unlimited ones; the kernel width
    stays the 2^15 table's). SAC + BBE (no claim compares it) and SAC 2Q do not fit the
    budget. Timed cells (CPU-s per 1000-step episode after the warm-up, one loaded core):
    SAC 10.3, SAC + DEEP about 20 with a full 4096 table (34 at 8192, 102 at 2^15). Cost: 16
    x (280 + 570) s ~ 3.8 CPU-hours, about 1.9 h on 2 workers.

    Raises:
      InputError: ``scale`` is not one of quick, standard, paper.
    """
    if scale == "paper":
        return ControlExploreConfig()
    if scale == "standard":
        return ControlExploreConfig(
            seeds=8,
            tasks=("ball_in_cup-catch", "ball_in_cup-catch_explore"),
            methods=("sac", "sac_deep"),
            episodes=30,
            episode_steps=1000,
            eval_every=5,
            final_eval_episodes=5,
            sac_overrides=dict(STANDARD_SAC),
            deep_preset="fast",
            count_capacity=4096,
            buffer_size=100_000,
        )
    if scale != "quick":
        raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")
    return ControlExploreConfig(
        seeds=2,
        tasks=("walker-walk", "walker-walk_explore"),
        methods=BASE_METHODS,  # SAC 2Q does not fit the quick budget; paper runs it
        episodes=8,
        episode_steps=100,
        eval_every=2,
        final_eval_episodes=5,
        sac_overrides=dict(QUICK_SAC),
        deep_overrides=dict(QUICK_DEEP),
        count_capacity=1024,  # more than the 800 quick steps: never evicts
        buffer_size=100_000,
    )


_COST_ORDER = ("sac_deep", "sac_2q", "sac_bbe", "sac")
"""Methods from the most to the least expensive (compile and per-step cost)."""
_EXPENSIVE = ("sac_deep", "sac_2q")


def cells(config: ControlExploreConfig) -> list[Cell]:
    """One cell per (task, method, seed).

    Order (scheduling only; cells are independent): one cell of each expensive method
    first, so its programs are compiled (and land in the runner's compiled-program cache)
    while the other workers run the cheap methods, then the cheap cells, then the rest.
    """
    methods = sorted(config.methods, key=_COST_ORDER.index)
    every = [
        Cell(f"{t}-{m}-seed{s}", {"task": t, "method": m}, s)
        for m in methods
        for t in config.tasks
        for s in range(config.seeds)
    ]
    firsts = {m: next(c for c in every if c.params["method"] == m) for m in methods}
    lead = [firsts[m] for m in methods if m in _EXPENSIVE]
    cheap = [c for c in every if c.params["method"] not in _EXPENSIVE]
    rest = [c for c in every if c.params["method"] in _EXPENSIVE and c not in lead]
    return lead + cheap + rest


def make_task_env(task: str, episode_steps: int) -> Any:
    """The task as ``make_env`` builds it, with ``episode_steps``-step episodes."""
    from gymnasium.wrappers import TimeLimit

    from frugalrl.envs import make_env

    env = make_env(f"dmc:{task}")
    return TimeLimit(env, max_episode_steps=episode_steps) if episode_steps < 1000 else env


def prepare(config: ControlExploreConfig, cell: Cell, workdir: Path) -> OnlineCell:
    """One method on one task: the run, and its final evaluation and curves."""
    task, name = str(cell.params["task"]), str(cell.params["method"])
    env = make_task_env(task, config.episode_steps)
    eval_env = make_task_env(task, config.episode_steps)
    method = make_method(config, name, task, int(np.prod(env.action_space.shape)))
    run = OnlineRun(
        method,
        env,
        episodes=config.episodes,
        seed=cell.seed,
        eval_every=config.eval_every,
        eval_env=eval_env,
        buffer_size=config.buffer_size,
        state_id=lambda obs: 0,  # distinct states are not a metric on continuous tasks
    )

    def finish(res: OnlineResult) -> Metrics:
        key = jax.random.PRNGKey(10_007 + cell.seed)
        finals = []
        for i in range(config.final_eval_episodes):
            key, k = jax.random.split(key)
            seed = 1_000_003 * (cell.seed + 1) + i
            finals.append(evaluate_episode(method, res.state, eval_env, k, seed=seed))
        env.close()
        eval_env.close()
        curve = res.eval_return[~np.isnan(res.eval_return)]
        return {
            "task": task,
            "method": name,
            "eval_episodes": [int(e) for e in np.flatnonzero(~np.isnan(res.eval_return)) + 1],
            "eval_return": curve,
            "train_return": res.train_return,
            "final_return": float(np.mean(finals)),
            "final_returns": finals,
            "mean_train_return": float(np.mean(res.train_return)),
        }

    return OnlineCell(run, finish)


def run_cell(config: ControlExploreConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train one method on one task; evaluate along the way and at the end."""
    return run_prepared(prepare(config, cell, workdir))


def run_seed_group(
    config: ControlExploreConfig, cells: Sequence[Cell], workdirs: Sequence[Path]
) -> list[Metrics]:
    """Cells of one (task, method), their seeds trained in lock-step in this process;
    each cell's metrics are those :func:`run_cell` gives it."""
    return run_group([prepare(config, c, w) for c, w in zip(cells, workdirs, strict=True)])


EXPERIMENT = Experiment(
    name="control-explore",
    summary="Fig 3.5/3.6/3.8: SAC vs SAC+BBE vs SAC+DEEP on DMC tasks and explore variants.",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
    run_seed_group=run_seed_group,
)
