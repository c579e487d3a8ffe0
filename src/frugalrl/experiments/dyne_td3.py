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
(:func:`frugalrl.core.io.exclusive_lock`): the first DynE cell of a ``(family, k,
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
λ = 1e-4 of :class:`~frugalrl.dyne.DecoderConfig`: their penalty is the norm summed over
a batch of 128 plans while the reconstruction term is averaged over batch and
dimensions, i.e. λ = 1e-4 · 128 · z_a in frugalrl's per-plan units (0.0256 on the
Reacher family). With the literal 1e-4 the decoded plans of every z keep about
random-action norm (``||a||^2`` about 0.7 per step, so ReacherVertical's action penalty
alone costs about 70 per 100-step episode whatever DynE-TD3 does; ``norm_weight`` sets
it).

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
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium
import jax
import numpy as np
from gymnasium import spaces

from frugalrl.agents.td3.config import TD3Config
from frugalrl.core.errors import InputError
from frugalrl.core.io import exclusive_lock
from frugalrl.runner.evidence import Part, compare, decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

ENV_IDS: dict[str, str] = {
    "ReacherVertical": "frugalrl/ReacherVertical-v0",
    "ReacherTurn": "frugalrl/ReacherTurn-v0",
    "ReacherPush": "frugalrl/ReacherPush-v0",
    "Pusher": "Pusher-v5",
    "Striker": "frugalrl/Striker-v0",
    "Thrower": "frugalrl/Thrower-v0",
}
"""Task name -> the Gymnasium id it runs on."""

FAMILIES: dict[str, tuple[str, ...]] = {
    "reacher": ("ReacherVertical", "ReacherTurn", "ReacherPush"),
    "7dof": ("Pusher", "Striker", "Thrower"),
}
"""Family -> its tasks, the source (simplest) task first (App. 5.A)."""

METHODS = ("dyne-td3", "td3")
"""The two methods compared in every task."""


def family_of(task: str) -> str:
    """The family a task belongs to.

    Raises:
      InputError: unknown task.
    """
    for family, tasks in FAMILIES.items():
        if task in tasks:
            return family
    raise InputError(f"task: unknown task {task!r}; known: {tuple(ENV_IDS)}")


AUTHORS_NORM_WEIGHT = 1e-4
"""λ of eq. 5.4 in the authors' code , on a norm summed over the batch."""
AUTHORS_BATCH = 128
"""The authors' decoder batch size."""


@dataclass(frozen=True)
class EmbeddingConfig:
    """How the DynE action space of a family is trained (App. 5.B)."""

    data_steps: int = 4_000
    """Uniform-random-policy steps on the source task (thesis: 100K)."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden widths of encoder, predictor and decoder (thesis: 400, 400)."""
    model_steps: int = 1_200
    """Adam updates of the DynE model."""
    decoder_steps: int = 1_000
    """Adam updates of the decoder (eq. 5.4)."""
    learning_rate: float = 1e-3
    """Adam step size of both (thesis: 1e-4)."""
    norm_weight: float | None = None
    """λ of the decoder's action-norm penalty (eq. 5.4) in
    :func:`~frugalrl.dyne.decoder_loss`'s units; ``None``: ``1e-4 · 128 · z_a``, the
    weight the authors' code applies (λ = 1e-4 on the norm SUMMED over a batch of 128,
    against a reconstruction error AVERAGED over batch and the z_a dimensions)."""


PAPER_EMBEDDING = EmbeddingConfig(
    data_steps=100_000,
    hidden=(400, 400),
    model_steps=50_000,
    decoder_steps=20_000,
    learning_rate=1e-4,
)
"""App. 5.B's DynE training: 100K random steps, 400-unit networks, Adam 1e-4."""


@dataclass(frozen=True)
class TD3Settings:
    """The TD3 hyperparameters shared by TD3 and DynE-TD3 (App. 5.B: the TD3 defaults)."""

    preset: str = "quick"
    """``frugalrl.dyne.DYNE_TD3_PRESETS`` entry: ``paper`` = the TD3 code's defaults."""
    hidden: tuple[int, ...] | None = None
    """Actor and critic widths; ``None`` keeps the preset's."""
    warmup_steps: int | None = None
    """Random-action steps before learning; ``None`` keeps the preset's."""
    batch_size: int | None = None
    """Minibatch size; ``None`` keeps the preset's."""


