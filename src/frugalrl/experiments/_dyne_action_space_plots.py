"""The plot of dyne-action-space (private to :mod:`frugalrl.experiments.dyne_action_space`):
Fig 5.10, outcome space and DynE action space side by side."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from frugalrl.runner.experiment import Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.dyne_action_space import DynEActionSpaceConfig


def _colours(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    def unit(v: np.ndarray) -> np.ndarray:
        return (v - v.min()) / max(float(np.ptp(v)), 1e-12)

    u, v = unit(x), unit(y)
    return np.clip(np.stack([u, 0.3 + 0.4 * (1 - u) * v, v], axis=-1), 0.0, 1.0)


def plots(config: DynEActionSpaceConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Fig 5.10: outcome space and DynE action space side by side, coloured by outcome."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not metrics:
        return []
    m = metrics[sorted(metrics)[0]]
    ox, oy = np.asarray(m["outcome_x"]), np.asarray(m["outcome_y"])
    colours = _colours(ox, oy)
    fig, axes = plt.subplots(1, 2, figsize=(8, 4))
    axes[0].scatter(ox, oy, c=colours, s=4)
    axes[0].set_title("(a) outcome space")
    axes[0].set_xlabel("Δx")
    axes[0].set_ylabel("Δy")
    axes[1].scatter(np.asarray(m["z_x"]), np.asarray(m["z_y"]), c=colours, s=4)
    axes[1].set_title("(b) DynE action space")
    axes[1].set_xlabel("z_1 (whitened)")
    axes[1].set_ylabel("z_2 (whitened)")
    for ax in axes:
        ax.set_aspect("equal", adjustable="datalim")
    path = outdir / "dyne_action_space.png"
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    return [path]
