"""The offline benchmark of thesis §7.5-7.6 on one dataset and seed.

Alg. 3's first two steps, ``beta_hat`` and ``Q^beta``, are trained once per dataset and
seed, and every algorithm and hyperparameter is warm-started from them (as the thesis
does), so the policies of one seed differ only by their improvement.

- :func:`fit_shared` trains them and draws what every policy's measurements read: the
  states of the ``KL(pi || beta_hat)`` estimate and, for the Fig 7.3/7.5 diagnostics,
  the tracked state-actions and the held-out ``beta_hat`` data (a :class:`SharedFit`).
- :func:`fit_and_measure` fits one policy from a :class:`SharedFit` and measures it:
  the normalised score of its mean action, its learning curve, the learned Q minus the
  Monte-Carlo return at the episodes' first steps, its KL to ``beta_hat`` and, with a
  :class:`DiagnosisPlan`, the §7.6 diagnostics at checkpoints and at the end.

Every random draw comes from the seed: the policy with index ``i`` of a seed gets the
same keys whatever else that seed runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.offline.dataset import OfflineDataset
from frugalrl.offline.diagnostics import (
    TrackedPairs,
    behaviour_heldout,
    diagnose_policy,
    kl_to_behaviour,
    summarize_diagnoses,
    tracked_pairs,
)
from frugalrl.offline.drivers import FitResult, OfflineConfig, fit
from frugalrl.offline.evaluation import evaluate_fit, first_step_q_errors
from frugalrl.offline.hooks import chain_hooks, diagnosis_hook, score_hook
from frugalrl.offline.scores import has_d4rl_reference, mean_score, normalized_score


@dataclass(frozen=True)
class SharedFit:
    """What every policy of one dataset and seed shares (:func:`fit_shared`)."""

    env_id: str
    """The task the policies are evaluated on."""
    dataset: OfflineDataset
    """The training data."""
    base: FitResult
    """``beta_hat`` and ``Q^beta`` (the ``warm_start`` of every policy)."""
    key: jax.Array
    """The seed's PRNG key."""
    eval_seed: int
    """Reset seed of the first evaluation episode."""
    ref_min: float
    """Random return of the normalised score (0)."""
    ref_max: float
    """Expert return of the normalised score (100)."""
    kl_obs: jax.Array
    """``(B, obs_dim)`` dataset states of the KL estimate."""
    pairs: TrackedPairs | None
    """State-actions of the Fig 7.3/7.5 diagnostics (``None``: no diagnostics)."""
    heldout: OfflineDataset | None
    """Held-out ``beta_hat`` data of the independent ``Q^pi`` (``None``: none)."""


def fit_shared(
    dataset: OfflineDataset,
    env_id: str,
    base_cfg: OfflineConfig,
    seed: int,
    *,
    ref_min: float,
    ref_max: float,
    kl_states: int = 1000,
    mc_pairs: int = 0,
    heldout_steps: int | None = None,
) -> SharedFit:
    """Train ``beta_hat`` and ``Q^beta`` once and draw what the measurements read.

    Args:
      dataset: training data (with ``infos/qpos``/``infos/qvel`` where ``mc_pairs > 0``).
      env_id: the task of the evaluations and diagnostics.
      base_cfg: config of the shared fit (its ``bc_steps``, ``q_steps`` and networks are
        those of every policy warm-started from it).
      seed: the seed; its key is ``PRNGKey(seed)``, one numpy generator of the same seed
        draws the KL states and then the tracked pairs.
      ref_min: random return of the normalised score.
      ref_max: expert return of the normalised score.
      kl_states: dataset states of the KL estimate (at most the dataset's size).
      mc_pairs: state-actions tracked by the Fig 7.3/7.5 diagnostics (0: none).
      heldout_steps: held-out transitions sampled with ``beta_hat`` for an independent
        ``Q^pi`` (App. 7.C.2: the training set's size; ``None``: none).

    Returns:
      The :class:`SharedFit`.

    Raises:
      InputError: ``kl_states`` below 1, ``mc_pairs`` below 0, ``heldout_steps`` below 1,
        or ``mc_pairs`` on data without MuJoCo states (naming ``dataset``).
    """
    if kl_states < 1:
        raise InputError(f"kl_states: must be >= 1, got {kl_states}")
    if mc_pairs < 0:
        raise InputError(f"mc_pairs: must be >= 0, got {mc_pairs}")
    if heldout_steps is not None and heldout_steps < 1:
        raise InputError(f"heldout_steps: must be >= 1 or None, got {heldout_steps}")
    key = jax.random.PRNGKey(seed)
    base = fit(key, dataset, base_cfg)
    rng = np.random.default_rng(seed)
    n = dataset.size
    kl_obs = dataset.observations[rng.choice(n, min(kl_states, n), replace=False)]
    pairs = None
    if mc_pairs > 0:
        pairs = tracked_pairs(dataset, rng.choice(n, min(mc_pairs, n), replace=False))
    heldout = None
    if heldout_steps is not None:
        heldout = behaviour_heldout(jax.random.fold_in(key, 5000), env_id, base.beta,
                                    base_cfg.policy, heldout_steps,
                                    seed=50_000 + 1000 * seed)  # fmt: skip
    return SharedFit(env_id, dataset, base, key, 10_000 * (seed + 1), float(ref_min),
                     float(ref_max), jnp.asarray(kl_obs), pairs, heldout)  # fmt: skip


