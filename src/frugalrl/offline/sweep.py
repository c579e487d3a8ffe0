"""Hyperparameter sweeps of offline algorithms (Tables 7.1-7.3): which policies a sweep
trains and the config of each.

A sweep runs every algorithm once per value of its operator's hyperparameter (the
operator's own :attr:`~frugalrl.offline.operators.Operator.sweep`, or a set given per
operator), and once for an operator without one (BC). Each run is a :class:`SweepRun`;
:func:`run_key` names its metrics and :func:`sweep_config` builds its
:class:`~frugalrl.offline.drivers.OfflineConfig`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

from frugalrl.core.errors import InputError
from frugalrl.offline.drivers import ALGOS, OfflineConfig, make_config
from frugalrl.offline.operators import Operator, get_operator


class SweepRun(NamedTuple):
    """One policy of a sweep."""

    algo: str
    """Algorithm name (a key of :data:`~frugalrl.offline.drivers.ALGOS`)."""
    hyper: str | None
    """Its operator's hyperparameter (``None``: the operator has none)."""
    value: float | None
    """The hyperparameter's value in this run (``None`` with ``hyper``)."""

    @property
    def key(self) -> str:
        """:func:`run_key` of this run."""
        return run_key(self.algo, self.value)


def operator_of(algo: str) -> Operator:
    """The :class:`~frugalrl.offline.operators.Operator` an algorithm name runs.

    Raises:
      InputError: ``algo`` is not a key of :data:`~frugalrl.offline.drivers.ALGOS`.
    """
    algos = dict(ALGOS)
    if algo not in algos:
        raise InputError(f"algo: expected one of {sorted(algos)}, got {algo!r}")
    return get_operator(algos[algo][1])


def sweep_runs(
    algos: Sequence[str], sweeps: Mapping[str, Sequence[float]] | None = None
) -> list[SweepRun]:
    """Every policy a sweep of ``algos`` trains, in the order of ``algos``.

    Args:
      algos: algorithm names.
      sweeps: operator name -> the values its hyperparameter is swept over; an operator
        missing here uses its own :attr:`~frugalrl.offline.operators.Operator.sweep`.

    Returns:
      One :class:`SweepRun` per value (as a ``float``), or one with ``hyper`` and
      ``value`` ``None`` for an operator without a hyperparameter.

    Raises:
      InputError: an unknown algorithm name (naming ``algo``).
    """
    sweeps = {} if sweeps is None else sweeps
    out: list[SweepRun] = []
    for algo in algos:
        op = operator_of(algo)
        if op.hyper is None:
            out.append(SweepRun(algo, None, None))
        else:
            values = sweeps.get(op.name, op.sweep)
            out.extend(SweepRun(algo, op.hyper, float(v)) for v in values)
    return out


def run_key(algo: str, value: float | None) -> str:
    """Metric-name prefix of one policy, e.g. ``"onestep-revkl@0.1"`` (``"bc"``: none)."""
    return algo if value is None else f"{algo}@{value:g}"


def sweep_config(run: SweepRun, preset: str = "quick", **overrides: Any) -> OfflineConfig:
    """The config of one run: :func:`~frugalrl.offline.drivers.make_config` of its algorithm
    with its hyperparameter set.

    Args:
      run: the run (:func:`sweep_runs`).
      preset: ``"paper"`` or ``"quick"``.
      **overrides: other :class:`~frugalrl.offline.drivers.OfflineConfig` fields.

    Returns:
      The config; the value is checked by the operator first (an ``int`` where it counts,
      Easy BCQ's ``M``).

    Raises:
      InputError: a bad value (naming the hyperparameter) or override.
    """
    if run.hyper is not None:
        overrides[run.hyper] = operator_of(run.algo).check(run.value)
    return make_config(run.algo, preset, **overrides)
