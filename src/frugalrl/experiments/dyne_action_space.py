"""``dyne-action-space`` (thesis App. 5.D, Fig 5.10): DynE embeds action sequences by outcome.

Per seed: train the DynE model (eq. 5.1-5.3) on uniform-random-policy PointMass data
with the (x, y) position as the state (Fig 5.10: "an easy-to-visualize 2D (x, y) state";
``position_only=False`` keeps the velocity too);
sample ``sequences`` (10k in the thesis) uniform random sequences of k = 4 actions, run
each from the origin in the environment and record its outcome ``(Δx, Δy) = s_{t+4} -
s_t`` (positions); embed each sequence with the action encoder's posterior mean, whitened
per dimension as the agent's action space is (:class:`~frugalrl.dyne.ActionEmbedding`).

The thesis states that "all pairs of action sequences with similar outcomes are close
together in the embedding space" and that the two plots are similar with a smooth colour
gradient. Two numbers test it, each also computed for a *random embedding*: the same
encoder architecture, untrained (a fresh initialisation of the seed), whitened the same
way.

* **rank correlation of distances**: Spearman's ρ between ``||o_i - o_j||`` and
  ``||z_i - z_j||`` over ``pairs`` random pairs. A map that keeps neighbourhoods and the
  layout (Fig 5.10) orders distances alike; we require ρ >= 0.8, the usual "very strong"
  band, since the thesis calls the two spaces' correspondence strong and the plots similar.
* **k-NN overlap**: for ``queries`` sequences, the fraction of their ``knn`` nearest
  neighbours in outcome space that are also among their ``knn`` nearest in embedding
  space (chance: ``knn / sequences``). "All pairs with similar outcomes are close" asks
  that most outcome neighbours stay neighbours: we require at least half of them, and at
  least twice the random embedding's overlap.

The overlap of neighbours in the raw 8-D action-sequence space is reported too: raw
sequences with the same outcome can be far apart, which is what the embedding removes.

Each claim is decided (``decisive``) from per-seed values: ρ against ``min_spearman``;
the overlap against ``min_overlap`` and ``overlap - min_overlap_ratio * overlap_random``
against 0 (whose mean is positive exactly when the ratio of the mean overlaps reaches
``min_overlap_ratio``), each by its 95% bootstrap interval over >= 5 seeds
(:mod:`frugalrl.runner.evidence`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit, TransformObservation

from frugalrl.core.errors import InputError
from frugalrl.dyne import DynEConfig, collect_random_windows, init_dyne_params, train_dyne
from frugalrl.dyne.action_space_measures import (
    distance_rank_correlation,
    embed_action_sequences,
    knn_overlap,
)
from frugalrl.dyne.action_space_measures import pointmass_outcomes as outcomes
from frugalrl.envs.pointmass import PointMassEnv
from frugalrl.experiments._dyne_action_space_plots import plots
from frugalrl.runner.evidence import decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

__all__ = [
    "EXPERIMENT",
    "THESIS",
    "DynEActionSpaceConfig",
    "cells",
    "claims",
    "distance_rank_correlation",
    "knn_overlap",
    "make_config",
    "outcomes",
    "plots",
    "run_cell",
]

THESIS = (
    "Fig 5.10, 10K random 4-action sequences on PointMass: outcome space and DynE action "
    "space look alike, with a smooth colour gradient (a picture, no number)"
)
"""What the thesis shows for both claims."""


@dataclass(frozen=True)
class DynEActionSpaceConfig:
    """Config of the action-space visualisation experiment (App. 5.D)."""

    seeds: int = 2
    """Independent DynE trainings."""
    k: int = 4
    """Actions per sequence (Fig 5.10: four)."""
    position_only: bool = True
    """Train DynE on the (x, y) position as the state, as Fig 5.10's "2D (x, y) state";
    ``False`` keeps PointMass's full ``[qpos, qvel]`` observation, whose velocity is the
    last action, so the 2-D embedding must then also encode that action."""
    data_steps: int = 5000
    """Random-policy environment steps for training DynE."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden widths of the encoder and predictor."""
    model_steps: int = 3000
    """Adam updates of the DynE model."""
    learning_rate: float = 1e-3
    """Adam step size."""
    sequences: int = 10_000
    """Random action sequences embedded (Fig 5.10: 10K)."""
    pairs: int = 20_000
    """Random pairs for the distance rank correlation."""
    knn: int = 10
    """Neighbours compared per query sequence."""
    queries: int = 2_000
    """Query sequences for the k-NN overlap."""
    plot_points: int = 2_000
    """Sequences kept in the metrics for the scatter plot."""
    min_spearman: float = 0.8
    """Claim: distance rank correlation at least this."""
    min_overlap: float = 0.5
    """Claim: k-NN overlap at least this ..."""
    min_overlap_ratio: float = 2.0
    """... and at least this many times the random embedding's."""


