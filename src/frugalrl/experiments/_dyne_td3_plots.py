"""The plots of dyne-td3 (private to :mod:`frugalrl.experiments.dyne_td3`; ``dyne-k``
draws its curves with :func:`plot_curves` too)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from frugalrl.experiments._dyne_td3_claims import METHODS
from frugalrl.runner.experiment import Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.dyne_td3 import DynETD3ExpConfig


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
