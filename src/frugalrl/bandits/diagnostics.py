"""Diagnostics of chapter 6: action-stability test (Fig 6.1) and regret decomposition (§6.3).

- :func:`tv_distance_matrix`: mean total-variation distance between learned policies.
- :func:`action_stability`: retrain each learner on R action resamplings of one dataset
  (same contexts and reward vectors) and compare the policies on held-out contexts.
- :func:`regret_decomposition`: approximation / estimation / bandit error from the test
  values of the optimal, full-feedback and bandit-feedback policies over many datasets.
- :func:`synthetic_regret_decomposition`: the Fig 6.2 protocol end to end.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.bandits.data import BanditDataset, resample_actions, stack_datasets
from frugalrl.bandits.learners import LearnerConfig, TrainResult, population_probs, train, train_dr
from frugalrl.bandits.synthetic import SyntheticConfig, make_synthetic_problem
from frugalrl.core.errors import InputError


def tv_distance_matrix(probs: object) -> np.ndarray:
    """Mean TV distance between every pair of policies.

    Args:
      probs: (S, M, K) action probabilities of S policies at M contexts.

    Returns:
      (S, S) matrix D[i, j] = (1/M) Σ_m ½ Σ_a |π_i(a|x_m) - π_j(a|x_m)|.
    """
    p = np.asarray(probs, dtype=np.float64)
    if p.ndim != 3 or p.shape[1] == 0:
        raise InputError(f"probs: expected a non-empty (S, M, K) array, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError("probs: contains NaN or inf")
    out = np.zeros((p.shape[0], p.shape[0]))
    for i in range(p.shape[0]):
        out[i] = 0.5 * np.abs(p[i][None] - p).sum(-1).mean(-1)
    return out


def mean_off_diagonal(matrix: object) -> float:
    """Mean of the off-diagonal entries of a square matrix (the summary of Fig 6.1)."""
    m = np.asarray(matrix, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape[0] < 2:
        raise InputError(f"matrix: expected a square matrix of size >= 2, got {m.shape}")
    return float(m[~np.eye(m.shape[0], dtype=bool)].mean())


def _train_learner(
    keys: jax.Array,
    data: Mapping[str, np.ndarray],
    config: LearnerConfig,
    test: Mapping[str, np.ndarray],
    init_keys: jax.Array | None = None,
) -> TrainResult:
    if config.objective == "dr":
        return train_dr(keys, data, config, test, cross_fit=False)
    return train(keys, data, config, test, init_keys=init_keys)


@dataclass(frozen=True)
class StabilityResult:
    """Action-stability test results per learner.

    Attributes:
      tv: learner -> (R, R) TV-distance matrix on the test contexts.
      mean_tv: learner -> mean off-diagonal TV distance.
      curves: learner -> learning curves (metric -> (R, P)).
      curve_epochs: (P,) epochs of the curve points.
    """

    tv: dict[str, np.ndarray]
    mean_tv: dict[str, float]
    curves: dict[str, dict[str, np.ndarray]]
    curve_epochs: np.ndarray


def action_stability(
    key: jax.Array,
    dataset: BanditDataset,
    test: BanditDataset,
    learners: Mapping[str, LearnerConfig],
    num_resamples: int = 20,
    share_init: bool = True,
) -> StabilityResult:
    """The action-stability test of §6.6.1 / Fig 6.1.

    Actions are resampled ``num_resamples`` times from the logged behaviour at the same
    contexts and reward vectors; each learner is trained on every resample (one vmapped
    program per learner) and the learned policies are compared on ``test`` contexts.

    Args:
      key: PRNG key (action resamples, initialisation, minibatch order).
      dataset: training data with ``behaviour`` and ``full_rewards``.
      test: held-out data (contexts and value rewards used).
      learners: name -> learner config.
      num_resamples: R, number of action resamplings (thesis: 20).
      share_init: one network initialisation for all resamples (the authors' sweep
        fixes the training seed and varies only the action seed); False draws one each.

    Returns:
      TV matrices, their off-diagonal means and the learning curves.
    """
    if num_resamples < 2:
        raise InputError(f"num_resamples: needs >= 2, got {num_resamples}")
    if not learners:
        raise InputError("learners: give at least one learner")
    k_act, k_init, k_train = jax.random.split(key, 3)
    sets = [resample_actions(dataset, k) for k in jax.random.split(k_act, num_resamples)]
    data = stack_datasets(sets)
    test_arrays = {
        "x": np.broadcast_to(test.contexts, (num_resamples, *test.contexts.shape)),
        "q_true": np.broadcast_to(
            test.value_rewards(), (num_resamples, *test.value_rewards().shape)
        ),
    }
    init_keys = jnp.stack([k_init] * num_resamples) if share_init else None
    tv, mean_tv, curves = {}, {}, {}
    epochs = np.zeros(0)
    for i, (name, cfg) in enumerate(learners.items()):
        keys = jax.random.split(jax.random.fold_in(k_train, i), num_resamples)
        res = _train_learner(keys, data, cfg, test_arrays, init_keys)
        probs = population_probs(res.params, test.contexts, cfg)
        tv[name] = tv_distance_matrix(probs)
        mean_tv[name] = mean_off_diagonal(tv[name])
        curves[name] = res.curves
        epochs = res.curve_epochs
    return StabilityResult(tv, mean_tv, curves, epochs)


@dataclass(frozen=True)
class RegretDecomposition:
    """§6.3 regret decomposition of one learner over D datasets (mean and std over datasets).

    regret = approximation + estimation + bandit, with
    approximation = V(π*) - sup_Π V(π), estimation = sup_Π V(π) - V(π_F),
    bandit = V(π_F) - V(π_B). When the best in-class value is not given the thesis's
    assumption of no approximation error (§6.6.1) is used: approximation = 0.
    """

    regret: tuple[float, float]
    approximation: tuple[float, float]
    estimation: tuple[float, float]
    bandit: tuple[float, float]
    num_datasets: int

    def as_dict(self) -> dict[str, float]:
        """Flat dict of means and stds."""
        out: dict[str, float] = {"num_datasets": float(self.num_datasets)}
        for name in ("regret", "approximation", "estimation", "bandit"):
            m, s = getattr(self, name)
            out[f"{name}_mean"], out[f"{name}_std"] = m, s
        return out


def _vec(name: str, v: object, n: int | None = None) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    if a.ndim != 1 or a.size == 0:
        raise InputError(f"{name}: expected a non-empty (D,) array, got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise InputError(f"{name}: length {a.shape[0]} does not match D={n}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: contains NaN or inf")
    return a


def _ms(x: np.ndarray) -> tuple[float, float]:
    return float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0


def regret_decomposition(
    optimal_values: object,
    full_feedback_values: object,
    bandit_values: object,
    best_in_class_values: object | None = None,
) -> RegretDecomposition:
    """Decompose the regret of a bandit learner (§6.3) from per-dataset test values.

    Args:
      optimal_values: (D,) V(π*) on each dataset's test set.
      full_feedback_values: (D,) V(π_F) of the full-feedback learner.
      bandit_values: (D,) V(π_B) of the bandit-feedback learner.
      best_in_class_values: optional (D,) sup_Π V(π); default: = V(π*) (no
        approximation error, the thesis's assumption).

    Returns:
      Means and standard deviations over datasets of each term.
    """
    opt = _vec("optimal_values", optimal_values)
    ff = _vec("full_feedback_values", full_feedback_values, opt.shape[0])
    vb = _vec("bandit_values", bandit_values, opt.shape[0])
    best = (
        opt
        if best_in_class_values is None
        else _vec("best_in_class_values", best_in_class_values, opt.shape[0])
    )
    return RegretDecomposition(
        regret=_ms(opt - vb),
        approximation=_ms(opt - best),
        estimation=_ms(best - ff),
        bandit=_ms(ff - vb),
        num_datasets=int(opt.shape[0]),
    )


def synthetic_datasets(
    key: jax.Array, num_datasets: int, problem: SyntheticConfig | None = None
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Sample D independent synthetic problems (θ, contexts, rewards, actions); stacked arrays."""
    problem = problem or SyntheticConfig()
    if num_datasets < 1:
        raise InputError(f"num_datasets: must be >= 1, got {num_datasets}")
    probs = [make_synthetic_problem(k, problem) for k in jax.random.split(key, num_datasets)]
    train_arr = stack_datasets([p.train for p in probs])
    test_arr = {
        "x": np.stack([p.test.contexts for p in probs]),
        "q_true": np.stack([p.test.value_rewards() for p in probs]),
    }
    return train_arr, test_arr


def final_test_values(result: TrainResult) -> np.ndarray:
    """(S,) final test value V(π) of each member of a trained population."""
    return np.asarray(result.curves["test_value"][:, -1], dtype=np.float64)


def synthetic_regret_decomposition(
    key: jax.Array,
    learners: Mapping[str, LearnerConfig],
    full_feedback: LearnerConfig,
    num_datasets: int = 50,
    problem: SyntheticConfig | None = None,
) -> dict[str, RegretDecomposition]:
    """Fig 6.2: regret decomposition over ``num_datasets`` independent synthetic datasets.

    Args:
      key: PRNG key.
      learners: name -> bandit-feedback learner config.
      full_feedback: the full-feedback learner (objective ``"full"``).
      num_datasets: D (thesis: 50).
      problem: the synthetic problem (default: the §6.6.1 settings).

    Returns:
      name -> decomposition (V(π*) is known from θ).
    """
    problem = problem or SyntheticConfig()
    if full_feedback.objective != "full":
        raise InputError("full_feedback: objective must be 'full'")
    k_data, k_train = jax.random.split(key)
    data, test = synthetic_datasets(k_data, num_datasets, problem)
    opt = test["q_true"].max(axis=2).mean(axis=1)
    ff = final_test_values(
        train(jax.random.split(k_train, num_datasets), data, full_feedback, test)
    )
    out = {}
    for i, (name, cfg) in enumerate(learners.items()):
        keys = jax.random.split(jax.random.fold_in(k_train, i + 1), num_datasets)
        vb = final_test_values(_train_learner(keys, data, cfg, test))
        out[name] = regret_decomposition(opt, ff, vb)
    return out
