"""D4RL normalised scores: ``100 (return - min) / (max - min)`` (Fu et al. 2020).

The reference returns are D4RL's published random/expert scores . For locally
generated data pass your own measured ``ref_min``/``ref_max`` (say so in reports:
:func:`reference_returns` returns which reference it used).
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from frugalrl.core.errors import InputError

D4RL_REF: dict[str, tuple[float, float]] = {
    "halfcheetah": (-280.178953, 12135.0),
    "hopper": (-20.272305, 3234.3),
    "walker2d": (1.629008, 4592.3),
    "ant": (-325.6, 3879.7),
}
"""Published D4RL random (min) and expert (max) returns per task family."""


def task_family(name: str) -> str:
    """``"hopper-medium-v2"``, ``"Hopper-v5"``, ``"mujoco/hopper/expert-v0"`` -> ``"hopper"``.

    Args:
      name: a D4RL dataset name, Minari id or Gymnasium env id.

    Returns:
      The family key of :data:`D4RL_REF`.

    Raises:
      InputError: no known family in ``name``.
    """
    fam = _family(name)
    if fam is None:
        raise InputError(f"env: no D4RL reference returns for {name!r}; known: {sorted(D4RL_REF)}")
    return fam


def _family(name: str) -> str | None:
    low = name.lower()
    for fam in sorted(D4RL_REF, key=len, reverse=True):
        if re.search(rf"(^|[/\-_:]){fam}", low):
            return fam
    return None


def has_d4rl_reference(name: str) -> bool:
    """Whether :func:`task_family` knows ``name`` (so that :func:`normalized_score` can
    score it against D4RL's references)."""
    return _family(name) is not None


def reference_returns(
    name: str | None = None, ref_min: float | None = None, ref_max: float | None = None
) -> dict[str, Any]:
    """The (min, max) reference returns to normalise with, and where they come from.

    Args:
      name: dataset or env name (for the D4RL reference).
      ref_min: own measured random return (overrides D4RL).
      ref_max: own measured expert return (overrides D4RL).

    Returns:
      ``{"min", "max", "source"}`` with source ``"d4rl:<family>"`` or ``"user"``.
    """
    if ref_min is not None and ref_max is not None:
        if not ref_max > ref_min:
            raise InputError("ref_max: must exceed ref_min")
        return {"min": float(ref_min), "max": float(ref_max), "source": "user"}
    if name is None:
        raise InputError("env: give a task name or both ref_min and ref_max")
    fam = task_family(name)
    lo, hi = D4RL_REF[fam]
    return {"min": lo, "max": hi, "source": f"d4rl:{fam}"}


def normalized_score(
    returns: Any,
    name: str | None = None,
    *,
    ref_min: float | None = None,
    ref_max: float | None = None,
) -> np.ndarray:
    """D4RL normalised score ``100 (R - min) / (max - min)``.

    Args:
      returns: undiscounted episode return(s).
      name: task name for the D4RL reference (e.g. ``"hopper-medium-v2"``).
      ref_min: own random-policy return (with ``ref_max``, replaces D4RL's).
      ref_max: own expert return.

    Returns:
      Scores with the shape of ``returns`` (0 = random, 100 = expert).
    """
    ref = reference_returns(name, ref_min, ref_max)
    r = np.asarray(returns, dtype=np.float64)
    return 100.0 * (r - ref["min"]) / (ref["max"] - ref["min"])


def mean_score(returns: Any, *, ref_min: float, ref_max: float) -> float:
    """Mean normalised score of episode returns against one's own references.

    Args:
      returns: undiscounted episode returns.
      ref_min: random-policy return (score 0).
      ref_max: expert return (score 100).

    Returns:
      ``mean(100 (R - ref_min) / (ref_max - ref_min))``.
    """
    return float(normalized_score(returns, ref_min=ref_min, ref_max=ref_max).mean())
