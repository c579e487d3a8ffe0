"""``dyne-td3`` (thesis §5.6.1, Fig 5.5): TD3 learns faster in a transferred DynE action space.

Per task family the DynE action space (eq. 5.1-5.4) is trained ONCE per seed, on
uniform-random-policy data of the family's simplest task (ReacherVertical for the
Reacher family, Pusher for the 7-DoF family; App. 5.A) with the joint angles and
velocities as the state (App. 5.B), and transferred unchanged to every task of the
family. Each cell ``(task, method, seed)`` trains either DynE-TD3 (§5.3.2,
:func:`frugalrl.dyne.train_dyne_td3`) in that action space or plain TD3
(:func:`frugalrl.loop.train`) on raw actions, with the SAME TD3 hyperparameters, and
records the deterministic evaluation return every ``eval_every`` environment steps.

The embedding is shared between cells through a file-locked cache folder
(:func:`frugalrl.dyne.source_embedding.cached_embedding`): the first DynE cell of a ``(family, k,
seed)`` trains and saves it (:func:`frugalrl.dyne.save_embedding`), the others load it.
The folder is ``config.embedding_dir`` or, by default, ``_dyne_embeddings`` beside the
cell folders of the run (``DIR/cells/_dyne_embeddings``); its name carries a hash of
everything the embedding depends on, so a changed config never reuses a stale one.

Two claims per family, each from the mean over seeds:

* ``dyne-td3-faster-<family>`` — "across all the environments, TD3 learns faster with
  the DynE action space than with the raw actions" (Fig 5.5): on every task of the
  family, DynE-TD3's area under the learning curve (the mean evaluation return over
  training, evaluations ``eval_every`` steps apart) is higher than TD3's.
* ``dyne-gain-grows-<family>`` — "the gains from DynE increase as the tasks become
  harder" (§5.6.1): the AUC gain relative to TD3, ``(AUC_DynE - AUC_TD3) / |AUC_TD3|``,
  is positive on every harder task and larger there than on the source task (a
  smaller loss is not a gain). Rewards of the tasks differ
  in scale (Turn and Push weight distances by 10), so the gain is read relative to
  TD3's AUC; the absolute gains are reported beside it.

Whether a run decides a claim (``decisive``) comes from per-seed values paired by seed
(:mod:`frugalrl.runner.evidence`): ``faster`` from each task's ``AUC_DynE - AUC_TD3``;
``grows`` from each seed's relative gain ``(AUC_DynE - AUC_TD3) / |mean AUC_TD3|`` (the
denominator is the task's mean over seeds, so the mean of the per-seed gains is the gain
the claim reads; its interval treats that mean as fixed), on each harder task against 0
and against the source task's gain. A claim is decided when every such 95% bootstrap
interval over >= 5 seeds lies on the claimed side, or one lies wholly on the other.

The decoder's action-norm weight follows the authors' code rather than the literal
λ = 1e-4 of :class:`~frugalrl.dyne.DecoderConfig` (1e-4 · 128 · z_a, 0.0256 on the
Reacher family; :func:`~frugalrl.dyne.source_embedding.decoder_norm_weight`). With the
literal 1e-4 the decoded plans of every z keep about random-action norm (``||a||^2``
about 0.7 per step, so ReacherVertical's action penalty alone costs about 70 per
100-step episode whatever DynE-TD3 does; ``norm_weight`` sets it).

At quick scale both claims fail from a budget effect (docs/experiments.md): right after
the random steps the actor drives ``π(s)`` to the corners of the embedded box, beyond
the embedding's data, where decoded plans are large and the action penalty dominates;
the policy recovers by about 2.4k steps and from there does as well as TD3 or better,
but the area under a 2k-step curve is decided by that transient.

Departures: App. 5.B uses k = 8 for Thrower (the Pusher embedding is then trained with
k = 8 too: ``k_overrides``). The text does not give Fig 5.5's training length; paper
scale trains 1M steps per task (Fig 5.9's budget on ReacherPush). Only TD3 and DynE-TD3
are run (Fig 5.5's SAC, SAC-LSP and PPO baselines are not part of the claim).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from frugalrl.core.errors import InputError
from frugalrl.dyne.curves import curve_metrics
from frugalrl.dyne.families import FAMILIES, family_of
from frugalrl.dyne.families import TASK_IDS as ENV_IDS
from frugalrl.dyne.source_embedding import (
    PAPER_EMBEDDING,
    EmbeddingConfig,
    cached_embedding,
    config_digest,
    train_source_embedding,
)
from frugalrl.dyne.td3 import authors_target_smoothing, check_target_smoothing
from frugalrl.dyne.td3_settings import TD3Settings, td3_config
from frugalrl.experiments._dyne_td3_claims import METHODS, claims
from frugalrl.experiments._dyne_td3_plots import plot_curves as plot_curves  # for dyne-k
from frugalrl.experiments._dyne_td3_plots import plots
from frugalrl.runner.experiment import SCALES, Cell, Experiment, Metrics


@dataclass(frozen=True)
class DynETD3ExpConfig:
    """Config of the DynE-TD3 vs TD3 experiment (Fig 5.5)."""

    seeds: int = 1
    """Seeds per (task, method); one embedding per (family, seed)."""
    tasks: tuple[str, ...] = ("ReacherVertical", "ReacherTurn")
    """Tasks to run (names of :data:`ENV_IDS`)."""
    steps: int = 2_000
    """Environment steps of policy training per cell (thesis: x axis of Fig 5.5)."""
    eval_every: int = 400
    """Steps between deterministic evaluations."""
    eval_episodes: int = 5
    """Episodes per evaluation."""
    k: int = 4
    """Raw actions per DynE action (App. 5.B)."""
    k_overrides: tuple[tuple[str, int], ...] = (("Thrower", 8),)
    """Per-task k (App. 5.B: k = 8 on Thrower)."""
    embedding: EmbeddingConfig = field(default_factory=EmbeddingConfig)
    """How each family's action space is trained."""
    td3: TD3Settings = field(default_factory=lambda: TD3Settings(warmup_steps=400))
    """TD3 hyperparameters of both methods."""
    embedding_dir: str | None = None
    """Embedding cache; ``None``: ``_dyne_embeddings`` beside the run's cell folders."""
    methods: tuple[str, ...] = METHODS
    """Methods to run, a subset of ``("dyne-td3", "td3")``; the claims need both."""
    target_smoothing: str = "td3"
    """DynE-TD3's target-policy smoothing: ``"td3"`` (TD3's noise in ``u`` units) or
    ``"authors"`` (their code's, :func:`~frugalrl.dyne.authors_target_smoothing`)."""


