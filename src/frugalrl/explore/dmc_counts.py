"""Kernel pseudo-counts for the DeepMind Control exploration tasks (thesis §3.5.2).

:func:`dmc_kernel_counter` builds a :class:`frugalrl.explore.KernelCounter` on ``[s, a]``
with the task's observation bounds (:func:`frugalrl.envs.dmc_explore.obs_bounds`), actions
in ``[-1, 1]`` and the authors' duplicate tolerance of its domain
(:data:`MERGE_THRESHOLDS`).
"""

from __future__ import annotations

from frugalrl.core.errors import InputError
from frugalrl.envs.dmc_explore import obs_bounds
from frugalrl.explore.counts import KernelCounter

MERGE_THRESHOLDS = {"ball_in_cup": 0.9, "reacher": 0.9, "finger": 0.5, "walker": 0.5}
"""Duplicate tolerance of the kernel counts per domain (authors' code)."""


def dmc_kernel_counter(
    task: str, action_dim: int, capacity: int, bandwidth_samples: int | None = None
) -> KernelCounter:
    """Kernel counts on ``[s, a]`` with the task's observation bounds and tolerance.

    Args:
      task: ``DOMAIN-TASK`` name of an original task or its ``_explore`` variant (the
        domain, the part before the first ``-``, picks the tolerance).
      action_dim: action dimensions (each in ``[-1, 1]``).
      capacity: count table size.
      bandwidth_samples: ``n`` of the bandwidth's rule of thumb (eq. 3.10); ``None``: the
        counter's default.

    Returns:
      The counter.

    Raises:
      InputError: a domain with no tolerance, or a task with no observation bounds.
    """
    domain = task.split("-")[0]
    if domain not in MERGE_THRESHOLDS:
        raise InputError(f"task: no tolerance for domain {domain!r}; have {list(MERGE_THRESHOLDS)}")
    low, high = obs_bounds(f"dmc:{task}")
    return KernelCounter(
        tuple(float(x) for x in low),
        tuple(float(x) for x in high),
        (-1.0,) * action_dim,
        (1.0,) * action_dim,
        capacity=capacity,
        bandwidth_samples=bandwidth_samples,
        merge_threshold=MERGE_THRESHOLDS[domain],
    )
