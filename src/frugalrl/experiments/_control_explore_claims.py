"""Claims of ``control-explore`` (Fig 3.5/3.6 and 3.8; see
:mod:`frugalrl.experiments.control_explore`): per-task means with 95% bootstrap intervals,
paired by seed."""

from __future__ import annotations

from typing import Any

import numpy as np

from frugalrl.experiments._explore_claims import matching, mean_ci
from frugalrl.experiments._explore_claims import per_seed as per_seed_of
from frugalrl.runner.evidence import Part, compare, decide, part
from frugalrl.runner.experiment import Claim, Metrics

ORIGINAL_TASKS = (
    "ball_in_cup-catch",
    "reacher-hard",
    "finger-turn_hard",
    "walker-walk",
)
"""The four original Control Suite tasks of §3.5.2."""
EXPLORE_TASKS = tuple(f"{t}_explore" for t in ORIGINAL_TASKS)
"""Their explore variants (App. 3.D)."""


def _runs(metrics: dict[str, Metrics], task: str, method: str) -> list[Metrics]:
    # in the order of ``metrics`` (the curves' means and intervals are computed in it)
    return [m for _, m in matching(metrics, task=task, method=method)]


def final_stats(
    metrics: dict[str, Metrics], task: str, method: str, n_boot: int = 1000
) -> tuple[float, float, float, int]:
    """``(mean, ci_low, ci_high, seeds)`` of the return after N episodes over seeds."""
    return mean_ci([r["final_return"] for r in _runs(metrics, task, method)], n_boot)


