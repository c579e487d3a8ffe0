"""``dyne-state-value`` (thesis §5.5.2, Fig 5.4): DynE state embeddings have neighbourhoods of
similar value.

The thesis collects 10K ReacherVertical states, embeds them three ways (the DynE embedding
of state images, the low-dimensional joint states, pixels), reduces each with t-SNE and
colours every point by its value under a fully trained TD3 policy on the low-d states:
"DynE embeddings have neighborhoods with more similar values than states or pixels". The
figure is qualitative; here a number tests it.

Per seed (one cell):

1. train TD3 (:func:`frugalrl.loop.train`) on ReacherVertical's 10-D low-d observation;
2. collect states: ``policy_episodes`` rollouts of that policy with Gaussian behaviour
   noise ``behaviour_noise`` plus ``random_episodes`` of the uniform random policy (the
   thesis uses random-policy states only, as the paper scale does), keeping for every
   state its low-d observation, its simulator state and, when rendering works, its 64x64
   frame stack (:class:`~frugalrl.dyne.PixelStack`);
3. value of each state (``value``): by default ``"mc"``, the discounted return of the
   deterministic policy over ``value_horizon`` steps from the restored simulator state
   (:func:`~frugalrl.dyne.reacher_policy_values`; the environment is deterministic, so it
   is exact). The other
   estimate, the critic's clipped double-Q ``min_j Q_j(s, pi(s))``, is reported beside it
   (``knn_var_ratio_other_value_*``, ``value_critic_mc_spearman``): the critic is an MLP
   of the low-d state, so its values are smooth in that representation by construction,
   and a short training leaves it far from the policy's true values;
4. representations of the same states: ``state`` (the low-d observation), ``dyne`` (the
   posterior mean of the DynE state encoder ``e_s``, :func:`~frugalrl.dyne.encode_states`,
   trained with a state encoder on uniform-random windows of the same 10-D observation,
   eq. 5.1-5.3), ``pixels`` (the current 64x64 RGB frame, flattened) and, where
   ``pixel_dyne`` is set, ``pixel_dyne`` (the S-DynE embedding of the 4-frame stack,
   :func:`~frugalrl.dyne.train_pixel_model`: the thesis's Fig 5.4a representation);
5. smoothness of value: every representation is standardised per dimension (z-scores);
   DynE latents whose posterior mean varies by less than ``active_threshold`` over the
   states are dropped first (the "active units" criterion of Burda et al. 2016: such a
   latent carries no information, and z-scoring would blow its noise up to unit scale).
   For every state the variance of the values of its ``knn`` nearest neighbours (itself
   excluded) is taken; the mean over states divided by the variance of all values is the
   representation's ``knn_var_ratio``: 0 when neighbours share values, about
   ``(knn - 1) / knn`` for random neighbours. The ratio without standardisation is
   reported too (``knn_var_ratio_unscaled_*``), and, as a diagnostic, how much of the
   target position and of ``tip - target`` a linear map recovers from the low-d DynE
   embedding (``dyne_target_r2``, ``dyne_tip_to_target_r2``; ``pixel_dyne_target_r2``),
   the ratio of that embedding with the target position appended
   (``knn_var_ratio_dyne_with_target``: a control for what the embedding lacks) and how
   far the policy's rollouts end from the target (``policy_final_distance``).

Claims (means over seeds): ``state-dyne-smoothest-value`` — the low-d DynE state
embedding's ratio is lower than both the low-d state's and the pixels'; and, where
``pixel_dyne`` is run, ``pixel-dyne-smoothest-value`` — the same for the pixel S-DynE
embedding. Without rendering the pixel representations are skipped (``pixels_available
= 0`` in the evidence) and the claims, which need them, are NOT REPRODUCED. Plot:
``dyne_state_value_tsne.png``, t-SNE of each representation coloured by value (Fig 5.4).
Whether a run decides a claim (``decisive``, :mod:`frugalrl.runner.evidence`) comes from
the per-seed differences ``ratio_state - ratio_X`` and ``ratio_pixels - ratio_X`` (paired
within a cell): decided when both 95% bootstrap intervals over >= 5 seeds lie above 0,
or one lies below.

Departures: Fig 5.4 shows the DynE embedding of state images (Fig 5.4a), the low-d states
and pixels; a DynE embedding of low-d states is not in it, so the quick claim
``state-dyne-smoothest-value`` is a stand-in for the thesis's ``pixel-dyne-smoothest-value``.
The low-d DynE model is trained on the task's 10-D observation (which includes
the target), not on "all the joint angles and velocities" (App. 5.B), so that it could
carry what the value depends on; its predictor's target ``s_{t+k} - s_t`` does not depend
on the target position, though, so nothing in the objective asks it to keep it. The quick
scale collects mostly policy states and skips the pixel S-DynE model (~0.1 s per update
on a CPU, far over the quick budget).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from scipy.stats import spearmanr

import frugalrl.dyne.pixels  # noqa: F401  (chooses EGL before MuJoCo loads, so cells can render)
from frugalrl.core.errors import InputError
from frugalrl.dyne.representation_smoothness import compare_representations, frame_pixels
from frugalrl.dyne.state_value_embed import dyne_state_embedding, pixel_dyne_state_embedding
from frugalrl.dyne.state_value_policy import train_td3_policy
from frugalrl.dyne.value_smoothness import (
    active_dims,
    collect_reacher_states,
    final_distance,
    knn_value_variance,
    linear_r2,
    reacher_policy_values,
    td3_state_values,
)
from frugalrl.experiments._dyne_state_value_claims import THESIS, claims
from frugalrl.experiments._dyne_state_value_plots import REPRESENTATIONS, TITLES, plots
from frugalrl.runner.experiment import SCALES, Cell, Experiment, Metrics

__all__ = [
    "ENV_ID",
    "EXPERIMENT",
    "REPRESENTATIONS",
    "THESIS",
    "TITLES",
    "VALUES",
    "DynEStateValueConfig",
    "cells",
    "claims",
    "collect_states",
    "make_config",
    "plots",
    "run_cell",
]

ENV_ID = "frugalrl/ReacherVertical-v0"
"""The task of Fig 5.4."""

VALUES = ("mc", "critic")
"""The two value estimates (:attr:`DynEStateValueConfig.value`)."""


@dataclass(frozen=True)
class DynEStateValueConfig:
    """Config of the state-representation / value experiment (Fig 5.4)."""

    seeds: int = 1
    """Independent cells (each trains its own TD3 policy and DynE models)."""
    td3_preset: str = "quick"
    """``frugalrl.dyne.DYNE_TD3_PRESETS`` entry of the TD3 policy."""
    td3_steps: int = 4_000
    """Environment steps of TD3 training on the low-d states."""
    td3_warmup: int = 500
    """Random-action steps before TD3 learns."""
    policy_episodes: int = 7
    """Rollouts of the trained policy whose states are compared (100 states each)."""
    random_episodes: int = 3
    """Uniform-random-policy rollouts whose states are compared (thesis: all, 10K states)."""
    behaviour_noise: float = 0.1
    """Std of the Gaussian noise on the policy's actions in those rollouts."""
    value: str = "mc"
    """How a state's value is estimated: ``"mc"``, the discounted return of the
    deterministic policy over ``value_horizon`` steps from the restored state
    (:func:`~frugalrl.dyne.reacher_policy_values`), or ``"critic"``, ``min_j Q_j(s, pi(s))``."""
    value_horizon: int = 100
    """Steps of each Monte-Carlo rollout (gamma^H of the tail is left out)."""
    k: int = 4
    """Action-sequence length of both DynE models (App. 5.B)."""
    dyne_data_steps: int = 5_000
    """Uniform-random-policy steps the low-d DynE model is trained on (thesis: 100K)."""
    dyne_hidden: tuple[int, ...] = (64, 64)
    """Hidden widths of the low-d DynE networks (thesis: 400, 400)."""
    dyne_state_dim: int = 6
    """Size of the DynE state embedding z_s on low-d states."""
    dyne_steps: int = 2_000
    """Adam updates of the low-d DynE model."""
    dyne_learning_rate: float = 1e-3
    """Adam step size of the low-d DynE model (thesis: 1e-4)."""
    pixels: bool = True
    """Render frames for the pixel representations (skipped when rendering fails)."""
    frame_size: int = 64
    """Side of the rendered frames (App. 5.A.1: 64)."""
    pixel_dyne: bool = False
    """Also train the pixel S-DynE model (Fig 5.4a's representation) and compare it."""
    pixel_preset: str = "quick"
    """``frugalrl.dyne.PIXEL_PRESETS`` entry of the pixel model (method set to s-dyne)."""
    pixel_steps: int | None = None
    """Adam updates of the pixel model; ``None`` keeps the preset's."""
    pixel_data_steps: int = 5_000
    """Uniform-random-policy rendered steps the pixel model is trained on."""
    knn: int = 10
    """Neighbours per state in the value-variance measure."""
    active_threshold: float = 0.01
    """A DynE latent is kept when its posterior mean's variance over the states exceeds this."""
    tsne_points: int = 1_000
    """States embedded by t-SNE for the plot (a random subset when there are more)."""
    tsne_iterations: int = 500
    """t-SNE optimisation steps."""


