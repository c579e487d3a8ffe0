"""``dyne-k`` (thesis App. 5.C, Fig 5.9): DynE-TD3 on ReacherPush with varying k.

Per cell ``(k, seed)``: a DynE action space of k-step sequences is trained on
uniform-random data of ReacherVertical, the Reacher family's source task (as in Fig 5.5;
App. 5.C does not say which task Fig 5.9's embeddings were trained on), and DynE-TD3
(§5.3.2) is trained in it on ReacherPush. Embedding training and caching are those of
:mod:`frugalrl.experiments.dyne_td3` (one embedding per ``(k, seed)``, file-locked).

The thesis finds that "increased temporal abstraction improves performance up to a
point, beyond which the action space is no longer able to represent the optimal policy
and performance degrades", plotting the mean reward after training (1M steps, 4 seeds)
for k in {1, 2, 4, 8}. The claim ``intermediate-k-best``: the k with the highest final
evaluation return (mean over seeds) is neither the smallest nor the largest k of the
grid, i.e. performance rises and then falls. The area under each learning curve (mean
evaluation return over training: "learning speed") is reported beside it.

Whether a run decides it (``decisive``, :mod:`frugalrl.runner.evidence`): an interior k
beats an end k when the 95% bootstrap interval of their per-seed difference of final
returns (paired by seed) lies above 0. The claim is decided for when some interior k
beats both ends so, and decided against when every interior k is beaten so by one of
the ends.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.dyne.td3 import check_target_smoothing
from frugalrl.experiments.dyne_td3 import (
    PAPER_EMBEDDING,
    EmbeddingConfig,
    TD3Settings,
    family_of,
    plot_curves,
    run_dyne_td3,
)
from frugalrl.runner.evidence import Part, compare, decide
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

THESIS = (
    "Fig 5.9, ReacherPush, mean reward after 1M steps (min-max bars over 4 seeds) for k in "
    "{1, 2, 4, 8}: performance rises with k up to a point, then degrades (a figure; the "
    "text names no best k)"
)
"""What the thesis shows for the claim."""


@dataclass(frozen=True)
class DynEKConfig:
    """Config of the temporal-abstraction sweep (Fig 5.9)."""

    seeds: int = 1
    """Seeds per k (thesis: 4)."""
    task: str = "ReacherPush"
    """Task DynE-TD3 is trained on (a task of :data:`~frugalrl.experiments.dyne_td3.ENV_IDS`)."""
    ks: tuple[int, ...] = (1, 4, 8)
    """Plan lengths compared (thesis: 1, 2, 4, 8)."""
    steps: int = 1_200
    """Environment steps of DynE-TD3 training per cell (thesis: 1M)."""
    eval_every: int = 300
    """Steps between deterministic evaluations."""
    eval_episodes: int = 3
    """Episodes per evaluation."""
    embedding: EmbeddingConfig = field(
        default_factory=lambda: EmbeddingConfig(
            data_steps=3_000, model_steps=800, decoder_steps=800
        )
    )
    """How each k's action space is trained (on the family's source task)."""
    td3: TD3Settings = field(default_factory=lambda: TD3Settings(warmup_steps=300))
    """TD3 hyperparameters of DynE-TD3."""
    embedding_dir: str | None = None
    """Embedding cache; ``None``: ``_dyne_embeddings`` beside the run's cell folders."""
    target_smoothing: str = "td3"
    """DynE-TD3's target-policy smoothing: ``"td3"`` or ``"authors"``
    (:func:`~frugalrl.dyne.authors_target_smoothing`)."""