def curve_stats(
    metrics: dict[str, Metrics], task: str, method: str, n_boot: int = 1000
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``(episodes, mean, ci (K, 2))`` of the evaluation curve over seeds, or ``None``."""
    from frugalrl.represent.measures import mean_curve_ci

    runs = _runs(metrics, task, method)
    if not runs:
        return None
    k = min(len(r["eval_return"]) for r in runs)
    if k == 0:
        return None
    arr = np.asarray([np.asarray(r["eval_return"], float)[:k] for r in runs]).T  # (K, S)
    eps = np.asarray(runs[0]["eval_episodes"][:k], float)
    return eps, arr.mean(1), mean_curve_ci(arr, n_boot=n_boot, seed=0)


def per_seed(metrics: dict[str, Metrics], task: str, method: str) -> dict[Any, float]:
    """``{seed: return after N episodes}`` of one (task, method): keyed by the seed in the
    cell id, or by position in sorted cell-id order where the ids carry none."""
    return per_seed_of(metrics, "final_return", task=task, method=method)


def _compare(
    config: Any,
    metrics: dict[str, Metrics],
    tasks: tuple[str, ...],
    better: str,
    worse: str,
    rule: str,
) -> tuple[bool, dict[str, float], list[str], list[Part]]:
    ok, evidence, tested, parts = True, {}, [], []
    for t in tasks:
        b = final_stats(metrics, t, better, config.n_boot)
        w = final_stats(metrics, t, worse, config.n_boot)
        if b[3] == 0 or w[3] == 0:
            continue
        for name, s in ((better, b), (worse, w)):
            evidence[f"{t}/{name}/mean"] = s[0]
            evidence[f"{t}/{name}/ci_low"] = s[1]
            evidence[f"{t}/{name}/ci_high"] = s[2]
        if b[0] == 0.0 and w[0] == 0.0 and b[2] == 0.0 and w[2] == 0.0:
            evidence[f"{t}/no_signal"] = 1.0  # both exactly 0: this task cannot decide
            continue
        tested.append(t)
        pb, pw = per_seed(metrics, t, better), per_seed(metrics, t, worse)
        if rule == "geq_ci_low":
            ok = ok and b[0] >= w[1]
            # the claim's own threshold, the low end of the worse method's interval
            parts.append(part(f"{t}/{better}_vs_{worse}_ci_low", list(pb.values()), w[1], True))
        else:  # strictly greater mean
            ok = ok and b[0] > w[0]
            common = sorted(set(pb) & set(pw))
            parts.append(
                compare(
                    f"{t}/{better}_minus_{worse}",
                    [pb[k] for k in common],
                    [pw[k] for k in common],
                )
            )
    evidence["tasks_tested"] = float(len(tested))
    return bool(ok and tested), evidence, tested, parts


def _decide(parts: list[Part]) -> tuple[bool, str, dict[str, float]]:
    """``decide`` over the tested tasks' parts; no tested task decides nothing."""
    if not parts:
        return False, "no task gave a signal (every return exactly 0, or no cells)", {}
    return decide(parts)


def _where(tested: list[str], of: int, evidence: dict[str, float]) -> str:
    silent = sorted(k.split("/")[0] for k in evidence if k.endswith("/no_signal"))
    note = f" No signal (every return exactly 0) on: {', '.join(silent)}." if silent else ""
    if not tested:
        return f" Not decided: none of the {of} tasks gave a signal in this run.{note}"
    return f" Tested on {len(tested)} of {of}: {', '.join(tested)}.{note}"


def claims(config: Any, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 3.5/3.6 (originals, explore variants) and, with SAC 2Q, Fig 3.8; each decided by
    the 95% bootstrap intervals of its tested tasks (all of them must be decided)."""
    out = []
    ok, ev, tested, parts = _compare(
        config, metrics, ORIGINAL_TASKS, "sac_deep", "sac", "geq_ci_low"
    )
    ev["seeds"] = float(config.seeds)
    decisive, why, intervals = _decide(parts)
    out.append(
        Claim(
            "deep-matches-sac-originals",
            "Fig 3.5/3.6: on the original Control Suite tasks SAC + DEEP performs as well as "
            "or better than SAC (DEEP's mean return after "
            f"{config.episodes} episodes >= the low end of SAC's 95% CI)."
            + _where(tested, len(ORIGINAL_TASKS), ev),
            ok,
            {**ev, **intervals},
            decisive=decisive,
            why=why,
            thesis="Fig 3.5/3.6 (means, 95% CIs over 8 seeds; no numbers in the text): on "
            "the originals DEEP gives similar or slightly better performance than SAC",
        )
    )
    ok, ev, tested, parts = _compare(config, metrics, EXPLORE_TASKS, "sac_deep", "sac", "gt_mean")
    ev["seeds"] = float(config.seeds)
    decisive, why, intervals = _decide(parts)
    out.append(
        Claim(
            "deep-beats-sac-explore",
            "Fig 3.5/3.6: on the explore variants SAC + DEEP does better than SAC (higher "
            f"mean return after {config.episodes} episodes)."
            + _where(tested, len(EXPLORE_TASKS), ev),
            ok,
            {**ev, **intervals},
            decisive=decisive,
            why=why,
            thesis="Fig 3.5/3.6 (8 seeds; no numbers in the text): on the explore variants "
            "DEEP learns much faster than SAC and is best after 100 episodes",
        )
    )
    if "sac_2q" in config.methods:
        all_tasks = ORIGINAL_TASKS + EXPLORE_TASKS
        ok, ev, tested, parts = _compare(config, metrics, all_tasks, "sac_bbe", "sac_2q", "gt_mean")
        ev["seeds"] = float(config.seeds)
        decisive, why, intervals = _decide(parts)
        out.append(
            Claim(
                "sac2q-worse-than-bbe",
                "Fig 3.8: SAC 2Q performs worse than SAC + BBE (lower mean return after "
                f"{config.episodes} episodes on every task)." + _where(tested, len(all_tasks), ev),
                ok,
                {**ev, **intervals},
                decisive=decisive,
                why=why,
                thesis="Fig 3.8 / App. 3.F (no numbers in the text): SAC 2Q performs "
                "uniformly worse than SAC + BBE",
            )
        )
    return out
