"""The plot of dyne-exploration (private to :mod:`frugalrl.experiments.dyne_exploration`):
distance histograms of raw and DynE random exploration, Fig 5.3 (right) and 5.12."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from frugalrl.runner.experiment import Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.dyne_exploration import DynEExplorationConfig

TITLES = {"pointmass": "PointMass", "reacher_vertical": "ReacherVertical"}
"""Display name of each environment."""


def plots(config: DynEExplorationConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Distance histograms of raw vs DynE random exploration (first seed of each env)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    firsts: dict[str, Metrics] = {}
    for cid in sorted(metrics):
        firsts.setdefault(str(metrics[cid].get("env", "pointmass")), metrics[cid])
    if not firsts:
        return []
    fig, axes = plt.subplots(1, len(firsts), figsize=(4.5 * len(firsts), 3.2), squeeze=False)
    for ax, (env, m) in zip(axes[0], sorted(firsts.items()), strict=True):
        bins = np.asarray(m["bins"])
        centres = 0.5 * (bins[1:] + bins[:-1])
        for name in ("raw", "dyne"):
            h = np.asarray(m[f"{name}_hist"])
            ax.plot(centres, h / max(h.sum(), 1.0), label=name)
        ax.axvline(float(m["far_radius"]), ls="--", c="gray")
        ax.set_title(TITLES.get(env, env))
        ax.set_xlabel("distance from start" + (" (rad)" if env != "pointmass" else ""))
        ax.set_ylabel("fraction of visits")
        ax.set_yscale("log")
        ax.legend()
    path = outdir / "dyne_exploration.png"
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    return [path]