def make_config(scale: str) -> DynEKConfig:
    """Quick: k in {1, 4, 8}, 1 seed, 1.2k steps; paper: k in {1, 2, 4, 8}, 4 seeds, 1M steps.

    Standard: the thesis's grid k in {1, 2, 4, 8}, 5 seeds (paper: 4), 100k steps per cell
    (paper: 1M), the TD3 code's defaults (400-300 networks, 10k random steps) and App.
    5.B's embedding for every k, evaluations every 5k steps over 10 episodes. The budget
    is what fits about 2.5 hours on 2 cores: timed on one core (CPU seconds, ReacherPush,
    2k -> 6k steps) DynE-TD3 costs 5.0 ms per environment step at k = 1 and 2.5 ms at
    k = 8 (4.6 ms at k = 4), an embedding about 200 s; so about 8,500 s of training and
    4,000 s of embeddings (one per k and seed), 1.7 hours on 2 workers. Fig 5.9 reads
    the return after 1M steps, ten times this budget, so the run shows the ordering of k
    early in learning.

    Raises:
      InputError: unknown scale.
    """
    if scale not in SCALES:
        raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")
    if scale == "paper":
        return DynEKConfig(
            seeds=4,
            ks=(1, 2, 4, 8),
            steps=1_000_000,
            eval_every=5_000,
            eval_episodes=10,
            embedding=PAPER_EMBEDDING,
            td3=TD3Settings(preset="paper"),
        )
    if scale == "standard":
        return DynEKConfig(
            seeds=5,
            ks=(1, 2, 4, 8),
            steps=100_000,
            eval_every=5_000,
            eval_episodes=10,
            embedding=PAPER_EMBEDDING,
            td3=TD3Settings(preset="paper"),
        )
    return DynEKConfig()


def cells(config: DynEKConfig) -> list[Cell]:
    """One cell per (k, seed)."""
    family_of(config.task)
    if not config.ks:
        raise InputError("config.ks: must hold at least one k")
    for k in config.ks:
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise InputError(f"config.ks: every k must be an integer >= 1, got {k!r}")
    if len(set(config.ks)) != len(config.ks):
        raise InputError(f"config.ks: repeated k in {config.ks}")
    check_target_smoothing(config.target_smoothing)
    return [
        Cell(id=f"k{k}-seed{s}", params={"k": k}, seed=s)
        for k in config.ks
        for s in range(config.seeds)
    ]


def run_cell(config: DynEKConfig, cell: Cell, workdir: Path) -> Metrics:
    """DynE-TD3 with the cell's k on the task; its evaluation curve, AUC and final return."""
    k = int(cell.params["k"])
    metrics = run_dyne_td3(config, config.task, k, cell.seed, workdir)
    return {**metrics, "task": config.task, "method": f"k={k}"}


def _per_k(metrics: dict[str, Metrics], k: int, name: str) -> list[float]:
    return [float(m[name]) for m in metrics.values() if int(m.get("k", -1)) == k]


def _by_seed(metrics: dict[str, Metrics], k: int) -> dict[int, float]:
    """``{seed: final return}`` of one k (the seed read from the cell id ``k{k}-seed{s}``)."""
    return {
        int(cid.rsplit("-seed", 1)[1]): float(m["final_return"])
        for cid, m in metrics.items()
        if int(m.get("k", -1)) == k and "-seed" in cid
    }


def decision(
    metrics: dict[str, Metrics], ks: list[int], means: dict[int, float]
) -> tuple[bool, str, dict[str, float]]:
    """``(decisive, why, intervals)`` of "an interior k beats both ends" (paired by seed).

    For it: some interior k beats both ends with both intervals above 0. Against: every
    interior k is beaten by an end with an interval below 0.
    """
    if len(ks) < 3:
        return False, "fewer than 3 values of k: no interior k to test", {}
    finals = {k: _by_seed(metrics, k) for k in ks}

    def parts(k: int) -> list[Part]:
        out = []
        for end in (ks[0], ks[-1]):
            seeds = sorted(set(finals[k]) & set(finals[end]))
            a, b = [finals[k][s] for s in seeds], [finals[end][s] for s in seeds]
            out.append(compare(f"k{k}_minus_k{end}:final_return", a, b))
        return out

    interior = ks[1:-1]
    verdicts = {k: (parts(k), decide(parts(k))) for k in interior}
    intervals: dict[str, float] = {}
    for _, (_, _, ci) in verdicts.values():
        intervals.update(ci)
    wins = [k for k, (ps, (d, _, _)) in verdicts.items() if d and all(p.holds for p in ps)]
    if wins:
        return True, f"k = {wins[0]} beats both ends: {verdicts[wins[0]][1][1]}", intervals
    finite = [k for k in interior if np.isfinite(means[k])]
    best = max(finite, key=means.__getitem__) if finite else interior[0]
    why = verdicts[best][1][1]
    if all(d and not all(p.holds for p in ps) for ps, (d, _, _) in verdicts.values()):
        return True, f"every interior k loses to an end (best, k = {best}: {why})", intervals
    return False, f"best interior k = {best}: {why}", intervals