@dataclass(frozen=True)
class DiagnosisPlan:
    """How :func:`fit_and_measure` diagnoses a policy (App. 7.C.2)."""

    every: int
    """Policy steps between diagnosed checkpoints (App. 7.C.2: 5000); the final policy is
    always diagnosed."""
    rollouts: int = 3
    """Monte-Carlo rollouts per tracked state-action."""
    horizon: int = 1000
    """Steps per rollout at most."""
    heldout_q_steps: int = 1
    """FQE steps of each independently trained ``Q^pi``."""
    heldout_final: bool = False
    """Train an independent ``Q^pi`` for the final policy (Fig 7.5)."""
    heldout_curve: bool = False
    """And for every checkpoint (Fig 7.3's MSE curve; implies ``heldout_final``)."""

    def __post_init__(self) -> None:
        for name in ("every", "rollouts", "horizon", "heldout_q_steps"):
            if getattr(self, name) < 1:
                raise InputError(f"{name}: must be >= 1, got {getattr(self, name)}")


def fit_and_measure(
    shared: SharedFit,
    cfg: OfflineConfig,
    index: int,
    *,
    episodes: int,
    curve_every: int,
    diagnosis: DiagnosisPlan | None = None,
) -> dict[str, Any]:
    """Fit one policy warm-started from ``shared`` and measure it.

    Args:
      shared: from :func:`fit_shared`.
      cfg: the policy's config (its networks and ``bc_steps``/``q_steps`` as the shared
        fit's).
      index: the policy's index among the seed's policies (its keys:
        ``fold_in(shared.key, 1000 + index)`` acts in the evaluation, ``2000 + index``
        estimates the KL, ``3000 + index`` diagnoses).
      episodes: evaluation episodes of the policy mean (also those of the curve).
      curve_every: policy steps between the learning curve's evaluations.
      diagnosis: the §7.6 diagnostics (``None``, or ``shared.pairs`` ``None``: none).

    Returns:
      ``return`` (mean undiscounted) and ``score`` (normalised with ``shared``'s
      references), ``d4rl_score`` (with D4RL's, where the task has them), ``q_minus_mc``
      (where the fit has a Q: :func:`~frugalrl.offline.evaluation.first_step_q_errors`)
      and, for an operator that improves on ``beta_hat``, ``curve_steps``/``curve_score``
      (the final policy last) and ``kl``; with a diagnosis,
      :func:`~frugalrl.offline.diagnostics.summarize_diagnoses`'s names.
    """
    improves = cfg.op.improves  # trains a policy: curves, KL and diagnostics apply
    run_diag = shared.pairs is not None and diagnosis is not None and improves
    env_id, key = shared.env_id, shared.key
    k_diag = jax.random.fold_in(key, 3000 + index)
    curve = score_hook(curve_every, cfg.pi_steps, beta=shared.base.beta, cfg=cfg,
                       env_id=env_id, episodes=episodes, key=key, seed=shared.eval_seed,
                       ref_min=shared.ref_min, ref_max=shared.ref_max)  # fmt: skip
    hooks: Any = curve
    if run_diag:
        assert diagnosis is not None
        diag_args = {"env_id": env_id, "beta_params": shared.base.beta, "cfg": cfg,
                     "kl_obs": shared.kl_obs, "pairs": shared.pairs,
                     "rollouts": diagnosis.rollouts, "horizon": diagnosis.horizon,
                     "seed": shared.eval_seed,
                     "heldout_steps": diagnosis.heldout_q_steps}  # fmt: skip
        curve_heldout = shared.heldout if diagnosis.heldout_curve else None
        tracked = diagnosis_hook(k_diag, diagnosis.every, cfg.pi_steps, heldout=curve_heldout,
                                 **diag_args)  # fmt: skip
        hooks = chain_hooks(curve, tracked)
    result = fit(key, shared.dataset, cfg, warm_start=shared.base,
                 critic_checkpoint=hooks if improves else None)  # fmt: skip
    roll = evaluate_fit(result, cfg, env_id, episodes, key=jax.random.fold_in(key, 1000 + index),
                        seed=shared.eval_seed)  # fmt: skip
    score = mean_score(roll.returns, ref_min=shared.ref_min, ref_max=shared.ref_max)
    out: dict[str, Any] = {"return": float(roll.returns.mean()), "score": score}
    if improves:
        points = [*curve.rows, (cfg.pi_steps, score)]
        out["curve_steps"] = [float(d) for d, _ in points]
        out["curve_score"] = [v for _, v in points]
    if has_d4rl_reference(env_id):
        out["d4rl_score"] = float(normalized_score(roll.returns, env_id).mean())
    if result.q is not None:
        out["q_minus_mc"] = first_step_q_errors(result.q, roll).tolist()
    kl_key = jax.random.fold_in(key, 2000 + index)
    if improves:
        kl = kl_to_behaviour(kl_key, result.policy, result.beta, shared.kl_obs, cfg.policy)
        out["kl"] = float(kl)
    if run_diag:
        assert diagnosis is not None
        independent = diagnosis.heldout_final or diagnosis.heldout_curve
        final = diagnose_policy(jax.random.fold_in(k_diag, cfg.pi_steps),
                                pi_params=result.policy, q_params=result.q, kl_key=kl_key,
                                heldout=shared.heldout if independent else None,
                                **diag_args)  # fmt: skip
        rows = [*tracked.rows, (cfg.pi_steps, final)]
        out.update(summarize_diagnoses(rows, diagnosis.heldout_curve))
    return out
