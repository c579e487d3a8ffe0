"""What an experiment is: a typed config, a grid of cells, a cell function, claims, plots.

An experiment module defines one module-level ``EXPERIMENT = Experiment(...)``. The
runner does the rest: parallelism, skipping finished cells, the run directory, the
report. Every callable must be a module-level function so worker processes (local or
Ray) can import it by the experiment's name.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

SCALES = ("quick", "standard", "paper")
"""Preset sizes: ``quick`` (a smoke test in minutes), ``standard`` (the smallest settings
under which the thesis's effect should be visible, sized to hours on 2 CPU cores) and
``paper`` (the thesis's own budget)."""

SCALE_DECISIVE_DEFAULT = {
    "quick": (False, "quick scale is a smoke test: budgets and seeds too small to decide it"),
    "standard": (False, "the experiment did not assess whether this run can decide it"),
    "paper": (False, "the experiment did not assess whether this run can decide it"),
}
"""What ``decisive`` and ``why`` a claim gets when its experiment leaves them unset."""

Metrics = dict[str, Any]
"""A cell's result: a flat dict of numbers and 1-D lists/arrays of numbers."""


@dataclass(frozen=True)
class Cell:
    """One unit of work: a point of the experiment's grid and a seed.

    Attributes:
      id: unique, filesystem-safe name, e.g. ``"raw_bits-seed0"``.
      params: JSON-able parameters that distinguish this cell (written to the run dir).
      seed: the seed this cell uses; cells are independent given their seed.
    """

    id: str
    params: Mapping[str, Any]
    seed: int


@dataclass(frozen=True)
class Claim:
    """A thesis claim checked on this run's numbers.

    Attributes:
      id: short stable identifier, e.g. ``"va-ranking-flips"``.
      statement: the claim in one sentence, citing the thesis section or figure.
      reproduced: whether this run's numbers support it.
      evidence: the numbers the verdict was based on.
      decisive: whether this run is large enough to decide the claim (enough seeds for
        an interval that separates the methods, a budget at which the baseline learns);
        ``None`` leaves it to the scale's default (:data:`SCALE_DECISIVE_DEFAULT`).
      why: one line saying why the run can or cannot decide the claim.
      thesis: the thesis's own numbers for this claim, in a few words (shown beside
        this run's evidence in the results summary).
    """

    id: str
    statement: str
    reproduced: bool
    evidence: dict[str, float] = field(default_factory=dict)
    decisive: bool | None = None
    why: str = ""
    thesis: str = ""


@dataclass(frozen=True)
class Experiment:
    """An experiment of the thesis, as the runner sees it.

    Attributes:
      name: registry name (``frugalrl run NAME``).
      summary: one-line claim shown by ``frugalrl list``.
      make_config: ``scale -> config`` (a frozen dataclass with an int field ``seeds``).
      cells: ``config -> [Cell]`` (the grid, already including seeds).
      run_cell: ``(config, cell, workdir) -> Metrics``; ``workdir`` is the cell's own
        folder for any artifacts.
      claims: ``(config, {cell_id: Metrics}) -> [Claim]``; reads numbers only.
      plots: ``(config, {cell_id: Metrics}, outdir) -> [paths of PNGs written]``.
      scales: the scales ``make_config`` defines (``frugalrl run`` refuses the others).
      run_seed_group: optional ``(config, cells, workdirs) -> [Metrics]``: cells whose
        ``params`` are equal (they differ only by seed) run together in one process, in
        lock-step (:func:`frugalrl.loop.train_seeds`); each cell's metrics, in order, the
        numbers ``run_cell`` gives it (timings aside). Used with ``--seed-group N``.
    """

    name: str
    summary: str
    make_config: Callable[[str], Any]
    cells: Callable[[Any], list[Cell]]
    run_cell: Callable[[Any, Cell, Path], Metrics]
    claims: Callable[[Any, dict[str, Metrics]], list[Claim]]
    plots: Callable[[Any, dict[str, Metrics], Path], list[Path]]
    scales: tuple[str, ...] = ("quick", "paper")
    run_seed_group: Callable[[Any, Sequence[Cell], Sequence[Path]], list[Metrics]] | None = None
