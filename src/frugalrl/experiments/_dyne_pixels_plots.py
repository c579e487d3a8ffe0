"""The plot of dyne-pixels (private to :mod:`frugalrl.experiments.dyne_pixels`): Fig 5.6's
evaluation curves."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from frugalrl.dyne.pixel_representations import REPRESENTATIONS as METHODS
from frugalrl.represent.measures import mean_curve_ci
from frugalrl.runner.experiment import Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.dyne_pixels import DynEPixelsConfig


def plots(config: DynEPixelsConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Fig 5.6: per task, each method's mean evaluation curve with a 95% bootstrap band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = [
        t
        for t in config.tasks
        if any("eval_return" in m and m.get("task") == t for m in metrics.values())
    ]
    if not tasks:
        return []
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.4 * len(tasks), 3.3), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for i, method in enumerate(METHODS):
            runs = [
                m
                for m in metrics.values()
                if m.get("task") == task and m.get("method") == method and "eval_return" in m
            ]
            if not runs:
                continue
            n = min(len(m["eval_return"]) for m in runs)
            arr = np.asarray([np.asarray(m["eval_return"][:n], float) for m in runs]).T
            x = np.asarray(runs[0]["eval_step"][:n])
            ci = mean_curve_ci(arr, n_boot=config.n_boot, seed=0)
            ax.plot(x, arr.mean(1), color=f"C{i}", lw=2, label=method)
            ax.fill_between(x, ci[:, 0], ci[:, 1], color=f"C{i}", alpha=0.2)
        ax.set_title(task)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation return")
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(outdir) / "dyne_pixels_curves.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return [path]
