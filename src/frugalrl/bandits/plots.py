"""Figures of chapter 6: TV heatmaps (Fig 6.1), regret bars (Fig 6.2/6.3), curves (Fig 6.4-6.6).

Each function renders with matplotlib's Agg backend and writes the PNG atomically.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from frugalrl.core.io import atomic_write_bytes  # noqa: E402


def _save(fig, path: str | Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def plot_tv_heatmaps(
    tv: Mapping[str, np.ndarray], path: str | Path, vmax: float | None = None
) -> Path:
    """One heatmap per learner of the (R, R) TV-distance matrix between action seeds."""
    names = list(tv)
    top = vmax if vmax is not None else max(float(np.max(m)) for m in tv.values()) or 1.0
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.2), squeeze=False)
    im = None
    for ax, name in zip(axes[0], names, strict=True):
        im = ax.imshow(np.asarray(tv[name]), vmin=0.0, vmax=top, cmap="viridis")
        ax.set_title(name)
        ax.set_xlabel("Action seed")
        ax.set_ylabel("Action seed")
    if im is not None:
        fig.colorbar(im, ax=axes[0].tolist(), label="TV distance")
    return _save(fig, path)


def plot_regret_bars(
    decompositions: Mapping[str, Mapping[str, float]],
    path: str | Path,
    terms: Sequence[str] = ("estimation", "bandit", "regret"),
    title: str = "",
) -> Path:
    """Grouped bars (mean ± 1 std) of the regret terms per learner.

    ``decompositions``: learner -> dict with ``{term}_mean`` / ``{term}_std`` entries.
    """
    names = list(decompositions)
    width = 0.8 / max(1, len(terms))
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(names), 3.2))
    xs = np.arange(len(names))
    for j, term in enumerate(terms):
        means = [float(decompositions[n].get(f"{term}_mean", np.nan)) for n in names]
        stds = [float(decompositions[n].get(f"{term}_std", 0.0)) for n in names]
        ax.bar(
            xs + (j - (len(terms) - 1) / 2) * width, means, width, yerr=stds, capsize=3, label=term
        )
    ax.axhline(0.0, color="black", linewidth=0.6)
    ax.set_xticks(xs, names)
    ax.set_ylabel("Value gap")
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return _save(fig, path)


def plot_learning_curves(
    curves: Mapping[str, Mapping[str, np.ndarray]],
    epochs: np.ndarray,
    path: str | Path,
) -> Path:
    """Fig 6.4-style curves per learner: every member's train objective / values vs epoch."""
    names = list(curves)
    fig, axes = plt.subplots(1, len(names), figsize=(4.0 * len(names), 3.2), squeeze=False)
    colours = {
        "train_objective": "tab:blue",
        "test_value": "tab:orange",
        "train_value": "tab:green",
        "test_optimal": "tab:red",
    }
    for ax, name in zip(axes[0], names, strict=True):
        for metric, colour in colours.items():
            if metric not in curves[name]:
                continue
            vals = np.atleast_2d(np.asarray(curves[name][metric]))
            for i, row in enumerate(vals):
                ax.plot(epochs, row, color=colour, alpha=0.35, label=metric if i == 0 else None)
        ax.set_title(name)
        ax.set_xlabel("Epoch")
        ax.set_ylabel("Value")
        ax.legend(fontsize=7)
    return _save(fig, path)
