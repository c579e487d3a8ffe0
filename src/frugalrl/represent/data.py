"""Evaluation data for representation probes (thesis ch. 4, App. 4.A).

:func:`prepare_probe_data` turns features (an array, or a callable applied to raw inputs)
and labels into a :class:`ProbeData`: a training split that probes learn from, and a
validation split that stands in for the population loss. Features are whitened with
*training* statistics only (App. 4.A: "each representation is normalized to have zero mean
and unit variance before probing"), in one of three ways (``whiten=``):

- ``"per_feature"`` (default): each feature dimension gets its own mean and std;
- ``"global"``: one scalar mean and one scalar std over all training entries, as the
  authors' reprieve code does (its ``whiten=True``). On raw pixels this keeps near-constant
  border pixels near zero instead of amplifying their tiny variations to unit variance;
- ``"none"``: the features as given.

App. 4.A's sentence does not say which of the first two it means. Regression targets are
always standardised per dimension, so regression losses are in units of the training
target standard deviation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import jax
import numpy as np

from frugalrl.core.errors import InputError

Task = Literal["classification", "regression"]
TASKS: tuple[str, ...] = ("classification", "regression")
Whiten = Literal["per_feature", "global", "none"]
WHITEN_MODES: tuple[str, ...] = ("per_feature", "global", "none")

FeatureFn = Callable[[Any], Any]


@dataclass(frozen=True)
class ProbeData:
    """Standardised training and validation splits for probing one representation."""

    x_train: np.ndarray
    """(N, D) float32 features whitened with training statistics (constant dims: std 1)."""
    y_train: np.ndarray
    """Classification: (N,) int32 in [0, num_classes). Regression: (N, T) float32, standardised."""
    x_val: np.ndarray
    """(M, D) float32 validation features, whitened with the training statistics."""
    y_val: np.ndarray
    """Validation labels, same encoding as ``y_train``."""
    task: Task
    """"classification" or "regression"."""
    num_classes: int | None
    """Number of classes seen in training (classification only)."""
    classes: np.ndarray | None = None
    """Original label value of each class index (classification only): ``classes[y]``."""
    target_mean: np.ndarray | None = None
    """(T,) training mean of the raw regression targets (regression only)."""
    target_std: np.ndarray | None = None
    """(T,) training std of the raw regression targets, 1 where constant (regression only)."""
    whiten: Whiten = "per_feature"
    """How the features were whitened: "per_feature", "global" or "none"."""

    @property
    def n_train(self) -> int:
        """Number of training examples N."""
        return int(self.x_train.shape[0])

    @property
    def out_dim(self) -> int:
        """Probe output width: number of classes or of target dimensions."""
        if self.task == "classification":
            assert self.num_classes is not None
            return int(self.num_classes)
        return int(self.y_train.shape[1])

    def uniform_cost(self) -> float:
        """Per-example code length (nats) of the first prequential block (eq. 4.7, block 1).

        Classification: ``log(num_classes)`` (uniform code over the classes).
        Regression: mean Gaussian NLL, summed over target dims, of the training targets
        under ``N(mean_train, var_train)``; in standardised units this is ``N(0, 1)``, the
        same unit-variance model the probes use, i.e. ``0.5 * T * (log(2 pi) + 1)`` for
        non-constant targets.
        """
        if self.task == "classification":
            assert self.num_classes is not None
            return float(math.log(self.num_classes))
        y = self.y_train.astype(np.float64)
        t = y.shape[1]
        return float(0.5 * t * math.log(2 * math.pi) + 0.5 * np.mean(np.sum(y**2, axis=1)))


def _as_features(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name}: cannot be converted to a float array ({e})") from None
    if arr.ndim != 2:
        raise InputError(f"{name}: expected a 2-D array (N, D), got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise InputError(f"{name}: is empty (no examples)")
    if arr.shape[1] == 0:
        raise InputError(f"{name}: has zero feature dimensions")
    bad = ~np.isfinite(arr)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        kind = "NaN" if np.isnan(arr[row]).any() else "inf"
        raise InputError(f"{name}: contains {kind} at row {row}")
    return arr


def _apply_features(name: str, fn: FeatureFn, inputs: Any, batch_size: int) -> np.ndarray:
    """Apply a feature callable to ``inputs`` in batches (numpy in, numpy out)."""
    try:
        n = len(inputs)
    except TypeError:
        raise InputError(f"{name}: inputs must support len() and slicing") from None
    if n == 0:
        raise InputError(f"{name}: is empty (no examples)")
    outs = []
    for start in range(0, n, batch_size):
        batch = inputs[start : start + batch_size]
        out = np.asarray(fn(batch))
        rows = min(batch_size, n - start)
        if out.ndim != 2 or out.shape[0] != rows:
            raise InputError(
                f"features: the callable must map a batch of {rows} inputs to an array "
                f"({rows}, D), got shape {out.shape} (from {name})"
            )
        outs.append(out)
    return np.concatenate(outs, axis=0)


def _as_labels(name: str, value: Any, task: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.shape[:1] == (0,) or arr.size == 0:
        raise InputError(f"{name}: is empty (no examples)")
    if task == "classification":
        if arr.ndim != 1:
            raise InputError(f"{name}: class labels must be 1-D (N,), got shape {arr.shape}")
        if arr.dtype == np.bool_:
            return arr.astype(np.int64)
        if np.issubdtype(arr.dtype, np.integer):
            return arr.astype(np.int64)
        if not np.issubdtype(arr.dtype, np.floating):
            raise InputError(f"{name}: class labels must be integers, got dtype {arr.dtype}")
        bad = ~np.isfinite(arr) | (arr != np.round(arr))
        if bad.any():
            row = int(np.argmax(bad))
            raise InputError(f"{name}: non-integer class label {arr[row]!r} at row {row}")
        return arr.astype(np.int64)
    try:
        arr = arr.astype(np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name}: regression targets must be numeric") from None
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise InputError(f"{name}: regression targets must be (N,) or (N, T), got {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        kind = "NaN" if np.isnan(arr[row]).any() else "inf"
        raise InputError(f"{name}: contains {kind} at row {row}")
    return arr


def _standardiser(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std of the columns of ``x``; (near-)constant columns get std 1."""
    mean = x.mean(axis=0)
    std = x.std(axis=0)
    constant = std <= 1e-8 * np.maximum(1.0, np.abs(mean))
    return mean, np.where(constant, 1.0, std)


