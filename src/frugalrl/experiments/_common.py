"""Glue shared by the chapter-4 experiments: probe config, per-cell metrics, seed aggregation.

A cell stores its loss-data curve as flat lists (``sizes``, ``nll_mean``, ``error_mean``)
plus the measures of that curve alone. :func:`aggregate_curves` stacks the cells of one
representation into one :class:`LossDataCurve` whose seed axis is the cells, so claims and
plots read measures off the mean curve over seeds, as the thesis does (App. 4.A).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl.represent.curves import LossDataCurve
from frugalrl.represent.measures import compute_measures, esc, mdl, sdl, va
from frugalrl.represent.probes import ProbeConfig
from frugalrl.represent.report import Comparison
from frugalrl.runner.evidence import MIN_SEEDS, compare
from frugalrl.runner.experiment import Metrics


def probe_config(config: Any) -> ProbeConfig:
    """The probe of an experiment config (fields ``hidden, learning_rate, steps, batch_size``)."""
    return ProbeConfig(
        hidden=tuple(config.hidden),
        learning_rate=float(config.learning_rate),
        steps=int(config.steps),
        batch_size=int(config.batch_size),
    )


def eps_key(eps: float) -> str:
    """Metric-name fragment of a tolerance, e.g. ``0.1 -> "eps0.1"``."""
    return f"eps{eps:g}"


def curve_measures(
    sizes: np.ndarray,
    nll: np.ndarray,
    error: np.ndarray,
    uniform_cost: float,
    eps: Sequence[float],
    small_n: int,
) -> Metrics:
    """Flat metrics of one loss-data curve: the curve and its measures at the ends of the grid.

    Args:
      sizes: ``(K,)`` grid of evaluation-set sizes.
      nll: ``(K,)`` mean validation NLL (nats).
      error: ``(K,)`` mean validation 0-1 error.
      uniform_cost: per-example nats of the first MDL block.
      eps: tolerances for SDL and eSC (on the NLL).
      small_n: the "small" evaluation-set size, a grid point; "large" is the last one.
        (It should not be the first grid point: there MDL is ``n_1 * uniform_cost`` for
        every representation, by the left-edge Riemann sum of App. 4.A.)

    Returns:
      ``sizes, nll_mean, error_mean`` lists; ``uniform_cost, n_small, n_large``; for
      ``at`` in ``small, large``: ``va_nll_<at>, va_error_<at>, mdl_<at>`` and per eps
      ``sdl_<eps>_<at>, esc_<eps>_<at>`` with ``..._lower_bound`` as 0/1.
    """
    sizes = np.asarray(sizes, np.int64)
    nll = np.asarray(nll, np.float64)
    error = np.asarray(error, np.float64)
    out: Metrics = {
        "sizes": [int(s) for s in sizes],
        "nll_mean": [float(v) for v in nll],
        "error_mean": [float(v) for v in error],
        "uniform_cost": float(uniform_cost),
        "n_small": int(small_n),
        "n_large": int(sizes[-1]),
    }
    for at, n in (("small", int(small_n)), ("large", int(sizes[-1]))):
        out[f"va_nll_{at}"] = va(sizes, nll, n)
        out[f"va_error_{at}"] = va(sizes, error, n)
        out[f"mdl_{at}"] = mdl(sizes, nll, n, uniform_cost)
        for e in eps:
            value, lower = sdl(sizes, nll, e, n, uniform_cost)
            out[f"sdl_{eps_key(e)}_{at}"] = value
            out[f"sdl_{eps_key(e)}_{at}_lower_bound"] = int(lower)
            value, lower = esc(sizes, nll, e, n)
            out[f"esc_{eps_key(e)}_{at}"] = value
            out[f"esc_{eps_key(e)}_{at}_lower_bound"] = int(lower)
    return out


def aggregate_curves(
    metrics: dict[str, Metrics], representations: Sequence[str]
) -> dict[str, LossDataCurve]:
    """Stack finished cells into one curve per representation; seed axis = cells.

    Args:
      metrics: ``cell_id -> metrics`` with ``representation, sizes, nll_mean, error_mean,
        uniform_cost`` (cells with another grid than the first are skipped).
      representations: names to collect, in order; absent ones are left out.

    Returns:
      ``name -> LossDataCurve`` with ``losses[metric]`` of shape ``(K, cells)``.
    """
    out: dict[str, LossDataCurve] = {}
    for rep in representations:
        mine = [m for _, m in sorted(metrics.items()) if m.get("representation") == rep]
        if not mine:
            continue
        sizes = np.asarray(mine[0]["sizes"], np.int64)
        same = [m for m in mine if np.array_equal(np.asarray(m["sizes"], np.int64), sizes)]
        out[rep] = LossDataCurve(
            name=rep,
            sizes=sizes,
            losses={
                k: np.stack([np.asarray(m[f"{k}_mean"], np.float64) for m in same], axis=1)
                for k in ("nll", "error")
            },
            task="classification",
            num_classes=2 if "num_classes" not in same[0] else int(same[0]["num_classes"]),
            uniform_cost=float(same[0]["uniform_cost"]),
        )
    return out


def comparison(
    curves: dict[str, LossDataCurve],
    eps: Sequence[float],
    metric: str = "nll",
    at: Sequence[int] | None = None,
) -> Comparison:
    """A :class:`Comparison` of aggregated curves with measures at ``at`` (default: grid ends)."""
    measures = {
        name: compute_measures(c, eps=list(eps), at=at, metric=metric, n_boot=1000, seed=0)
        for name, c in curves.items()
    }
    return Comparison(curves=curves, measures=measures, eps=list(eps), metric=metric)


def plot_curves(
    curves: dict[str, LossDataCurve], eps: Sequence[float], outdir: Path, stem: str
) -> list[Path]:
    """Log-log loss-data curves (mean over seeds, bootstrap band): one PNG for NLL, one for error.

    Args:
      curves: from :func:`aggregate_curves`.
      eps: NLL tolerances drawn as dashed lines on the NLL plot.
      outdir: folder of the PNGs.
      stem: file-name prefix; writes ``<stem>_nll.png`` and ``<stem>_error.png``.

    Returns:
      The paths written.
    """
    paths = []
    for metric, lines in (("nll", list(eps)), ("error", [])):
        path = Path(outdir) / f"{stem}_{metric}.png"
        comparison(curves, lines, metric).plot(path)
        paths.append(path)
    return paths


def per_seed_measure(
    metrics: dict[str, Metrics], representation: str, kind: str, n: int
) -> dict[int, float]:
    """``seed -> VA (validation NLL) or MDL at n`` of each finished cell's own curve.

    Cells are named ``<representation>-seed<k>``; the mean over seeds of either measure
    equals the measure of the seed-averaged curve (both are linear in the curve).
    """
    out: dict[int, float] = {}
    prefix = f"{representation}-seed"
    for cid, m in metrics.items():
        if not cid.startswith(prefix) or m.get("representation") != representation:
            continue
        sizes, nll = np.asarray(m["sizes"], np.int64), np.asarray(m["nll_mean"], np.float64)
        value = va(sizes, nll, n) if kind == "VA" else mdl(sizes, nll, n, m["uniform_cost"])
        out[int(cid[len(prefix) :])] = float(value)
    return out


def paired(a: dict[int, float], b: dict[int, float]) -> tuple[list[float], list[float]]:
    """The values of the seeds both ``a`` and ``b`` have, in seed order."""
    seeds = sorted(set(a) & set(b))
    return [a[s] for s in seeds], [b[s] for s in seeds]


def ranking_flip_decision(
    small: dict[str, dict[int, float]], large: dict[str, dict[int, float]], flipped: bool
) -> tuple[bool, str, dict[str, float]]:
    """Whether per-seed measures decide a "the ranking changes with n" claim.

    A pair of representations *decidedly swaps* when the 95% intervals of its paired
    per-seed difference at both sizes exclude 0 with opposite signs. A changed ranking is
    decided by one such pair; an unchanged one when every pair's order is decided (both
    intervals exclude 0) at both sizes.
    """
    names = sorted(small)
    evidence: dict[str, float] = {}
    swaps, open_pairs = [], []
    seeds = 0
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            decided_signs = []
            for at, table in (("small", small), ("large", large)):
                x, y = paired(table[a], table[b])
                seeds = max(seeds, len(x))
                p = compare(f"{a}_minus_{b}_{at}", x, y)
                lo, hi = p.interval
                evidence[f"{p.name}_ci_low"], evidence[f"{p.name}_ci_high"] = lo, hi
                decided_signs.append(0 if not p.decided else (1 if lo > 0 else -1))
            if 0 in decided_signs or len(x) < MIN_SEEDS:
                open_pairs.append(f"{a}/{b}")
            elif decided_signs[0] != decided_signs[1]:
                swaps.append(f"{a}/{b}")
    evidence["interval_seeds"] = float(seeds)
    if seeds < MIN_SEEDS:
        return False, f"only {seeds} seed(s): fewer than {MIN_SEEDS} cannot order them", evidence
    if flipped and swaps:
        return True, f"{', '.join(swaps)} swap with both 95% intervals excluding 0", evidence
    if flipped:
        return False, "no pair's swap has both 95% intervals excluding 0", evidence
    if open_pairs:
        return False, f"the order of {', '.join(open_pairs)} is within noise", evidence
    return True, "every pair's order is decided (95% intervals exclude 0) at both n", evidence


def unanimous_decision(per_seed_verdicts: Sequence[bool], verdict: bool) -> tuple[bool, str]:
    """A yes/no property read off curves is decided when every seed's own curve agrees
    with the verdict of the seed-averaged curve (at least :data:`MIN_SEEDS` seeds)."""
    n = len(per_seed_verdicts)
    agree = sum(bool(v) == bool(verdict) for v in per_seed_verdicts)
    if n < MIN_SEEDS:
        return False, f"only {n} seed(s): fewer than {MIN_SEEDS} cannot decide it"
    if agree == n:
        return True, f"all {n} seeds' own curves give the same verdict as their mean"
    return False, f"{agree} of {n} seeds' own curves give the mean curve's verdict"
