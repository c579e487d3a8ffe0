"""Claims of ``deep-presets``: the ``fast`` preset keeps the ``paper`` preset's coverage,
and both cover more than plain SAC (see :mod:`frugalrl.experiments.deep_presets`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from frugalrl.experiments._explore_claims import mean_ci, paired, runs
from frugalrl.runner.evidence import compare, decide, part
from frugalrl.runner.experiment import Claim, Metrics

METHODS = ("sac", "deep_paper", "deep_fast")
"""Plain SAC, SAC + DEEP ``paper`` preset, SAC + DEEP ``fast`` preset."""


def stats(
    metrics: dict[str, Metrics], method: str, key: str = "coverage", n_boot: int = 1000
) -> tuple[float, float, float, int]:
    """``(mean, ci_low, ci_high, seeds)`` of ``key`` over a method's seeds (95% bootstrap)."""
    return mean_ci([r[key] for r in runs(metrics, method=method)], n_boot)


def _median(metrics: dict[str, Metrics], method: str, key: str) -> float:
    vals = [r[key] for r in runs(metrics, method=method)]
    return float(np.median(vals)) if vals else float("nan")


def claims(config: Any, metrics: dict[str, Metrics]) -> list[Claim]:
    """(a) ``fast`` >= the low end of ``paper``'s 95% CI; (b) both presets above SAC."""
    ev: dict[str, float] = {}
    st = {}
    for m in METHODS:
        st[m] = stats(metrics, m, "coverage", config.n_boot)
        mean, lo, hi, n = st[m]
        ev[f"{m}/coverage_mean"], ev[f"{m}/coverage_ci_low"] = mean, lo
        ev[f"{m}/coverage_ci_high"], ev[f"{m}/seeds"] = hi, float(n)
        ev[f"{m}/max_distance_mean"] = stats(metrics, m, "max_distance", config.n_boot)[0]
    speed = {m: _median(metrics, m, "steps_per_s") for m in METHODS}
    a_ev = {k: v for k, v in ev.items() if k.startswith(("deep_paper/", "deep_fast/"))}
    for m in METHODS:
        a_ev[f"{m}/env_steps_per_s_median"] = speed[m]
    a_ev["fast_over_paper_steps_per_s"] = speed["deep_fast"] / speed["deep_paper"]
    a_ev["sac_over_fast_steps_per_s"] = speed["sac"] / speed["deep_fast"]
    paper, fast, sac = st["deep_paper"], st["deep_fast"], st["sac"]
    ok_a = paper[3] > 0 and fast[3] > 0 and fast[0] >= paper[1]
    ok_b = sac[3] > 0 and paper[3] > 0 and fast[3] > 0 and min(paper[0], fast[0]) > sac[0]
    where = (
        f" Reward-free hallway (L = {config.length:g}), coverage of a {config.bins[0]} x "
        f"{config.bins[1]} grid after {config.episodes} episodes of {config.episode_steps} steps."
    )
    # (a): the threshold is the claim's own, the low end of paper's interval; decided when
    # fast's interval lies wholly on one side of it
    fast_cov = np.asarray([r["coverage"] for r in runs(metrics, method="deep_fast")], np.float64)
    if paper[3] and fast[3]:
        dec_a = decide([part("deep_fast_coverage_vs_paper_ci_low", fast_cov, paper[1], True)])
    else:
        dec_a = (False, "no cells of the fast or the paper preset", {})
    # (b): per-seed differences of each preset's coverage from SAC's
    p_cov, f_cov, s_cov = paired(
        metrics, "coverage", {"method": "deep_paper"}, {"method": "deep_fast"}, {"method": "sac"}
    )
    if p_cov.size and s_cov.size:
        dec_b = decide(
            [
                compare("deep_paper_minus_sac_coverage", p_cov, s_cov),
                compare("deep_fast_minus_sac_coverage", f_cov, s_cov),
            ]
        )
    else:
        dec_b = (False, "no seed has cells of all three methods", {})
    return [
        Claim(
            "fast-keeps-coverage",
            "DEEP presets (App. 3.E): the `fast` preset keeps the `paper` preset's "
            "coverage: its mean coverage is >= the low end of `paper`'s 95% bootstrap CI." + where,
            bool(ok_a),
            {**a_ev, **dec_a[2]},
            decisive=dec_a[0],
            why=dec_a[1],
            thesis="not in the thesis: App. 3.E gives only the paper Q (2x512, 64 update and "
            "64 behaviour candidates); the fast preset is this library's",
        ),
        Claim(
            "deep-covers-more-than-sac",
            "Fig 3.3 / §3.5.1 (DEEP covers states quickly): SAC + DEEP with either preset "
            "covers more of the hallway than plain SAC (higher mean coverage)." + where,
            bool(ok_b),
            {**ev, **dec_b[2]},
            decisive=dec_b[0],
            why=dec_b[1],
            thesis="§3.5.1 / Fig 3.3 (no numbers in the text): DEEP covers states quickly; "
            "fast-adapting exploration covers the grid-world faster than BBE and uniform",
        ),
    ]
