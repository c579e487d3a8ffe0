"""``dyne-pixels`` (thesis §5.6.2, Fig 5.6): TD3 from pixels with learned state representations.

On the Reacher family (App. 5.A) rendered as stacks of the 4 latest frames (App. 5.A.1,
:class:`~frugalrl.dyne.PixelStack`), TD3 is trained with six representations (methods):

* ``pixel-td3``: TD3 on the raw stacks, with a convolutional encoder in the actor and in
  each critic (:mod:`frugalrl.dyne.pixel_td3`; the DCGAN encoder of the pixel models);
* ``vae``: a per-frame VAE; the 4 frames are encoded independently and their means
  concatenated (§5.6.2);
* ``s-deterministic`` / ``s-dyne``: the state encoder ``e_s`` of a pixel model predicting
  the 2 latest frames at ``t+k`` from the stack and the k raw actions, without / with
  noise and KL on ``z_s`` (:mod:`frugalrl.dyne.pixel_model`);
* ``sa-deterministic`` / ``sa-dyne``: the same with the actions embedded by ``e_a``;
  TD3 then sees ``e_s`` AND acts in the DynE action space of the same model's ``e_a``
  (DynE-TD3, :func:`~frugalrl.dyne.train_dyne_td3`, decoder of eq. 5.4 fitted by
  :func:`~frugalrl.dyne.pixel_actions.pixel_action_embedding`).

A cell is :func:`frugalrl.dyne.pixel_representations.td3_from_pixels` on the cached data
set of its task and seed (:func:`frugalrl.dyne.pixel_data.cached_pixel_windows`).

Each representation is trained once per ``(task, seed)`` on the same uniform-random
data set with no reward (thesis: 100K steps; cached on disk and shared by the cells of
that task and seed), then frozen; the policy is trained with the TD3 defaults. One cell
per ``(task, method, seed)`` records the deterministic evaluation return every
``eval_every`` steps.

Claims (means over seeds of the final evaluation return, 95% percentile-bootstrap
intervals over seeds in the evidence):

* ``dyne-pixels-ranking`` — on every task run, SA-DynE >= S-DynE > VAE and S-DynE >
  pixel TD3 ("the single-image methods are unable to solve any of the three tasks ...
  S-DynE and S-Deterministic ... perform far better"; "the improvement of SA-DynE over
  S-DynE shows that the state and action representations are complementary");
* ``dyne-beats-deterministic`` — on every task run, S-DynE > S-Deterministic and SA-DynE
  > SA-Deterministic ("the minimality imposed by the DynE objective allows S-DynE and
  SA-DynE to outperform their deterministic ablations").

A comparison needs both its methods with every seed on every task of the run. A claim is
checked on the comparisons that ran (``comparisons_tested`` of ``comparisons_total`` in
its evidence, the methods without complete runs as ``missing:METHOD``, and its statement
says which comparisons were tested); with none it is NOT REPRODUCED as untested. The
quick scale runs only S-DynE and S-Deterministic to fit its time budget, so it tests the
S pair of ``dyne-beats-deterministic`` and not ``dyne-pixels-ranking``. Without a working
renderer no cell can run (``rendering_available = 0``) and both claims are NOT
REPRODUCED.

Whether a run decides a claim (``decisive``, :mod:`frugalrl.runner.evidence`) comes from
each tested comparison's per-seed difference of final returns (paired by seed: both
methods' representations are trained on the same data set), on every task: decided when
every 95% bootstrap interval over >= 5 seeds lies above 0, or one lies below. A claim
with an untested comparison can be decided against but never for.

Departures: the pixel models have no batch normalisation (see
:mod:`frugalrl.dyne.pixel_model`); DARLA is not run (the claims do not need it); the
text does not give Fig 5.6's training length, the paper scale trains 1M steps per cell
(as ``dyne-td3``); pixel TD3's architecture search is not redone: it uses the pixel
models' DCGAN encoder, and a replay of 100K stacks (the authors' pixel-TD3 default; 1M
uint8 stacks of 64x64x12 would take ~100 GB). The SA decoder's action-norm weight is
the authors' (``1e-4 · 128 · z_a``, see :mod:`frugalrl.dyne.source_embedding`); the
pixel models train with plain Adam (the authors': AMSGrad at 3e-4). Quick scale:
ReacherVertical only, 16x16 frames, tiny networks, 1 seed and only the S-DynE /
S-Deterministic pair of methods.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import frugalrl.dyne.pixels  # noqa: F401  (chooses EGL before MuJoCo loads, so cells can render)
from frugalrl.core.errors import InputError
from frugalrl.dyne import pixel_data
from frugalrl.dyne.families import FAMILIES, TASK_IDS
from frugalrl.dyne.pixel_representations import REPRESENTATIONS as METHODS
from frugalrl.dyne.pixel_representations import PixelModelSettings, td3_from_pixels
from frugalrl.dyne.pixel_td3 import PixelEncoderConfig
from frugalrl.dyne.pixels import PixelWindowDataset
from frugalrl.dyne.source_embedding import config_digest
from frugalrl.dyne.td3_settings import TD3Settings, td3_config
from frugalrl.experiments._dyne_pixels_claims import claims
from frugalrl.experiments._dyne_pixels_plots import plots
from frugalrl.runner.experiment import SCALES, Cell, Experiment, Metrics
from frugalrl.runner.rundir import shared_dir

ENV_IDS: dict[str, str] = {t: TASK_IDS[t] for t in FAMILIES["reacher"]}
"""Task name -> Gymnasium id (the Reacher family, App. 5.A)."""


PAPER_MODEL = PixelModelSettings(
    state_embed_dim=100,
    base_channels=32,
    hidden=400,
    learning_rate=3e-4,
    batch_size=128,
    steps=3_900,
    decoder_steps=10_000,
)
"""The authors' pixel models: z_s = 100, DCGAN widths, 400-unit dense layers."""


