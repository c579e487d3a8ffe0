"""``dyne-exploration`` (thesis §5.5.1, Fig 5.3 and 5.12): random DynE actions explore farther.

Per environment and seed: train DynE (eq. 5.1-5.3) and its decoder (eq. 5.4) on
uniform-random-policy data, then run ``episodes`` 100-step episodes with (a) a uniform
random raw action every step and (b) a uniform random DynE action every k steps
(decoded and run open-loop), recording the distance from the episode's start after
every step. Each claim compares how often each policy reaches "far" states: beyond the
``far_quantile`` of the raw-action distances of the same seed.

Environments:

- ``pointmass`` (Fig 5.12): DynE state ``[qpos, qvel]``; episodes start at the origin;
  distance = position distance ``||qpos_t - qpos_0||``.
- ``reacher_vertical`` (Fig 5.3): the vertical 2-link arm of
  :mod:`frugalrl.envs.reacher`; DynE state = all joint angles and velocities (App. 5.B);
  episodes start from the env's random reset; distance = joint-space distance
  ``||q_t - q_0||`` (radians, shoulder angle unwrapped). The fingertip's Cartesian
  distance is reported too, but it is bounded by the arm's reach (0.82 m), so "far"
  saturates there; it is evidence only.

Each claim is decided (``decisive``) by the per-seed difference ``dyne_far_fraction -
min_ratio * raw_far_fraction``: its mean over seeds is positive exactly when the ratio of
the mean fractions reaches ``min_ratio``, and the claim is decided when the difference's
95% bootstrap interval over >= 5 seeds excludes 0 (:mod:`frugalrl.runner.evidence`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium
import jax
import numpy as np
from gymnasium.wrappers import TimeLimit

from frugalrl.core.errors import InputError
from frugalrl.dyne import (
    DecoderConfig,
    DynEActionWrapper,
    DynEConfig,
    collect_random_windows,
    train_decoder,
    train_dyne,
)
from frugalrl.dyne.exploration_distances import exploration_distances
from frugalrl.dyne.joint_state import JointState
from frugalrl.envs.pointmass import PointMassEnv
from frugalrl.envs.reacher import ReacherVerticalEnv
from frugalrl.experiments._dyne_exploration_plots import TITLES, plots
from frugalrl.runner.evidence import decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

ENVS = ("pointmass", "reacher_vertical")
"""The environments this experiment knows."""

_CLAIM_IDS = {
    "pointmass": "dyne-reaches-far-states",
    "reacher_vertical": "dyne-reaches-far-states-reacher",
}
_FIGURES = {"pointmass": "Fig 5.3, 5.12", "reacher_vertical": "Fig 5.3"}
_THESIS = {
    "pointmass": (
        "Fig 5.12, ten random episodes on PointMass: DynE actions 'explore much more widely' "
        "than raw ones (a picture, no number)"
    ),
    "reacher_vertical": (
        "Fig 5.3 (right), ReacherVertical, k = 4, 100-step episodes: DynE reaches faraway "
        "states 'very much more often' (a visit-ratio curve; the text gives no number)"
    ),
}


@dataclass(frozen=True)
class DynEExplorationConfig:
    """Config of the exploration experiment."""

    seeds: int = 2
    """Independent DynE trainings (and rollouts) per environment."""
    envs: tuple[str, ...] = ENVS
    """Environments to run (a subset of :data:`ENVS`)."""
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
    episodes: int = 20
    """Rollout episodes per policy (Fig 5.12 draws ten; more make the far tail less noisy)."""
    horizon: int = 100
    """Episode length."""
    far_quantile: float = 0.95
    """"Far" = beyond this quantile of the raw-action distances."""
    min_ratio: float = 3.0
    """The claim needs DynE to reach far states at least this many times as often."""


def make_config(scale: str) -> DynEExplorationConfig:
    """Quick: small networks, short training; paper: 400-unit networks, Adam 1e-4.

    Standard is paper (App. 5.B's DynE: 100K random steps, 400-400 networks, 50k + 20k
    Adam steps at 1e-4; 100 episodes per policy) with 8 seeds instead of 4: a cell costs
    about 200 s of one core (timed at 5k + 2k Adam steps and extrapolated), so 8 seeds per
    environment fit in about half an hour on 2 cores and give the per-seed differences a
    bootstrap interval.

    Raises:
      InputError: unknown scale.
    """
    if scale not in SCALES:
        raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")
    if scale in ("standard", "paper"):
        return DynEExplorationConfig(
            seeds=8 if scale == "standard" else 4,
            data_steps=100_000,
            hidden=(400, 400),
            model_steps=50_000,
            decoder_steps=20_000,
            learning_rate=1e-4,
            episodes=100,
        )
    return DynEExplorationConfig()


def cells(config: DynEExplorationConfig) -> list[Cell]:
    """One cell per environment and seed (each trains its own embedding, runs both policies)."""
    for env in config.envs:
        if env not in ENVS:
            raise InputError(f"config.envs: unknown environment {env!r}; known: {ENVS}")
    return [
        Cell(
            id=f"{env}-seed{s}",
            params={"env": env},
            seed=s,
        )
        for env in config.envs
        for s in range(config.seeds)
    ]


def _make_env(name: str, horizon: int, *, rollout: bool) -> gymnasium.Env:  # type: ignore[type-arg]
    """The environment DynE trains on (``rollout=False``) or that is explored."""
    if name == "pointmass":
        # training data from random starts; exploration from the origin (Fig 5.12)
        return TimeLimit(PointMassEnv(init_range=0.0 if rollout else 0.5), horizon)
    return JointState(TimeLimit(ReacherVerticalEnv(), horizon))


def run_cell(config: DynEExplorationConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train DynE on random data of the cell's env; distances of raw vs DynE exploration."""
    name = str(cell.params.get("env", "pointmass"))
    data = collect_random_windows(
        _make_env(name, config.horizon, rollout=False),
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
    raw, raw_tip = exploration_distances(
        _make_env(name, config.horizon, rollout=True), "raw",
        episodes=config.episodes, seed=cell.seed,
    )  # fmt: skip
    wrapped = DynEActionWrapper(_make_env(name, config.horizon, rollout=True), emb)
    dyne, dyne_tip = exploration_distances(
        wrapped, "dyne", episodes=config.episodes, seed=cell.seed
    )
    far = float(np.quantile(raw, config.far_quantile))
    far_tip = float(np.quantile(raw_tip, config.far_quantile))
    bins = np.linspace(0.0, max(raw.max(), dyne.max()) + 1e-9, 21)
    return {
        "env": name,
        "far_radius": far,
        "raw_far_fraction": float(np.mean(raw > far)),
        "dyne_far_fraction": float(np.mean(dyne > far)),
        "raw_mean_distance": float(raw.mean()),
        "dyne_mean_distance": float(dyne.mean()),
        "raw_tip_far_fraction": float(np.mean(raw_tip > far_tip)),
        "dyne_tip_far_fraction": float(np.mean(dyne_tip > far_tip)),
        "model_loss_final": float(losses[-100:].mean()),
        "decoder_loss_final": float(dec_losses[-100:].mean()),
        "bins": bins,
        "raw_hist": np.histogram(raw, bins)[0].astype(float),
        "dyne_hist": np.histogram(dyne, bins)[0].astype(float),
    }


def _ratio(dyne: float, raw: float) -> float:
    return dyne / raw if raw > 0 else float("inf") if dyne > 0 else 0.0


def claims(config: DynEExplorationConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 5.3 (right) / 5.12: DynE random exploration reaches far states much more often.

    One claim per configured environment, on the mean far-fractions over its seeds.
    """
    out = []
    for env in config.envs:
        ms = [m for m in metrics.values() if m.get("env", "pointmass") == env]
        decisive, why, intervals = decide(
            [
                part(
                    f"dyne_minus_{config.min_ratio:g}x_raw_far_fraction",
                    [m["dyne_far_fraction"] - config.min_ratio * m["raw_far_fraction"] for m in ms],
                    0.0,
                    True,
                )
            ]
        )
        raw = float(np.mean([m["raw_far_fraction"] for m in ms])) if ms else 0.0
        dyne = float(np.mean([m["dyne_far_fraction"] for m in ms])) if ms else 0.0
        ratio = _ratio(dyne, raw)
        evidence = {
            "raw_far_fraction": raw,
            "dyne_far_fraction": dyne,
            "visit_ratio": ratio,
            "cells": float(len(ms)),
        }
        what = "distance"
        if env == "reacher_vertical":
            what = "joint-space distance"
            if ms:
                raw_tip = float(np.mean([m["raw_tip_far_fraction"] for m in ms]))
                dyne_tip = float(np.mean([m["dyne_tip_far_fraction"] for m in ms]))
                evidence["tip_visit_ratio"] = _ratio(dyne_tip, raw_tip)
                evidence["raw_mean_distance"] = float(np.mean([m["raw_mean_distance"] for m in ms]))
                evidence["dyne_mean_distance"] = float(
                    np.mean([m["dyne_mean_distance"] for m in ms])
                )
        out.append(
            Claim(
                id=_CLAIM_IDS[env],
                statement=(
                    f"Uniform random DynE actions reach far states (beyond the raw-action "
                    f"{config.far_quantile:.0%} {what} quantile) at least {config.min_ratio:g}x "
                    f"as often as uniform random raw actions on {TITLES[env]} "
                    f"(§5.5.1, {_FIGURES[env]})."
                ),
                reproduced=bool(ms) and ratio >= config.min_ratio,
                evidence={**evidence, **intervals},
                decisive=decisive,
                why=why,
                thesis=_THESIS[env],
            )
        )
    return out


EXPERIMENT = Experiment(
    name="dyne-exploration",
    summary="Random DynE actions reach far states much more often than raw ones (Fig 5.3).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