def make_config(scale: str) -> DynEActionSpaceConfig:
    """Quick: small networks, short training; paper: App. 5.B's 400-unit networks, Adam 1e-4.

    Standard is paper (100K random steps, 400-400 networks, 50k Adam steps at 1e-4, the
    thesis's 10K sequences) with 8 seeds instead of 4: a cell costs about 160 s of one core
    (timed at 2k Adam steps and extrapolated), so 8 seeds take about 11 minutes on 2 cores
    and give each per-seed measure a bootstrap interval.

    Raises:
      InputError: unknown scale.
    """
    if scale not in SCALES:
        raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")
    if scale in ("standard", "paper"):
        return DynEActionSpaceConfig(
            seeds=8 if scale == "standard" else 4,
            data_steps=100_000,
            hidden=(400, 400),
            model_steps=50_000,
            learning_rate=1e-4,
            pairs=100_000,
            queries=10_000,
        )
    return DynEActionSpaceConfig()


def cells(config: DynEActionSpaceConfig) -> list[Cell]:
    """One cell per seed (each trains its own DynE model)."""
    return [Cell(id=f"seed{s}", params={}, seed=s) for s in range(config.seeds)]


def run_cell(config: DynEActionSpaceConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train DynE on PointMass; compare outcome space and embedding space of random sequences."""
    env: Any = TimeLimit(PointMassEnv(), 100)
    if config.position_only:
        box = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
        env = TransformObservation(env, lambda obs: obs[:2], box)
    data = collect_random_windows(env, num_steps=config.data_steps, k=config.k, seed=cell.seed)
    key_model, key_random = jax.random.split(jax.random.key(cell.seed))
    model_cfg = DynEConfig(
        hidden=config.hidden, steps=config.model_steps, learning_rate=config.learning_rate
    )
    model, losses = train_dyne(data, key_model, model_cfg)
    rng = np.random.default_rng(cell.seed + 7)
    low, high = model.action_low, model.action_high
    seqs = rng.uniform(low, high, (config.sequences, config.k, model.action_dim))
    seqs = seqs.astype(np.float32)
    out = outcomes(seqs)
    act = model.config.activation
    z = embed_action_sequences(model.params["action_encoder"], seqs, low, high, act)
    random_encoder = init_dyne_params(
        key_random, model.state_dim, model.action_dim, model.k, model_cfg
    )["action_encoder"]
    z_random = embed_action_sequences(random_encoder, seqs, low, high, act)
    raw = seqs.reshape(len(seqs), -1).astype(np.float64)
    i = rng.integers(0, len(seqs), config.pairs)
    j = (i + rng.integers(1, len(seqs), config.pairs)) % len(seqs)  # j != i
    queries = rng.choice(len(seqs), min(config.queries, len(seqs)), replace=False)
    m = min(config.plot_points, len(seqs))
    return {
        "spearman": distance_rank_correlation(out, z, i, j),
        "spearman_random": distance_rank_correlation(out, z_random, i, j),
        "knn_overlap": knn_overlap(out, z, queries, config.knn),
        "knn_overlap_random": knn_overlap(out, z_random, queries, config.knn),
        "knn_overlap_raw_actions": knn_overlap(out, raw, queries, config.knn),
        "knn_chance": config.knn / (len(seqs) - 1),
        "model_loss_final": float(losses[-100:].mean()),
        "outcome_x": out[:m, 0],
        "outcome_y": out[:m, 1],
        "z_x": z[:m, 0],
        "z_y": z[:m, 1 % z.shape[1]],
    }


def _mean(metrics: dict[str, Metrics], name: str) -> float:
    return float(np.mean([m[name] for m in metrics.values()])) if metrics else float("nan")


def claims(config: DynEActionSpaceConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """App. 5.D / Fig 5.10: outcome neighbourhoods are kept in the DynE action space."""
    rho, rho_rand = _mean(metrics, "spearman"), _mean(metrics, "spearman_random")
    ov, ov_rand = _mean(metrics, "knn_overlap"), _mean(metrics, "knn_overlap_random")
    ratio = ov / ov_rand if ov_rand > 0 else float("inf")
    rows = list(metrics.values())
    rho_decisive, rho_why, rho_ci = decide(
        [part("spearman", [m["spearman"] for m in rows], config.min_spearman, True)]
    )
    nn_decisive, nn_why, nn_ci = decide(
        [
            part("knn_overlap", [m["knn_overlap"] for m in rows], config.min_overlap, True),
            part(
                f"knn_overlap_minus_{config.min_overlap_ratio:g}x_random",
                [
                    m["knn_overlap"] - config.min_overlap_ratio * m["knn_overlap_random"]
                    for m in rows
                ],
                0.0,
                True,
            ),
        ]
    )
    return [
        Claim(
            id="distances-preserved",
            statement=(
                "Distances between random 4-action sequences in the DynE action space "
                "order like the distances between their outcomes (Δx, Δy) on PointMass: "
                f"Spearman ρ >= {config.min_spearman:g} (App. 5.D, Fig 5.10)."
            ),
            reproduced=bool(metrics) and rho >= config.min_spearman,
            evidence={
                "spearman": rho,
                "spearman_min_over_seeds": min(
                    (float(m["spearman"]) for m in metrics.values()), default=float("nan")
                ),
                "spearman_random_embedding": rho_rand,
                "cells": float(len(metrics)),
                **rho_ci,
            },
            decisive=rho_decisive,
            why=rho_why,
            thesis=THESIS,
        ),
        Claim(
            id="neighbourhoods-preserved",
            statement=(
                "Sequences with similar outcomes embed close together: at least "
                f"{config.min_overlap:.0%} of each sequence's {config.knn} nearest outcome "
                f"neighbours are among its {config.knn} nearest in the DynE action space, "
                f"and at least {config.min_overlap_ratio:g}x the overlap of a random "
                "(untrained) embedding (App. 5.D, Fig 5.10)."
            ),
            reproduced=bool(metrics)
            and ov >= config.min_overlap
            and ratio >= config.min_overlap_ratio,
            evidence={
                "knn_overlap": ov,
                "knn_overlap_random_embedding": ov_rand,
                "overlap_ratio": ratio,
                "knn_overlap_raw_actions": _mean(metrics, "knn_overlap_raw_actions"),
                "knn_chance": _mean(metrics, "knn_chance"),
                "cells": float(len(metrics)),
                **nn_ci,
            },
            decisive=nn_decisive,
            why=nn_why,
            thesis=THESIS,
        ),
    ]


EXPERIMENT = Experiment(
    name="dyne-action-space",
    summary="DynE embeds 4-action sequences by their outcome: neighbourhoods kept (Fig 5.10).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
