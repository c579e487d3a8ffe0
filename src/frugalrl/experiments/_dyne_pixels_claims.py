"""The claims of dyne-pixels (private to :mod:`frugalrl.experiments.dyne_pixels`): the
ranking of the representations, and DynE against its deterministic ablations."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from frugalrl.dyne.pixel_representations import REPRESENTATIONS as METHODS
from frugalrl.represent.measures import mean_curve_ci
from frugalrl.runner.evidence import compare as paired_difference
from frugalrl.runner.evidence import decide
from frugalrl.runner.experiment import Claim, Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.dyne_pixels import DynEPixelsConfig

RANKING = (("sa-dyne", ">=", "s-dyne"), ("s-dyne", ">", "vae"), ("s-dyne", ">", "pixel-td3"))
"""The comparisons of ``dyne-pixels-ranking``: ``(better, rule, worse)``."""

ABLATIONS = (("s-dyne", ">", "s-deterministic"), ("sa-dyne", ">", "sa-deterministic"))
"""The comparisons of ``dyne-beats-deterministic``."""


def final_stats(
    metrics: dict[str, Metrics], task: str, method: str, n_boot: int = 1000
) -> tuple[float, float, float, int]:
    """``(mean, ci_low, ci_high, seeds)`` of the final evaluation return over seeds
    (95% percentile bootstrap; ``nan`` and 0 seeds when the method has no run)."""
    vals = np.asarray(
        [
            float(m["final_return"])
            for m in metrics.values()
            if m.get("task") == task and m.get("method") == method and "final_return" in m
        ],
        np.float64,
    )
    if vals.size == 0:
        return float("nan"), float("nan"), float("nan"), 0
    lo, hi = mean_curve_ci(vals[None, :], n_boot=n_boot, seed=0)[0]
    return float(vals.mean()), float(lo), float(hi), int(vals.size)


def compare(
    config: DynEPixelsConfig,
    metrics: dict[str, Metrics],
    comparisons: tuple[tuple[str, str, str], ...],
) -> tuple[bool, list[str], list[str], dict[str, float]]:
    """Check ``better RULE worse`` on the seed means of every task of the run.

    A comparison is tested when both its methods have all ``config.seeds`` seeds on every
    task; untested ones are reported, never counted as holding.

    Args:
      config: the run's config (tasks, seeds, n_boot).
      metrics: every cell's metrics.
      comparisons: ``(better, ">" | ">=", worse)`` method triples.

    Returns:
      ``(holds, tested, untested, evidence)``: ``holds`` when at least one comparison was
      tested and every tested one holds on every task; ``tested`` / ``untested`` name the
      comparisons (``"BETTER RULE WORSE"``); evidence has ``TASK/METHOD/mean|ci_low|ci_high``,
      ``TASK/BETTER-vs-WORSE`` (1/0), ``missing:METHOD`` for methods without complete
      runs, ``comparisons_tested`` and ``comparisons_total``.
    """
    names = sorted({m for b, _, w in comparisons for m in (b, w)}, key=METHODS.index)
    evidence: dict[str, float] = {"seeds": float(config.seeds)}
    complete = dict.fromkeys(names, True)
    stats = {}
    for task in config.tasks:
        for m in names:
            mean, lo, hi, n = stats[task, m] = final_stats(metrics, task, m, config.n_boot)
            if n == 0 or n < config.seeds:
                complete[m] = False
                continue
            evidence.update({f"{task}/{m}/mean": mean, f"{task}/{m}/ci_low": lo})
            evidence[f"{task}/{m}/ci_high"] = hi
    evidence.update({f"missing:{m}": 1.0 for m, ok in complete.items() if not ok})
    holds, tested, untested = True, [], []
    for better, rule, worse in comparisons:
        label = f"{better} {rule} {worse}"
        if not (complete[better] and complete[worse]):
            untested.append(label)
            continue
        tested.append(label)
        for task in config.tasks:
            b, w = stats[task, better][0], stats[task, worse][0]
            ok = bool(b >= w) if rule == ">=" else bool(b > w)  # False on nan
            evidence[f"{task}/{better}-vs-{worse}"] = float(ok)
            holds = holds and ok
    evidence["comparisons_tested"] = float(len(tested))
    evidence["comparisons_total"] = float(len(comparisons))
    return bool(tested and holds), tested, untested, evidence


def _seed_finals(metrics: dict[str, Metrics], task: str, method: str) -> dict[int, float]:
    """``{seed: final return}`` of one method on one task (seed read from the cell id)."""
    return {
        int(cid.rsplit("-seed", 1)[1]): float(m["final_return"])
        for cid, m in metrics.items()
        if m.get("task") == task and m.get("method") == method and "final_return" in m
        and "-seed" in cid
    }  # fmt: skip


def decision(
    config: DynEPixelsConfig,
    metrics: dict[str, Metrics],
    comparisons: tuple[tuple[str, str, str], ...],
    tested: list[str],
    untested: list[str],
) -> tuple[bool, str, dict[str, float]]:
    """``(decisive, why, intervals)`` of the tested comparisons, paired by seed, per task.

    Untested comparisons are open: with any, the claim can be decided only against.
    """
    if not tested:
        return False, "no comparison of this claim ran completely", {}
    parts = []
    for better, rule, worse in comparisons:
        if f"{better} {rule} {worse}" not in tested:
            continue
        for task in config.tasks:
            b, w = _seed_finals(metrics, task, better), _seed_finals(metrics, task, worse)
            seeds = sorted(set(b) & set(w))
            parts.append(
                paired_difference(
                    f"{task}/{better}-minus-{worse}", [b[s] for s in seeds], [w[s] for s in seeds]
                )
            )
    decisive, why, intervals = decide(parts)
    against = decisive and not all(p.holds for p in parts)
    if untested and not against:
        return False, f"not run: {'; '.join(untested)} (and: {why})", intervals
    return decisive, why, intervals


THESIS = {
    "dyne-pixels-ranking": (
        "Fig 5.6, 8 seeds per task: TD3 from pixels diverges on all three tasks, VAE and "
        "DARLA learn gradually at best, S-DynE and S-Deterministic far better, SA-DynE "
        "best, nearly TD3 from states (curves only; no number in the text)"
    ),
    "dyne-beats-deterministic": (
        "Fig 5.6: S-DynE and SA-DynE outperform their deterministic ablations (curves only; "
        "no number in the text)"
    ),
}
"""What the thesis shows for each claim."""


def _note(tested: list[str], untested: list[str]) -> str:
    if not untested:
        return ""
    if not tested:
        return " NOT TESTED in this run: none of its methods' comparisons ran completely."
    return (
        f" Tested on {len(tested)} of {len(tested) + len(untested)} comparisons "
        f"({'; '.join(tested)}); not run: {'; '.join(untested)}."
    )


def claims(config: DynEPixelsConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 5.6: SA-DynE >= S-DynE > VAE and pixel TD3; DynE beats its deterministic ablations."""
    tasks = ", ".join(config.tasks)
    rendered = [float(m.get("rendering_available", 0.0)) for m in metrics.values()]
    render_ok = float(bool(rendered) and min(rendered) == 1.0)
    what = f"mean final evaluation return over {config.seeds} seed(s) after {config.steps} steps"
    out = []
    for claim_id, comparisons, text in (
        (
            "dyne-pixels-ranking",
            RANKING,
            "SA-DynE >= S-DynE > VAE and S-DynE > TD3 on raw pixels",
        ),
        (
            "dyne-beats-deterministic",
            ABLATIONS,
            "S-DynE > S-Deterministic and SA-DynE > SA-Deterministic (the same models "
            "without noise or KL)",
        ),
    ):
        ok, tested, untested, ev = compare(config, metrics, comparisons)
        ev["rendering_available"] = render_ok
        decisive, why, intervals = decision(config, metrics, comparisons, tested, untested)
        out.append(
            Claim(
                id=claim_id,
                statement=(
                    f"TD3 from pixels on {tasks}: {text} ({what}; §5.6.2, Fig 5.6)."
                    + _note(tested, untested)
                ),
                reproduced=ok,
                evidence=ev | intervals,
                decisive=decisive,
                why=why,
                thesis=THESIS[claim_id],
            )
        )
    return out
