"""``dyne-exploration`` (thesis §5.5.1, Fig 5.3 and 5.12): random DynE actions explore farther.

Per seed: train DynE (eq. 5.1-5.3) and its decoder (eq. 5.4) on uniform-random-policy
data from PointMass, then run ``episodes`` 100-step episodes from the origin with (a) a
uniform random raw action every step and (b) a uniform random DynE action every k steps
(decoded and run open-loop), recording the distance from the start after every step.
The claim compares how often each reaches "far" states: beyond the 95th percentile of
the raw-action distances of the same seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import numpy as np
from gymnasium.wrappers import TimeLimit

from frugalrl.dyne import (
    DecoderConfig,
    DynEActionWrapper,
    DynEConfig,
    collect_random_windows,
    train_decoder,
    train_dyne,
)
from frugalrl.envs.pointmass import PointMassEnv
from frugalrl.runner.experiment import Cell, Claim, Experiment, Metrics


@dataclass(frozen=True)
class DynEExplorationConfig:
    """Config of the exploration experiment."""

    seeds: int = 2
    """Independent DynE trainings (and rollouts)."""
    k: int = 4
    """Raw actions per DynE action (App. 5.B)."""
    data_steps: int = 5000
    """Random-policy environment steps for training DynE."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden widths of the encoder, predictor and decoder."""
    model_steps: int = 3000
    """Adam updates of the DynE model."""
    decoder_steps: int = 3000
    """Adam updates of the decoder."""
    learning_rate: float = 1e-3
    """Adam step size of both."""
    episodes: int = 10
    """Rollout episodes per policy (Fig 5.12: ten)."""
    horizon: int = 100
    """Episode length."""
    far_quantile: float = 0.95
    """"Far" = beyond this quantile of the raw-action distances."""
    min_ratio: float = 3.0
    """The claim needs DynE to reach far states at least this many times as often."""


def make_config(scale: str) -> DynEExplorationConfig:
    """Quick: small networks, short training; paper: 400-unit networks, Adam 1e-4."""
    if scale == "paper":
        return DynEExplorationConfig(
            seeds=4,
            data_steps=100_000,
            hidden=(400, 400),
            model_steps=50_000,
            decoder_steps=20_000,
            learning_rate=1e-4,
            episodes=100,
        )
    return DynEExplorationConfig()


def cells(config: DynEExplorationConfig) -> list[Cell]:
    """One cell per seed (each trains its own embedding and runs both policies)."""
    return [Cell(id=f"seed{s}", params={}, seed=s) for s in range(config.seeds)]


def _distances(env: Any, policy: str, config: DynEExplorationConfig, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed + 1000)
    out = []
    for ep in range(config.episodes):
        obs, _ = env.reset(seed=seed * 1000 + ep)
        start = np.asarray(obs[:2])
        done = False
        while not done:
            if policy == "raw":
                obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2))
                out.append(np.linalg.norm(obs[:2] - start))
            else:
                u = rng.uniform(-1, 1, 2).astype(np.float32)
                inner = env.env
                for a in env.plan(u):
                    obs, _, term, trunc, _ = inner.step(a)
                    out.append(np.linalg.norm(obs[:2] - start))
                    if term or trunc:
                        break
            done = bool(term or trunc)
    return np.asarray(out)


def run_cell(config: DynEExplorationConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train DynE on PointMass random data; distances of raw vs DynE random exploration."""
    make = lambda: TimeLimit(PointMassEnv(init_range=0.0), config.horizon)
    data = collect_random_windows(
        TimeLimit(PointMassEnv(), config.horizon),
        num_steps=config.data_steps,
        k=config.k,
        seed=cell.seed,
    )
    key_model, key_dec = jax.random.split(jax.random.key(cell.seed))
    model_cfg = DynEConfig(
        hidden=config.hidden, steps=config.model_steps, learning_rate=config.learning_rate
    )
    model, losses = train_dyne(data, key_model, model_cfg)
    dec_cfg = DecoderConfig(
        hidden=config.hidden, steps=config.decoder_steps, learning_rate=config.learning_rate
    )
    emb, dec_losses = train_decoder(model, data, key_dec, dec_cfg)
    raw = _distances(make(), "raw", config, cell.seed)
    dyne = _distances(DynEActionWrapper(make(), emb), "dyne", config, cell.seed)
    far = float(np.quantile(raw, config.far_quantile))
    bins = np.linspace(0.0, max(raw.max(), dyne.max()) + 1e-9, 21)
    return {
        "far_radius": far,
        "raw_far_fraction": float(np.mean(raw > far)),
        "dyne_far_fraction": float(np.mean(dyne > far)),
        "raw_mean_distance": float(raw.mean()),
        "dyne_mean_distance": float(dyne.mean()),
        "model_loss_final": float(losses[-100:].mean()),
        "decoder_loss_final": float(dec_losses[-100:].mean()),
        "bins": bins,
        "raw_hist": np.histogram(raw, bins)[0].astype(float),
        "dyne_hist": np.histogram(dyne, bins)[0].astype(float),
    }


def claims(config: DynEExplorationConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 5.3 (right) / 5.12: DynE random exploration reaches far states much more often."""
    raw = float(np.mean([m["raw_far_fraction"] for m in metrics.values()])) if metrics else 0.0
    dyne = float(np.mean([m["dyne_far_fraction"] for m in metrics.values()])) if metrics else 0.0
    ratio = dyne / raw if raw > 0 else float("inf") if dyne > 0 else 0.0
    return [
        Claim(
            id="dyne-reaches-far-states",
            statement=(
                "Uniform random DynE actions reach far states (beyond the raw-action "
                f"{config.far_quantile:.0%} distance quantile) at least {config.min_ratio:g}x "
                "as often as uniform random raw actions on PointMass (§5.5.1, Fig 5.3, 5.12)."
            ),
            reproduced=bool(metrics) and ratio >= config.min_ratio,
            evidence={
                "raw_far_fraction": raw,
                "dyne_far_fraction": dyne,
                "visit_ratio": ratio,
                "cells": float(len(metrics)),
            },
        )
    ]


def plots(config: DynEExplorationConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Distance histograms of raw vs DynE random exploration (first seed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not metrics:
        return []
    m = metrics[sorted(metrics)[0]]
    bins = np.asarray(m["bins"])
    centres = 0.5 * (bins[1:] + bins[:-1])
    fig, ax = plt.subplots(figsize=(4.5, 3.2))
    for name in ("raw", "dyne"):
        h = np.asarray(m[f"{name}_hist"])
        ax.plot(centres, h / max(h.sum(), 1.0), label=name)
    ax.axvline(float(m["far_radius"]), ls="--", c="gray")
    ax.set_xlabel("distance from start")
    ax.set_ylabel("fraction of visits")
    ax.legend()
    path = outdir / "dyne_exploration.png"
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    return [path]


EXPERIMENT = Experiment(
    name="dyne-exploration",
    summary="Random DynE actions reach far states much more often than raw ones (Fig 5.3).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
)
