"""Claims of ``hallway`` (Fig 3.4a and 3.4b; see :mod:`frugalrl.experiments.hallway`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from frugalrl.experiments._explore_claims import paired as paired_groups
from frugalrl.experiments._explore_claims import runs
from frugalrl.runner.evidence import compare, decide, part
from frugalrl.runner.experiment import Claim, Metrics

METHODS = ("sac", "deep")
"""Plain SAC and SAC + DEEP."""


def _runs(metrics: dict[str, Metrics], task: str, method: str) -> list[Metrics]:
    return runs(metrics, task=task, method=method)


def _mean(runs: list[Metrics], key: str) -> float:
    return float(np.mean([r[key] for r in runs])) if runs else float("nan")


def paired(metrics: dict[str, Metrics], task: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """``(SAC, DEEP)`` per-seed values of ``key`` on ``task``, paired by seed (by the seed
    in the cell id; by sorted cell id where the ids carry none), on the shared seeds."""
    sac, deep = paired_groups(
        metrics, key, {"task": task, "method": "sac"}, {"task": task, "method": "deep"}
    )
    return sac, deep


def _found(runs: list[Metrics], episodes: int) -> float:
    """Fraction of runs whose training hit the 1.0 goal at least once."""
    if not runs:
        return float("nan")
    return float(np.mean([r["first_goal_episode"] <= episodes for r in runs]))


def task_claims(configs: dict[str, Any], metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 3.4 (a) and (b) from fractions / means over seeds; ``configs`` maps each task
    run to the settings it ran with (``hallway.task_config``)."""
    out = []
    if "far-goal-with-distractor" in configs:
        tc = configs["far-goal-with-distractor"]
        sac = _runs(metrics, "far-goal-with-distractor", "sac")
        dp = _runs(metrics, "far-goal-with-distractor", "deep")
        ev = {
            "sac_frac_at_distractor": _mean(sac, "final_at_distractor"),
            "sac_frac_at_goal": _mean(sac, "final_reaches_goal"),
            "deep_frac_at_goal": _mean(dp, "final_reaches_goal"),
            "deep_frac_at_distractor": _mean(dp, "final_at_distractor"),
            "sac_frac_goal_hit_in_training": _found(sac, tc.episodes),
            "deep_frac_goal_hit_in_training": _found(dp, tc.episodes),
            "sac_max_x": _mean(sac, "max_x_reached"),
            "deep_max_x": _mean(dp, "max_x_reached"),
            "goal_x": tc.length / 2 - 0.2,
        }
        ok = (
            ev["sac_frac_at_distractor"] >= 0.5
            and ev["deep_frac_at_goal"] >= 0.5
            and ev["deep_frac_at_goal"] > ev["sac_frac_at_goal"]
        )
        sac_dis, _ = paired(metrics, "far-goal-with-distractor", "final_at_distractor")
        sac_goal, deep_goal = paired(metrics, "far-goal-with-distractor", "final_reaches_goal")
        decisive, why, intervals = decide(
            [
                part("sac_at_distractor", sac_dis, 0.5, above=True),
                part("deep_at_goal", deep_goal, 0.5, above=True),
                compare("deep_minus_sac_at_goal", deep_goal, sac_goal),
            ]
        )
        out.append(
            Claim(
                "distractor-sac-stuck-deep-reaches-goal",
                "Fig 3.4a: with a 0.1 distractor near the start SAC settles for it while "
                "SAC+DEEP reaches the far 1.0 goal (final evaluations: >= half of SAC's seeds "
                "at the distractor, >= half of DEEP's at the goal, DEEP's fraction above SAC's).",
                bool(ok),
                {**ev, **intervals},
                decisive=decisive,
                why=why,
                thesis="Fig 3.4a (curves, 4 seeds, no numbers in the text): SAC gets stuck at "
                "the 0.1 distractor; SAC+DEEP finds it, moves on and quickly reaches the far "
                "1.0 goal",
            )
        )
    if "small-near-goal" in configs:
        tc = configs["small-near-goal"]
        sac = _runs(metrics, "small-near-goal", "sac")
        dp = _runs(metrics, "small-near-goal", "deep")
        ev = {
            "sac_mean_first_hit_episode": _mean(sac, "first_goal_episode"),
            "deep_mean_first_hit_episode": _mean(dp, "first_goal_episode"),
            "sac_frac_found": _found(sac, tc.episodes),
            "deep_frac_found": _found(dp, tc.episodes),
            "never_found_counts_as": float(tc.episodes + 1),
            "seeds": float(len(sac)),
            "length": tc.length,
            "goal_distance_from_start": 0.1 * tc.length,
        }
        ok = (
            ev["sac_mean_first_hit_episode"] < ev["deep_mean_first_hit_episode"]
            and ev["deep_frac_found"] >= 0.5
        )
        sac_first, deep_first = paired(metrics, "small-near-goal", "first_goal_episode")
        decisive, why, intervals = decide(
            [
                compare("deep_minus_sac_first_hit", deep_first, sac_first),
                part("deep_found", deep_first <= tc.episodes, 0.5, above=True),
            ]
        )
        out.append(
            Claim(
                "small-goal-sac-first-deep-eventually",
                "Fig 3.4b: with a very small goal near the start SAC finds it before SAC+DEEP "
                "(earlier mean first training episode with a goal hit) and SAC+DEEP finds it "
                "eventually (in >= half of its seeds).",
                bool(ok),
                {**ev, **intervals},
                decisive=decisive,
                why=why,
                thesis="Fig 3.4b (curves, no numbers in the text): SAC discovers the small "
                "near goal faster than SAC+DEEP, though DEEP does eventually find it as well",
            )
        )
    return out
