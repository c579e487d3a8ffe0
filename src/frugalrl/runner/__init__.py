"""Experiment registry, backends, run directories and reports.

An experiment is a module defining ``EXPERIMENT = Experiment(...)`` (see
:mod:`frugalrl.runner.experiment`), registered by name in
:mod:`frugalrl.runner.registry`. :func:`run_experiment` runs its cells (in-process,
in local worker processes, or as Ray tasks) into a run directory
(:mod:`frugalrl.runner.rundir`) and writes the claims report
(:mod:`frugalrl.runner.report`).
"""

from frugalrl.runner.backends import BACKENDS, CellOutcome, execute_cell, run_cells
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics
from frugalrl.runner.registry import (
    ListedExperiment,
    experiment_names,
    get_experiment,
    list_experiments,
    register_experiment,
)
from frugalrl.runner.run import (
    ReproduceResult,
    RunResult,
    render,
    reproduce,
    resolve_config,
    run_experiment,
)

__all__ = [
    "BACKENDS",
    "SCALES",
    "Cell",
    "CellOutcome",
    "Claim",
    "Experiment",
    "ListedExperiment",
    "Metrics",
    "ReproduceResult",
    "RunResult",
    "execute_cell",
    "experiment_names",
    "get_experiment",
    "list_experiments",
    "register_experiment",
    "render",
    "reproduce",
    "resolve_config",
    "run_cells",
    "run_experiment",
]
