"""``deep-presets``: DEEP's ``fast`` preset keeps the coverage result of the ``paper`` preset
(thesis §3.4.3, §3.5.1, Fig 3.3, App. 3.C/3.E).

Per (method, seed) one cell trains online with :func:`frugalrl.loop.run_online` on a
**reward-free Hallway** (:class:`frugalrl.envs.hallway.HallwayEnv`, the
``far-goal-with-distractor`` geometry with every reward replaced by 0, so this is the
pure-exploration setting of Fig 3.3 on the continuous task of §3.5.1). Methods:

* ``sac``: plain SAC (no exploration bonus; with no reward it is a maximum-entropy
  random walk, the floor);
* ``deep_paper``: SAC + DEEP with :data:`frugalrl.explore.DEEP_PRESETS` ``["paper"]``;
* ``deep_fast``: SAC + DEEP with ``DEEP_PRESETS["fast"]`` (2x128 exploration Q, 16
  update / 32 behaviour candidates; everything else as ``paper``).

Both DEEP methods use the same task SAC and the same kernel counter on ``[s, a]`` (the
authors' hallway bandwidth 0.02 of the range, merge threshold 0.9); a scale's
``deep_overrides`` (the quick scale's smaller batch) are applied to *both* presets, so the
two differ in exactly the fields the ``fast`` preset changes.

**Coverage** (the measure): the observation is the sphere's position rescaled from the
hallway's bounds ``[-L/2, L/2] x [-W/2, W/2]`` to ``[-1, 1]^2``. A fixed grid of
``bins = (n_x, n_y)`` equal cells covers those bounds; an observation ``o`` falls in cell
``(i, j)`` with ``i = min(floor((o_x + 1) / 2 * n_x), n_x - 1)`` (same for ``j``; the
upper bound belongs to the last cell). The coverage after ``n`` episodes is the number of
distinct cells that hold at least one observation of the first ``n`` training episodes
(every reset observation and every observation after a step, all acted by the behaviour
policy: DEEP's eq. 3.4 sampler, SAC's stochastic policy), divided by ``n_x n_y``. The
*max distance* is the largest ``|x - x_start|`` (hallway units) over those observations.

Claims, fixed before any run:

- (a) ``fast-keeps-coverage``: the ``fast`` preset's mean coverage after ``episodes``
  episodes (over seeds) is at least the lower end of the ``paper`` preset's 95%
  percentile-bootstrap interval of its mean coverage (with one seed: at least its
  coverage);
- (b) ``deep-covers-more-than-sac`` (Fig 3.3 / §3.5.1 "DEEP covers states quickly"): the
  mean coverage of *both* DEEP presets exceeds plain SAC's.

Env-steps/s of every cell (the last training episode's rate, when all updates run and the
programs are compiled) are recorded and their ratios listed in claim (a)'s evidence: for
information, not part of any verdict.

Scales. ``paper``: the thesis's 4-long hallway with 1000-step episodes at the 0.02 s
control step, 20 episodes, 8 seeds, the thesis's task SAC (``deep-paper``) and the presets
as they are, a 2^15-entry count table; bins of 0.05 (80 x 4). ``quick`` (see
:func:`make_config`): a 2-long hallway, 3 episodes of 100 steps, 3 seeds, a small SAC and,
for both presets, an exploration batch of 16 and 64 warm-up steps.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium.wrappers import RescaleObservation, TimeLimit, TransformReward

from frugalrl.agents import SACConfig, get_agent
from frugalrl.core.errors import InputError
from frugalrl.envs.hallway import HallwayEnv
from frugalrl.experiments._online import OnlineCell, run_group, run_prepared
from frugalrl.loop import OnlineResult, OnlineRun
from frugalrl.runner.evidence import compare, decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

METHODS = ("sac", "deep_paper", "deep_fast")
"""Plain SAC, SAC + DEEP ``paper`` preset, SAC + DEEP ``fast`` preset."""
PRESET_OF = {"deep_paper": "paper", "deep_fast": "fast"}
"""The DEEP preset of each DEEP method."""


@dataclass(frozen=True)
class DeepPresetsConfig:
    """Config of the preset coverage study."""

    seeds: int = 8
    """Seeds per method."""
    methods: tuple[str, ...] = METHODS
    """Methods run (a subset of :data:`METHODS`)."""
    episodes: int = 20
    """Training episodes; coverage is measured over all of them."""
    episode_steps: int = 1000
    """Steps per episode (authors: 20 s at a 0.02 s control step)."""
    length: float = 4.0
    """Hallway length ``L`` (authors: 4)."""
    frame_skip: int = 1
    """Physics steps per env step (authors: 1)."""
    bins: tuple[int, int] = (80, 4)
    """Coverage grid cells along ``x`` and ``y`` (paper: 0.05 x 0.05 cells)."""
    sac: SACConfig = field(default_factory=lambda: get_agent("sac").preset("deep-paper"))
    """The task SAC of every method (the thesis's pytorch_sac settings)."""
    deep_overrides: dict[str, Any] = field(default_factory=dict)
    """DEEPConfig fields replaced in *both* presets (the quick scale's cheaper updates)."""
    counter_capacity: int = 2**15
    """Kernel count table size (App. 3.B.1)."""
    state_bandwidth: float = 0.02
    """Kernel std per normalised state dim (authors' hallway ``density_state_scale``)."""
    merge_threshold: float = 0.9
    """Duplicate tolerance of the counter (0.9 on hallway)."""
    buffer_size: int = 1_000_000
    """Replay capacity."""
    n_boot: int = 1000
    """Bootstrap resamples of the 95% intervals."""

    def __post_init__(self) -> None:
        for m in self.methods:
            if m not in METHODS:
                raise InputError(f"methods: unknown method {m!r}; choose from {list(METHODS)}")
        for name in ("seeds", "episodes", "episode_steps", "frame_skip", "counter_capacity"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise InputError(f"{name}: must be an integer >= 1, got {v!r}")
        b = tuple(self.bins)
        if len(b) != 2 or any(not isinstance(n, int) or n < 1 for n in b):
            raise InputError(f"bins: must be two positive integers, got {self.bins!r}")


def make_config(scale: str) -> DeepPresetsConfig:
    """Paper: the thesis's hallway and settings. Quick (about 30 CPU-seconds) changes:

    a 2-long hallway (bins of 0.05: 40 x 4) with 100-step episodes of frame skip 2 (a
    0.04 s control step), 3 episodes, 3 seeds; a 2x64 SAC (lr 1e-3, batch 64, 64 warm-up
    steps, initial alpha 0.1); for *both* presets an exploration batch of 16, one
    exploration update per step and 64 warm-up steps (the presets' widths and candidate
    counts, the only fields ``fast`` changes, are kept; the ``paper`` Q on 16 x 64 next
    state / candidate pairs still costs ~14 ms a step on this CPU); a 1024-entry count
    table (never full in 300 steps).

    Standard keeps the paper's 4-long hallway, its 80 x 4 bins, its 20 episodes and 8
    seeds, and runs both presets exactly as they are (no overrides); it departs in
    200-step episodes of frame skip 2 (a 0.04 s control step: an episode can travel 8, the
    paper's 20) and a 2x256 task SAC (the ``deep-paper`` preset with batch 256, lr 3e-4
    and 1000 warm-up steps: the paper's 5 of 20 episodes acted uniformly). The table
    (2^15) never fills in 4000 steps. Timed cells (CPU-s per 200-step episode): ``paper``
    38 on an idle core, up to 50 on a loaded one (its 2x512 Q over 128 x 64 next-state /
    candidate pairs, twice a step), ``fast`` about 3, SAC about 2 after its warm-up;
    8 x (1000 + 80 + 30) s ~ 2.5 CPU-hours, about 1.3 h on 2 workers.

    Raises:
      InputError: ``scale`` is not one of quick, standard, paper.
    """
    if scale == "paper":
        return DeepPresetsConfig()
    if scale == "standard":
        return DeepPresetsConfig(
            seeds=8,
            episodes=20,
            episode_steps=200,
            length=4.0,
            frame_skip=2,
            bins=(80, 4),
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
            counter_capacity=2**15,
            buffer_size=100_000,
        )
    if scale != "quick":
        raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")
    return DeepPresetsConfig(
        seeds=3,
        episodes=3,
        episode_steps=100,
        length=2.0,
        frame_skip=2,
        bins=(40, 4),
        sac=SACConfig(
            actor_hidden=(64, 64),
            critic_hidden=(64, 64),
            batch_size=64,
            warmup_steps=64,
            actor_lr=1e-3,
            critic_lr=1e-3,
            temperature_lr=1e-3,
            init_temperature=0.1,
        ),
        deep_overrides={"batch_size": 16, "updates_per_step": 1, "warmup_steps": 64},
        counter_capacity=1024,
        buffer_size=100_000,
    )


# ------------------------------------------------------------------ coverage


def cell_indices(obs: Any, bins: tuple[int, ...], low: Any = -1.0, high: Any = 1.0) -> np.ndarray:
    """Grid cell of each observation: ``(M, d)`` -> ``(M, d)`` int indices.

    Cell ``i`` of dimension ``k`` holds ``low_k + i w_k <= o_k < low_k + (i + 1) w_k`` with
    ``w_k = (high_k - low_k) / bins_k``; the upper bound belongs to the last cell and
    values outside the bounds are clipped into the first / last cell.

    Args:
      obs: ``(M, d)`` observations (or one ``(d,)``).
      bins: cells per dimension (``d`` positive integers).
      low: lower bounds (scalar or ``(d,)``).
      high: upper bounds (scalar or ``(d,)``), above ``low``.

    Returns:
      ``(M, d)`` int64 cell indices.

    Raises:
      InputError: shapes or bounds do not fit.
    """
    o = np.atleast_2d(np.asarray(obs, np.float64))
    nb = np.asarray(bins, np.int64)
    if nb.ndim != 1 or nb.size != o.shape[1] or np.any(nb < 1):
        raise InputError(f"bins: expected {o.shape[1]} positive integers, got {bins!r}")
    lo = np.broadcast_to(np.asarray(low, np.float64), nb.shape)
    hi = np.broadcast_to(np.asarray(high, np.float64), nb.shape)
    if np.any(hi <= lo):
        raise InputError(f"high: must exceed low in every dim, got {low!r} / {high!r}")
    idx = np.floor((o - lo) / (hi - lo) * nb).astype(np.int64)
    return np.clip(idx, 0, nb - 1)


def coverage_curve(
    episodes: list[Any], bins: tuple[int, ...], low: Any = -1.0, high: Any = 1.0
) -> np.ndarray:
    """Fraction of grid cells visited by the first ``n`` episodes, for every ``n``.

    Args:
      episodes: per episode an ``(T_e, d)`` array of its observations.
      bins, low, high: the grid (see :func:`cell_indices`).

    Returns:
      ``(len(episodes),)`` cumulative fractions in ``[0, 1]``.
    """
    total = int(np.prod(bins))
    seen: set[tuple[int, ...]] = set()
    out = []
    for ep in episodes:
        seen.update(map(tuple, cell_indices(ep, bins, low, high).tolist()))
        out.append(len(seen) / total)
    return np.asarray(out, np.float64)


# ------------------------------------------------------------------ env and methods


class PositionRecorder(gymnasium.Wrapper):  # type: ignore[type-arg]
    """Keeps every observation of every episode (reset and step), one list per episode."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self.episodes: list[list[np.ndarray]] = []

    def reset(self, **kwargs: Any) -> Any:
        """Start a new episode record."""
        obs, info = self.env.reset(**kwargs)
        self.episodes.append([np.array(obs, np.float64)])
        return obs, info

    def step(self, action: Any) -> Any:
        """Step and record the new observation."""
        out = self.env.step(action)
        self.episodes[-1].append(np.array(out[0], np.float64))
        return out


def make_env(config: DeepPresetsConfig) -> PositionRecorder:
    """The reward-free hallway, observations rescaled to ``[-1, 1]^2``, time-limited."""
    base = HallwayEnv(length=config.length, frame_skip=config.frame_skip)
    one = np.ones(2, np.float32)
    env = TransformReward(RescaleObservation(base, -one, one), lambda r: 0.0)
    return PositionRecorder(TimeLimit(env, config.episode_steps))


def deep_config(config: DeepPresetsConfig, method: str) -> Any:
    """The DEEPConfig of a DEEP method: its preset with the scale's shared overrides."""
    from frugalrl.explore import DEEP_PRESETS

    if method not in PRESET_OF:
        raise InputError(f"method: not a DEEP method: {method!r}; choose from {list(PRESET_OF)}")
    return replace(DEEP_PRESETS[PRESET_OF[method]], **config.deep_overrides)


_METHODS: dict[tuple[str, str], Any] = {}


def make_method(config: DeepPresetsConfig, method: str) -> Any:
    """``sac`` (plain) or SAC + DEEP with a preset; kernel counts over ``[s, a]``.

    Cached per (config, method): the methods hold no learned state, and reusing one
    keeps its jitted programs compiled across the cells a worker runs.
    """
    from frugalrl.explore import KernelCounter, deep, plain

    key = (repr(config), method)
    if key not in _METHODS:
        if method == "sac":
            _METHODS[key] = plain("sac", config=config.sac)
        else:
            counter = KernelCounter(
                (-1.0, -1.0),
                (1.0, 1.0),
                (-1.0, -1.0),
                (1.0, 1.0),
                capacity=config.counter_capacity,
                state_bandwidth=config.state_bandwidth,
                merge_threshold=config.merge_threshold,
            )
            _METHODS[key] = deep(
                "sac", counter, task_config=config.sac, config=deep_config(config, method)
            )
    return _METHODS[key]


# ------------------------------------------------------------------ cells


def cells(config: DeepPresetsConfig) -> list[Cell]:
    """One cell per (method, seed); the most expensive method's cells first."""
    order = sorted(config.methods, key=("deep_paper", "deep_fast", "sac").index)
    return [Cell(f"{m}-seed{s}", {"method": m}, s) for m in order for s in range(config.seeds)]


def prepare(config: DeepPresetsConfig, cell: Cell, workdir: Path) -> OnlineCell:
    """One method reward-free: the run, and the coverage and distance of its behaviour."""
    name = str(cell.params["method"])
    env = make_env(config)
    method = make_method(config, name)
    stamps: list[float] = []
    run = OnlineRun(
        method,
        env,
        episodes=config.episodes,
        seed=cell.seed,
        buffer_size=config.buffer_size,
        state_id=lambda obs: 0,  # coverage is computed below on the grid
    )
    start = time.perf_counter()

    def finish(res: OnlineResult) -> Metrics:
        episodes = [np.asarray(e) for e in env.episodes]
        env.close()
        curve = coverage_curve(episodes, config.bins)
        half = config.length / 2.0
        x_start = float(episodes[0][0, 0]) * half  # rescaled [-1, 1] -> hallway units
        dist = np.maximum.accumulate(
            [float(np.max(np.abs(e[:, 0] * half - x_start))) for e in episodes]
        )
        durations = np.diff([start, *stamps])
        return {
            "method": name,
            "coverage_curve": curve,
            "coverage": float(curve[-1]),
            "cells_visited": float(round(curve[-1] * int(np.prod(config.bins)))),
            "max_distance_curve": np.asarray(dist, float),
            "max_distance": float(dist[-1]),
            "steps_per_s": float(config.episode_steps / max(float(durations[-1]), 1e-9)),
            "wall_s": float(stamps[-1] - start),
        }

    return OnlineCell(run, finish, progress=lambda n: stamps.append(time.perf_counter()))


def run_cell(config: DeepPresetsConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train one method reward-free; the coverage and distance of its behaviour."""
    return run_prepared(prepare(config, cell, workdir))


def run_seed_group(
    config: DeepPresetsConfig, cells: Sequence[Cell], workdirs: Sequence[Path]
) -> list[Metrics]:
    """Cells of one method, their seeds trained in lock-step in this process; each
    cell's metrics are those :func:`run_cell` gives it (its timings aside: the seeds'
    episodes interleave, so ``steps_per_s`` and ``wall_s`` are the group's pace)."""
    return run_group([prepare(config, c, w) for c, w in zip(cells, workdirs, strict=True)])


# ------------------------------------------------------------------ claims


def _runs(metrics: dict[str, Metrics], method: str) -> list[Metrics]:
    return [m for _, m in sorted(metrics.items()) if m.get("method") == method]


def stats(
    metrics: dict[str, Metrics], method: str, key: str = "coverage", n_boot: int = 1000
) -> tuple[float, float, float, int]:
    """``(mean, ci_low, ci_high, seeds)`` of ``key`` over a method's seeds (95% bootstrap)."""
    from frugalrl.represent.measures import mean_curve_ci

    vals = np.asarray([r[key] for r in _runs(metrics, method)], float)
    if vals.size == 0:
        return float("nan"), float("nan"), float("nan"), 0
    lo, hi = mean_curve_ci(vals[None, :], n_boot=n_boot, seed=0)[0]
    return float(vals.mean()), float(lo), float(hi), int(vals.size)


def paired(metrics: dict[str, Metrics], key: str, *methods: str) -> list[np.ndarray]:
    """Per-seed ``key`` of each method on the seeds they all have, paired by the seed in
    the cell id (by sorted cell id where the ids carry none)."""
    by = []
    for method in methods:
        items = sorted((cid, m) for cid, m in metrics.items() if m.get("method") == method)
        tails = [cid.rsplit("-seed", 1) for cid, _ in items]
        seeds = [int(t[1]) if len(t) == 2 and t[1].isdigit() else None for t in tails]
        keys: list[Any] = seeds if None not in seeds else list(range(len(items)))
        by.append({k: float(m[key]) for k, (_, m) in zip(keys, items, strict=True)})
    common = sorted(set.intersection(*(set(b) for b in by))) if by else []
    return [np.asarray([b[k] for k in common], np.float64) for b in by]


def _median(metrics: dict[str, Metrics], method: str, key: str) -> float:
    vals = [r[key] for r in _runs(metrics, method)]
    return float(np.median(vals)) if vals else float("nan")


def claims(config: DeepPresetsConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """(a) ``fast`` >= the low end of ``paper``'s 95% CI; (b) both presets above SAC."""
    ev: dict[str, float] = {}
    st = {}
    for m in METHODS:
        st[m] = stats(metrics, m, "coverage", config.n_boot)
        mean, lo, hi, n = st[m]
        ev[f"{m}/coverage_mean"], ev[f"{m}/coverage_ci_low"] = mean, lo
        ev[f"{m}/coverage_ci_high"], ev[f"{m}/seeds"] = hi, float(n)
        ev[f"{m}/max_distance_mean"] = stats(metrics, m, "max_distance", config.n_boot)[0]
    speed = {m: _median(metrics, m, "steps_per_s") for m in METHODS}
    a_ev = {k: v for k, v in ev.items() if k.startswith(("deep_paper/", "deep_fast/"))}
    for m in METHODS:
        a_ev[f"{m}/env_steps_per_s_median"] = speed[m]
    a_ev["fast_over_paper_steps_per_s"] = speed["deep_fast"] / speed["deep_paper"]
    a_ev["sac_over_fast_steps_per_s"] = speed["sac"] / speed["deep_fast"]
    paper, fast, sac = st["deep_paper"], st["deep_fast"], st["sac"]
    ok_a = paper[3] > 0 and fast[3] > 0 and fast[0] >= paper[1]
    ok_b = sac[3] > 0 and paper[3] > 0 and fast[3] > 0 and min(paper[0], fast[0]) > sac[0]
    where = (
        f" Reward-free hallway (L = {config.length:g}), coverage of a {config.bins[0]} x "
        f"{config.bins[1]} grid after {config.episodes} episodes of {config.episode_steps} steps."
    )
    # (a): the threshold is the claim's own, the low end of paper's interval; decided when
    # fast's interval lies wholly on one side of it
    fast_cov = np.asarray([r["coverage"] for r in _runs(metrics, "deep_fast")], np.float64)
    if paper[3] and fast[3]:
        dec_a = decide([part("deep_fast_coverage_vs_paper_ci_low", fast_cov, paper[1], True)])
    else:
        dec_a = (False, "no cells of the fast or the paper preset", {})
    # (b): per-seed differences of each preset's coverage from SAC's
    p_cov, f_cov, s_cov = paired(metrics, "coverage", "deep_paper", "deep_fast", "sac")
    if p_cov.size and s_cov.size:
        dec_b = decide(
            [
                compare("deep_paper_minus_sac_coverage", p_cov, s_cov),
                compare("deep_fast_minus_sac_coverage", f_cov, s_cov),
            ]
        )
    else:
        dec_b = (False, "no seed has cells of all three methods", {})
    return [
        Claim(
            "fast-keeps-coverage",
            "DEEP presets (App. 3.E): the `fast` preset keeps the `paper` preset's "
            "coverage: its mean coverage is >= the low end of `paper`'s 95% bootstrap CI." + where,
            bool(ok_a),
            {**a_ev, **dec_a[2]},
            decisive=dec_a[0],
            why=dec_a[1],
            thesis="not in the thesis: App. 3.E gives only the paper Q (2x512, 64 update and "
            "64 behaviour candidates); the fast preset is this library's",
        ),
        Claim(
            "deep-covers-more-than-sac",
            "Fig 3.3 / §3.5.1 (DEEP covers states quickly): SAC + DEEP with either preset "
            "covers more of the hallway than plain SAC (higher mean coverage)." + where,
            bool(ok_b),
            {**ev, **dec_b[2]},
            decisive=dec_b[0],
            why=dec_b[1],
            thesis="§3.5.1 / Fig 3.3 (no numbers in the text): DEEP covers states quickly; "
            "fast-adapting exploration covers the grid-world faster than BBE and uniform",
        ),
    ]


def plots(config: DeepPresetsConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Coverage and max distance after each episode (mean over seeds, min-max band)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = {"sac": "SAC", "deep_paper": "SAC+DEEP paper", "deep_fast": "SAC+DEEP fast"}
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    for ax, key, ylabel in (
        (axes[0], "coverage_curve", "fraction of cells visited"),
        (axes[1], "max_distance_curve", "max distance from start"),
    ):
        for m in config.methods:
            runs = _runs(metrics, m)
            if not runs:
                continue
            arr = np.asarray([np.asarray(r[key], float) for r in runs])
            x = np.arange(1, arr.shape[1] + 1)
            ax.plot(x, arr.mean(0), marker="o", label=labels[m])
            ax.fill_between(x, arr.min(0), arr.max(0), alpha=0.2)
        ax.set_xlabel("episode")
        ax.set_ylabel(ylabel)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    path = outdir / "deep_presets_coverage.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return [path]


EXPERIMENT = Experiment(
    name="deep-presets",
    summary="DEEP's CPU-friendly fast preset keeps the paper preset's coverage (reward-free "
    "Hallway); both beat plain SAC.",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
    run_seed_group=run_seed_group,
)