def make_config(scale: str) -> DynEStateValueConfig:
    """Quick: 4k TD3 steps, 1000 states (700 policy, 300 random), a small low-d DynE, no
    pixel DynE. Paper: 3 seeds, TD3 with the TD3 code's defaults for 200k steps, 10K
    random-policy states (the thesis), App. 5.B's DynE sizes, the pixel S-DynE model.

    Standard: 5 seeds; the thesis's 10K random-policy states; TD3 with the TD3 code's
    defaults for 100k steps (paper: 200k; at quick scale TD3's evaluation return was
    already -18.2 after 4k steps and -16.7 after 20k); App. 5.B's low-d DynE; and the
    pixel S-DynE model of Fig 5.4a, so that the thesis's own claim
    (``pixel-dyne-smoothest-value``) is tested, sized for a CPU: the ``quick`` pixel
    preset (z_s = 16, 8 base channels, 64-unit layers, batch 32, Adam 1e-3; the paper
    preset's 50 updates did not finish in 4 CPU-minutes here) for 6k updates on 30K
    random frames. t-SNE (the plot only) uses 2k of the states. Timed pieces (CPU
    seconds on one core): TD3 6.1 ms per step, the low-d DynE 160 s, the pixel model
    80 ms per update, rendering 2.2 ms per frame, and at 2k states 13.6 s of Monte-Carlo
    values and 7 s of pixel nearest neighbours (x25 at 10K); about 1,650 s per seed, one
    cell each, so 1.4 hours on 2 workers (3 rounds of cells).

    Raises:
      InputError: unknown scale.
    """
    if scale not in SCALES:
        raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")
    if scale == "paper":
        return DynEStateValueConfig(
            seeds=3,
            td3_preset="paper",
            td3_steps=200_000,
            td3_warmup=10_000,
            policy_episodes=0,
            random_episodes=100,
            dyne_data_steps=100_000,
            dyne_hidden=(400, 400),
            dyne_steps=50_000,
            dyne_learning_rate=1e-4,
            pixel_dyne=True,
            pixel_preset="paper",
            pixel_data_steps=100_000,
            tsne_points=10_000,
            tsne_iterations=1_000,
        )
    if scale == "standard":
        return DynEStateValueConfig(
            seeds=5,
            td3_preset="paper",
            td3_steps=100_000,
            td3_warmup=10_000,
            policy_episodes=0,
            random_episodes=100,
            dyne_data_steps=100_000,
            dyne_hidden=(400, 400),
            dyne_steps=50_000,
            dyne_learning_rate=1e-4,
            pixel_dyne=True,
            pixel_preset="quick",
            pixel_steps=6_000,
            pixel_data_steps=30_000,
            tsne_points=2_000,
            tsne_iterations=1_000,
        )
    return DynEStateValueConfig()


