"""``hallway``: SAC vs SAC+DEEP on the two Hallway reward structures (thesis §3.5.1, Fig 3.4).

Per (task, method, seed): train online with :func:`frugalrl.loop.run_online` and
evaluate the task policy (deterministic; DEEP: the task policy alone) every
``eval_every`` episodes and after the last one. Every episode records its return, the
largest single-step reward and the farthest ``x`` reached. A step reward of at least
``hit_reward`` (0.5) is only possible next to the 1.0-scale goal (the other goal gives at
most 0.1), so it marks "reached the goal". Claims (Fig 3.4):

- (a) ``far-goal-with-distractor``: SAC settles for the 0.1 distractor while SAC+DEEP
  reaches the far goal — at least half of SAC's seeds end (final evaluation) at the
  distractor and not at the goal, at least half of DEEP's seeds end at the goal, and DEEP's
  fraction at the goal exceeds SAC's;
- (b) ``small-near-goal``: SAC finds the small goal first and SAC+DEEP finds it eventually
  — SAC's mean first training episode with a goal hit is earlier than DEEP's (a seed that
  never hits counts as ``episodes + 1``) and at least half of DEEP's seeds hit it.

Observations are rescaled from the hallway's bounds to ``[-1, 1]^2`` for every learner
(the authors normalised the exploration Q's inputs by the task's bounds); the kernel
counter uses those bounds, the authors' hallway bandwidth (0.02 of the range) and merge
threshold 0.9 .

The small-near-goal task may run with its own hallway length, episode length, frame skip,
episode count and seed count (:class:`TaskSettings`, ``HallwayConfig.small_goal``); the
paper config shares every setting between the tasks, as the authors did.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import jax
import numpy as np

from frugalrl.agents import SACConfig, get_agent
from frugalrl.core.errors import InputError
from frugalrl.envs.hallway import TASKS, task_goals
from frugalrl.envs.hallway_explore import unit_hallway
from frugalrl.envs.recorders import HallwayRecorder, first_episode_reaching
from frugalrl.experiments._explore_plots import hallway_plot
from frugalrl.experiments._hallway_claims import METHODS, task_claims
from frugalrl.experiments._hallway_methods import hallway_method
from frugalrl.experiments._online import OnlineCell, run_group, run_prepared
from frugalrl.explore import (
    DEEP_PRESETS,
    DEEPConfig,
)
from frugalrl.loop import OnlineResult, OnlineRun, evaluate_episode
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics


@dataclass(frozen=True)
class TaskSettings:
    """Per-task replacements of :class:`HallwayConfig`'s shared settings (``None``: shared)."""

    length: float | None = None
    """Hallway length ``L``."""
    episode_steps: int | None = None
    """Steps per episode."""
    frame_skip: int | None = None
    """Physics steps per env step."""
    episodes: int | None = None
    """Training episodes."""
    seeds: int | None = None
    """Seeds per method (``frugalrl run --seeds`` sets the shared value only)."""
    warmup_steps: int | None = None
    """Uniform-random warm-up steps of the task SAC (both methods act uniformly for them)."""

    def __post_init__(self) -> None:
        for name in ("episode_steps", "frame_skip", "episodes", "seeds", "warmup_steps"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 1):
                raise InputError(f"{name}: must be None or a positive integer, got {v!r}")
        if self.length is not None and not (np.isfinite(self.length) and self.length > 0.6):
            raise InputError(f"length: must be None or > 0.6, got {self.length!r}")

    def changes(self) -> dict[str, Any]:
        """The settings this replaces: ``{field: value}`` for every field that is not ``None``."""
        names = ("length", "episode_steps", "frame_skip", "episodes", "seeds", "warmup_steps")
        return {n: getattr(self, n) for n in names if getattr(self, n) is not None}


