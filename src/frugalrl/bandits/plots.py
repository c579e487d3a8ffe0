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
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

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
    # constrained layout keeps each panel's labels and the shared colour bar clear of
    # the neighbouring panel
    fig, axes = plt.subplots(
        1, len(names), figsize=(3.4 * len(names) + 1.0, 3.2), squeeze=False, layout="constrained"
    )
    im = None
    for ax, name in zip(axes[0], names, strict=True):
        im = ax.imshow(np.asarray(tv[name]), vmin=0.0, vmax=top, cmap="viridis")
        ax.set_title(name)
        ax.set_xlabel("Action seed")
        # seeds are whole numbers: no 2.5 ticks whatever the panel's height
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    axes[0, 0].set_ylabel("Action seed")
    if im is not None:
        fig.colorbar(im, ax=axes[0].tolist(), label="TV distance", shrink=0.9)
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
    fig, ax = plt.subplots(figsize=(2.8 + 1.4 * len(names), 3.2), layout="constrained")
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
    # outside the axes: inside, the legend sat over the tallest bars
    fig.legend(loc="outside right upper", fontsize=8)
    if title:
        ax.set_title(title)
    return _save(fig, path)


# the rows of the curve figure: the training objective is on its own scale (a loss or an
# estimate, not a policy value), so it gets its own row rather than sharing the value axis
_OBJECTIVE = {"train_objective": "tab:blue"}
_VALUES = {"test_value": "tab:orange", "train_value": "tab:green", "test_optimal": "tab:red"}


def plot_learning_curves(
    curves: Mapping[str, Mapping[str, np.ndarray]],
    epochs: np.ndarray,
    path: str | Path,
) -> Path:
    """Fig 6.4-style curves per learner: every member's train objective / values vs epoch.

    One column per learner; the top row is the training objective, the bottom row the
    policy values (test, train and the optimal test value); one legend for the figure.
    """
    names = list(curves)
    fig, axes = plt.subplots(
        2,
        len(names),
        figsize=(3.6 * len(names) + 1.6, 5.2),
        squeeze=False,
        sharex="col",
        layout="constrained",
    )
    handles: dict[str, Line2D] = {}
    for col, name in enumerate(names):
        for row, colours in enumerate((_OBJECTIVE, _VALUES)):
            ax = axes[row, col]
            for metric, colour in colours.items():
                if metric not in curves[name]:
                    continue
                vals = np.atleast_2d(np.asarray(curves[name][metric]))
                # faint lines show the spread of many members; a lone one stays legible
                alpha = 0.35 if vals.shape[0] > 1 else 0.9
                for row_vals in vals:
                    (line,) = ax.plot(epochs, row_vals, color=colour, alpha=alpha)
                handles.setdefault(metric, line)
        axes[0, col].set_title(name)
        axes[1, col].set_xlabel("Epoch")
    axes[0, 0].set_ylabel("Train objective")
    axes[1, 0].set_ylabel("Policy value")
    fig.align_ylabels(axes[:, 0])
    if handles:
        # one legend outside the panels: inside, it covered the curves
        leg = fig.legend(
            list(handles.values()), list(handles), loc="outside right upper", fontsize=8
        )
        for h in leg.legend_handles:
            if h is not None:
                h.set_alpha(1.0)
    return _save(fig, path)