@dataclass(frozen=True)
class DynEPixelsConfig:
    """Config of the TD3-from-pixels experiment (Fig 5.6)."""

    seeds: int = 1
    """Seeds per (task, method); one data set per (task, seed)."""
    tasks: tuple[str, ...] = ("ReacherVertical",)
    """Tasks (names of :data:`ENV_IDS`)."""
    methods: tuple[str, ...] = ("s-deterministic", "s-dyne")
    """Methods run (a subset of :data:`METHODS`)."""
    frame_size: int = 16
    """Frame side in pixels, a power of two (App. 5.A.1: 64)."""
    frames: int = 4
    """Frames per observation (App. 5.A.1: 4)."""
    k: int = 4
    """Actions per window of the dynamics models (App. 5.B: 4)."""
    predict_frames: int = 2
    """Frames of ``t+k`` the models predict (App. 5.B: the 2 latest)."""
    data_steps: int = 600
    """Uniform-random-policy steps the representations are trained on (thesis: 100K)."""
    model: PixelModelSettings = field(default_factory=PixelModelSettings)
    """Pixel model sizes and training."""
    pixel_encoder: PixelEncoderConfig = field(
        default_factory=lambda: PixelEncoderConfig(base_channels=4, hidden=32, feature_dim=16)
    )
    """Pixel TD3's conv encoder (one per network)."""
    pixel_replay: int = 100_000
    """Replay capacity of pixel TD3 (authors' pixel TD3: 100K)."""
    steps: int = 1_000
    """Environment steps of policy training per cell."""
    eval_every: int = 500
    """Steps between deterministic evaluations."""
    eval_episodes: int = 2
    """Episodes per evaluation."""
    td3: TD3Settings = field(
        default_factory=lambda: TD3Settings(hidden=(32, 32), warmup_steps=200, batch_size=64)
    )
    """TD3 hyperparameters of every method (App. 5.B: the TD3 defaults)."""
    n_boot: int = 1000
    """Bootstrap resamples of the seed means."""
    data_dir: str | None = None
    """Data-set cache; ``None``: the run's shared folder (``rundir.shared_dir``)."""


STANDARD_MODEL = PixelModelSettings(
    state_embed_dim=16,
    base_channels=8,
    hidden=64,
    learning_rate=1e-3,
    batch_size=32,
    steps=2_000,
    decoder_steps=2_000,
)
"""The standard scale's pixel models: ``PIXEL_PRESETS["quick"]``'s sizes (about 80 ms per
update on 64x64 frames on one CPU core; 50 updates of the authors' sizes did not finish
in 4 CPU-minutes)."""

STANDARD_METHODS = ("vae", "s-deterministic", "s-dyne", "sa-deterministic", "sa-dyne")
"""Every method but ``pixel-td3``, whose update (a conv encoder in the actor and in each
twin critic) takes about 0.9 s on one CPU core (32x32 frames, batch 100), over a hundred
times a flat TD3 step."""


