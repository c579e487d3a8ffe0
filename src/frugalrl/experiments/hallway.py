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

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium
import jax
import numpy as np
from gymnasium.wrappers import RescaleObservation, TimeLimit

from frugalrl.agents import SACConfig, get_agent
from frugalrl.core.errors import InputError
from frugalrl.envs.hallway import TASKS, HallwayEnv, task_goals
from frugalrl.experiments._online import OnlineCell, run_group, run_prepared
from frugalrl.explore import (
    DEEP_PRESETS,
    DEEPConfig,
    KernelCounter,
    deep,
    plain,
)
from frugalrl.loop import OnlineResult, OnlineRun, evaluate_episode
from frugalrl.runner.evidence import compare, decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

METHODS = ("sac", "deep")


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


class EpisodeRecorder(gymnasium.Wrapper):  # type: ignore[type-arg]
    """Records each episode's largest step reward and farthest ``x`` (hallway position)."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self.max_reward: list[float] = []
        self.max_x: list[float] = []
        self._hallway: Any = env.unwrapped

    def reset(self, **kwargs: Any) -> Any:
        """Start a new record."""
        out = self.env.reset(**kwargs)
        self.max_reward.append(0.0)
        self.max_x.append(float(self._hallway.data.qpos[0]))
        return out

    def step(self, action: Any) -> Any:
        """Step and update the current record."""
        out = self.env.step(action)
        self.max_reward[-1] = max(self.max_reward[-1], float(out[1]))
        self.max_x[-1] = max(self.max_x[-1], float(self._hallway.data.qpos[0]))
        return out


def make_env(config: HallwayConfig, task: str) -> EpisodeRecorder:
    """The hallway of ``task`` with observations rescaled to ``[-1, 1]^2``, time-limited."""
    base = HallwayEnv(
        task=task,
        length=config.length,
        frame_skip=config.frame_skip,
        goal_radius=config.goal_radius,
    )
    one = np.ones(2, np.float32)
    return EpisodeRecorder(TimeLimit(RescaleObservation(base, -one, one), config.episode_steps))


def make_method(config: HallwayConfig, name: str) -> Any:
    """``"sac"`` (plain) or ``"deep"`` (SAC + DEEP with kernel counts over ``[s, a]``).

    Cached on the settings it reads: the methods are immutable, and reusing one keeps its
    jitted functions compiled across the cells a worker runs.
    """
    if name == "sac":
        return _method(name, config.sac, None, 0, 0.0, 0.0)
    return _method(
        name,
        config.sac,
        config.deep,
        config.counter_capacity,
        config.state_bandwidth,
        config.merge_threshold,
    )


@functools.lru_cache(maxsize=8)
def _method(
    name: str,
    sac: SACConfig,
    deep_config: DEEPConfig | None,
    capacity: int,
    bandwidth: float,
    merge: float,
) -> Any:
    if name == "sac":
        return plain("sac", config=sac)
    counter = KernelCounter(
        (-1.0, -1.0),
        (1.0, 1.0),
        (-1.0, -1.0),
        (1.0, 1.0),
        capacity=capacity,
        state_bandwidth=bandwidth,
        merge_threshold=merge,
    )
    assert deep_config is not None
    return deep("sac", counter, task_config=sac, config=deep_config)


def cells(config: HallwayConfig) -> list[Cell]:
    """One cell per (task, method, seed) (each task with its own seed count)."""
    return [
        Cell(f"{t}-{m}-seed{s}", {"task": t, "method": m}, s)
        for t in config.tasks
        for m in METHODS
        for s in range(task_config(config, t).seeds)
    ]


def _first_hit(max_reward: np.ndarray, threshold: float) -> int:
    hits = np.flatnonzero(max_reward >= threshold)
    return int(hits[0]) + 1 if hits.size else len(max_reward) + 1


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
            "first_goal_episode": float(_first_hit(train_max, config.hit_reward)),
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


def _runs(metrics: dict[str, Metrics], task: str, method: str) -> list[Metrics]:
    return [m for _, m in sorted(metrics.items()) if m["task"] == task and m["method"] == method]


def _mean(runs: list[Metrics], key: str) -> float:
    return float(np.mean([r[key] for r in runs])) if runs else float("nan")


def _seed(cell_id: str) -> int | None:
    tail = cell_id.rsplit("-seed", 1)
    return int(tail[1]) if len(tail) == 2 and tail[1].isdigit() else None


def paired(metrics: dict[str, Metrics], task: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """``(SAC, DEEP)`` per-seed values of ``key`` on ``task``, paired by seed (by the seed
    in the cell id; by sorted cell id where the ids carry none), on the shared seeds."""
    by: dict[str, dict[Any, float]] = {}
    for method in METHODS:
        items = sorted(
            (cid, m) for cid, m in metrics.items() if m["task"] == task and m["method"] == method
        )
        seeds = [_seed(cid) for cid, _ in items]
        keys: list[Any] = seeds if None not in seeds else list(range(len(items)))
        by[method] = {k: float(m[key]) for k, (_, m) in zip(keys, items, strict=True)}
    common = sorted(set(by["sac"]) & set(by["deep"]))
    return (
        np.asarray([by["sac"][k] for k in common], np.float64),
        np.asarray([by["deep"][k] for k in common], np.float64),
    )


def _found(runs: list[Metrics], episodes: int) -> float:
    """Fraction of runs whose training hit the 1.0 goal at least once."""
    if not runs:
        return float("nan")
    return float(np.mean([r["first_goal_episode"] <= episodes for r in runs]))


def claims(config: HallwayConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 3.4 (a) and (b) from fractions / means over seeds."""
    out = []
    if "far-goal-with-distractor" in config.tasks:
        tc = task_config(config, "far-goal-with-distractor")
        sac = _runs(metrics, "far-goal-with-distractor", "sac")
        dp = _runs(metrics, "far-goal-with-distractor", "deep")
        ev = {
            "sac_frac_at_distractor": _mean(sac, "final_at_distractor"),
            "sac_frac_at_goal": _mean(sac, "final_reaches_goal"),
            "deep_frac_at_goal": _mean(dp, "final_reaches_goal"),
            "deep_frac_at_distractor": _mean(dp, "final_at_distractor"),
            "sac_frac_goal_hit_in_training": _found(sac, tc.episodes),
            "deep_frac_goal_hit_in_training": _found(dp, tc.episodes),
            "sac_max_x": _mean(sac, "max_x_reached"),
            "deep_max_x": _mean(dp, "max_x_reached"),
            "goal_x": tc.length / 2 - 0.2,
        }
        ok = (
            ev["sac_frac_at_distractor"] >= 0.5
            and ev["deep_frac_at_goal"] >= 0.5
            and ev["deep_frac_at_goal"] > ev["sac_frac_at_goal"]
        )
        sac_dis, _ = paired(metrics, "far-goal-with-distractor", "final_at_distractor")
        sac_goal, deep_goal = paired(metrics, "far-goal-with-distractor", "final_reaches_goal")
        decisive, why, intervals = decide(
            [
                part("sac_at_distractor", sac_dis, 0.5, above=True),
                part("deep_at_goal", deep_goal, 0.5, above=True),
                compare("deep_minus_sac_at_goal", deep_goal, sac_goal),
            ]
        )
        out.append(
            Claim(
                "distractor-sac-stuck-deep-reaches-goal",
                "Fig 3.4a: with a 0.1 distractor near the start SAC settles for it while "
                "SAC+DEEP reaches the far 1.0 goal (final evaluations: >= half of SAC's seeds "
                "at the distractor, >= half of DEEP's at the goal, DEEP's fraction above SAC's).",
                bool(ok),
                {**ev, **intervals},
                decisive=decisive,
                why=why,
                thesis="Fig 3.4a (curves, 4 seeds, no numbers in the text): SAC gets stuck at "
                "the 0.1 distractor; SAC+DEEP finds it, moves on and quickly reaches the far "
                "1.0 goal",
            )
        )
    if "small-near-goal" in config.tasks:
        tc = task_config(config, "small-near-goal")
        sac = _runs(metrics, "small-near-goal", "sac")
        dp = _runs(metrics, "small-near-goal", "deep")
        ev = {
            "sac_mean_first_hit_episode": _mean(sac, "first_goal_episode"),
            "deep_mean_first_hit_episode": _mean(dp, "first_goal_episode"),
            "sac_frac_found": _found(sac, tc.episodes),
            "deep_frac_found": _found(dp, tc.episodes),
            "never_found_counts_as": float(tc.episodes + 1),
            "seeds": float(len(sac)),
            "length": tc.length,
            "goal_distance_from_start": 0.1 * tc.length,
        }
        ok = (
            ev["sac_mean_first_hit_episode"] < ev["deep_mean_first_hit_episode"]
            and ev["deep_frac_found"] >= 0.5
        )
        sac_first, deep_first = paired(metrics, "small-near-goal", "first_goal_episode")
        decisive, why, intervals = decide(
            [
                compare("deep_minus_sac_first_hit", deep_first, sac_first),
                part("deep_found", deep_first <= tc.episodes, 0.5, above=True),
            ]
        )
        out.append(
            Claim(
                "small-goal-sac-first-deep-eventually",
                "Fig 3.4b: with a very small goal near the start SAC finds it before SAC+DEEP "
                "(earlier mean first training episode with a goal hit) and SAC+DEEP finds it "
                "eventually (in >= half of its seeds).",
                bool(ok),
                {**ev, **intervals},
                decisive=decisive,
                why=why,
                thesis="Fig 3.4b (curves, no numbers in the text): SAC discovers the small "
                "near goal faster than SAC+DEEP, though DEEP does eventually find it as well",
            )
        )
    return out


