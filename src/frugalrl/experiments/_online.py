"""Cells that are one episode-budget online run each, run alone or as a seed group.

An experiment of such cells defines ``prepare(config, cell, workdir) -> OnlineCell``: the
run's settings and what turns its result into the cell's metrics. :func:`run_prepared`
runs one (the experiment's ``run_cell``); :func:`run_group` runs several that differ only
by seed in lock-step (its ``run_seed_group``, :func:`frugalrl.loop.run_online_seeds`), and
each cell gets the metrics ``run_prepared`` gives it, bit for bit (timings aside).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from frugalrl.loop import OnlineResult, OnlineRun, run_online_seeds
from frugalrl.loop.episodic import run_online_run
from frugalrl.runner.experiment import Metrics


@dataclass(frozen=True)
class OnlineCell:
    """One cell's run and the step from its result to the cell's metrics."""

    run: OnlineRun
    finish: Callable[[OnlineResult], Metrics]
    """Called once with the run's result (may evaluate further, close the envs)."""
    progress: Callable[[int], None] | None = None
    """Called with the training episode number after each training episode."""


def run_prepared(cell: OnlineCell) -> Metrics:
    """Run one prepared cell alone."""
    return cell.finish(run_online_run(cell.run, cell.progress))


def run_group(cells: Sequence[OnlineCell]) -> list[Metrics]:
    """Run prepared cells of different seeds in lock-step; their metrics, in order."""
    results = run_online_seeds(
        [c.run for c in cells], strategy="calls", progress=[c.progress for c in cells]
    )
    return [c.finish(r) for c, r in zip(cells, results, strict=True)]
