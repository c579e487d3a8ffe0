"""The plots of offline-mujoco (private to :mod:`frugalrl.experiments.offline_mujoco`):
Fig 7.2 (score vs alpha, learning curves), Tables 7.1/7.2 (best scores), Fig 7.6
(mixtures), the iterative Q's first-step over-estimation and Fig 7.3/7.5."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from frugalrl.experiments._offline_mujoco_evidence import kl_mse_points, table
from frugalrl.offline.behaviour import mixture_kind
from frugalrl.offline.sweep import run_key
from frugalrl.runner.experiment import Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.offline_mujoco import OfflineMujocoConfig


def plots(config: OfflineMujocoConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Score vs alpha per dataset (Fig 7.2 right), best scores (Tables 7.1/7.2), learning
    curves per alpha (Fig 7.2 left), the mixture curve (Fig 7.6), the iterative Q's
    over-estimation at the evaluation episodes' first steps, and Fig 7.3/7.5."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = table(config, metrics)
    if not rows:
        return []
    paths: list[Path] = []
    revkl = ("onestep-revkl", "multistep-revkl", "iterative-revkl")
    base = [(ek, e) for ek, e in rows.items() if not ek[1].startswith("mixture-")]
    fig, axes = plt.subplots(1, len(base), figsize=(3.6 * len(base), 3.0), squeeze=False)
    for ax, ((env, kind), entry) in zip(axes[0], base, strict=True):
        for algo in revkl:
            if algo in entry:
                vals = sorted(entry[algo]["by_value"])
                ax.plot(vals, [entry[algo]["by_value"][v][0] for v in vals], "o-", label=algo)
        ax.set_xscale("log")
        ax.set_xlabel("alpha")
        ax.set_title(f"{env} {kind}", fontsize=9)
    axes[0][0].set_ylabel("normalised score")
    axes[0][0].legend(fontsize=7)
    path = outdir / "score_vs_alpha.png"
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    paths.append(path)

    fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(base), 3.0))
    algos = sorted({a for _, e in base for a in e})
    width = 0.8 / max(len(algos), 1)
    for j, algo in enumerate(algos):
        xs = [i + j * width for i, (_, e) in enumerate(base) if algo in e]
        ys = [e[algo]["mean"] for _, e in base if algo in e]
        err = [e[algo]["std"] for _, e in base if algo in e]
        ax.bar(xs, ys, width, yerr=err, label=algo)
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(base))])
    ax.set_xticklabels([f"{e}\n{k}" for (e, k), _ in base], fontsize=7)
    ax.set_ylabel("best normalised score")
    ax.legend(fontsize=6)
    path = outdir / "best_scores.png"
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    paths.append(path)

    curves = [(ek, a) for ek, e in base for a in revkl if a in e]
    if curves:
        ncol = len({a for _, a in curves})
        nrow = len(base)
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 2.6 * nrow), squeeze=False)
        cols = sorted({a for _, a in curves}, key=revkl.index)
        for r, ((env, kind), _) in enumerate(base):
            for c, algo in enumerate(cols):
                ax = axes[r][c]
                for algo_, _, value in config.runs(kind):
                    if algo_ != algo:
                        continue
                    key = f"{run_key(algo, value)}:curve_score"
                    rows_ = [m for cid, m in sorted(metrics.items())
                             if cid.startswith(f"{env}-{kind}-seed") and key in m]  # fmt: skip
                    if not rows_:
                        continue
                    steps = rows_[0][f"{run_key(algo, value)}:curve_steps"]
                    ys = np.mean([np.asarray(m[key], float) for m in rows_], axis=0)
                    ax.plot(steps, ys, label=f"alpha={value:g}")
                ax.set_title(f"{algo} {env} {kind}", fontsize=8)
                ax.set_xlabel("policy steps", fontsize=8)
        axes[0][0].set_ylabel("normalised score")
        axes[0][0].legend(fontsize=6)
        fig.tight_layout()
        path = outdir / "learning_curves.png"
        fig.savefig(path, dpi=70)
        plt.close(fig)
        paths.append(path)

    if config.mixtures:
        fig, ax = plt.subplots(figsize=(4.5, 3.2))
        for env in config.envs:
            for algo in config.mixture_algos:
                ps = [p for p in config.mixtures if (env, mixture_kind(p)) in rows]
                ys = [rows[(env, mixture_kind(p))].get(algo, {}).get("mean", np.nan) for p in ps]
                ax.plot(ps, ys, "o-", label=f"{env} {algo}")
        ax.set_xlabel("fraction of medium trajectories p_m")
        ax.set_ylabel("best normalised score")
        ax.legend(fontsize=6)
        path = outdir / "mixtures.png"
        fig.savefig(path, dpi=80, bbox_inches="tight")
        plt.close(fig)
        paths.append(path)

    errors = [
        x
        for m in metrics.values()
        for k, v in m.items()
        if k.startswith("iterative-revkl@") and k.endswith(":q_minus_mc")
        for x in v
    ]
    if errors:
        fig, ax = plt.subplots(figsize=(4.0, 3.0))
        ax.hist(errors, bins=30)
        ax.axvline(0.0, c="k", lw=0.8)
        ax.set_xlabel("Q(s0, a0) - Monte-Carlo return (iterative rev-KL)")
        ax.set_ylabel("episodes")
        path = outdir / "iterative_overestimation.png"
        fig.savefig(path, dpi=80, bbox_inches="tight")
        plt.close(fig)
        paths.append(path)
    paths += _diag_plots(config, metrics, outdir, plt)
    return paths


def _diag_plots(
    config: OfflineMujocoConfig, metrics: dict[str, Metrics], outdir: Path, plt: Any
) -> list[Path]:
    """Fig 7.3 (KL vs independent-Q MSE; MSE and KL curves per algorithm and alpha) and
    Fig 7.5 (histograms of training and independent Q minus Monte-Carlo Q)."""
    from frugalrl.offline.diagnostics import shared_histograms

    datasets = config.diag_datasets()
    algos = [a for a in config.diag_algos if a in ("onestep-revkl", "multistep-revkl",
                                                     "iterative-revkl")]  # fmt: skip
    colours = {"onestep-revkl": "C0", "multistep-revkl": "C1", "iterative-revkl": "C2"}
    values = list(config.sweeps["revkl"])

    def curve(env: str, kind: str, p: str, name: str) -> tuple[list[float], np.ndarray] | None:
        here = [m for cid, m in sorted(metrics.items())
                if cid.startswith(f"{env}-{kind}-seed") and f"{p}:{name}" in m]  # fmt: skip
        if not here:
            return None
        n = min(len(m[f"{p}:{name}"]) for m in here)
        ys = np.mean([np.asarray(m[f"{p}:{name}"][:n], float) for m in here], axis=0)
        return [float(x) for x in here[0][f"{p}:diag_steps"][:n]], ys

    paths: list[Path] = []
    if any(curve(e, k, run_key(a, v), "kl_curve") for e, k in datasets for a in algos
           for v in values):  # fmt: skip
        fig, axes = plt.subplots(len(datasets), 4, figsize=(14, 3.0 * len(datasets)),
                                 squeeze=False)  # fmt: skip
        points = kl_mse_points(config, metrics)
        for r, (env, kind) in enumerate(datasets):
            ax = axes[r][0]
            if points:
                ax.scatter([p[0] for p in points], [p[1] for p in points], s=12, c="C2")
            ax.set_xlabel("KL(pi || beta_hat)")
            ax.set_ylabel("MSE, independent Q^pi")
            ax.set_title(f"iterative policies, {env} {kind}", fontsize=8)
            for j, v in enumerate(values):
                shade = 0.35 + 0.65 * (j + 1) / len(values)
                got = curve(env, kind, run_key("iterative-revkl", v), "heldout_mse_curve")
                if got:
                    axes[r][1].plot(*got, c="C2", alpha=shade, label=f"alpha={v:g}")
                for algo in algos:
                    for col, name in ((2, "mse_curve"), (3, "kl_curve")):
                        got = curve(env, kind, run_key(algo, v), name)
                        if got:
                            axes[r][col].plot(*got, c=colours[algo], alpha=shade,
                                              label=f"{algo} alpha={v:g}")  # fmt: skip
            for col, title in ((1, "MSE, independent Q^pi (iterative)"),
                               (2, "MSE, training Q"), (3, "KL(pi || beta_hat)")):  # fmt: skip
                axes[r][col].set_title(title, fontsize=8)
                axes[r][col].set_xlabel("policy steps", fontsize=8)
            axes[r][2].set_yscale("log")
        axes[0][1].legend(fontsize=6)
        axes[0][3].legend(fontsize=5)
        fig.tight_layout()
        path = outdir / "fig7_3_mse_kl.png"
        fig.savefig(path, dpi=70)
        plt.close(fig)
        paths.append(path)

    def pooled(algo: str, name: str) -> list[float]:
        out: list[float] = []
        for e, k in datasets:
            for v in values:
                for cid, m in sorted(metrics.items()):
                    if cid.startswith(f"{e}-{k}-seed"):
                        out += m.get(f"{run_key(algo, v)}:{name}", [])
        return out

    lists = {f"{a} {label}": pooled(a, name) for a in ("iterative-revkl", "onestep-revkl")
             for label, name in (("training Q", "train_q_errors"),
                                 ("independent Q", "heldout_q_errors"))}  # fmt: skip
    errs = {k: np.asarray(v, float) for k, v in lists.items() if v}
    if any(k.startswith("iterative-revkl") for k in errs):
        edges, counts = shared_histograms(errs, bins=30)
        fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.0), sharex=True)
        for ax, label in zip(axes, ("training Q", "independent Q"), strict=True):
            for algo, style in (("iterative-revkl", "bar"), ("onestep-revkl", "step")):
                name = f"{algo} {label}"
                if name in counts:
                    ax.hist(edges[:-1], bins=edges, weights=counts[name], histtype=style,
                            color=colours[algo], alpha=0.7 if style == "bar" else 1.0,
                            label=f"{algo} (mean {errs[name].mean():.3g})")  # fmt: skip
            ax.axvline(0.0, c="k", lw=0.8)
            ax.set_title(f"{label}: Q - Monte-Carlo Q^pi", fontsize=9)
            ax.legend(fontsize=6)
        axes[0].set_ylabel("state-actions")
        path = outdir / "fig7_5_overestimation.png"
        fig.savefig(path, dpi=80, bbox_inches="tight")
        plt.close(fig)
        paths.append(path)
    return paths
