"""What an experiment is: a typed config, a grid of cells, a cell function, claims, plots.

An experiment module defines one module-level ``EXPERIMENT = Experiment(...)``. The
runner does the rest: parallelism, skipping finished cells, the run directory, the
report. Every callable must be a module-level function so worker processes (local or
Ray) can import it by the experiment's name.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

SCALES = ("quick", "paper")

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
    """

    id: str
    statement: str
    reproduced: bool
    evidence: dict[str, float] = field(default_factory=dict)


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
    """

    name: str
    summary: str
    make_config: Callable[[str], Any]
    cells: Callable[[Any], list[Cell]]
    run_cell: Callable[[Any, Cell, Path], Metrics]
    claims: Callable[[Any, dict[str, Metrics]], list[Claim]]
    plots: Callable[[Any, dict[str, Metrics], Path], list[Path]]