def check_whiten(whiten: object, name: str = "whiten") -> Whiten:
    """Validate a feature-whitening mode: one of :data:`WHITEN_MODES`.

    Raises:
      InputError: naming ``name`` for any other value.
    """
    if not isinstance(whiten, str) or whiten not in WHITEN_MODES:
        raise InputError(f"{name}: must be one of {WHITEN_MODES}, got {whiten!r}")
    return whiten  # type: ignore[return-value]


def _whiten_features(
    x_tr: np.ndarray, x_va: np.ndarray, whiten: str
) -> tuple[np.ndarray, np.ndarray]:
    """Whiten both splits with statistics of the training split ``x_tr`` (App. 4.A).

    "per_feature": column means and stds (:func:`_standardiser`). "global": the scalar mean
    and (population) std of every entry of ``x_tr``, reprieve's ``compute_stats``; std 1 if
    (near-)constant. "none": unchanged. Returns float32 arrays.
    """
    if whiten == "none":
        return x_tr.astype(np.float32), x_va.astype(np.float32)
    if whiten == "global":
        g_mean, g_std = float(x_tr.mean()), float(x_tr.std())
        if g_std <= 1e-8 * max(1.0, abs(g_mean)):
            g_std = 1.0
        return (
            ((x_tr - g_mean) / g_std).astype(np.float32),
            ((x_va - g_mean) / g_std).astype(np.float32),
        )
    mean, std = _standardiser(x_tr)
    return ((x_tr - mean) / std).astype(np.float32), ((x_va - mean) / std).astype(np.float32)


