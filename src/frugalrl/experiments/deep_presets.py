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

**Coverage** (the measure, :func:`frugalrl.explore.coverage.coverage_curve`): the
observation is the sphere's position rescaled from the hallway's bounds
``[-L/2, L/2] x [-W/2, W/2]`` to ``[-1, 1]^2``. A fixed grid of ``bins = (n_x, n_y)``
equal cells covers those bounds; an observation ``o`` falls in cell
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

import numpy as np

from frugalrl.agents import SACConfig, get_agent
from frugalrl.core.errors import InputError
from frugalrl.envs.hallway_explore import unit_hallway
from frugalrl.envs.recorders import ObservationRecorder
from frugalrl.experiments._deep_presets_claims import METHODS, claims
from frugalrl.experiments._explore_plots import coverage_plot as plots
from frugalrl.experiments._hallway_methods import hallway_method
from frugalrl.experiments._online import OnlineCell, run_group, run_prepared
from frugalrl.explore.coverage import coverage_curve, max_distance_curve
from frugalrl.loop import OnlineResult, OnlineRun
from frugalrl.runner.experiment import SCALES, Cell, Experiment, Metrics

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
        for m in self.methods:  # a bad override is refused here, not in every cell
            if m in PRESET_OF:
                deep_config(self, m)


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


# ------------------------------------------------------------------ env and methods


def make_env(config: DeepPresetsConfig) -> ObservationRecorder:
    """The reward-free hallway, observations rescaled to ``[-1, 1]^2``, time-limited."""
    return ObservationRecorder(
        unit_hallway(
            config.episode_steps,
            length=config.length,
            frame_skip=config.frame_skip,
            reward_free=True,
        )
    )


def deep_config(config: DeepPresetsConfig, method: str) -> Any:
    """The DEEPConfig of a DEEP method: its preset with the scale's shared overrides."""
    from frugalrl.explore import DEEP_PRESETS
    from frugalrl.loop.overrides import apply_overrides

    if method not in PRESET_OF:
        raise InputError(f"method: not a DEEP method: {method!r}; choose from {list(PRESET_OF)}")
    # typed as `--set` types them: a JSON list becomes the tuple a width field holds
    return apply_overrides(
        DEEP_PRESETS[PRESET_OF[method]], config.deep_overrides, "DEEP", flag="deep_overrides"
    )


def make_method(config: DeepPresetsConfig, method: str) -> Any:
    """``sac`` (plain) or SAC + DEEP with a preset; kernel counts over ``[s, a]``."""
    if method == "sac":
        return hallway_method(config.sac, None)
    return hallway_method(
        config.sac,
        deep_config(config, method),
        config.counter_capacity,
        config.state_bandwidth,
        config.merge_threshold,
    )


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
        # rescaled [-1, 1] -> hallway units
        dist = max_distance_curve(episodes, dim=0, scale=config.length / 2.0)
        durations = np.diff([start, *stamps])
        return {
            "method": name,
            "coverage_curve": curve,
            "coverage": float(curve[-1]),
            "cells_visited": float(round(curve[-1] * int(np.prod(config.bins)))),
            "max_distance_curve": dist,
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