def cells(config: DynEStateValueConfig) -> list[Cell]:
    """One cell per seed."""
    if config.value not in VALUES:
        raise InputError(f"config.value: must be one of {VALUES}, got {config.value!r}")
    if config.policy_episodes + config.random_episodes < 1:
        raise InputError("config.policy_episodes: with random_episodes, must give >= 1 episode")
    return [Cell(id=f"seed{s}", params={}, seed=s) for s in range(config.seeds)]


# ---------------------------------------------------------------- the cell


def _make_env(pixels: bool, size: int) -> Any:
    from frugalrl.dyne import PixelStack
    from frugalrl.envs import make_env

    if not pixels:
        return make_env(ENV_ID)
    return PixelStack(gymnasium.make(ENV_ID, render_mode="rgb_array"), size=size, frames=4)


def collect_states(
    config: DynEStateValueConfig, state: Any, seed: int, pixels: bool
) -> dict[str, np.ndarray]:
    """The config's policy and random rollouts (:func:`~frugalrl.dyne.collect_reacher_states`)."""
    env = _make_env(pixels, config.frame_size)
    try:
        return collect_reacher_states(
            env, state, policy_episodes=config.policy_episodes,
            random_episodes=config.random_episodes, behaviour_noise=config.behaviour_noise,
            seed=seed, pixels=pixels,
        )  # fmt: skip
    finally:
        env.close()


