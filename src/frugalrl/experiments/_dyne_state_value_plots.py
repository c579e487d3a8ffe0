"""The plot of dyne-state-value (private to :mod:`frugalrl.experiments.dyne_state_value`):
Fig 5.4, t-SNE maps of every representation coloured by value."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from frugalrl.runner.experiment import Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.dyne_state_value import DynEStateValueConfig

REPRESENTATIONS = ("state", "dyne", "pixels", "pixel_dyne")
"""Every representation the experiment can compare, in plot order."""

TITLES = {
    "state": "low-d state",
    "dyne": "DynE (low-d states)",
    "pixels": "pixels",
    "pixel_dyne": "DynE (pixels)",
}


def plots(config: DynEStateValueConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Fig 5.4: t-SNE of every representation, each point coloured by its value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not metrics:
        return []
    m = metrics[sorted(metrics)[0]]
    names = [n for n in REPRESENTATIONS if f"tsne_{n}_x" in m]
    value = np.asarray(m["tsne_value"])
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.4), squeeze=False)
    sc = None
    for ax, name in zip(axes[0], names, strict=True):
        sc = ax.scatter(
            np.asarray(m[f"tsne_{name}_x"]), np.asarray(m[f"tsne_{name}_y"]),
            c=value, s=3, cmap="viridis",
        )  # fmt: skip
        ratio = float(m[f"knn_var_ratio_{name}"])
        ax.set_title(f"{TITLES[name]}\nkNN value var ratio {ratio:.3f}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    if sc is not None:
        label = (
            f"value: return of π over {config.value_horizon} steps"
            if config.value == "mc"
            else "value: min_j Q_j(s, π(s))"
        )
        fig.colorbar(sc, ax=list(axes[0]), label=label, shrink=0.8)
    path = outdir / "dyne_state_value_tsne.png"
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    return [path]
