"""bandit-stability: the action-stability test of §6.6.1 / Fig 6.1.

One synthetic dataset of contexts and reward vectors per seed; the actions are
resampled ``num_resamples`` times from the uniform behaviour; every learner is trained
on every resample (one vmapped program per cell) and the learned policies are compared
by mean TV distance on 500 held-out contexts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import jax
import numpy as np

from frugalrl.bandits import (
    LearnerConfig,
    SyntheticConfig,
    TrainResult,
    action_stability,
    make_synthetic_problem,
    plot_learning_curves,
    plot_tv_heatmaps,
)
from frugalrl.core.errors import InputError
from frugalrl.experiments._bandit_common import (
    SYNTHETIC_LEARNERS,
    curve_metrics,
    learner_config,
    matrix_metrics,
    unflatten_curves,
    unflatten_matrix,
)
from frugalrl.runner.evidence import decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics


@dataclass(frozen=True)
class StabilityConfig:
    """Config of the Fig 6.1 experiment."""

    seeds: int = 1
    """Independent problems (θ, contexts, rewards); the thesis uses one."""
    num_resamples: int = 20
    """Action resamplings per problem (thesis: 20)."""
    learners: tuple[str, ...] = ("policy", "value", "full")
    """Learners compared (names of ``_bandit_common.SYNTHETIC_LEARNERS``)."""
    problem: SyntheticConfig = field(default_factory=SyntheticConfig)
    """The synthetic problem (K=2, d=10, ε=0.1, N=100, 500 test points)."""
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    """Model and optimiser shared by all learners (App. 6.E.1)."""
    share_init: bool = True
    """One network initialisation for all resamples (as the authors' sweep)."""
    policy_tv_min: float = 0.2
    """Claim: the policy-based mean TV distance is at least this ("large")."""
    value_tv_max: float = 0.1
    """Claim: the value-based mean TV distance is at most this ("near zero")."""


def make_config(scale: str) -> StabilityConfig:
    """``paper``: 1000 epochs, lr ÷10 after 200 (App. 6.E.1); ``quick``: 300 epochs.

    ``standard`` is ``paper`` on 5 independent problems (the thesis shows one): the claim
    compares learners, and 5 problems give a bootstrap interval of each mean TV.
    """
    if scale == "paper":
        return StabilityConfig()
    if scale == "standard":
        return StabilityConfig(seeds=5)
    if scale == "quick":
        return StabilityConfig(learner=LearnerConfig(epochs=300, curve_points=10))
    raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")


def cells(config: StabilityConfig) -> list[Cell]:
    """One cell per (learner, problem seed)."""
    for name in config.learners:
        if name not in SYNTHETIC_LEARNERS or name == "dr-crossfit":
            raise InputError(f"learners: unknown learner {name!r}")
    return [
        Cell(id=f"{name}-seed{seed}", params={"learner": name}, seed=seed)
        for name in config.learners
        for seed in range(config.seeds)
    ]


def run_cell(config: StabilityConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train one learner on every action resample of problem ``cell.seed``."""
    name = str(cell.params["learner"])
    k_problem, k_test = jax.random.split(jax.random.PRNGKey(cell.seed))
    problem = make_synthetic_problem(k_problem, config.problem)
    res = action_stability(
        k_test,
        problem.train,
        problem.test,
        {name: learner_config(config.learner, name, SYNTHETIC_LEARNERS)},
        num_resamples=config.num_resamples,
        share_init=config.share_init,
    )
    curves = res.curves[name]
    out: Metrics = {
        "mean_tv": res.mean_tv[name],
        "test_value": float(curves["test_value"][:, -1].mean()),
        "test_optimal": float(curves["test_optimal"][:, -1].mean()),
        "train_value": float(curves["train_value"][:, -1].mean()),
        "train_objective": float(curves["train_objective"][:, -1].mean()),
        **matrix_metrics("tv", res.tv[name]),
    }
    out.update(curve_metrics(TrainResult([], curves, res.curve_epochs)))
    return out


def _tvs(config: StabilityConfig, metrics: dict[str, Metrics], name: str) -> list[float]:
    """Each finished problem's mean TV distance for one learner."""
    return [
        float(metrics[f"{name}-seed{s}"]["mean_tv"])
        for s in range(config.seeds)
        if f"{name}-seed{s}" in metrics
    ]


def _mean_tv(config: StabilityConfig, metrics: dict[str, Metrics], name: str) -> float | None:
    vals = _tvs(config, metrics, name)
    return float(np.mean(vals)) if vals else None


def claims(config: StabilityConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 6.1: policy-based TV across action seeds is large, value-based near zero."""
    pol, val = _mean_tv(config, metrics, "policy"), _mean_tv(config, metrics, "value")
    statement = (
        "Fig 6.1 / §6.6.1: across action resamplings the policy-based learner's policies "
        f"differ (mean TV >= {config.policy_tv_min}) while the value-based learner's "
        f"barely do (mean TV <= {config.value_tv_max})."
    )
    if pol is None or val is None:
        return [Claim("tv-policy-large-value-small", statement, False, {"missing_cells": 1.0})]
    evidence = {"policy_mean_tv": pol, "value_mean_tv": val, "ratio": pol / max(val, 1e-12)}
    full = _mean_tv(config, metrics, "full")
    if full is not None:
        evidence["full_feedback_mean_tv"] = full
    ok = pol >= config.policy_tv_min and val <= config.value_tv_max
    decisive, why, intervals = decide(
        [
            part("policy_mean_tv", _tvs(config, metrics, "policy"), config.policy_tv_min, True),
            part("value_mean_tv", _tvs(config, metrics, "value"), config.value_tv_max, False),
        ]
    )
    return [
        Claim(
            "tv-policy-large-value-small",
            statement,
            bool(ok),
            {**evidence, **intervals},
            decisive=decisive,
            why=why,
            thesis="Fig 6.1: policy-based TV large across resamples, value-based near zero",
        )
    ]


def plots(config: StabilityConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """TV heatmaps (Fig 6.1) and learning curves (Fig 6.4) of problem seed 0."""
    names = [n for n in config.learners if f"{n}-seed0" in metrics]
    if not names:
        return []
    tv = {n: unflatten_matrix(metrics[f"{n}-seed0"], "tv") for n in names}
    curves, epochs = {}, np.zeros(0)
    for n in names:
        curves[n], epochs = unflatten_curves(metrics[f"{n}-seed0"])
    outdir = Path(outdir)
    return [
        plot_tv_heatmaps(tv, outdir / "bandit_stability_tv.png"),
        plot_learning_curves(curves, epochs, outdir / "bandit_stability_curves.png"),
    ]


EXPERIMENT = Experiment(
    name="bandit-stability",
    summary="Fig 6.1: policy-based bandit learners are action-unstable, value-based are stable.",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
