"""Shared glue of the chapter-6 experiments (bandit-stability, -error, -classification).

Cells return flat metrics: scalars and 1-D lists. Matrices and per-member curves are
flattened and their shapes stored beside them (``*_rows`` / ``*_cols``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from frugalrl.bandits import LearnerConfig, TrainResult

CURVE_METRICS = ("train_objective", "train_value", "test_value", "test_optimal")

# Synthetic learners of §6.6.1: policy-based IPS (b = 0), value-based DM, full feedback,
# and (Fig 6.2 extras) doubly robust without / with two-fold cross-fitting.
SYNTHETIC_LEARNERS: dict[str, dict[str, Any]] = {
    "policy": {"objective": "ips"},
    "value": {"objective": "dm"},
    "full": {"objective": "full"},
    "dr": {"objective": "dr"},
    "dr-crossfit": {"objective": "dr"},
}


def learner_config(
    base: LearnerConfig, name: str, table: Mapping[str, Mapping[str, Any]]
) -> LearnerConfig:
    """``base`` with the fields of learner ``name`` from ``table``."""
    return replace(base, **dict(table[name]))


def curve_metrics(result: TrainResult, prefix: str = "curve") -> dict[str, Any]:
    """Flatten learning curves: ``{prefix}_{metric}`` (S*P values), shape and epochs."""
    out: dict[str, Any] = {f"{prefix}_epochs": [int(e) for e in result.curve_epochs]}
    for m in CURVE_METRICS:
        arr = np.asarray(result.curves[m], dtype=np.float64)
        out[f"{prefix}_{m}"] = arr.ravel().tolist()
        out[f"{prefix}_rows"], out[f"{prefix}_cols"] = int(arr.shape[0]), int(arr.shape[1])
    return out


def unflatten_curves(
    metrics: Mapping[str, Any], prefix: str = "curve"
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Inverse of :func:`curve_metrics`."""
    rows, cols = int(metrics[f"{prefix}_rows"]), int(metrics[f"{prefix}_cols"])
    curves = {
        m: np.asarray(metrics[f"{prefix}_{m}"], dtype=np.float64).reshape(rows, cols)
        for m in CURVE_METRICS
    }
    return curves, np.asarray(metrics[f"{prefix}_epochs"])


def matrix_metrics(name: str, matrix: np.ndarray) -> dict[str, Any]:
    """Flatten a matrix into ``{name}`` plus ``{name}_rows`` / ``{name}_cols``."""
    m = np.asarray(matrix, dtype=np.float64)
    return {
        name: m.ravel().tolist(),
        f"{name}_rows": int(m.shape[0]),
        f"{name}_cols": int(m.shape[1]),
    }


def unflatten_matrix(metrics: Mapping[str, Any], name: str) -> np.ndarray:
    """Inverse of :func:`matrix_metrics`."""
    return np.asarray(metrics[name], dtype=np.float64).reshape(
        int(metrics[f"{name}_rows"]), int(metrics[f"{name}_cols"])
    )