def make_config(scale: str) -> DynEPixelsConfig:
    """Quick: ReacherVertical, 1 seed, 16x16 frames, tiny models, S-DynE and
    S-Deterministic only, 1k steps. Paper: the 3 Reacher tasks, all 6 methods, 8 seeds,
    64x64 frames, 100K random steps, the authors' pixel models, the TD3 code's defaults,
    1M steps per cell.

    Standard: ReacherVertical, 5 seeds, the thesis's 64x64 frames and TD3 defaults (400-300
    networks, 10k random steps), 30k steps per cell evaluated every 2k over 10 episodes,
    every method but pixel TD3 (:data:`STANDARD_METHODS`), pixel models of
    :data:`STANDARD_MODEL` trained for 2k updates on 20K random steps. Departures from
    paper, to fit about 2.5 hours on 2 cores: one task, 5 seeds, small pixel models, 30k
    steps, and no pixel TD3 (so ``dyne-pixels-ranking``'s S-DynE > pixel TD3 is untested
    and that claim can only be decided against). Timed on one core (CPU seconds): a
    pixel-model update 80 ms, an S-DynE TD3 step 9.8 ms with rendering, encoding and an
    evaluation every 1k steps (2k -> 4k steps), 2.2 ms per rendered frame of data; about
    450 s per cell, 11,300 s in all, 1.6 hours on 2 workers.

    Raises:
      InputError: unknown scale.
    """
    if scale not in SCALES:
        raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")
    if scale == "paper":
        return DynEPixelsConfig(
            seeds=8,
            tasks=tuple(ENV_IDS),
            methods=METHODS,
            frame_size=64,
            data_steps=100_000,
            model=PAPER_MODEL,
            pixel_encoder=PixelEncoderConfig(),
            steps=1_000_000,
            eval_every=5_000,
            eval_episodes=10,
            td3=TD3Settings(preset="paper"),
        )
    if scale == "standard":
        return DynEPixelsConfig(
            seeds=5,
            tasks=("ReacherVertical",),
            methods=STANDARD_METHODS,
            frame_size=64,
            data_steps=20_000,
            model=STANDARD_MODEL,
            steps=30_000,
            eval_every=2_000,
            eval_episodes=10,
            td3=TD3Settings(preset="paper"),
        )
    return DynEPixelsConfig()


def _check(config: DynEPixelsConfig) -> None:
    from frugalrl.core.conv import check_size

    if not config.tasks:
        raise InputError("config.tasks: must name at least one task")
    for t in config.tasks:
        if t not in ENV_IDS:
            raise InputError(f"config.tasks: unknown task {t!r}; known: {tuple(ENV_IDS)}")
    if not config.methods:
        raise InputError("config.methods: must name at least one method")
    for m in config.methods:
        if m not in METHODS:
            raise InputError(f"config.methods: unknown method {m!r}; known: {METHODS}")
    check_size(config.frame_size)
    if not 1 <= config.predict_frames <= config.frames:
        raise InputError(
            f"config.predict_frames: must be in [1, {config.frames}], got {config.predict_frames}"
        )


def cells(config: DynEPixelsConfig) -> list[Cell]:
    """One cell per (task, method, seed)."""
    _check(config)
    return [
        Cell(id=f"{task}-{method}-seed{s}", params={"task": task, "method": method}, seed=s)
        for s in range(config.seeds)
        for task in config.tasks
        for method in config.methods
    ]


def pixel_env(config: DynEPixelsConfig, task: str) -> Any:
    """``task`` rendered as stacks of ``config.frames`` frames of ``config.frame_size``."""
    return pixel_data.pixel_env(ENV_IDS[task], config.frame_size, config.frames)


def random_data(
    config: DynEPixelsConfig, task: str, seed: int, cache_root: Path
) -> PixelWindowDataset:
    """The uniform-random windows of ``(task, seed)``: loaded from the cache or collected.

    Cells take turns through a file lock, so each data set is collected once per run.
    """
    what = {
        "task": task,
        "seed": seed,
        "size": config.frame_size,
        "frames": config.frames,
        "k": config.k,
        "predict_frames": config.predict_frames,
        "steps": config.data_steps,
    }
    return pixel_data.cached_pixel_windows(
        Path(cache_root) / f"{task}-seed{seed}-{config_digest(what)}",
        lambda: pixel_env(config, task),
        num_steps=config.data_steps,
        k=config.k,
        predict_frames=config.predict_frames,
        seed=seed,
    )


def data_root(config: DynEPixelsConfig, workdir: Path) -> Path:
    """Where data sets are cached: ``config.data_dir`` or beside the cell folders."""
    if config.data_dir is not None:
        return Path(config.data_dir)
    return shared_dir(workdir) / "dyne-pixel-data"


def run_cell(config: DynEPixelsConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train one method's representation (if any) and TD3 on one task with one seed."""
    task, method = str(cell.params["task"]), str(cell.params["method"])
    if task not in ENV_IDS or method not in METHODS:
        raise InputError(f"cell.params: unknown task {task!r} or method {method!r}")
    base: Metrics = {"task": task, "method": method}
    try:
        metrics = td3_from_pixels(
            method,
            lambda: pixel_env(config, task),
            lambda: random_data(config, task, cell.seed, data_root(config, workdir)),
            cell.seed,
            td3=td3_config(config.td3),
            model=config.model,
            pixel_encoder=config.pixel_encoder,
            pixel_replay=config.pixel_replay,
            steps=config.steps,
            eval_every=config.eval_every,
            eval_episodes=config.eval_episodes,
        )
    except RuntimeError as err:  # no GL backend: the cell cannot run on this machine
        if "renderer" not in str(err):
            raise
        return {**base, "rendering_available": 0.0, "render_error": str(err)}
    return {**base, "rendering_available": 1.0, **metrics}


EXPERIMENT = Experiment(
    name="dyne-pixels",
    summary="TD3 from pixels: dynamics-aware representations beat single-frame ones (Fig 5.6).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
