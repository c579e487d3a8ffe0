"""Aggregation of offline-mujoco's metrics over cells (private to
:mod:`frugalrl.experiments.offline_mujoco`): tuned scores per dataset (Tables 7.1/7.2),
per-seed values and the paired parts and decisions its claims read."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from frugalrl.offline.sweep import run_key
from frugalrl.runner.evidence import Part, compare
from frugalrl.runner.experiment import Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.offline_mujoco import OfflineMujocoConfig


def values_of(metrics: dict[str, Metrics], env: str, kind: str, name: str) -> list[float]:
    return [
        float(m[name])
        for cid, m in sorted(metrics.items())
        if cid.startswith(f"{env}-{kind}-seed") and name in m
    ]


def table(config: OfflineMujocoConfig, metrics: dict[str, Metrics]) -> dict[tuple[str, str], Any]:
    """``{(env, kind): {algo: {"best": value, "mean": score, "std": ..., "by_value": {...}}}}``.

    Scores are means over seeds; each algorithm reports its best hyperparameter value
    (tuned as in Tables 7.1/7.2).
    """
    rows: dict[tuple[str, str], Any] = {}
    for env in config.envs:
        for kind in config.all_kinds():
            entry: dict[str, Any] = {}
            for algo, _, value in config.runs(kind):
                scores = values_of(metrics, env, kind, f"{run_key(algo, value)}:score")
                if not scores:
                    continue
                a = entry.setdefault(algo, {"by_value": {}})
                a["by_value"][value] = (float(np.mean(scores)), float(np.std(scores)), len(scores))
            for a in entry.values():
                best = max(a["by_value"], key=lambda v: a["by_value"][v][0])
                a["best"], (a["mean"], a["std"], a["n"]) = best, a["by_value"][best]
            if entry:
                rows[(env, kind)] = entry
    return rows


def compare_best(
    rows: dict[tuple[str, str], Any], kind: str, better: str, worse: str
) -> dict[str, float]:
    ev: dict[str, float] = {}
    wins = tested = 0
    for (env, k), entry in rows.items():
        if k != kind or better not in entry or worse not in entry:
            continue
        tested += 1
        b, w = entry[better]["mean"], entry[worse]["mean"]
        ev[f"{env}:{better}"], ev[f"{env}:{worse}"] = b, w
        wins += int(b > w if kind == "random" else b >= w)
    ev["datasets_tested"], ev["datasets_supporting"] = float(tested), float(wins)
    return ev


def spread(entry: dict[str, Any]) -> float:
    means = [v[0] for v in entry["by_value"].values()]
    return float(max(means) - min(means))


def seed_of(cell_id: str) -> int:
    return int(cell_id.rsplit("-seed", 1)[1])


def by_seed(metrics: dict[str, Metrics], env: str, kind: str, name: str) -> dict[int, float]:
    """``{seed: value}`` of a scalar metric over the cells of ``(env, kind)``."""
    return {
        seed_of(cid): float(m[name])
        for cid, m in metrics.items()
        if cid.startswith(f"{env}-{kind}-seed") and name in m
    }


def paired_part(name: str, a: dict[int, float], b: dict[int, float]) -> Part | None:
    """The part "mean of ``a - b`` above 0" over the seeds both have (``None``: none)."""
    seeds = sorted(set(a) & set(b))
    if not seeds:
        return None
    return compare(name, [a[s] for s in seeds], [b[s] for s in seeds])


def spread_by_seed(
    metrics: dict[str, Metrics], env: str, kind: str, algo: str, entry: dict[str, Any]
) -> dict[int, float]:
    """Per seed: the score at the best minus at the worst alpha (by seed mean): its mean
    over seeds is :func:`spread`."""
    by_value = entry["by_value"]
    worst = min(by_value, key=lambda v: by_value[v][0])
    hi = by_seed(metrics, env, kind, f"{run_key(algo, entry['best'])}:score")
    lo = by_seed(metrics, env, kind, f"{run_key(algo, worst)}:score")
    return {s: hi[s] - lo[s] for s in sorted(set(hi) & set(lo))}


def mean_of(metrics: dict[str, Metrics], env: str, kind: str, name: str) -> float | None:
    vals = values_of(metrics, env, kind, name)
    return float(np.mean(vals)) if vals else None


def paired_means(
    config: OfflineMujocoConfig,
    metrics: dict[str, Metrics],
    first: tuple[str, str],
    second: tuple[str, str],
    label: tuple[str, str],
    context: tuple[str, ...] = (),
) -> dict[str, float]:
    """Per diagnostic dataset and alpha: the seed means of ``first`` and ``second``
    (``(algo, metric)``); a pair supports when the first is larger. ``context``: algos
    whose mean Monte-Carlo Q^pi is reported beside them (the scale of the errors)."""
    ev: dict[str, float] = {}
    tested = wins = 0
    for env, kind in config.diag_datasets():
        for value in config.sweeps["revkl"]:
            a = mean_of(metrics, env, kind, f"{run_key(first[0], value)}:{first[1]}")
            b = mean_of(metrics, env, kind, f"{run_key(second[0], value)}:{second[1]}")
            if a is None or b is None:
                continue
            at = f"{env}:{kind}:alpha={value:g}"
            ev[f"{at}:{label[0]}"], ev[f"{at}:{label[1]}"] = a, b
            for algo in context:
                mc = mean_of(metrics, env, kind, f"{run_key(algo, value)}:mc_q")
                if mc is not None:
                    ev[f"{at}:{algo}:mc_q"] = mc
            tested += 1
            wins += int(a > b)
    ev["pairs_tested"], ev["pairs_supporting"] = float(tested), float(wins)
    return ev


def kl_mse_points(
    config: OfflineMujocoConfig, metrics: dict[str, Metrics], algo: str = "iterative-revkl"
) -> list[tuple[float, float]]:
    """``(KL, MSE of the independently trained Q)`` of every diagnosed ``algo`` policy
    (checkpoints where they were diagnosed with one, else the final policies; Fig 7.3
    left)."""
    points: list[tuple[float, float]] = []
    for env, kind in config.diag_datasets():
        for value in config.sweeps["revkl"]:
            p = run_key(algo, value)
            for cid, m in sorted(metrics.items()):
                if not cid.startswith(f"{env}-{kind}-seed") or f"{p}:kl_curve" not in m:
                    continue
                if f"{p}:heldout_mse_curve" in m:
                    points += zip(m[f"{p}:kl_curve"], m[f"{p}:heldout_mse_curve"], strict=True)
                elif f"{p}:heldout_mse" in m:
                    points.append((m[f"{p}:kl_curve"][-1], m[f"{p}:heldout_mse"]))
    return [(float(a), float(b)) for a, b in points]
