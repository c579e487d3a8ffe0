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
the authors' (``1e-4 · 128 · z_a``, see :mod:`frugalrl.experiments.dyne_td3`); the
pixel models train with plain Adam (the authors': AMSGrad at 3e-4). Quick scale:
ReacherVertical only, 16x16 frames, tiny networks, 1 seed and only the S-DynE /
S-Deterministic pair of methods.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import frugalrl.dyne.pixels  # noqa: F401  (chooses EGL before MuJoCo loads, so cells can render)
from frugalrl.core.errors import InputError
from frugalrl.core.io import arrays_computed_once
from frugalrl.dyne.pixel_td3 import PixelEncoderConfig
from frugalrl.experiments.dyne_td3 import TD3Settings, curve_metrics, td3_config
from frugalrl.runner.evidence import compare as paired_difference
from frugalrl.runner.evidence import decide
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics
from frugalrl.runner.rundir import shared_dir

ENV_IDS: dict[str, str] = {
    "ReacherVertical": "frugalrl/ReacherVertical-v0",
    "ReacherTurn": "frugalrl/ReacherTurn-v0",
    "ReacherPush": "frugalrl/ReacherPush-v0",
}
"""Task name -> Gymnasium id (the Reacher family, App. 5.A)."""

METHODS = ("pixel-td3", "vae", "s-deterministic", "s-dyne", "sa-deterministic", "sa-dyne")
"""Every representation of Fig 5.6 that is run, in plot order."""

MODEL_OF: dict[str, tuple[str, bool]] = {
    "vae": ("vae", False),
    "s-deterministic": ("s-dyne", True),
    "s-dyne": ("s-dyne", False),
    "sa-deterministic": ("sa-dyne", True),
    "sa-dyne": ("sa-dyne", False),
}
"""Method -> ``(PixelDynEConfig.method, deterministic)`` of its pixel model."""

RANKING = (("sa-dyne", ">=", "s-dyne"), ("s-dyne", ">", "vae"), ("s-dyne", ">", "pixel-td3"))
"""The comparisons of ``dyne-pixels-ranking``: ``(better, rule, worse)``."""

ABLATIONS = (("s-dyne", ">", "s-deterministic"), ("sa-dyne", ">", "sa-deterministic"))
"""The comparisons of ``dyne-beats-deterministic``."""


@dataclass(frozen=True)
class PixelModelSettings:
    """Sizes and training of every pixel model (App. 5.B "Training on pixels")."""

    state_embed_dim: int = 8
    """z_s (App. 5.B: 100); per frame for the VAE."""
    base_channels: int = 4
    """Channels of the first conv layer (DCGAN: 32, doubled per halving)."""
    hidden: int = 32
    """Dense widths (App. 5.B: 400)."""
    learning_rate: float = 1e-3
    """Adam step size (authors' code: 3e-4)."""
    batch_size: int = 32
    """Windows per update (authors: 128)."""
    steps: int = 150
    """Adam updates (authors: 50 epochs of 10K windows at batch 128, ~3900)."""
    decoder_steps: int = 300
    """Adam updates of the SA decoder (eq. 5.4; authors: 10 x 1000)."""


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


# ---------------------------------------------------------------- data and models


def pixel_env(config: DynEPixelsConfig, task: str) -> Any:
    """``task`` rendered as stacks of ``config.frames`` frames of ``config.frame_size``."""
    import gymnasium

    import frugalrl.envs  # noqa: F401  (registers the frugalrl/ ids)
    from frugalrl.dyne import PixelStack

    env = gymnasium.make(ENV_IDS[task], render_mode="rgb_array")
    return PixelStack(env, size=config.frame_size, frames=config.frames)


def _data_hash(config: DynEPixelsConfig, task: str, seed: int) -> str:
    what = {
        "task": task,
        "seed": seed,
        "size": config.frame_size,
        "frames": config.frames,
        "k": config.k,
        "predict_frames": config.predict_frames,
        "steps": config.data_steps,
    }
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:12]


def random_data(config: DynEPixelsConfig, task: str, seed: int, cache_root: Path) -> Any:
    """The uniform-random windows of ``(task, seed)``: loaded from the cache or collected.

    Cells take turns through a file lock, so each data set is collected once per run.
    """
    from frugalrl.dyne import PixelWindowDataset, collect_pixel_windows

    folder = Path(cache_root) / f"{task}-seed{seed}-{_data_hash(config, task, seed)}"
    folder.mkdir(parents=True, exist_ok=True)

    def collect() -> dict[str, np.ndarray]:
        env = pixel_env(config, task)
        try:
            data = collect_pixel_windows(
                env,
                num_steps=config.data_steps,
                k=config.k,
                predict_frames=config.predict_frames,
                seed=seed,
            )
        finally:
            env.close()
        names = ("frames", "obs_index", "target_index", "actions", "action_low", "action_high")
        return {name: getattr(data, name) for name in names}

    return PixelWindowDataset(**arrays_computed_once(folder / "windows.npz", collect))