@dataclass(frozen=True)
class HallwayConfig:
    """Config of the Hallway study (Fig 3.4)."""

    seeds: int = 4
    """Seeds per (task, method) (the authors ran 4)."""
    episodes: int = 500
    """Training episodes (authors: 500)."""
    length: float = 4.0
    """Hallway length ``L`` (authors: 4)."""
    episode_steps: int = 1000
    """Steps per episode (authors: 20 s at a 0.02 s control step)."""
    frame_skip: int = 1
    """Physics steps per env step (authors: 1)."""
    goal_radius: float | None = None
    """Radius of the 1.0 goal; ``None`` = the task's (0.05 far goal; 0.01 small
    goal). The authors' final Fig 3.4a runs used 0.2."""
    eval_every: int = 10
    """Evaluate the task policy every this many episodes (and after the last)."""
    tasks: tuple[str, ...] = TASKS
    """Reward structures to run."""
    sac: SACConfig = field(default_factory=lambda: get_agent("sac").preset("deep-paper"))
    """The task SAC (the thesis's pytorch_sac settings)."""
    deep: DEEPConfig = field(default_factory=DEEPConfig)
    """DEEP's exploration side (App. 3.C, 3.E)."""
    counter_capacity: int = 2**15
    """Kernel count table size (App. 3.B.1)."""
    state_bandwidth: float = 0.02
    """Kernel std per normalised state dim (authors' hallway ``density_state_scale``)."""
    merge_threshold: float = 0.9
    """Duplicate tolerance of the counter (0.9 on hallway)."""
    hit_reward: float = 0.5
    """A step reward at least this large means the 1.0-scale goal was reached."""
    buffer_size: int = 1_000_000
    """Replay capacity."""
    small_goal: TaskSettings = field(default_factory=TaskSettings)
    """Settings of the ``small-near-goal`` task that differ from the shared ones (paper:
    none)."""


def task_config(config: HallwayConfig, task: str) -> HallwayConfig:
    """The settings ``task`` runs with: ``config`` with the task's own replacements.

    Raises:
      InputError: unknown task.
    """
    if task not in TASKS:
        raise InputError(f"task: unknown hallway task {task!r}; choose from {list(TASKS)}")
    if task == "small-near-goal":
        changes = config.small_goal.changes()
        warmup = changes.pop("warmup_steps", None)
        out = replace(config, **changes)
        if warmup is not None:
            out = replace(out, sac=replace(out.sac, warmup_steps=warmup))
        return out
    return config


