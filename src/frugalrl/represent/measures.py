"""Measures of representation quality read off a loss-data curve (thesis §4.2.2, §4.4).

Every measure is a simple function of the loss-data curve ``L(n)`` estimated on a grid
``n_1 < ... < n_K`` (App. 4.A):

- **VA** (eq. 4.2): the validation loss at a grid point ``n``.
- **MI** (eq. 4.5): the limit ``n -> inf``, estimated by the loss at the largest ``n``.
- **MDL** (eq. 4.7): the area under the curve on ``[0, n]``, as a Riemann sum on the grid
  in one of two conventions (``convention=``):

  - ``"left"`` (default; App. 4.A's text, "values taken from the left edge of the
    interval", the chunked code of Voita & Titov 2020): the first block ``[0, n_1)`` is
    sent at the uniform code's cost, chunk ``[n_j, n_{j+1})`` at ``L(n_j)``;
  - ``"right"`` (the authors' released reprieve code, which produced Table 4.1): the first
    block ``[0, n_1)`` is sent at ``L(n_1)``, chunk ``(n_{j-1}, n_j]`` at ``L(n_j)``; the
    uniform cost is not used.

  For a non-increasing curve the left sum over-estimates and the right sum
  under-estimates the area between grid points.
- **SDL** (eq. 4.11): the same sum of the surplus ``[L - eps]_+``; a lower bound while the
  curve has not reached ``eps`` by ``n``. The flag is ``L(n) > eps`` under both
  conventions: with a non-increasing curve the next chunk costs ``[L(n) - eps]_+`` (left)
  or at most that (right), so once ``L(n) <= eps`` nothing more is added, while
  ``L(n) > eps`` leaves the sum open.
- **eSC** (eq. 4.12): the first grid ``n`` with ``L(n) <= eps``; ``> n`` otherwise. It does
  not depend on the convention (App. 4.A: "the first measured n at which the loss is less
  than eps", reprieve likewise).

The functions here are pure numpy on ``(sizes, mean_losses)``; :func:`compute_measures`
applies them to a :class:`~frugalrl.represent.curves.LossDataCurve` and attaches
bootstrap confidence intervals over its seeds.

MDL and SDL are description lengths: they need ``metric="nll"`` (nats).
:func:`compute_measures` computes them only for that metric and refuses an explicit request
for them with another metric (the thesis extends only eSC to other losses, §4.4.2). The
pure :func:`mdl` / :func:`sdl` functions are metric-agnostic areas and accept any curve.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from frugalrl.core.errors import InputError

if TYPE_CHECKING:
    from frugalrl.represent.curves import LossDataCurve

MeasureName = Literal["VA", "MI", "MDL", "SDL", "eSC"]
MEASURE_NAMES: tuple[str, ...] = ("VA", "MI", "MDL", "SDL", "eSC")
Convention = Literal["left", "right"]
CONVENTIONS: tuple[str, ...] = ("left", "right")
_CODELENGTHS = ("MDL", "SDL")


@dataclass(frozen=True)
class Measure:
    """One measure of one representation, with its bootstrap confidence interval."""

    measure: MeasureName  # "VA" | "MI" | "MDL" | "SDL" | "eSC"
    n: int | None  # evaluation-set size it is computed at; None for MI (a limit n -> inf)
    eps: float | None  # loss tolerance (SDL, eSC); None for VA, MI, MDL
    value: float  # nats for VA/MI/MDL/SDL with metric "nll"; a number of examples for eSC
    lower_bound: bool  # True: the true value is larger ("> value"): the curve never reached eps
    ci: tuple[float, float]  # percentile bootstrap interval over seeds; (value, value) if S == 1
    metric: str  # the loss the curve measures: "nll", "error" or "mse"


# --------------------------------------------------------------------------- validation


def _check_curve(sizes: object, mean_losses: object) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(sizes)
    if s.ndim != 1 or s.size == 0:
        raise InputError(f"sizes: expected a non-empty 1-D array, got shape {s.shape}")
    if not np.issubdtype(s.dtype, np.number) or not np.all(np.isfinite(s)):
        raise InputError("sizes: must be finite numbers")
    if np.any(s != np.round(s)):
        raise InputError("sizes: must be integers")
    s = s.astype(np.int64)
    if s[0] < 1:
        raise InputError(f"sizes: must be >= 1, got {int(s[0])}")
    if np.any(np.diff(s) <= 0):
        raise InputError(f"sizes: must be strictly increasing, got {s.tolist()}")
    losses = np.asarray(mean_losses, dtype=np.float64)
    if losses.shape != s.shape:
        raise InputError(
            f"mean_losses: expected shape {s.shape} (one loss per size), got {losses.shape}"
        )
    if not np.all(np.isfinite(losses)):
        raise InputError(
            f"mean_losses: contains NaN/inf at index {int(np.argmin(np.isfinite(losses)))}"
        )
    return s, losses


def _grid_index(sizes: np.ndarray, n: object, name: str = "n") -> int:
    try:
        n_int = int(n)  # type: ignore[call-overload]
    except (TypeError, ValueError) as err:
        raise InputError(f"{name}: expected an integer grid size, got {n!r}") from err
    if n_int != n:
        raise InputError(f"{name}: expected an integer grid size, got {n!r}")
    hits = np.nonzero(sizes == n_int)[0]
    if hits.size == 0:
        raise InputError(f"{name}: {n_int} is not on the grid of sizes {sizes.tolist()}")
    return int(hits[0])


def _check_eps(eps: object, name: str = "eps") -> float:
    try:
        e = float(eps)  # type: ignore[arg-type]
    except (TypeError, ValueError) as err:
        raise InputError(f"{name}: expected a positive number, got {eps!r}") from err
    if not np.isfinite(e) or e <= 0:
        raise InputError(f"{name}: must be a finite number > 0, got {eps!r}")
    return e


def _check_uniform_cost(uniform_cost: object) -> float:
    try:
        u = float(uniform_cost)  # type: ignore[arg-type]
    except (TypeError, ValueError) as err:
        raise InputError(f"uniform_cost: expected a number, got {uniform_cost!r}") from err
    if not np.isfinite(u):
        raise InputError(f"uniform_cost: must be finite, got {uniform_cost!r}")
    return u


def check_convention(convention: object, name: str = "convention") -> Convention:
    """Validate a Riemann-sum convention for MDL / SDL: ``"left"`` or ``"right"``.

    Args:
      convention: the value to check.
      name: the argument name used in the error message.

    Returns:
      The convention.

    Raises:
      InputError: naming ``name`` when the value is not one of :data:`CONVENTIONS`.
    """
    if not isinstance(convention, str) or convention not in CONVENTIONS:
        raise InputError(f"{name}: must be 'left' or 'right', got {convention!r}")
    return convention  # type: ignore[return-value]


# ------------------------------------------------- batched kernels on (B, K) loss arrays


def _mdl_batched(
    sizes: np.ndarray,
    losses: np.ndarray,
    k: int,
    uniform_cost: float,
    convention: str = "left",
) -> np.ndarray:
    if convention == "right":
        # block (n_{j-1}, n_j] (n_0 = 0) at L(n_j): reprieve's right edge
        widths = np.diff(sizes[: k + 1], prepend=0).astype(np.float64)  # (k+1,)
        return losses[..., : k + 1] @ widths
    widths = np.diff(sizes[: k + 1]).astype(np.float64)  # (k,) chunk lengths n_{j+1} - n_j
    return sizes[0] * uniform_cost + losses[..., :k] @ widths


def _sdl_batched(
    sizes: np.ndarray,
    losses: np.ndarray,
    eps: float,
    k: int,
    uniform_cost: float,
    convention: str = "left",
) -> tuple[np.ndarray, np.ndarray]:
    if convention == "right":
        widths = np.diff(sizes[: k + 1], prepend=0).astype(np.float64)
        value = np.maximum(losses[..., : k + 1] - eps, 0.0) @ widths
    else:
        widths = np.diff(sizes[: k + 1]).astype(np.float64)
        surplus = np.maximum(losses[..., :k] - eps, 0.0)
        value = sizes[0] * max(uniform_cost - eps, 0.0) + surplus @ widths
    return value, losses[..., k] > eps


def _esc_batched(
    sizes: np.ndarray, losses: np.ndarray, eps: float, k: int
) -> tuple[np.ndarray, np.ndarray]:
    below = losses[..., : k + 1] <= eps  # (B, k+1)
    reached = np.asarray(below.any(axis=-1))
    first = np.argmax(below, axis=-1)
    value = np.where(reached, sizes[first], sizes[k]).astype(np.float64)
    return value, np.logical_not(reached)


# ------------------------------------------------------------------- public measures


def va(
    sizes: Sequence[int] | np.ndarray, mean_losses: Sequence[float] | np.ndarray, n: int
) -> float:
    """Validation-loss measure, eq. 4.2: ``m_VA = L(A_phi, n)``.

    Args:
      sizes: ``(K,)`` strictly increasing evaluation-set sizes of the curve.
      mean_losses: ``(K,)`` mean validation loss at each size.
      n: the evaluation-set size; must be one of ``sizes``.

    Returns:
      The loss at ``n``.
    """
    s, losses = _check_curve(sizes, mean_losses)
    return float(losses[_grid_index(s, n)])


def mi_estimate(
    sizes: Sequence[int] | np.ndarray, mean_losses: Sequence[float] | np.ndarray
) -> float:
    """Mutual-information measure, eq. 4.5: ``lim_{n->inf} L(A_phi, n)`` at the largest size.

    A smaller value means a larger (variational lower bound on the) MI, eq. 4.4.

    Args:
      sizes: ``(K,)`` strictly increasing evaluation-set sizes.
      mean_losses: ``(K,)`` mean validation loss at each size.

    Returns:
      The loss at the largest size.
    """
    _, losses = _check_curve(sizes, mean_losses)
    return float(losses[-1])


def mdl(
    sizes: Sequence[int] | np.ndarray,
    mean_losses: Sequence[float] | np.ndarray,
    n: int,
    uniform_cost: float,
    *,
    convention: Convention = "left",
) -> float:
    """Population MDL, eq. 4.7, as a Riemann sum of the loss-data curve (App. 4.A).

    ``convention="left"`` (default, App. 4.A's text):
    ``MDL(n_k) = n_1 * uniform_cost + sum_{j<k} (n_{j+1} - n_j) * L(n_j)``: the first block
    is coded with the uniform code, each later chunk by the probe trained on the data
    before it (Voita & Titov 2020's chunking).

    ``convention="right"`` (the authors' reprieve code, behind Table 4.1):
    ``MDL(n_k) = n_1 * L(n_1) + sum_{2<=j<=k} (n_j - n_{j-1}) * L(n_j)``; ``uniform_cost`` is
    validated but not used.

    Args:
      sizes: ``(K,)`` strictly increasing evaluation-set sizes.
      mean_losses: ``(K,)`` mean validation loss (nats per example) at each size.
      n: upper end of the integral; must be one of ``sizes``.
      uniform_cost: per-example cost (nats) of the first block, e.g. ``log(num_classes)``.
      convention: ``"left"`` or ``"right"`` edge of each interval.

    Returns:
      The codelength of ``n`` labels in nats.
    """
    s, losses = _check_curve(sizes, mean_losses)
    k = _grid_index(s, n)
    conv = check_convention(convention)
    return float(_mdl_batched(s, losses, k, _check_uniform_cost(uniform_cost), conv))


def sdl(
    sizes: Sequence[int] | np.ndarray,
    mean_losses: Sequence[float] | np.ndarray,
    eps: float,
    n: int,
    uniform_cost: float,
    *,
    convention: Convention = "left",
) -> tuple[float, bool]:
    """Surplus description length, eq. 4.11, as a Riemann sum up to ``n`` (App. 4.A).

    ``convention="left"`` (default, App. 4.A's text):
    ``SDL = n_1 * [uniform_cost - eps]_+ + sum_{j<k} (n_{j+1} - n_j) * [L(n_j) - eps]_+``.

    ``convention="right"`` (the authors' reprieve code, behind Table 4.1):
    ``SDL = n_1 * [L(n_1) - eps]_+ + sum_{2<=j<=k} (n_j - n_{j-1}) * [L(n_j) - eps]_+``.

    In either convention, when every loss the sum uses (and, for "left", the uniform cost)
    is above ``eps``, this equals ``MDL(n) - n * eps`` (Table 4.1's identity).

    Args:
      sizes: ``(K,)`` strictly increasing evaluation-set sizes.
      mean_losses: ``(K,)`` mean validation loss at each size.
      eps: loss tolerance, > 0.
      n: last evaluation-set size available; must be one of ``sizes``.
      uniform_cost: per-example cost of the first block ("left" only; validated always).
      convention: ``"left"`` or ``"right"`` edge of each interval.

    Returns:
      ``(value, lower_bound)``; ``lower_bound`` is True when ``L(n) > eps`` (the curve has
      not reached ``eps``, so more data would add to the sum: the true SDL is ``> value``).
      The flag is the same under both conventions (a non-increasing curve adds nothing
      after the first ``n`` with ``L(n) <= eps``), so it agrees with :func:`esc`'s.
    """
    s, losses = _check_curve(sizes, mean_losses)
    e = _check_eps(eps)
    k = _grid_index(s, n)
    conv = check_convention(convention)
    value, lower = _sdl_batched(s, losses, e, k, _check_uniform_cost(uniform_cost), conv)
    return float(value), bool(lower)


def esc(
    sizes: Sequence[int] | np.ndarray,
    mean_losses: Sequence[float] | np.ndarray,
    eps: float,
    n: int,
) -> tuple[float, bool]:
    """Epsilon sample complexity, eq. 4.12: the first grid ``n' <= n`` with ``L(n') <= eps``.

    Args:
      sizes: ``(K,)`` strictly increasing evaluation-set sizes.
      mean_losses: ``(K,)`` mean validation loss at each size (any monotone loss: NLL, 0-1).
      eps: loss tolerance, > 0.
      n: last evaluation-set size available; must be one of ``sizes``.

    Returns:
      ``(n', False)`` for the first grid point reaching ``eps``, else ``(n, True)`` meaning
      "more than ``n`` examples".
    """
    s, losses = _check_curve(sizes, mean_losses)
    e = _check_eps(eps)
    k = _grid_index(s, n)
    value, lower = _esc_batched(s, losses, e, k)
    return float(value), bool(lower)


# ------------------------------------------------------------------ bootstrap over seeds


def _check_bootstrap(n_boot: object, ci: object) -> tuple[int, float]:
    if not isinstance(n_boot, int | np.integer) or isinstance(n_boot, bool) or n_boot < 0:
        raise InputError(f"n_boot: expected an integer >= 0, got {n_boot!r}")
    try:
        level = float(ci)  # type: ignore[arg-type]
    except (TypeError, ValueError) as err:
        raise InputError(f"ci: expected a level in (0, 1), got {ci!r}") from err
    if not 0.0 < level < 1.0:
        raise InputError(f"ci: expected a level in (0, 1), got {ci!r}")
    return int(n_boot), level


def bootstrap_means(losses: np.ndarray, n_boot: int, seed: int) -> np.ndarray:
    """Bootstrap resamples of the mean curve: seed columns drawn with replacement.

    Args:
      losses: ``(K, S)`` loss per size and seed.
      n_boot: number of resamples.
      seed: seed of the numpy generator (this is numpy-only code, outside JAX).

    Returns:
      ``(n_boot, K)`` mean curves, one per resample.
    """
    losses = np.asarray(losses, dtype=np.float64)
    if losses.ndim != 2 or losses.shape[1] < 1:
        raise InputError(f"losses: expected shape (K, S) with S >= 1, got {losses.shape}")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, losses.shape[1], size=(n_boot, losses.shape[1]))
    return losses[:, idx].mean(axis=-1).T


def _interval(samples: np.ndarray, value: float, level: float, n_seeds: int) -> tuple[float, float]:
    if n_seeds == 1 or samples.size == 0:
        return (value, value)
    alpha = 1.0 - level
    lo, hi = np.quantile(samples, [alpha / 2, 1 - alpha / 2])
    return (float(lo), float(hi))


def mean_curve_ci(
    losses: np.ndarray, *, n_boot: int = 1000, seed: int = 0, ci: float = 0.95
) -> np.ndarray:
    """Percentile bootstrap interval (over seeds) of the mean loss at each size.

    Args:
      losses: ``(K, S)`` loss per size and seed.
      n_boot: number of resamples (0: no bootstrap, the interval collapses to the mean).
      seed: numpy generator seed.
      ci: confidence level in (0, 1).

    Returns:
      ``(K, 2)`` array of ``[lo, hi]``; ``[mean, mean]`` when ``S == 1``.
    """
    n_boot, level = _check_bootstrap(n_boot, ci)
    boots = bootstrap_means(losses, n_boot, seed)  # validates the (K, S) shape
    losses = np.asarray(losses, dtype=np.float64)
    mean = losses.mean(axis=1)
    return np.array(
        [_interval(boots[:, j], float(mean[j]), level, losses.shape[1]) for j in range(mean.size)]
    ).reshape(-1, 2)


def compute_measures(
    curve: LossDataCurve,
    *,
    eps: Sequence[float] = (),
    at: Sequence[int] | None = None,
    metric: str = "nll",
    measures: Sequence[str] | None = None,
    n_boot: int = 1000,
    seed: int = 0,
    ci: float = 0.95,
    convention: Convention = "left",
) -> list[Measure]:
    """Every measure of one loss-data curve, with bootstrap confidence intervals.

    Values are computed on the mean curve over seeds. The interval resamples the ``S`` seed
    columns with replacement ``n_boot`` times (one shared set of resamples for all
    measures), recomputes the mean curve and the measure on each, and takes the percentile
    interval. With ``S == 1`` (or ``n_boot == 0``) the interval is ``(value, value)``.

    Args:
      curve: the loss-data curve (``curve.losses[metric]`` has shape ``(K, S)``).
      eps: loss tolerances for SDL and eSC, each > 0.
      at: evaluation-set sizes (grid points) for VA, MDL, SDL and eSC; default the smallest
        and largest grid size.
      metric: which loss of the curve to use.
      measures: subset of ``("VA", "MI", "MDL", "SDL", "eSC")``; default all that apply to
        ``metric`` (MDL and SDL only for ``"nll"``, since they are codelengths in nats).
      n_boot: bootstrap resamples.
      seed: numpy seed of the bootstrap.
      ci: confidence level in (0, 1).
      convention: Riemann-sum convention of MDL and SDL (see :func:`mdl`): ``"left"``
        (default, App. 4.A's text) or ``"right"`` (reprieve's code, Table 4.1). VA, MI and
        eSC, and SDL's lower-bound flag, do not depend on it.

    Returns:
      For each ``n`` in ``at``: VA, MDL, then SDL for each eps, then eSC for each eps; then MI.
    """
    conv = check_convention(convention)
    if metric not in curve.losses:
        raise InputError(f"metric: {metric!r} not in the curve's metrics {sorted(curve.losses)}")
    losses = np.asarray(curve.losses[metric], dtype=np.float64)
    sizes, mean = _check_curve(curve.sizes, losses.mean(axis=1) if losses.ndim == 2 else losses)
    if losses.ndim != 2 or losses.shape[0] != sizes.size or losses.shape[1] < 1:
        raise InputError(
            f"curve.losses[{metric!r}]: expected shape ({sizes.size}, S), got {losses.shape}"
        )
    if isinstance(eps, int | float):
        eps = (eps,)
    eps_list = [_check_eps(e, "eps") for e in eps]
    at_list = [sizes[0], sizes[-1]] if at is None else list(at)
    if len(at_list) == 0:
        raise InputError("at: expected at least one grid size")
    ks = sorted({_grid_index(sizes, n, "at") for n in at_list})
    if measures is None:
        wanted = [m for m in MEASURE_NAMES if metric == "nll" or m not in _CODELENGTHS]
    else:
        wanted = list(measures)
        unknown = [m for m in wanted if m not in MEASURE_NAMES]
        if unknown:
            raise InputError(f"measures: unknown {unknown}; choose from {list(MEASURE_NAMES)}")
        if metric != "nll" and any(m in _CODELENGTHS for m in wanted):
            raise InputError(
                f"measures: MDL and SDL are codelengths in nats and need metric='nll' "
                f"(got metric={metric!r}); eSC, VA and MI work with any loss"
            )
    n_boot, level = _check_bootstrap(n_boot, ci)
    n_seeds = losses.shape[1]
    uc = _check_uniform_cost(curve.uniform_cost)
    both = np.concatenate([mean[None], bootstrap_means(losses, n_boot, seed)])  # (1 + B, K)

    out: list[Measure] = []

    def add(name: MeasureName, n: int | None, e: float | None, vals: np.ndarray, lb: bool) -> None:
        value = float(vals[0])
        out.append(
            Measure(name, n, e, value, lb, _interval(vals[1:], value, level, n_seeds), metric)
        )

    for k in ks:
        n = int(sizes[k])
        if "VA" in wanted:
            add("VA", n, None, both[:, k], False)
        if "MDL" in wanted:
            add("MDL", n, None, _mdl_batched(sizes, both, k, uc, conv), False)
        if "SDL" in wanted:
            for e in eps_list:
                vals, lower = _sdl_batched(sizes, both, e, k, uc, conv)
                add("SDL", n, e, vals, bool(lower[0]))
        if "eSC" in wanted:
            for e in eps_list:
                vals, lower = _esc_batched(sizes, both, e, k)
                add("eSC", n, e, vals, bool(lower[0]))
    if "MI" in wanted:
        add("MI", None, None, both[:, -1], False)
    return out
