"""Learning-curve summaries of an evaluation protocol: the curve, its AUC, its last value.

A run evaluated every ``eval_every`` steps gives a curve of mean evaluation returns; the
DynE experiments compare methods by its area (the mean return over training, the
evaluations being evenly spaced) and by its final value, and a gain by
:func:`relative_gain` so that tasks with rewards of different scales can be compared.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from frugalrl.core.errors import InputError


def curve_metrics(steps: Any, returns: Any) -> dict[str, Any]:
    """Learning-curve metrics: the curve, its AUC (mean evaluation return) and final return.

    Args:
      steps: ``(V,)`` environment steps of the evaluations.
      returns: ``(V,)`` mean evaluation returns.

    Returns:
      ``eval_step``, ``eval_return`` (lists), ``auc``, ``final_return``.

    Raises:
      InputError: ``returns`` is empty.
    """
    r = np.asarray(returns, np.float64)
    if r.size == 0:
        raise InputError("returns: the run made no evaluation")
    return {
        "eval_step": [int(s) for s in np.asarray(steps)],
        "eval_return": [float(v) for v in r],
        "auc": float(r.mean()),
        "final_return": float(r[-1]),
    }


def relative_gain(auc_new: float, auc_base: float) -> float:
    """``(auc_new - auc_base) / |auc_base|`` (``nan`` when either is not finite or
    ``auc_base`` is 0), e.g. the AUC gain of DynE-TD3 over TD3 relative to TD3's."""
    if not np.isfinite(auc_new) or not np.isfinite(auc_base) or auc_base == 0:
        return float("nan")
    return float((auc_new - auc_base) / abs(auc_base))
