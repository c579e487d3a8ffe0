"""The claims of dyne-state-value (private to :mod:`frugalrl.experiments.dyne_state_value`):
Fig 5.4's DynE embeddings against the low-d states and pixels, by the k-NN value-variance
ratio."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from frugalrl.runner.evidence import compare, decide
from frugalrl.runner.experiment import Claim, Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.dyne_state_value import DynEStateValueConfig


def _mean(metrics: dict[str, Metrics], name: str) -> float:
    got = [float(m[name]) for m in metrics.values() if name in m]
    return float(np.mean(got)) if got else float("nan")


THESIS = (
    "Fig 5.4, t-SNE of 10K random-policy ReacherVertical states coloured by a near-optimal "
    "TD3 policy's value: the DynE embedding of pixels keeps states of similar value together; "
    "low-d states have many regions of mixed value, pixels a very complex relation (a "
    "picture, no number)"
)
"""What the thesis shows (for the pixel embedding; it shows no DynE embedding of low-d states)."""


def _decision(metrics: dict[str, Metrics], rep: str) -> tuple[bool, str, dict[str, float]]:
    """Paired per-cell differences of the ratios, rivals minus ``rep``, against 0."""
    names = [f"knn_var_ratio_{n}" for n in ("state", "pixels", rep)]
    rows = [m for m in metrics.values() if all(n in m for n in names)]
    ratio = {n: [float(m[f"knn_var_ratio_{n}"]) for m in rows] for n in ("state", "pixels", rep)}
    return decide(
        [compare(f"{r}_minus_{rep}_ratio", ratio[r], ratio[rep]) for r in ("state", "pixels")]
    )


def _smoothest_claim(
    config: DynEStateValueConfig, metrics: dict[str, Metrics], rep: str, claim_id: str, what: str
) -> Claim:
    ratios = {name: _mean(metrics, f"knn_var_ratio_{name}") for name in ("state", "pixels", rep)}
    pixels = _mean(metrics, "pixels_available")
    mine = ratios[rep]
    rivals = [ratios["state"], ratios["pixels"]]
    done = [m for m in metrics.values() if f"knn_var_ratio_{rep}" in m]
    reproduced = (
        bool(done)
        and pixels == 1.0
        and np.isfinite(mine)
        and all(np.isfinite(r) and mine < r for r in rivals)
    )
    evidence = {
        f"knn_var_ratio_{name}": value for name, value in ratios.items()
    } | {
        f"knn_var_ratio_unscaled_{name}": _mean(metrics, f"knn_var_ratio_unscaled_{name}")
        for name in ("state", "pixels", rep)
    } | {
        f"knn_var_ratio_other_value_{name}": _mean(metrics, f"knn_var_ratio_other_value_{name}")
        for name in ("state", "pixels", rep)
    } | {
        "chance_ratio": (config.knn - 1) / config.knn,
        "seeds_lowest": float(
            sum(
                all(
                    m[f"knn_var_ratio_{rep}"] < m.get(f"knn_var_ratio_{o}", -np.inf)
                    for o in ("state", "pixels")
                )
                for m in done
            )
        ),
        "pixels_available": pixels,
        "value_critic_mc_spearman": _mean(metrics, "value_critic_mc_spearman"),
        "td3_final_eval_return": _mean(metrics, "td3_final_eval_return"),
        "policy_final_distance": _mean(metrics, "policy_final_distance"),
        f"{rep}_target_r2": _mean(metrics, f"{rep}_target_r2"),
        "cells": float(len(done)),
    } | ({
        "knn_var_ratio_dyne_with_target": _mean(metrics, "knn_var_ratio_dyne_with_target"),
        "dyne_tip_to_target_r2": _mean(metrics, "dyne_tip_to_target_r2"),
    } if rep == "dyne" else {})  # fmt: skip
    decisive, why, intervals = _decision(metrics, rep)
    return Claim(
        id=claim_id,
        statement=(
            f"{what} has neighbourhoods of more similar value than the low-d states or "
            f"pixels: the variance of TD3 values among each state's {config.knn} nearest "
            "neighbours (per-dimension standardised), relative to the variance of all "
            "values, is lower for it than for both (§5.5.2, Fig 5.4)."
        ),
        reproduced=bool(reproduced),
        evidence=evidence | intervals,
        decisive=decisive,
        why=why,
        thesis=THESIS,
    )


def claims(config: DynEStateValueConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 5.4: DynE embeddings are smoother in value than states or pixels."""
    out = [
        _smoothest_claim(
            config, metrics, "dyne", "state-dyne-smoothest-value",
            "The DynE state embedding trained on low-d states (a stand-in: Fig 5.4a shows "
            "the DynE embedding of state images)",
        )
    ]  # fmt: skip
    if config.pixel_dyne:
        out.append(
            _smoothest_claim(
                config, metrics, "pixel_dyne", "pixel-dyne-smoothest-value",
                "The DynE embedding of state images (S-DynE)",
            )
        )  # fmt: skip
    return out