def make_config(scale: str) -> HallwayConfig:
    """Paper: the thesis/authors' settings. Quick (about a minute on 2 cores) changes:

    a 1.2-long hallway (goals keep their radii, so they are relatively larger) with
    100-step episodes of frame skip 2 (a 0.04 s control step), 12 episodes, 2 seeds; 2x64 SAC
    (lr 1e-3, batch 64, 200 warm-up steps, 2 updates per step, initial alpha 0.1; with one
    update per step the task SAC has not yet learned from the few far-goal transitions
    DEEP collects) and a 2x64 exploration Q
    (1 update per step, batch 64, 16 update / 32 behaviour candidates, c = 1); a 4096-entry
    count table; evaluation every 4 episodes. The small-near-goal task runs in a 2.4-long
    hallway with 200-step episodes, 8 episodes and 8 seeds: in the 1.2-long one its goal
    is 0.12 from the start and which method hits it first is luck. At 2.4 the goal (0.24
    away) is about 0.7 of a tanh-Gaussian random walk's spread over an episode and the
    hallway 0.3 of the farthest an episode can travel (thesis: about 1.0 and 0.2).

    Standard (the thesis's task SAC and DEEP ``paper`` Q do not fit 2 CPU cores: 2x1024 /
    batch 1024 and the 2x512 Q over 64 candidates cost ~0.25 s per env step here)
    departs from the paper as follows. Far-goal-with-distractor: a 2-long hallway with
    200-step episodes of frame skip 2 (distractor 0.4 from the start, 1.2 of a uniform
    random walk's spread over an episode, goal 1.7 away, 5 spreads; the hallway is 0.25
    of the farthest an episode can travel; thesis: 2.5 and 10 spreads, 0.2), 100 episodes
    (20k steps; thesis 500k), 12 seeds (thesis 4; the 95% interval of a fraction over 12
    seeds lies above one half from 10 of 12 on, over 10 seeds only from 9 of 10); the
    thesis's SAC (the ``deep-paper`` preset: alpha0 0.1, tau 0.005, target every 2
    updates, 1 update per step, 5 warm-up episodes) with 2x256 networks, batch 256 and
    lr 3e-4; DEEP's ``fast`` preset (2x128 exploration Q, 16 / 32 candidates; the
    ``deep-presets`` experiment checks it keeps the ``paper`` preset's coverage) and a
    2^13-entry table (the thesis found small tables, with many evictions, practically
    indistinguishable from unlimited ones, App. 3.B.1; a full 2^13 table costs 15 ms per
    step here, a 2^15 table holding 16k entries about 70). Small-near-goal: quick's
    2.4-long hallway with 200-step episodes, 30 episodes, 16 seeds, and a one-episode
    (200-step) SAC warm-up: both methods act identically (uniformly) during the warm-up,
    and a uniform walk there hits the goal within 5 episodes in 86% of 100 simulated
    seeds, so a 5-episode warm-up would tie most seeds. Timed cells (one loaded core,
    CPU-s per 200-step episode after the warm-up): SAC 1.8 (1.5 on the small-goal task),
    SAC+DEEP 5.0 with a full table. Cost: 12 x (175 + 490) s + 16 x (47 + 120) s ~ 3.0
    CPU-hours, about 1.5 h on 2 workers.

    Raises:
      InputError: ``scale`` is not one of quick, standard, paper.
    """
    if scale == "paper":
        return HallwayConfig()
    if scale == "standard":
        return HallwayConfig(
            seeds=12,
            episodes=100,
            length=2.0,
            episode_steps=200,
            frame_skip=2,
            eval_every=10,
            sac=replace(
                get_agent("sac").preset("deep-paper"),
                actor_hidden=(256, 256),
                critic_hidden=(256, 256),
                batch_size=256,
                warmup_steps=1000,
                actor_lr=3e-4,
                critic_lr=3e-4,
                temperature_lr=3e-4,
            ),
            deep=DEEP_PRESETS["fast"],
            counter_capacity=2**13,
            buffer_size=100_000,
            small_goal=TaskSettings(
                length=2.4, episode_steps=200, episodes=30, seeds=16, warmup_steps=200
            ),
        )
    if scale != "quick":
        raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")
    return HallwayConfig(
        seeds=2,
        episodes=12,
        length=1.2,
        episode_steps=100,
        frame_skip=2,
        eval_every=4,
        sac=SACConfig(
            actor_hidden=(64, 64),
            critic_hidden=(64, 64),
            batch_size=64,
            warmup_steps=200,
            updates_per_step=2,
            actor_lr=1e-3,
            critic_lr=1e-3,
            temperature_lr=1e-3,
            init_temperature=0.1,
        ),
        deep=DEEPConfig(
            hidden=(64, 64),
            batch_size=64,
            updates_per_step=1,
            update_candidates=16,
            behaviour_candidates=32,
            prior_count=1.0,
        ),
        counter_capacity=4096,
        buffer_size=100_000,
        small_goal=TaskSettings(length=2.4, episode_steps=200, episodes=8, seeds=8),
    )


def make_env(config: HallwayConfig, task: str) -> HallwayRecorder:
    """The hallway of ``task`` with observations rescaled to ``[-1, 1]^2``, time-limited."""
    return HallwayRecorder(
        unit_hallway(
            config.episode_steps,
            task=task,
            length=config.length,
            frame_skip=config.frame_skip,
            goal_radius=config.goal_radius,
        )
    )


