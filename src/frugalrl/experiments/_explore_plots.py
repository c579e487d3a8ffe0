"""Plots of the exploration experiments (hallway, deep-presets, control-explore)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl.experiments._control_explore_claims import curve_stats, final_stats
from frugalrl.experiments._explore_claims import runs
from frugalrl.runner.experiment import Metrics


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def coverage_plot(config: Any, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """``deep-presets``: coverage and max distance after each episode (mean over seeds,
    min-max band)."""
    plt = _pyplot()
    labels = {"sac": "SAC", "deep_paper": "SAC+DEEP paper", "deep_fast": "SAC+DEEP fast"}
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    for ax, key, ylabel in (
        (axes[0], "coverage_curve", "fraction of cells visited"),
        (axes[1], "max_distance_curve", "max distance from start"),
    ):
        for m in config.methods:
            group = runs(metrics, method=m)
            if not group:
                continue
            arr = np.asarray([np.asarray(r[key], float) for r in group])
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


def hallway_plot(
    tasks: Sequence[str],
    methods: Sequence[str],
    metrics: dict[str, Metrics],
    goal_x: dict[str, float],
    outdir: Path,
) -> list[Path]:
    """``hallway``: per task the evaluation return and the farthest x of each training
    episode (mean over seeds), the goal's ``x`` dashed."""
    plt = _pyplot()
    tasks = list(tasks)
    fig, axes = plt.subplots(2, len(tasks), figsize=(4.5 * len(tasks), 6), squeeze=False)
    for j, task in enumerate(tasks):
        top, bottom = axes[0, j], axes[1, j]
        for m in methods:
            group = runs(metrics, task=task, method=m)
            if not group:
                continue
            label = "SAC" if m == "sac" else "SAC+DEEP"
            x = np.asarray(group[0]["eval_episode"], float)
            ev = np.mean([np.asarray(r["eval_return"], float) for r in group], 0)
            top.plot(x, ev, marker="o", label=label)
            mx = np.mean([np.asarray(r["train_max_x"], float) for r in group], 0)
            bottom.plot(np.arange(1, len(mx) + 1), mx, label=label)
        top.set_title(task)
        top.set_xlabel("episode")
        top.set_ylabel("evaluation return")
        bottom.axhline(goal_x[task], color="gray", ls="--", lw=0.8)
        bottom.set_xlabel("episode")
        bottom.set_ylabel("farthest x (training episode)")
        top.legend()
    fig.tight_layout()
    path = outdir / "hallway.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return [path]


def control_plots(config: Any, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """``control-explore``: Fig 3.5 (curves with 95% CI bands per task) and Fig 3.6 (return
    after N episodes)."""
    plt = _pyplot()
    tasks = [t for t in config.tasks if any(m.get("task") == t for m in metrics.values())]
    if not tasks:
        return []
    paths = []
    cols = min(4, len(tasks))
    rows = (len(tasks) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False)
    for ax, t in zip(axes.ravel(), tasks, strict=False):
        for m in config.methods:
            st = curve_stats(metrics, t, m, config.n_boot)
            if st is None:
                continue
            eps, mean, ci = st
            ax.plot(eps, mean, label=m)
            ax.fill_between(eps, ci[:, 0], ci[:, 1], alpha=0.25)
        ax.set_title(t, fontsize=9)
        ax.set_xlabel("episode")
    for ax in axes.ravel()[len(tasks) :]:
        ax.axis("off")
    axes[0, 0].set_ylabel("evaluation return")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    p = outdir / "control_explore_curves.png"
    fig.savefig(p, dpi=80)
    plt.close(fig)
    paths.append(p)

    fig, ax = plt.subplots(figsize=(max(4.0, 1.4 * len(tasks)), 3.2))
    width = 0.8 / max(1, len(config.methods))
    for j, m in enumerate(config.methods):
        stats = [final_stats(metrics, t, m, config.n_boot) for t in tasks]
        mean = np.asarray([s[0] for s in stats])
        err = np.abs(np.asarray([[s[0] - s[1], s[2] - s[0]] for s in stats]).T)
        ax.bar(np.arange(len(tasks)) + j * width, mean, width, yerr=err, label=m, capsize=2)
    ax.set_xticks(np.arange(len(tasks)) + 0.4 - width / 2)
    ax.set_xticklabels(tasks, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel(f"return after {config.episodes} episodes")
    ax.legend(fontsize=7)
    fig.tight_layout()
    p = outdir / "control_explore_final.png"
    fig.savefig(p, dpi=80)
    plt.close(fig)
    paths.append(p)
    return paths