def _dyne_embedding(config: DynEStateValueConfig, seed: int, obs: np.ndarray) -> tuple[Any, float]:
    from frugalrl.dyne import DynEConfig
    from frugalrl.envs import make_env

    cfg = DynEConfig(
        hidden=tuple(int(h) for h in config.dyne_hidden),
        state_embed_dim=int(config.dyne_state_dim),
        steps=int(config.dyne_steps),
        learning_rate=float(config.dyne_learning_rate),
    )
    env = make_env(ENV_ID)
    try:
        return dyne_state_embedding(
            env, obs, cfg, data_steps=config.dyne_data_steps, k=config.k, seed=seed
        )
    finally:
        env.close()


def _pixel_dyne_embedding(
    config: DynEStateValueConfig, seed: int, frames: np.ndarray
) -> tuple[np.ndarray, float]:
    from frugalrl.dyne import PIXEL_PRESETS

    if config.pixel_preset not in PIXEL_PRESETS:
        raise InputError(
            f"config.pixel_preset: must be one of {sorted(PIXEL_PRESETS)}, "
            f"got {config.pixel_preset!r}"
        )
    cfg = dataclasses.replace(PIXEL_PRESETS[config.pixel_preset], method="s-dyne")
    if config.pixel_steps is not None:
        cfg = dataclasses.replace(cfg, steps=int(config.pixel_steps))
    env = _make_env(True, config.frame_size)
    try:
        return pixel_dyne_state_embedding(
            env, frames, cfg, data_steps=config.pixel_data_steps, k=config.k, seed=seed + 1
        )
    finally:
        env.close()


def run_cell(config: DynEStateValueConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train TD3, collect states, embed them every way, measure each one's value smoothness."""
    seed = cell.seed
    state, td3_metrics = train_td3_policy(
        ENV_ID, config.td3_preset, steps=config.td3_steps, warmup=config.td3_warmup,
        seed=seed, out=workdir / "td3",
    )  # fmt: skip
    pixels, pixels_error = config.pixels, ""
    if pixels:
        try:
            data = collect_states(config, state, seed, pixels=True)
        except RuntimeError as err:  # no GL backend: compare the low-d representations only
            pixels, pixels_error = False, str(err)
    if not pixels:
        data = collect_states(config, state, seed, pixels=False)
    obs = data["obs"]
    critic = td3_state_values(state, obs)
    mc = reacher_policy_values(state, data, config.value_horizon)
    values = mc if config.value == "mc" else critic
    z_dyne, dyne_loss = _dyne_embedding(config, seed, obs)
    keep = active_dims(z_dyne, config.active_threshold)
    reps: dict[str, np.ndarray] = {"state": obs, "dyne": z_dyne[:, keep]}
    metrics: Metrics = {
        "td3_final_eval_return": float(td3_metrics["final_eval_return"]),
        "td3_best_eval_return": float(td3_metrics["best_eval_return"]),
        "states": float(len(obs)),
        "policy_states": float(data["policy"].sum()),
        "value_mean": float(values.mean()),
        "value_std": float(values.std()),
        "value_critic_mc_spearman": float(spearmanr(critic, mc).statistic),
        "dyne_loss_final": dyne_loss,
        "dyne_active_dims": float(len(keep)),
        "dyne_target_r2": linear_r2(z_dyne[:, keep], data["target"]),
        "dyne_tip_to_target_r2": linear_r2(z_dyne[:, keep], obs[:, 8:10]),
        "knn_var_ratio_dyne_with_target": knn_value_variance(
            np.concatenate([z_dyne[:, keep], data["target"]], axis=1), values, config.knn
        ),
        "policy_final_distance": final_distance(data),
        "pixels_available": float(pixels),
        "pixels_error": pixels_error,
    }
    if pixels:
        frames = data["frames"]
        reps["pixels"] = frame_pixels(frames)
        if config.pixel_dyne:
            z_pix, pix_loss = _pixel_dyne_embedding(config, seed, frames)
            keep_pix = active_dims(z_pix, config.active_threshold)
            reps["pixel_dyne"] = z_pix[:, keep_pix]
            metrics["pixel_dyne_loss_final"] = pix_loss
            metrics["pixel_dyne_active_dims"] = float(len(keep_pix))
            metrics["pixel_dyne_target_r2"] = linear_r2(z_pix[:, keep_pix], data["target"])
    other = critic if config.value == "mc" else mc
    metrics |= compare_representations(
        reps, values, other, config.knn, tsne_points=config.tsne_points,
        tsne_iterations=config.tsne_iterations, seed=seed,
    )  # fmt: skip
    return metrics


EXPERIMENT = Experiment(
    name="dyne-state-value",
    summary="DynE state embeddings have neighbourhoods of similar value (Fig 5.4).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
