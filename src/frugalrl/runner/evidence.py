"""When a run can decide a claim: bootstrap intervals and the decisiveness rule.

A claim of the form "statistic beyond threshold" is *decided* by a run when the 95%
bootstrap interval of the statistic lies wholly on one side of the threshold: then the
verdict would not flip with another draw of the same number of seeds. A conjunction of
such parts is decided when every part is, or when one part is decided against (the
claim fails whatever the others do). The intervals are percentile bootstrap intervals of
the mean over seeds (``scipy.stats.bootstrap``), with a fixed resampling seed so that a
re-render gives the same numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

LEVEL = 0.95
"""Confidence level of every interval."""

RESAMPLES = 10_000
"""Bootstrap resamples."""

MIN_SEEDS = 5
"""Fewest independent seeds for which an interval is trusted to decide anything."""


def mean_interval(values: Sequence[float] | np.ndarray, seed: int = 0) -> tuple[float, float]:
    """95% percentile-bootstrap interval of the mean of ``values``.

    One value gives the degenerate interval ``(v, v)``; identical values likewise.
    """
    x = np.asarray(values, np.float64).ravel()
    if x.size == 0:
        return float("nan"), float("nan")
    if x.size == 1 or np.all(x == x[0]):
        return float(x[0]), float(x[0])
    res = stats.bootstrap(
        (x,),
        np.mean,
        confidence_level=LEVEL,
        n_resamples=RESAMPLES,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


@dataclass(frozen=True)
class Part:
    """One inequality of a claim, measured over seeds.

    Attributes:
      name: what is measured, e.g. ``"policy_mean_tv"``.
      values: one value per independent seed.
      threshold: the claim's threshold.
      above: the claim wants the mean above (``True``) or below (``False``) ``threshold``.
    """

    name: str
    values: tuple[float, ...]
    threshold: float
    above: bool

    @property
    def interval(self) -> tuple[float, float]:
        """95% bootstrap interval of the mean."""
        return mean_interval(self.values)

    @property
    def holds(self) -> bool:
        """The mean is on the claimed side of the threshold."""
        m = float(np.mean(self.values))
        return m >= self.threshold if self.above else m <= self.threshold

    @property
    def decided(self) -> bool:
        """The interval lies wholly on one side of the threshold."""
        lo, hi = self.interval
        return bool(lo > self.threshold or hi < self.threshold)


def part(name: str, values: Sequence[float] | np.ndarray, threshold: float, above: bool) -> Part:
    """A :class:`Part` (values copied into a tuple)."""
    return Part(name, tuple(float(v) for v in np.asarray(values).ravel()), float(threshold), above)


def decide(parts: Sequence[Part]) -> tuple[bool, str, dict[str, float]]:
    """``(decisive, why, evidence)`` of the conjunction of ``parts``.

    The evidence holds each part's interval (``<name>_ci_low`` / ``_ci_high``) and seed
    count. Fewer than :data:`MIN_SEEDS` seeds in any part is never decisive.
    """
    evidence: dict[str, float] = {}
    for p in parts:
        lo, hi = p.interval
        evidence[f"{p.name}_ci_low"] = lo
        evidence[f"{p.name}_ci_high"] = hi
    seeds = min((len(p.values) for p in parts), default=0)
    evidence["interval_seeds"] = float(seeds)
    if seeds < MIN_SEEDS:
        return (
            False,
            f"only {seeds} seed(s): fewer than {MIN_SEEDS} cannot separate the methods",
            evidence,
        )
    against = [p for p in parts if p.decided and not p.holds]
    open_parts = [p for p in parts if not p.decided]
    if against:
        names = ", ".join(p.name for p in against)
        return (
            True,
            f"the 95% interval of {names} lies wholly on the wrong side of its threshold",
            evidence,
        )
    if open_parts:
        names = ", ".join(p.name for p in open_parts)
        return (
            False,
            f"the 95% interval of {names} straddles its threshold over {seeds} seeds",
            evidence,
        )
    return True, f"every 95% interval ({seeds} seeds) lies wholly on the claimed side", evidence


Decision = tuple[bool, str, dict[str, float]]
"""``(decisive, why, evidence)``, as :func:`decide` returns it."""


def decide_all(parts: list[Part], unit: str) -> Decision:
    """:func:`decide` of "every part holds"; undecided when there is no part."""
    if not parts:
        return False, f"no {unit} tested", {}
    return decide(parts)


def decide_most(parts: list[Part], unit: str) -> Decision:
    """``(decisive, why, evidence)`` of "more than half of the parts hold" (each part's
    mean on the claimed side of its threshold): decided for when more than half of the
    95% intervals lie wholly on the claimed side, against when at least half lie wholly
    on the wrong side (then no draw of the others can make a majority); undecided with
    fewer than :data:`MIN_SEEDS` seeds or no part."""
    if not parts:
        return False, f"no {unit} tested", {}
    decisive, why, evidence = decide(parts)
    seeds = int(evidence["interval_seeds"])
    if seeds < MIN_SEEDS:
        return decisive, why, evidence
    n = len(parts)
    won = sum(p.decided and p.holds for p in parts)
    lost = sum(p.decided and not p.holds for p in parts)
    if won > n / 2:
        why = f"the 95% intervals of {won} of {n} {unit} lie wholly on the claimed side"
        return True, f"{why} ({seeds} seeds)", evidence
    if lost >= n / 2:
        why = f"the 95% intervals of {lost} of {n} {unit} lie wholly on the wrong side"
        return True, f"{why} ({seeds} seeds): no majority is possible", evidence
    why = f"{won} of {n} {unit} decided for, {lost} against, {n - won - lost} straddle"
    return False, f"{why} the threshold over {seeds} seeds", evidence


def compare(name: str, a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> Part:
    """The part "mean of ``a - b`` above 0", for values paired by seed."""
    x, y = np.asarray(a, np.float64).ravel(), np.asarray(b, np.float64).ravel()
    if x.shape != y.shape:
        raise ValueError(f"{name}: paired values need equal lengths, got {x.size} and {y.size}")
    return part(name, x - y, 0.0, True)
