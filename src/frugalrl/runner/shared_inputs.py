"""Keep one run on one version of an input its cells share.

Some experiments generate an input once and share it between cells through a cache that
is not part of the committed run folder (``offline-mujoco``'s SAC-generated datasets
live in the user data folder). A run continued later on another machine regenerates that
input, and training on XLA's CPU backend is not bit-reproducible across CPU models: the
same seed and library versions gave HalfCheetah-v5 a SAC expert of return 2527 on one
machine and 4011 on another. Cells trained on the two would be mixed in one run's
claims without anyone noticing.

:func:`check_matches_finished` compares a few numbers that identify the input (a
*fingerprint*, stored in each cell's metrics) with those of the run's finished cells
that share it, and refuses the cell when they differ, naming the cells and the numbers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from frugalrl.runner.rundir import load_metrics


class SharedInputMismatchError(RuntimeError):
    """A cell's shared input differs from the one the run's finished cells used."""


def _same(a: float, b: float, rel_tol: float) -> bool:
    if math.isnan(a) and math.isnan(b):
        return True
    return math.isclose(a, b, rel_tol=rel_tol, abs_tol=0.0)


def check_matches_finished(
    cell_folder: Path,
    sharing_prefix: str,
    fingerprint: Mapping[str, float],
    *,
    what: str,
    rel_tol: float = 1e-9,
) -> None:
    """Raise unless every finished cell sharing this input recorded the same fingerprint.

    Args:
      cell_folder: the cell's folder (``DIR/cells/<id>``, the ``workdir`` of
        ``run_cell``); its siblings are the run's other cells.
      sharing_prefix: the id prefix of the cells that share the input (e.g.
        ``"Hopper-v5-medium-seed"``); this cell is skipped.
      fingerprint: metric name -> value, as this cell will record them. Names a finished
        cell lacks are not compared; ``nan`` equals ``nan``.
      what: the input, for the message (e.g. ``"the Hopper-v5 medium data"``).
      rel_tol: relative tolerance of the comparison.

    Raises:
      SharedInputMismatchError: a finished cell recorded a different value; the message
        names the cell, the metrics and both values, and how to proceed.
    """
    cell_folder = Path(cell_folder)
    root = cell_folder.parent.parent  # DIR of DIR/cells/<id>
    for path in sorted(cell_folder.parent.glob(f"{sharing_prefix}*/metrics.json")):
        if path.parent.resolve() == cell_folder.resolve():
            continue
        try:  # load_metrics turns the null written for nan back into nan
            stored = load_metrics(root, [path.parent.name])[path.parent.name]
        except (OSError, ValueError):
            continue  # a damaged file is the runner's to set aside; that cell runs again
        differ = [
            f"{name} {float(value):.6g} here, {float(stored[name]):.6g} there"
            for name, value in fingerprint.items()
            if isinstance(stored.get(name), int | float)
            and not _same(float(value), float(stored[name]), rel_tol)
        ]
        if differ:
            raise SharedInputMismatchError(
                f"{what} differ from those finished cell {path.parent.name} used "
                f"({'; '.join(differ)}). A cached input regenerated on another machine "
                "can differ (training is not bit-reproducible across CPU models). Restore "
                "the cache the finished cells used, or move their folders out of "
                f"{cell_folder.parent} to rerun them on this input."
            )
