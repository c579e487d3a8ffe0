"""bandit-error: the regret decomposition on synthetic data (§6.3, §6.6.1, Fig 6.2).

``seeds`` independent synthetic datasets (θ, contexts, rewards, actions all resampled).
Each cell trains one learner on every dataset as one vmapped program; the claims pair
the learners' test values with the full-feedback learner's on the same dataset:
estimation error = V(π*) - V(π_F) (no approximation error assumed, as in §6.6.1),
bandit error = V(π_F) - V(π_B).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import jax
import numpy as np

from frugalrl.bandits import (
    LearnerConfig,
    SyntheticConfig,
    final_test_values,
    plot_regret_bars,
    regret_decomposition,
    synthetic_datasets,
    train,
    train_dr,
)
from frugalrl.core.errors import InputError
from frugalrl.experiments._bandit_common import SYNTHETIC_LEARNERS, curve_metrics, learner_config
from frugalrl.runner.evidence import decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics


@dataclass(frozen=True)
class ErrorConfig:
    """Config of the Fig 6.2 experiment."""

    seeds: int = 50
    """Independently sampled datasets (thesis: 50)."""
    learners: tuple[str, ...] = ("full", "policy", "value", "dr", "dr-crossfit")
    """Learners; ``full`` is required (it defines the bandit error)."""
    problem: SyntheticConfig = field(default_factory=SyntheticConfig)
    """The synthetic problem of §6.6.1."""
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    """Model and optimiser shared by all learners (App. 6.E.1)."""
    data_seed: int = 0
    """Seed of the datasets (shared by every cell so values pair up)."""
    policy_bandit_min: float = 0.05
    """Claim: the policy-based mean bandit error is at least this ("large")."""
    value_bandit_max: float = 0.02
    """Claim: the value-based |mean bandit error| is at most this ("near zero")."""


def make_config(scale: str) -> ErrorConfig:
    """``paper``: 50 datasets, 1000 epochs (App. 6.E.1); ``quick``: 20 datasets, 300 epochs.

    ``standard`` is ``paper``: the thesis's own 50 datasets and 1000 epochs fit minutes here.
    """
    if scale in ("paper", "standard"):
        return ErrorConfig()
    if scale == "quick":
        return ErrorConfig(seeds=20, learner=LearnerConfig(epochs=300, curve_points=10))
    raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")


def cells(config: ErrorConfig) -> list[Cell]:
    """One cell per learner (all datasets of a learner train as one vmapped program)."""
    if "full" not in config.learners:
        raise InputError("learners: must include 'full'")
    for name in config.learners:
        if name not in SYNTHETIC_LEARNERS:
            raise InputError(f"learners: unknown learner {name!r}")
    return [
        Cell(id=name, params={"learner": name}, seed=config.data_seed) for name in config.learners
    ]


def run_cell(config: ErrorConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train learner ``cell.params['learner']`` on every dataset; per-dataset test values."""
    name = str(cell.params["learner"])
    data, test = synthetic_datasets(jax.random.PRNGKey(cell.seed), config.seeds, config.problem)
    index = list(SYNTHETIC_LEARNERS).index(name)
    keys = jax.random.split(
        jax.random.fold_in(jax.random.PRNGKey(cell.seed + 1), index), config.seeds
    )
    cfg = learner_config(config.learner, name, SYNTHETIC_LEARNERS)
    if cfg.objective == "dr":
        res = train_dr(keys, data, cfg, test, cross_fit=name == "dr-crossfit")
    else:
        res = train(keys, data, cfg, test)
    values = final_test_values(res)
    return {
        "test_values": values.tolist(),
        "optimal_values": test["q_true"].max(axis=2).mean(axis=1).tolist(),
        "mean_test_value": float(values.mean()),
        **curve_metrics(res),
    }


def decompositions(config: ErrorConfig, metrics: dict[str, Metrics]) -> dict[str, dict[str, float]]:
    """Regret decomposition of every bandit learner present in ``metrics``."""
    if "full" not in metrics:
        return {}
    ff = np.asarray(metrics["full"]["test_values"])
    opt = np.asarray(metrics["full"]["optimal_values"])
    return {
        name: regret_decomposition(opt, ff, np.asarray(metrics[name]["test_values"])).as_dict()
        for name in config.learners
        if name != "full" and name in metrics
    }


def claims(config: ErrorConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 6.2: policy-based bandit error is large, value-based near zero."""
    dec = decompositions(config, metrics)
    statement = (
        "Fig 6.2 / §6.6.1: over independently sampled datasets the policy-based learner "
        f"has a large bandit error (mean >= {config.policy_bandit_min}) and the "
        f"value-based learner essentially none (|mean| <= {config.value_bandit_max})."
    )
    if "policy" not in dec or "value" not in dec:
        return [
            Claim("bandit-error-policy-large-value-zero", statement, False, {"missing_cells": 1.0})
        ]
    pol, val = dec["policy"], dec["value"]
    evidence = {
        "policy_bandit_mean": pol["bandit_mean"],
        "policy_bandit_std": pol["bandit_std"],
        "value_bandit_mean": val["bandit_mean"],
        "value_bandit_std": val["bandit_std"],
        "estimation_mean": val["estimation_mean"],
        "num_datasets": pol["num_datasets"],
    }
    for extra in ("dr", "dr-crossfit"):
        if extra in dec:
            evidence[f"{extra}_bandit_mean"] = dec[extra]["bandit_mean"]
    ok = (
        pol["bandit_mean"] >= config.policy_bandit_min
        and abs(val["bandit_mean"]) <= config.value_bandit_max
    )
    ff = np.asarray(metrics["full"]["test_values"])
    gap = {n: ff - np.asarray(metrics[n]["test_values"]) for n in ("policy", "value")}
    decisive, why, intervals = decide(
        [
            part("policy_bandit_error", gap["policy"], config.policy_bandit_min, above=True),
            part("value_bandit_error", gap["value"], config.value_bandit_max, above=False),
            part("value_bandit_error_neg", gap["value"], -config.value_bandit_max, above=True),
        ]
    )
    return [
        Claim(
            "bandit-error-policy-large-value-zero",
            statement,
            bool(ok),
            {**evidence, **intervals},
            decisive=decisive,
            why=why,
            thesis="Fig 6.2: policy-based bandit error large, value-based essentially zero",
        )
    ]


def plots(config: ErrorConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Bar plot of estimation / bandit error / regret with ±1 std error bars (Fig 6.2)."""
    dec = decompositions(config, metrics)
    if not dec:
        return []
    return [plot_regret_bars(dec, Path(outdir) / "bandit_error.png", title="Synthetic (Fig 6.2)")]


EXPERIMENT = Experiment(
    name="bandit-error",
    summary="Fig 6.2: policy-based learners have large bandit error, value-based almost none.",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