def prepare_probe_data(
    features: np.ndarray | FeatureFn,
    labels: Any,
    *,
    task: Task = "classification",
    val_features: np.ndarray | FeatureFn | None = None,
    val_labels: Any = None,
    val_fraction: float = 0.2,
    seed: int = 0,
    inputs: Any = None,
    val_inputs: Any = None,
    batch_size: int = 1024,
    whiten: Whiten = "per_feature",
) -> ProbeData:
    """Build whitened probe data from features and labels (thesis App. 4.A).

    Args:
      features: (N, D) array, or a callable mapping a batch of raw ``inputs`` to a
        (batch, D) array (numpy in, numpy out; applied in batches of ``batch_size``).
      labels: (N,) integer class labels, or (N,) / (N, T) regression targets.
      task: "classification" or "regression".
      val_features: explicit validation features (array or callable applied to
        ``val_inputs``). If omitted but ``val_inputs`` is given, ``features`` (a callable)
        is applied to ``val_inputs``. Without any, a shuffled split is used.
      val_labels: validation labels; required exactly when a validation set is given.
      val_fraction: fraction of the examples held out when no validation set is given;
        the split is a seeded random permutation (not the last rows).
      seed: seed of the validation split.
      inputs: raw training inputs for a callable ``features``.
      val_inputs: raw validation inputs for a callable ``features`` / ``val_features``.
      batch_size: batch size used when calling a feature callable.
      whiten: how features are normalised to "zero mean and unit variance" (App. 4.A),
        always with statistics of the training split, applied unchanged to the validation
        split: "per_feature" (default; one mean/std per dimension), "global" (one scalar
        mean and std over all entries, as in the authors' reprieve code) or "none".

    Returns:
      A :class:`ProbeData`; the arrays passed in are never modified. Class labels are
      re-indexed to ``0..C-1`` in sorted order of the training classes (``classes``).

    Raises:
      InputError: naming the argument, for mismatched lengths, NaN/inf, non-integer class
        labels, validation classes absent from training, empty data, a ``val_fraction``
        outside (0, 1), an unknown ``whiten`` mode, or arrays of the wrong number of
        dimensions.
    """
    if task not in TASKS:
        raise InputError(f"task: must be one of {TASKS}, got {task!r}")
    mode = check_whiten(whiten)
    if not isinstance(batch_size, int | np.integer) or batch_size < 1:
        raise InputError(f"batch_size: must be a positive integer, got {batch_size!r}")

    if callable(features):
        if inputs is None:
            raise InputError("inputs: required when features is a callable")
        x = _as_features("features", _apply_features("inputs", features, inputs, batch_size))
    else:
        if inputs is not None:
            raise InputError("inputs: only used when features is a callable")
        x = _as_features("features", features)
    y = _as_labels("labels", labels, task)
    if x.shape[0] != y.shape[0]:
        raise InputError(
            f"labels: length {y.shape[0]} differs from the {x.shape[0]} rows of features"
        )

    explicit_val = val_features is not None or val_inputs is not None
    if explicit_val:
        if val_labels is None:
            raise InputError("val_labels: required when a validation set is given")
        fn = val_features if val_features is not None else features
        if callable(fn):
            if val_inputs is None:
                raise InputError("val_inputs: required when the validation features are a callable")
            xv = _as_features(
                "val_features", _apply_features("val_inputs", fn, val_inputs, batch_size)
            )
        else:
            if val_inputs is not None:
                raise InputError("val_inputs: only used when the features are a callable")
            xv = _as_features("val_features", fn)
        yv = _as_labels("val_labels", val_labels, task)
        if xv.shape[0] != yv.shape[0]:
            raise InputError(
                f"val_labels: length {yv.shape[0]} differs from the {xv.shape[0]} rows of "
                "val_features"
            )
        if xv.shape[1] != x.shape[1]:
            raise InputError(
                f"val_features: has {xv.shape[1]} dimensions but features has {x.shape[1]}"
            )
        if task == "regression" and yv.shape[1] != y.shape[1]:
            raise InputError(
                f"val_labels: has {yv.shape[1]} target dimensions but labels has {y.shape[1]}"
            )
        x_tr, y_tr, x_va, y_va = x, y, xv, yv
        val_name = "val_labels"
    else:
        if val_labels is not None:
            raise InputError("val_labels: given without val_features or val_inputs")
        if not (isinstance(val_fraction, int | float) and 0.0 < float(val_fraction) < 1.0):
            raise InputError(f"val_fraction: must lie in (0, 1), got {val_fraction!r}")
        n = x.shape[0]
        n_val = int(round(float(val_fraction) * n))
        if n_val < 1 or n_val > n - 1:
            raise InputError(
                f"val_fraction: {val_fraction} of {n} examples leaves an empty training or "
                "validation split"
            )
        perm = np.asarray(jax.random.permutation(jax.random.key(seed), n))
        va, tr = perm[:n_val], perm[n_val:]
        x_tr, y_tr, x_va, y_va = x[tr], y[tr], x[va], y[va]
        val_name = "labels"

    x_train, x_val = _whiten_features(x_tr, x_va, mode)

    if task == "classification":
        classes = np.unique(y_tr)
        missing = np.setdiff1d(np.unique(y_va), classes)
        if missing.size:
            where = "the validation split" if val_name == "labels" else "val_labels"
            raise InputError(
                f"{val_name}: class {missing[0]} occurs in {where} but not in the training labels"
            )
        return ProbeData(
            x_train=x_train,
            y_train=np.searchsorted(classes, y_tr).astype(np.int32),
            x_val=x_val,
            y_val=np.searchsorted(classes, y_va).astype(np.int32),
            task="classification",
            num_classes=int(classes.size),
            classes=classes,
            whiten=mode,
        )
    t_mean, t_std = _standardiser(y_tr)
    return ProbeData(
        x_train=x_train,
        y_train=((y_tr - t_mean) / t_std).astype(np.float32),
        x_val=x_val,
        y_val=((y_va - t_mean) / t_std).astype(np.float32),
        task="regression",
        num_classes=None,
        target_mean=t_mean,
        target_std=t_std,
        whiten=mode,
    )
