"""Fig 4.3 and Table 4.1 of the MNIST representation experiment."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from frugalrl.core.io import atomic_write_text
from frugalrl.experiments._common import aggregate_curves, comparison, plot_curves
from frugalrl.experiments._mnist_claims import tolerances
from frugalrl.runner.experiment import Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.mnist import MnistConfig


def plots(
    config: MnistConfig,
    metrics: dict[str, Metrics],
    outdir: Path,
    representations: tuple[str, ...],
) -> list[Path]:
    """Fig 4.3: loss-data curves (NLL and 0-1 error), plus Table 4.1 as ``mnist_table.md``."""
    curves = aggregate_curves(metrics, representations)
    if not curves:
        return []
    eps = [e for _, e in tolerances(config, metrics)]
    paths = plot_curves(curves, eps, Path(outdir), "mnist")
    n_large = int(next(iter(curves.values())).sizes[-1])
    table = comparison(curves, eps, at=[config.small_n, n_large]).markdown_table()
    atomic_write_text(Path(outdir) / "mnist_table.md", table)
    return paths