def make_method(config: HallwayConfig, name: str) -> Any:
    """``"sac"`` (plain) or ``"deep"`` (SAC + DEEP with kernel counts over ``[s, a]``)."""
    if name == "sac":
        return hallway_method(config.sac, None, 0, 0.0, 0.0)
    return hallway_method(
        config.sac,
        config.deep,
        config.counter_capacity,
        config.state_bandwidth,
        config.merge_threshold,
    )


def cells(config: HallwayConfig) -> list[Cell]:
    """One cell per (task, method, seed) (each task with its own seed count)."""
    return [
        Cell(f"{t}-{m}-seed{s}", {"task": t, "method": m}, s)
        for t in config.tasks
        for m in METHODS
        for s in range(task_config(config, t).seeds)
    ]


def prepare(config: HallwayConfig, cell: Cell, workdir: Path) -> OnlineCell:
    """One method on one task: the run, and its per-episode records and final evaluation."""
    task, name = str(cell.params["task"]), str(cell.params["method"])
    config = task_config(config, task)
    env, eval_env = make_env(config, task), make_env(config, task)
    method = make_method(config, name)
    run = OnlineRun(
        method,
        env,
        episodes=config.episodes,
        seed=cell.seed,
        eval_every=config.eval_every,
        eval_env=eval_env,
        buffer_size=config.buffer_size,
    )

    def finish(res: OnlineResult) -> Metrics:
        episodes = [int(e) + 1 for e in np.flatnonzero(~np.isnan(res.eval_return))]
        returns = [float(r) for r in res.eval_return[~np.isnan(res.eval_return)]]
        if not episodes or episodes[-1] != config.episodes:  # always evaluate the final policy
            key = jax.random.PRNGKey(cell.seed + 1)
            returns.append(
                evaluate_episode(method, res.state, eval_env, key, seed=cell.seed + 7919)
            )
            episodes.append(config.episodes)
        eval_max = np.asarray(eval_env.max_reward, float)
        train_max = np.asarray(env.max_reward, float)
        final = float(eval_max[-1])
        return {
            "task": task,
            "method": name,
            "train_return": res.train_return,
            "train_max_reward": train_max,
            "train_max_x": np.asarray(env.max_x, float),
            "eval_episode": np.asarray(episodes, float),
            "eval_return": np.asarray(returns, float),
            "eval_max_reward": eval_max,
            "final_eval_return": float(returns[-1]),
            "final_max_reward": final,
            "final_reaches_goal": float(final >= config.hit_reward),
            "final_at_distractor": float(0.05 <= final < config.hit_reward),
            "first_goal_episode": float(first_episode_reaching(train_max, config.hit_reward)),
            "max_x_reached": float(np.max(env.max_x)),
        }

    return OnlineCell(run, finish)


def run_cell(config: HallwayConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train one method on one task; per-episode records and the final evaluation."""
    return run_prepared(prepare(config, cell, workdir))


def run_seed_group(
    config: HallwayConfig, cells: Sequence[Cell], workdirs: Sequence[Path]
) -> list[Metrics]:
    """Cells of one (task, method), their seeds trained in lock-step in this process;
    each cell's metrics are those :func:`run_cell` gives it."""
    return run_group([prepare(config, c, w) for c, w in zip(cells, workdirs, strict=True)])


def claims(config: HallwayConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 3.4 (a) and (b) from fractions / means over seeds."""
    return task_claims({t: task_config(config, t) for t in config.tasks}, metrics)


def plots(config: HallwayConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Learning curves per task: evaluation return, and the farthest x of each training
    episode (mean over seeds)."""
    goal_x = {t: task_goals(t, task_config(config, t).length)[0].x for t in config.tasks}
    return hallway_plot(config.tasks, METHODS, metrics, goal_x, outdir)


EXPERIMENT = Experiment(
    name="hallway",
    summary="Fig 3.4: Hallway, SAC vs SAC+DEEP with a distractor and with a small near goal.",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
    run_seed_group=run_seed_group,
)
