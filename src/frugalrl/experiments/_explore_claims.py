"""Claim helpers shared by the exploration experiments (hallway, deep-presets,
control-explore): selecting a group's cells, pairing groups by seed, mean and interval."""

from __future__ import annotations

from typing import Any

import numpy as np

from frugalrl.runner.experiment import Metrics


def matching(metrics: dict[str, Metrics], **params: Any) -> list[tuple[str, Metrics]]:
    """``(cell id, metrics)`` of the cells whose metrics hold every ``key=value`` of
    ``params``, in the order of ``metrics``."""
    return [(cid, m) for cid, m in metrics.items() if all(m.get(k) == v for k, v in params.items())]


def runs(metrics: dict[str, Metrics], **params: Any) -> list[Metrics]:
    """The matching cells' metrics, sorted by cell id."""
    return [m for _, m in sorted(matching(metrics, **params))]


def seed_of(cell_id: str) -> int | None:
    """The seed of a ``...-seedN`` cell id, or ``None``."""
    tail = cell_id.rsplit("-seed", 1)
    return int(tail[1]) if len(tail) == 2 and tail[1].isdigit() else None


def per_seed(metrics: dict[str, Metrics], key: str, **params: Any) -> dict[Any, float]:
    """``{seed: key}`` of the matching cells: keyed by the seed in the cell id, or by
    position in sorted cell-id order where the ids carry none (in sorted cell-id order)."""
    items = sorted(matching(metrics, **params))
    seeds = [seed_of(cid) for cid, _ in items]
    keys: list[Any] = seeds if None not in seeds else list(range(len(items)))
    return {k: float(m[key]) for k, (_, m) in zip(keys, items, strict=True)}


def paired(metrics: dict[str, Metrics], key: str, *groups: dict[str, Any]) -> list[np.ndarray]:
    """Per-seed ``key`` of each group (a dict of metric values its cells match) on the
    seeds every group has, in seed order (see :func:`per_seed`)."""
    by = [per_seed(metrics, key, **g) for g in groups]
    common = sorted(set.intersection(*(set(b) for b in by))) if by else []
    return [np.asarray([b[k] for k in common], np.float64) for b in by]


def mean_ci(values: Any, n_boot: int) -> tuple[float, float, float, int]:
    """``(mean, ci_low, ci_high, n)``: 95% percentile-bootstrap interval of the mean
    (bootstrap seed 0); NaNs and ``n = 0`` for no values."""
    from frugalrl.represent.measures import mean_curve_ci

    vals = np.asarray(values, float)
    if vals.size == 0:
        return float("nan"), float("nan"), float("nan"), 0
    lo, hi = mean_curve_ci(vals[None, :], n_boot=n_boot, seed=0)[0]
    return float(vals.mean()), float(lo), float(hi), int(vals.size)
