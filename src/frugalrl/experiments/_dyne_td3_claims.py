"""The claims of dyne-td3 (private to :mod:`frugalrl.experiments.dyne_td3`): DynE-TD3
learns faster than TD3 on every task of a family, and its gain grows with difficulty."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from frugalrl.dyne.curves import relative_gain
from frugalrl.dyne.families import FAMILIES
from frugalrl.runner.evidence import Part, compare, decide, part
from frugalrl.runner.experiment import Claim, Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.dyne_td3 import DynETD3ExpConfig

METHODS = ("dyne-td3", "td3")
"""The two methods compared in every task."""


def _mean_of(metrics: dict[str, Metrics], task: str, method: str, name: str) -> float:
    vals = [
        float(m[name])
        for m in metrics.values()
        if m.get("task") == task and m.get("method") == method
    ]
    return float(np.mean(vals)) if vals else float("nan")


def _count(metrics: dict[str, Metrics], task: str, method: str) -> int:
    return sum(1 for m in metrics.values() if m.get("task") == task and m.get("method") == method)


def _per_seed(metrics: dict[str, Metrics], task: str, method: str) -> dict[int, float]:
    """``{seed: AUC}`` of one method on one task (the seed read from the cell id)."""
    out = {}
    for cid, m in metrics.items():
        if m.get("task") == task and m.get("method") == method and "-seed" in cid:
            out[int(cid.rsplit("-seed", 1)[1])] = float(m["auc"])
    return out


def seed_gains(metrics: dict[str, Metrics], task: str) -> dict[int, float]:
    """``{seed: (AUC_DynE - AUC_TD3) / |mean AUC_TD3|}`` over the seeds both methods ran.

    The mean over seeds is :func:`relative_gain` of the mean AUCs; ``nan`` values when
    TD3's mean AUC is 0 or missing.
    """
    dyne, td3 = _per_seed(metrics, task, "dyne-td3"), _per_seed(metrics, task, "td3")
    scale = abs(float(np.mean(list(td3.values())))) if td3 else float("nan")
    ok = np.isfinite(scale) and scale > 0
    return {s: (dyne[s] - td3[s]) / scale if ok else float("nan") for s in dyne if s in td3}


def _faster_parts(metrics: dict[str, Metrics], tasks: list[str]) -> list[Part]:
    parts = []
    for t in tasks:
        dyne, td3 = _per_seed(metrics, t, "dyne-td3"), _per_seed(metrics, t, "td3")
        seeds = sorted(set(dyne) & set(td3))
        a, b = [dyne[s] for s in seeds], [td3[s] for s in seeds]
        parts.append(compare(f"{t}:auc_dyne_td3_minus_td3", a, b))
    return parts


def _grows_parts(metrics: dict[str, Metrics], source: str, harder: list[str]) -> list[Part]:
    src = seed_gains(metrics, source)
    parts = []
    for t in harder:
        gain = seed_gains(metrics, t)
        both = sorted(set(gain) & set(src))
        parts.append(part(f"{t}:relative_auc_gain", list(gain.values()), 0.0, True))
        parts.append(
            part(
                f"{t}_minus_{source}:relative_auc_gain",
                [gain[s] - src[s] for s in both],
                0.0,
                True,
            )
        )
    return parts


THESIS_FASTER = (
    "Fig 5.5, mean of 8 seeds with bootstrapped 95% intervals: on every task TD3 learns "
    "faster with the DynE action space than with raw actions (curves only; no number in "
    "the text)"
)
THESIS_GROWS = (
    "§5.6.1, Fig 5.5: 'the gains from DynE increase as the tasks become harder' (curves "
    "only; no number in the text)"
)


def claims(config: DynETD3ExpConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 5.5, per family: DynE-TD3 learns faster on every task; the gain grows with difficulty."""
    out = []
    for family, order in FAMILIES.items():
        tasks = [t for t in order if t in config.tasks]
        if not tasks:
            continue
        evidence: dict[str, float] = {"seeds": float(config.seeds)}
        faster, complete = True, True
        gains: dict[str, float] = {}
        for t in tasks:
            dyne, td3 = _mean_of(metrics, t, "dyne-td3", "auc"), _mean_of(metrics, t, "td3", "auc")
            complete &= all(_count(metrics, t, m) == config.seeds for m in METHODS)
            faster &= bool(dyne > td3)  # False when either is nan
            gains[t] = relative_gain(dyne, td3)
            evidence.update(
                {
                    f"{t}:auc_dyne_td3": dyne,
                    f"{t}:auc_td3": td3,
                    f"{t}:auc_gain": dyne - td3,
                    f"{t}:relative_auc_gain": gains[t],
                    f"{t}:final_dyne_td3": _mean_of(metrics, t, "dyne-td3", "final_return"),
                    f"{t}:final_td3": _mean_of(metrics, t, "td3", "final_return"),
                }
            )
        names = ", ".join(tasks)
        f_decisive, f_why, f_ci = decide(_faster_parts(metrics, tasks))
        out.append(
            Claim(
                id=f"dyne-td3-faster-{family}",
                statement=(
                    f"TD3 learns faster with the DynE action space (trained once on "
                    f"{order[0]}, transferred) than with raw actions on every task of the "
                    f"{family} family run here ({names}): higher area under the evaluation "
                    f"curve over {config.steps} steps, mean over {config.seeds} seed(s) "
                    "(§5.6.1, Fig 5.5)."
                ),
                reproduced=complete and faster,
                evidence={**evidence, **f_ci},
                decisive=f_decisive,
                why=f_why,
                thesis=THESIS_FASTER,
            )
        )
        harder = [t for t in tasks if t != order[0]]
        if order[0] in tasks and harder:
            src = gains[order[0]]
            # a smaller loss is no gain: the harder tasks' gains must also be positive
            grows = all(bool(gains[t] > max(src, 0.0)) for t in harder)  # False on nan
            g_decisive, g_why, g_ci = decide(_grows_parts(metrics, order[0], harder))
            out.append(
                Claim(
                    id=f"dyne-gain-grows-{family}",
                    statement=(
                        "The gains from DynE increase as the tasks become harder: the AUC "
                        "gain of DynE-TD3 over TD3 relative to TD3's AUC, (AUC_DynE - "
                        f"AUC_TD3) / |AUC_TD3|, is positive on {', '.join(harder)} and larger "
                        f"there than on the source task {order[0]} (§5.6.1, Fig 5.5)."
                    ),
                    reproduced=complete and grows,
                    evidence={
                        f"{t}:{name}": evidence[f"{t}:{name}"]
                        for t in tasks
                        for name in ("relative_auc_gain", "auc_gain")
                    }
                    | g_ci,
                    decisive=g_decisive,
                    why=g_why,
                    thesis=THESIS_GROWS,
                )
            )
    return out