def plots(config: HallwayConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Learning curves per task: evaluation return, and the farthest x of each training
    episode (mean over seeds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(config.tasks)
    fig, axes = plt.subplots(2, len(tasks), figsize=(4.5 * len(tasks), 6), squeeze=False)
    for j, task in enumerate(tasks):
        top, bottom = axes[0, j], axes[1, j]
        for m in METHODS:
            runs = _runs(metrics, task, m)
            if not runs:
                continue
            label = "SAC" if m == "sac" else "SAC+DEEP"
            x = np.asarray(runs[0]["eval_episode"], float)
            ev = np.mean([np.asarray(r["eval_return"], float) for r in runs], 0)
            top.plot(x, ev, marker="o", label=label)
            mx = np.mean([np.asarray(r["train_max_x"], float) for r in runs], 0)
            bottom.plot(np.arange(1, len(mx) + 1), mx, label=label)
        top.set_title(task)
        top.set_xlabel("episode")
        top.set_ylabel("evaluation return")
        goal_x = task_goals(task, task_config(config, task).length)[0].x
        bottom.axhline(goal_x, color="gray", ls="--", lw=0.8)
        bottom.set_xlabel("episode")
        bottom.set_ylabel("farthest x (training episode)")
        top.legend()
    fig.tight_layout()
    path = outdir / "hallway.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return [path]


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