def td3_config(settings: TD3Settings) -> TD3Config:
    """The :class:`TD3Config` of ``settings`` (same object for both methods)."""
    from frugalrl.dyne import DYNE_TD3_PRESETS

    if settings.preset not in DYNE_TD3_PRESETS:
        raise InputError(
            f"td3.preset: must be one of {sorted(DYNE_TD3_PRESETS)}, got {settings.preset!r}"
        )
    cfg = DYNE_TD3_PRESETS[settings.preset]
    changes: dict[str, Any] = {}
    if settings.hidden is not None:
        changes.update(actor_hidden=tuple(settings.hidden), critic_hidden=tuple(settings.hidden))
    if settings.warmup_steps is not None:
        changes["warmup_steps"] = int(settings.warmup_steps)
    if settings.batch_size is not None:
        changes["batch_size"] = int(settings.batch_size)
    return dataclasses.replace(cfg, **changes)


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
    return [
        Cell(
            id=f"{task}-{method}-seed{s}",
            params={"task": task, "method": method, "family": family_of(task)},
            seed=s,
        )
        for s in range(config.seeds)
        for task in config.tasks
        for method in METHODS
    ]


class JointState(gymnasium.ObservationWrapper):  # type: ignore[type-arg]
    """Observation = every joint angle and velocity ``[qpos, qvel]`` (DynE's state, App. 5.B)."""

    def __init__(self, env: gymnasium.Env) -> None:  # type: ignore[type-arg]
        super().__init__(env)
        data = env.unwrapped.data  # type: ignore[attr-defined]
        n = int(data.qpos.shape[0] + data.qvel.shape[0])
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)

    def observation(self, observation: Any) -> np.ndarray:
        """``[qpos, qvel]`` of the simulator after the step."""
        data = self.env.unwrapped.data  # type: ignore[attr-defined]
        return np.concatenate([data.qpos, data.qvel]).astype(np.float32)


def _embedding_hash(embedding: EmbeddingConfig, source: str, k: int, seed: int) -> str:
    what = {"embedding": dataclasses.asdict(embedding), "source": source, "k": k, "seed": seed}
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:12]


def decoder_norm_weight(embedding: EmbeddingConfig, embed_dim: int) -> float:
    """λ of the decoder: ``embedding.norm_weight`` or the authors' ``1e-4 · 128 · z_a``."""
    if embedding.norm_weight is not None:
        return float(embedding.norm_weight)
    return AUTHORS_NORM_WEIGHT * AUTHORS_BATCH * int(embed_dim)


def train_family_embedding(embedding: EmbeddingConfig, source: str, k: int, seed: int) -> Any:
    """Train a DynE action space on uniform-random data of the task ``source``.

    Args:
      embedding: training sizes.
      source: task name (:data:`ENV_IDS`) whose random-policy data is used.
      k: plan length.
      seed: seeds the data collection and both trainings.

    Returns:
      The :class:`~frugalrl.dyne.ActionEmbedding`.
    """
    from frugalrl.dyne import (
        DecoderConfig,
        DynEConfig,
        collect_random_windows,
        train_decoder,
        train_dyne,
    )
    from frugalrl.envs import make_env

    env = JointState(make_env(ENV_IDS[source]))
    try:
        data = collect_random_windows(env, num_steps=embedding.data_steps, k=k, seed=seed)
    finally:
        env.close()
    key_model, key_dec = jax.random.split(jax.random.key(seed))
    hidden = tuple(int(h) for h in embedding.hidden)
    lr = float(embedding.learning_rate)
    model, _ = train_dyne(
        data, key_model, DynEConfig(hidden=hidden, steps=embedding.model_steps, learning_rate=lr)
    )
    dec_cfg = DecoderConfig(
        hidden=hidden,
        steps=embedding.decoder_steps,
        learning_rate=lr,
        norm_weight=decoder_norm_weight(embedding, model.embed_dim),
        batch_size=AUTHORS_BATCH,
    )
    emb, _ = train_decoder(model, data, key_dec, dec_cfg)
    return emb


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
    from frugalrl.dyne import load_embedding, save_embedding

    source = FAMILIES[family][0]
    digest = _embedding_hash(embedding, source, k, seed)
    folder = Path(cache_root) / f"{family}-k{k}-seed{seed}-{digest}"
    folder.mkdir(parents=True, exist_ok=True)
    with exclusive_lock(folder / ".lock"):
        if (folder / "embedding.json").is_file():
            return load_embedding(folder), True
        emb = train_family_embedding(embedding, source, k, seed)
        save_embedding(folder, emb)
        return emb, False


def cache_root(config: Any, workdir: Path) -> Path:
    """Where embeddings are cached: ``config.embedding_dir`` or beside the cell folders."""
    if config.embedding_dir is not None:
        return Path(config.embedding_dir)
    return Path(workdir).parent / "_dyne_embeddings"


