"""Validation of flat transition arrays (shared by loaders and :func:`make_dataset`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from frugalrl.core.errors import InputError

REQUIRED = ("observations", "actions", "rewards", "terminals", "timeouts")
_NDIM = {
    "observations": 2,
    "actions": 2,
    "rewards": 1,
    "terminals": 1,
    "timeouts": 1,
    "next_observations": 2,
}


def _first_bad_row(x: np.ndarray) -> int:
    bad = ~np.isfinite(x)
    if bad.ndim > 1:
        bad = bad.reshape(bad.shape[0], -1).any(axis=1)
    return int(np.flatnonzero(bad)[0])


def validate_flat(
    arrays: dict[str, Any], where: str = "", min_steps: int = 2
) -> dict[str, np.ndarray]:
    """Check names, shapes, lengths, finiteness and action range; return clean copies.

    Args:
      arrays: name -> array-like; must hold every name of :data:`REQUIRED`.
      where: prefix for messages (e.g. ``"episode_3/"``).
      min_steps: the fewest steps accepted.

    Returns:
      Copies: float32 observations/actions/rewards(/next_observations), bool flags.
      Observations of more than two dimensions are flattened per step.

    Raises:
      InputError: naming the key.
    """
    for key in REQUIRED:
        if key not in arrays or arrays[key] is None:
            raise InputError(f"{where}{key}: missing")
    out: dict[str, np.ndarray] = {}
    for key, value in arrays.items():
        x = np.array(value)  # a copy: the caller's arrays are never modified
        if key in ("observations", "next_observations") and x.ndim > 2:
            x = x.reshape(x.shape[0], -1)
        if key == "actions" and x.ndim == 1:
            x = x[:, None]
        if key in ("rewards", "terminals", "timeouts") and x.ndim == 2 and x.shape[1] == 1:
            x = x[:, 0]
        if x.ndim != _NDIM[key]:
            raise InputError(f"{where}{key}: expected {_NDIM[key]} dimensions, got shape {x.shape}")
        if key in ("terminals", "timeouts"):
            if x.dtype.kind not in "biuf":
                raise InputError(f"{where}{key}: expected 0/1 or bool values, got {x.dtype}")
            if x.dtype.kind == "f" and not np.all(np.isfinite(x)):
                raise InputError(f"{where}{key}: NaN/inf at row {_first_bad_row(x)}")
            if not np.all((x == 0) | (x == 1)):
                raise InputError(f"{where}{key}: values must be 0/1")
            out[key] = x.astype(bool)
            continue
        if x.dtype.kind not in "biuf":
            raise InputError(f"{where}{key}: expected numbers, got dtype {x.dtype}")
        x = x.astype(np.float32)
        if not np.all(np.isfinite(x)):
            raise InputError(f"{where}{key}: NaN/inf at row {_first_bad_row(x)}")
        out[key] = x
    n = out["observations"].shape[0]
    if n < min_steps:
        raise InputError(f"{where}observations: need at least {min_steps} steps, got {n}")
    for key, x in out.items():
        if x.shape[0] != n:
            raise InputError(
                f"{where}{key}: length {x.shape[0]} differs from observations' length {n}"
            )
    if "next_observations" in out and out["next_observations"].shape != out["observations"].shape:
        raise InputError(f"{where}next_observations: shape differs from observations'")
    act = out["actions"]
    if act.min() < -1.0 or act.max() > 1.0:
        raise InputError(
            f"{where}actions: values outside [-1, 1] (min {act.min():.4g}, max {act.max():.4g}); "
            "pass rescale_actions=True (CLI: --rescale-actions) to map the data's range, or "
            "rescale_actions=(low, high) with the environment's bounds, linearly onto [-1, 1]"
        )
    return out


def rescale(actions: np.ndarray, low: Any, high: Any) -> np.ndarray:
    """Map actions linearly from ``[low, high]`` onto ``[-1, 1]`` (a new array).

    Args:
      actions: ``(N, act_dim)``.
      low: per-dimension (or scalar) lower bound.
      high: per-dimension (or scalar) upper bound.

    Returns:
      Rescaled float32 actions, clipped to ``[-1, 1]``.
    """
    low = np.broadcast_to(np.asarray(low, np.float64), actions.shape[1:])
    high = np.broadcast_to(np.asarray(high, np.float64), actions.shape[1:])
    if np.any(high <= low):
        raise InputError("rescale_actions: every high must exceed its low")
    x = 2.0 * (np.asarray(actions, np.float64) - low) / (high - low) - 1.0
    return np.clip(x, -1.0, 1.0).astype(np.float32)