def make_config(scale: str) -> DynETD3ExpConfig:
    """Quick: ReacherVertical and ReacherTurn, 1 seed, 2k steps, 64-64 networks.

    Standard: ReacherVertical (the source task) and ReacherPush (the family's hardest
    task, Fig 5.9's), 5 seeds, 100k steps per cell with the TD3 code's defaults (400-300
    networks, 10k random steps, batch 100) and App. 5.B's embedding, evaluations every 5k
    steps over 10 episodes. It departs from paper in the budget (100k steps, not 1M), the
    seeds (5, not 8) and the tasks (no ReacherTurn, no 7-DoF family): those are what fit
    about 2.5 hours on 2 cores. Timed on one core (CPU seconds, ReacherVertical, 4k -> 10k
    steps): DynE-TD3 4.6 ms and TD3 6.1 ms per environment step, an embedding about
    200 s; so about 12,000 CPU-seconds, 1.7 hours on 2 workers. TD3 learns ReacherVertical
    well inside the budget; on ReacherPush it did not learn in a 40k-step probe (64-64
    networks), and Fig 5.5's budget is longer than 100k (its note: shifting the DynE-TD3
    curves by 100K steps leaves the ordering unchanged on every task but ReacherVertical),
    so the Push half of each claim may stay undecided.

    Paper: all six tasks, 8 seeds (Fig 5.5), 1M steps, the TD3 code's defaults
    (400-300 networks, 10k random steps), the embedding of App. 5.B (100K random steps,
    400-400 networks, Adam 1e-4).

    Raises:
      InputError: unknown scale.
    """
    if scale not in SCALES:
        raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")
    if scale == "paper":
        return DynETD3ExpConfig(
            seeds=8,
            tasks=(*FAMILIES["reacher"], *FAMILIES["7dof"]),
            steps=1_000_000,
            eval_every=5_000,
            eval_episodes=10,
            embedding=PAPER_EMBEDDING,
            td3=TD3Settings(preset="paper"),
        )
    if scale == "standard":
        return DynETD3ExpConfig(
            seeds=5,
            tasks=("ReacherVertical", "ReacherPush"),
            steps=100_000,
            eval_every=5_000,
            eval_episodes=10,
            embedding=PAPER_EMBEDDING,
            td3=TD3Settings(preset="paper"),
        )
    return DynETD3ExpConfig()