def claims(config: DynEKConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """App. 5.C / Fig 5.9: the best k (final return) lies strictly inside the grid."""
    ks = sorted(config.ks)
    final = {k: _per_k(metrics, k, "final_return") for k in ks}
    auc = {k: _per_k(metrics, k, "auc") for k in ks}
    complete = all(len(final[k]) == config.seeds for k in ks)
    means = {k: float(np.mean(v)) if v else float("nan") for k, v in final.items()}
    evidence: dict[str, float] = {"seeds": float(config.seeds)}
    for k in ks:
        evidence[f"k{k}:final_return"] = means[k]
        evidence[f"k{k}:final_return_min"] = min(final[k], default=float("nan"))
        evidence[f"k{k}:final_return_max"] = max(final[k], default=float("nan"))
        evidence[f"k{k}:auc"] = float(np.mean(auc[k])) if auc[k] else float("nan")
    reproduced = False
    if complete and len(ks) >= 3 and all(np.isfinite(v) for v in means.values()):
        best = max(ks, key=lambda k: means[k])
        evidence["best_k"] = float(best)
        reproduced = ks[0] < best < ks[-1]
    decisive, why, intervals = decision(metrics, ks, means)
    return [
        Claim(
            id="intermediate-k-best",
            statement=(
                f"On {config.task}, increasing k improves DynE-TD3's final evaluation return "
                "up to a point, beyond which it degrades: the best k of "
                f"{{{', '.join(str(k) for k in ks)}}} (mean over {config.seeds} seed(s), after "
                f"{config.steps} steps) is neither the smallest nor the largest "
                "(App. 5.C, Fig 5.9)."
            ),
            reproduced=reproduced,
            evidence={**evidence, **intervals},
            decisive=decisive,
            why=why,
            thesis=THESIS,
        )
    ]


def plots(config: DynEKConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Fig 5.9: final return per k (mean, min-max bar), and the learning curves per k."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ks = [k for k in sorted(config.ks) if _per_k(metrics, k, "final_return")]
    if not ks:
        return []
    finals = [np.asarray(_per_k(metrics, k, "final_return")) for k in ks]
    means = np.asarray([f.mean() for f in finals])
    lo = means - np.asarray([f.min() for f in finals])
    hi = np.asarray([f.max() for f in finals]) - means
    fig, ax = plt.subplots(figsize=(4, 3.2))
    ax.errorbar(ks, means, yerr=[lo, hi], fmt="o", capsize=4)
    ax.set_xscale("log", base=2)
    ax.set_xticks(ks, [str(k) for k in ks])
    ax.set_xlabel("k (actions per DynE action)")
    ax.set_ylabel(f"final evaluation return ({config.task})")
    fig.tight_layout()
    bars = Path(outdir) / "dyne_k_final.png"
    fig.savefig(bars, dpi=80)
    plt.close(fig)
    methods = tuple(f"k={k}" for k in ks)
    curves = plot_curves(metrics, [config.task], methods, Path(outdir) / "dyne_k_curves.png")
    return [bars, curves]


EXPERIMENT = Experiment(
    name="dyne-k",
    summary="DynE-TD3 on ReacherPush: an intermediate k works best (Fig 5.9).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