def model_config(settings: PixelModelSettings, method: str) -> Any:
    """The :class:`~frugalrl.dyne.PixelDynEConfig` of ``method``'s representation."""
    from frugalrl.dyne import PixelDynEConfig

    if method not in MODEL_OF:
        raise InputError(f"method: {method!r} has no pixel model; those that do: {tuple(MODEL_OF)}")
    kind, deterministic = MODEL_OF[method]
    return PixelDynEConfig(
        method=kind,
        deterministic=deterministic,
        state_embed_dim=int(settings.state_embed_dim),
        base_channels=int(settings.base_channels),
        hidden=int(settings.hidden),
        learning_rate=float(settings.learning_rate),
        batch_size=int(settings.batch_size),
        steps=int(settings.steps),
    )


def data_root(config: DynEPixelsConfig, workdir: Path) -> Path:
    """Where data sets are cached: ``config.data_dir`` or beside the cell folders."""
    if config.data_dir is not None:
        return Path(config.data_dir)
    return shared_dir(workdir) / "dyne-pixel-data"


def _run_method(
    config: DynEPixelsConfig, task: str, method: str, seed: int, workdir: Path
) -> Metrics:
    import jax

    from frugalrl.dyne import PixelEmbeddingWrapper, train_dyne_td3, train_pixel_model
    from frugalrl.dyne.pixel_td3 import flat_learner, pixel_learner, train_td3_env

    td3 = td3_config(config.td3)
    env, eval_env = pixel_env(config, task), pixel_env(config, task)
    out: Metrics = {}
    try:
        action_dim = int(np.prod(env.action_space.shape))
        if method == "pixel-td3":
            td3 = dataclasses.replace(td3, buffer_size=min(td3.buffer_size, config.pixel_replay))
            shape = tuple(int(s) for s in env.observation_space.shape)
            learner = pixel_learner(shape, action_dim, td3, config.pixel_encoder)  # type: ignore[arg-type]
            _, hist = train_td3_env(
                env, learner, td3, steps=config.steps, seed=seed, eval_env=eval_env,
                eval_every=config.eval_every, eval_episodes=config.eval_episodes,
            )  # fmt: skip
            return curve_metrics(hist.eval_steps, hist.eval_returns)
        data = random_data(config, task, seed, data_root(config, workdir))
        k_model, k_dec = jax.random.split(jax.random.key(seed))
        model, losses = train_pixel_model(data, k_model, model_config(config.model, method))
        tail = losses[-max(len(losses) // 10, 1) :]
        out = {"model_loss_first": float(losses[0]), "model_loss_final": float(tail.mean())}
        env = PixelEmbeddingWrapper(env, model)
        eval_env = PixelEmbeddingWrapper(eval_env, model)
        if method.startswith("sa-"):
            from frugalrl.dyne import DecoderConfig
            from frugalrl.dyne.pixel_actions import pixel_action_embedding
            from frugalrl.experiments.dyne_td3 import (
                AUTHORS_BATCH,
                AUTHORS_NORM_WEIGHT,
            )

            za = action_dim
            dec = DecoderConfig(
                hidden=(int(config.model.hidden), int(config.model.hidden)),
                steps=int(config.model.decoder_steps),
                learning_rate=float(config.model.learning_rate),
                norm_weight=AUTHORS_NORM_WEIGHT * AUTHORS_BATCH * za,
                batch_size=AUTHORS_BATCH,
            )
            emb, dec_losses = pixel_action_embedding(model, data, k_dec, dec)
            out["decoder_loss_final"] = float(dec_losses[-max(len(dec_losses) // 10, 1) :].mean())
            _, dhist = train_dyne_td3(
                env, emb, seed, td3, config.steps, eval_env=eval_env,
                eval_every=config.eval_every, eval_episodes=config.eval_episodes,
            )  # fmt: skip
            return {**out, **curve_metrics(dhist.eval_steps, dhist.eval_returns)}
        flat = flat_learner(model.embed_dim, action_dim, td3)
        _, hist = train_td3_env(
            env, flat, td3, steps=config.steps, seed=seed, eval_env=eval_env,
            eval_every=config.eval_every, eval_episodes=config.eval_episodes,
        )  # fmt: skip
        return {**out, **curve_metrics(hist.eval_steps, hist.eval_returns)}
    finally:
        env.close()
        eval_env.close()


def run_cell(config: DynEPixelsConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train one method's representation (if any) and TD3 on one task with one seed."""
    task, method = str(cell.params["task"]), str(cell.params["method"])
    if task not in ENV_IDS or method not in METHODS:
        raise InputError(f"cell.params: unknown task {task!r} or method {method!r}")
    base: Metrics = {"task": task, "method": method}
    try:
        metrics = _run_method(config, task, method, cell.seed, workdir)
    except RuntimeError as err:  # no GL backend: the cell cannot run on this machine
        if "renderer" not in str(err):
            raise
        return {**base, "rendering_available": 0.0, "render_error": str(err)}
    return {**base, "rendering_available": 1.0, **metrics}


# ---------------------------------------------------------------- claims


def final_stats(
    metrics: dict[str, Metrics], task: str, method: str, n_boot: int = 1000
) -> tuple[float, float, float, int]:
    """``(mean, ci_low, ci_high, seeds)`` of the final evaluation return over seeds
    (95% percentile bootstrap; ``nan`` and 0 seeds when the method has no run)."""
    from frugalrl.represent.measures import mean_curve_ci

    vals = np.asarray(
        [
            float(m["final_return"])
            for m in metrics.values()
            if m.get("task") == task and m.get("method") == method and "final_return" in m
        ],
        np.float64,
    )
    if vals.size == 0:
        return float("nan"), float("nan"), float("nan"), 0
    lo, hi = mean_curve_ci(vals[None, :], n_boot=n_boot, seed=0)[0]
    return float(vals.mean()), float(lo), float(hi), int(vals.size)


def compare(
    config: DynEPixelsConfig,
    metrics: dict[str, Metrics],
    comparisons: tuple[tuple[str, str, str], ...],
) -> tuple[bool, list[str], list[str], dict[str, float]]:
    """Check ``better RULE worse`` on the seed means of every task of the run.

    A comparison is tested when both its methods have all ``config.seeds`` seeds on every
    task; untested ones are reported, never counted as holding.

    Args:
      config: the run's config (tasks, seeds, n_boot).
      metrics: every cell's metrics.
      comparisons: ``(better, ">" | ">=", worse)`` method triples.

    Returns:
      ``(holds, tested, untested, evidence)``: ``holds`` when at least one comparison was
      tested and every tested one holds on every task; ``tested`` / ``untested`` name the
      comparisons (``"BETTER RULE WORSE"``); evidence has ``TASK/METHOD/mean|ci_low|ci_high``,
      ``TASK/BETTER-vs-WORSE`` (1/0), ``missing:METHOD`` for methods without complete
      runs, ``comparisons_tested`` and ``comparisons_total``.
    """
    names = sorted({m for b, _, w in comparisons for m in (b, w)}, key=METHODS.index)
    evidence: dict[str, float] = {"seeds": float(config.seeds)}
    complete = dict.fromkeys(names, True)
    stats = {}
    for task in config.tasks:
        for m in names:
            mean, lo, hi, n = stats[task, m] = final_stats(metrics, task, m, config.n_boot)
            if n == 0 or n < config.seeds:
                complete[m] = False
                continue
            evidence.update({f"{task}/{m}/mean": mean, f"{task}/{m}/ci_low": lo})
            evidence[f"{task}/{m}/ci_high"] = hi
    evidence.update({f"missing:{m}": 1.0 for m, ok in complete.items() if not ok})
    holds, tested, untested = True, [], []
    for better, rule, worse in comparisons:
        label = f"{better} {rule} {worse}"
        if not (complete[better] and complete[worse]):
            untested.append(label)
            continue
        tested.append(label)
        for task in config.tasks:
            b, w = stats[task, better][0], stats[task, worse][0]
            ok = bool(b >= w) if rule == ">=" else bool(b > w)  # False on nan
            evidence[f"{task}/{better}-vs-{worse}"] = float(ok)
            holds = holds and ok
    evidence["comparisons_tested"] = float(len(tested))
    evidence["comparisons_total"] = float(len(comparisons))
    return bool(tested and holds), tested, untested, evidence


def _seed_finals(metrics: dict[str, Metrics], task: str, method: str) -> dict[int, float]:
    """``{seed: final return}`` of one method on one task (seed read from the cell id)."""
    return {
        int(cid.rsplit("-seed", 1)[1]): float(m["final_return"])
        for cid, m in metrics.items()
        if m.get("task") == task and m.get("method") == method and "final_return" in m
        and "-seed" in cid
    }  # fmt: skip


def decision(
    config: DynEPixelsConfig,
    metrics: dict[str, Metrics],
    comparisons: tuple[tuple[str, str, str], ...],
    tested: list[str],
    untested: list[str],
) -> tuple[bool, str, dict[str, float]]:
    """``(decisive, why, intervals)`` of the tested comparisons, paired by seed, per task.

    Untested comparisons are open: with any, the claim can be decided only against.
    """
    if not tested:
        return False, "no comparison of this claim ran completely", {}
    parts = []
    for better, rule, worse in comparisons:
        if f"{better} {rule} {worse}" not in tested:
            continue
        for task in config.tasks:
            b, w = _seed_finals(metrics, task, better), _seed_finals(metrics, task, worse)
            seeds = sorted(set(b) & set(w))
            parts.append(
                paired_difference(
                    f"{task}/{better}-minus-{worse}", [b[s] for s in seeds], [w[s] for s in seeds]
                )
            )
    decisive, why, intervals = decide(parts)
    against = decisive and not all(p.holds for p in parts)
    if untested and not against:
        return False, f"not run: {'; '.join(untested)} (and: {why})", intervals
    return decisive, why, intervals


THESIS = {
    "dyne-pixels-ranking": (
        "Fig 5.6, 8 seeds per task: TD3 from pixels diverges on all three tasks, VAE and "
        "DARLA learn gradually at best, S-DynE and S-Deterministic far better, SA-DynE "
        "best, nearly TD3 from states (curves only; no number in the text)"
    ),
    "dyne-beats-deterministic": (
        "Fig 5.6: S-DynE and SA-DynE outperform their deterministic ablations (curves only; "
        "no number in the text)"
    ),
}
"""What the thesis shows for each claim."""


def _note(tested: list[str], untested: list[str]) -> str:
    if not untested:
        return ""
    if not tested:
        return " NOT TESTED in this run: none of its methods' comparisons ran completely."
    return (
        f" Tested on {len(tested)} of {len(tested) + len(untested)} comparisons "
        f"({'; '.join(tested)}); not run: {'; '.join(untested)}."
    )


def claims(config: DynEPixelsConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 5.6: SA-DynE >= S-DynE > VAE and pixel TD3; DynE beats its deterministic ablations."""
    tasks = ", ".join(config.tasks)
    rendered = [float(m.get("rendering_available", 0.0)) for m in metrics.values()]
    render_ok = float(bool(rendered) and min(rendered) == 1.0)
    what = f"mean final evaluation return over {config.seeds} seed(s) after {config.steps} steps"
    out = []
    for claim_id, comparisons, text in (
        (
            "dyne-pixels-ranking",
            RANKING,
            "SA-DynE >= S-DynE > VAE and S-DynE > TD3 on raw pixels",
        ),
        (
            "dyne-beats-deterministic",
            ABLATIONS,
            "S-DynE > S-Deterministic and SA-DynE > SA-Deterministic (the same models "
            "without noise or KL)",
        ),
    ):
        ok, tested, untested, ev = compare(config, metrics, comparisons)
        ev["rendering_available"] = render_ok
        decisive, why, intervals = decision(config, metrics, comparisons, tested, untested)
        out.append(
            Claim(
                id=claim_id,
                statement=(
                    f"TD3 from pixels on {tasks}: {text} ({what}; §5.6.2, Fig 5.6)."
                    + _note(tested, untested)
                ),
                reproduced=ok,
                evidence=ev | intervals,
                decisive=decisive,
                why=why,
                thesis=THESIS[claim_id],
            )
        )
    return out


# ---------------------------------------------------------------- plot


def plots(config: DynEPixelsConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Fig 5.6: per task, each method's mean evaluation curve with a 95% bootstrap band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from frugalrl.represent.measures import mean_curve_ci

    tasks = [
        t
        for t in config.tasks
        if any("eval_return" in m and m.get("task") == t for m in metrics.values())
    ]
    if not tasks:
        return []
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.4 * len(tasks), 3.3), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for i, method in enumerate(METHODS):
            runs = [
                m
                for m in metrics.values()
                if m.get("task") == task and m.get("method") == method and "eval_return" in m
            ]
            if not runs:
                continue
            n = min(len(m["eval_return"]) for m in runs)
            arr = np.asarray([np.asarray(m["eval_return"][:n], float) for m in runs]).T
            x = np.asarray(runs[0]["eval_step"][:n])
            ci = mean_curve_ci(arr, n_boot=config.n_boot, seed=0)
            ax.plot(x, arr.mean(1), color=f"C{i}", lw=2, label=method)
            ax.fill_between(x, ci[:, 0], ci[:, 1], color=f"C{i}", alpha=0.2)
        ax.set_title(task)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation return")
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(outdir) / "dyne_pixels_curves.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return [path]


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