def curve_metrics(steps: Any, returns: Any) -> Metrics:
    """Learning-curve metrics: the curve, its AUC (mean evaluation return) and final return.

    Args:
      steps: ``(V,)`` environment steps of the evaluations.
      returns: ``(V,)`` mean evaluation returns.

    Returns:
      ``eval_step``, ``eval_return`` (lists), ``auc``, ``final_return``.
    """
    r = np.asarray(returns, np.float64)
    if r.size == 0:
        raise InputError("returns: the run made no evaluation")
    return {
        "eval_step": [int(s) for s in np.asarray(steps)],
        "eval_return": [float(v) for v in r],
        "auc": float(r.mean()),
        "final_return": float(r[-1]),
    }


def run_dyne_td3(config: Any, task: str, k: int, seed: int, workdir: Path) -> Metrics:
    """Train DynE-TD3 on ``task`` in its family's (cached) action space; curve metrics."""
    from frugalrl.dyne import train_dyne_td3
    from frugalrl.envs import make_env

    family = family_of(task)
    emb, cached = family_embedding(config.embedding, family, k, seed, cache_root(config, workdir))
    env, eval_env = make_env(ENV_IDS[task]), make_env(ENV_IDS[task])
    try:
        _, hist = train_dyne_td3(
            env,
            emb,
            seed,
            td3_config(config.td3),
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


def _mean_of(metrics: dict[str, Metrics], task: str, method: str, name: str) -> float:
    vals = [
        float(m[name])
        for m in metrics.values()
        if m.get("task") == task and m.get("method") == method
    ]
    return float(np.mean(vals)) if vals else float("nan")


def _count(metrics: dict[str, Metrics], task: str, method: str) -> int:
    return sum(1 for m in metrics.values() if m.get("task") == task and m.get("method") == method)


def relative_gain(auc_dyne: float, auc_td3: float) -> float:
    """``(AUC_DynE - AUC_TD3) / |AUC_TD3|`` (nan when TD3's AUC is 0 or missing)."""
    if not np.isfinite(auc_dyne) or not np.isfinite(auc_td3) or auc_td3 == 0:
        return float("nan")
    return float((auc_dyne - auc_td3) / abs(auc_td3))


def _per_seed(metrics: dict[str, Metrics], task: str, method: str) -> dict[int, float]:
    """``{seed: AUC}`` of one method on one task (the seed read from the cell id)."""
    out = {}
    for cid, m in metrics.items():
        if m.get("task") == task and m.get("method") == method and "-seed" in cid:
            out[int(cid.rsplit("-seed", 1)[1])] = float(m["auc"])
    return out


def seed_gains(metrics: dict[str, Metrics], task: str) -> dict[int, float]:
    """``{seed: (AUC_DynE - AUC_TD3) / |mean AUC_TD3|}`` over the seeds both methods ran.

    The mean over seeds is :func:`relative_gain` of the mean AUCs; ``nan`` values when
    TD3's mean AUC is 0 or missing.
    """
    dyne, td3 = _per_seed(metrics, task, "dyne-td3"), _per_seed(metrics, task, "td3")
    scale = abs(float(np.mean(list(td3.values())))) if td3 else float("nan")
    ok = np.isfinite(scale) and scale > 0
    return {s: (dyne[s] - td3[s]) / scale if ok else float("nan") for s in dyne if s in td3}


def _faster_parts(metrics: dict[str, Metrics], tasks: list[str]) -> list[Part]:
    parts = []
    for t in tasks:
        dyne, td3 = _per_seed(metrics, t, "dyne-td3"), _per_seed(metrics, t, "td3")
        seeds = sorted(set(dyne) & set(td3))
        a, b = [dyne[s] for s in seeds], [td3[s] for s in seeds]
        parts.append(compare(f"{t}:auc_dyne_td3_minus_td3", a, b))
    return parts


def _grows_parts(metrics: dict[str, Metrics], source: str, harder: list[str]) -> list[Part]:
    src = seed_gains(metrics, source)
    parts = []
    for t in harder:
        gain = seed_gains(metrics, t)
        both = sorted(set(gain) & set(src))
        parts.append(part(f"{t}:relative_auc_gain", list(gain.values()), 0.0, True))
        parts.append(
            part(
                f"{t}_minus_{source}:relative_auc_gain",
                [gain[s] - src[s] for s in both],
                0.0,
                True,
            )
        )
    return parts


THESIS_FASTER = (
    "Fig 5.5, mean of 8 seeds with bootstrapped 95% intervals: on every task TD3 learns "
    "faster with the DynE action space than with raw actions (curves only; no number in "
    "the text)"
)
THESIS_GROWS = (
    "§5.6.1, Fig 5.5: 'the gains from DynE increase as the tasks become harder' (curves "
    "only; no number in the text)"
)


def claims(config: DynETD3ExpConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 5.5, per family: DynE-TD3 learns faster on every task; the gain grows with difficulty."""
    out = []
    for family, order in FAMILIES.items():
        tasks = [t for t in order if t in config.tasks]
        if not tasks:
            continue
        evidence: dict[str, float] = {"seeds": float(config.seeds)}
        faster, complete = True, True
        gains: dict[str, float] = {}
        for t in tasks:
            dyne, td3 = _mean_of(metrics, t, "dyne-td3", "auc"), _mean_of(metrics, t, "td3", "auc")
            complete &= all(_count(metrics, t, m) == config.seeds for m in METHODS)
            faster &= bool(dyne > td3)  # False when either is nan
            gains[t] = relative_gain(dyne, td3)
            evidence.update(
                {
                    f"{t}:auc_dyne_td3": dyne,
                    f"{t}:auc_td3": td3,
                    f"{t}:auc_gain": dyne - td3,
                    f"{t}:relative_auc_gain": gains[t],
                    f"{t}:final_dyne_td3": _mean_of(metrics, t, "dyne-td3", "final_return"),
                    f"{t}:final_td3": _mean_of(metrics, t, "td3", "final_return"),
                }
            )
        names = ", ".join(tasks)
        f_decisive, f_why, f_ci = decide(_faster_parts(metrics, tasks))
        out.append(
            Claim(
                id=f"dyne-td3-faster-{family}",
                statement=(
                    f"TD3 learns faster with the DynE action space (trained once on "
                    f"{order[0]}, transferred) than with raw actions on every task of the "
                    f"{family} family run here ({names}): higher area under the evaluation "
                    f"curve over {config.steps} steps, mean over {config.seeds} seed(s) "
                    "(§5.6.1, Fig 5.5)."
                ),
                reproduced=complete and faster,
                evidence={**evidence, **f_ci},
                decisive=f_decisive,
                why=f_why,
                thesis=THESIS_FASTER,
            )
        )
        harder = [t for t in tasks if t != order[0]]
        if order[0] in tasks and harder:
            src = gains[order[0]]
            # a smaller loss is no gain: the harder tasks' gains must also be positive
            grows = all(bool(gains[t] > max(src, 0.0)) for t in harder)  # False on nan
            g_decisive, g_why, g_ci = decide(_grows_parts(metrics, order[0], harder))
            out.append(
                Claim(
                    id=f"dyne-gain-grows-{family}",
                    statement=(
                        "The gains from DynE increase as the tasks become harder: the AUC "
                        "gain of DynE-TD3 over TD3 relative to TD3's AUC, (AUC_DynE - "
                        f"AUC_TD3) / |AUC_TD3|, is positive on {', '.join(harder)} and larger "
                        f"there than on the source task {order[0]} (§5.6.1, Fig 5.5)."
                    ),
                    reproduced=complete and grows,
                    evidence={
                        f"{t}:{name}": evidence[f"{t}:{name}"]
                        for t in tasks
                        for name in ("relative_auc_gain", "auc_gain")
                    }
                    | g_ci,
                    decisive=g_decisive,
                    why=g_why,
                    thesis=THESIS_GROWS,
                )
            )
    return out


def plot_curves(
    metrics: dict[str, Metrics], tasks: list[str], methods: tuple[str, ...], path: Path
) -> Path:
    """One panel per task: each method's mean evaluation curve over seeds, seeds faint."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(tasks), figsize=(4.2 * len(tasks), 3.2), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for i, method in enumerate(methods):
            runs = [
                m for m in metrics.values() if m.get("task") == task and m.get("method") == method
            ]
            if not runs:
                continue
            colour = f"C{i}"
            for m in runs:
                ax.plot(m["eval_step"], m["eval_return"], color=colour, alpha=0.25, lw=1)
            n = min(len(m["eval_return"]) for m in runs)
            mean = np.mean([np.asarray(m["eval_return"][:n]) for m in runs], axis=0)
            ax.plot(runs[0]["eval_step"][:n], mean, color=colour, lw=2, label=method)
        ax.set_title(task)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation return")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def plots(config: DynETD3ExpConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Fig 5.5: learning curves of DynE-TD3 and TD3 on every task."""
    tasks = [t for t in config.tasks if any(m.get("task") == t for m in metrics.values())]
    if not tasks:
        return []
    return [plot_curves(metrics, tasks, METHODS, Path(outdir) / "dyne_td3_curves.png")]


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