def task_k(config: Any, task: str) -> int:
    """The plan length k used on ``task``."""
    return int(dict(config.k_overrides).get(task, config.k))


def cells(config: DynETD3ExpConfig) -> list[Cell]:
    """One cell per (task, method, seed); DynE-TD3 first, so the embedding is ready early."""
    if not config.tasks:
        raise InputError("config.tasks: must name at least one task")
    for task in config.tasks:
        family_of(task)
    unknown = [m for m in config.methods if m not in METHODS]
    if not config.methods or unknown or len(set(config.methods)) < len(config.methods):
        raise InputError(
            f"config.methods: must be distinct methods of {METHODS}, got {config.methods!r}"
        )
    check_target_smoothing(config.target_smoothing)
    return [
        Cell(
            id=f"{task}-{method}-seed{s}",
            params={"task": task, "method": method, "family": family_of(task)},
            seed=s,
        )
        for s in range(config.seeds)
        for task in config.tasks
        for method in METHODS
        if method in config.methods
    ]


def family_embedding(
    embedding: EmbeddingConfig,
    family: str,
    k: int,
    seed: int,
    cache_root: Path,
) -> tuple[Any, bool]:
    """The family's DynE action space for ``(k, seed)``: loaded from the cache or trained.

    Cells of one run take turns through a file lock, so it is trained once.

    Args:
      embedding: training sizes.
      family: a key of :data:`FAMILIES` (trained on its first task).
      k: plan length.
      seed: the seed.
      cache_root: folder holding one sub-folder per embedding.

    Returns:
      ``(embedding, was_cached)``.
    """
    from frugalrl.envs import make_env

    source = FAMILIES[family][0]
    what = {"embedding": dataclasses.asdict(embedding), "source": source, "k": k, "seed": seed}
    folder = Path(cache_root) / f"{family}-k{k}-seed{seed}-{config_digest(what)}"
    return cached_embedding(
        folder, lambda: train_source_embedding(embedding, make_env(ENV_IDS[source]), k, seed)
    )


def cache_root(config: Any, workdir: Path) -> Path:
    """Where embeddings are cached: ``config.embedding_dir`` or beside the cell folders."""
    if config.embedding_dir is not None:
        return Path(config.embedding_dir)
    return Path(workdir).parent / "_dyne_embeddings"


def run_dyne_td3(config: Any, task: str, k: int, seed: int, workdir: Path) -> Metrics:
    """Train DynE-TD3 on ``task`` in its family's (cached) action space; curve metrics."""
    from frugalrl.dyne import train_dyne_td3
    from frugalrl.envs import make_env

    family = family_of(task)
    emb, cached = family_embedding(config.embedding, family, k, seed, cache_root(config, workdir))
    td3 = td3_config(config.td3)
    if config.target_smoothing == "authors":  # checked with the grid, in cells()
        td3 = authors_target_smoothing(td3, k, emb.max_embedding)
    env, eval_env = make_env(ENV_IDS[task]), make_env(ENV_IDS[task])
    try:
        _, hist = train_dyne_td3(
            env,
            emb,
            seed,
            td3,
            config.steps,
            eval_env=eval_env,
            eval_every=config.eval_every,
            eval_episodes=config.eval_episodes,
        )
    finally:
        env.close()
        eval_env.close()
    return {
        **curve_metrics(hist.eval_steps, hist.eval_returns),
        "k": k,
        "embedding_cached": float(cached),
        "max_embedding": float(emb.max_embedding),
    }


def run_cell(config: DynETD3ExpConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train one method on one task with one seed; its evaluation curve, AUC, final return."""
    task, method = str(cell.params["task"]), str(cell.params["method"])
    base: Metrics = {"task": task, "method": method, "family": family_of(task)}
    if method == "dyne-td3":
        return {**base, **run_dyne_td3(config, task, task_k(config, task), cell.seed, workdir)}
    if method != "td3":
        raise InputError(f"cell.params: unknown method {method!r}; known: {METHODS}")
    from frugalrl.loop import train

    out = train(
        "td3",
        td3_config(config.td3),
        ENV_IDS[task],
        steps=config.steps,
        seed=cell.seed,
        eval_every=config.eval_every,
        eval_episodes=config.eval_episodes,
        progress=False,  # a runner cell: the runner draws its own bar over cells
        tensorboard=False,
    )
    return {**base, **curve_metrics(out["eval_step"], out["eval_return"])}


EXPERIMENT = Experiment(
    name="dyne-td3",
    summary="TD3 learns faster in a transferred DynE action space than in raw actions (Fig 5.5).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
