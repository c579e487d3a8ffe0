"""DMC kernel counters: the task's bounds, the domain's tolerance, errors."""

from __future__ import annotations

import pytest

from frugalrl.core.errors import InputError
from frugalrl.envs.dmc_explore import obs_bounds
from frugalrl.explore import KernelCounter
from frugalrl.explore.dmc_counts import MERGE_THRESHOLDS, dmc_kernel_counter


@pytest.mark.parametrize(
    ("task", "merge"), [("walker-walk_explore", 0.5), ("ball_in_cup-catch", 0.9)]
)
def test_counter_uses_task_bounds_and_domain_tolerance(task, merge):
    low, high = obs_bounds(f"dmc:{task}")
    want = KernelCounter(
        tuple(float(x) for x in low),
        tuple(float(x) for x in high),
        (-1.0,) * 3,
        (1.0,) * 3,
        capacity=64,
        bandwidth_samples=2**15,
        merge_threshold=merge,
    )
    assert dmc_kernel_counter(task, 3, 64, 2**15) == want
    assert MERGE_THRESHOLDS[task.split("-")[0]] == merge
    assert dmc_kernel_counter(task, 3, 64).bandwidth_samples is None


def test_unknown_domain():
    with pytest.raises(InputError, match="^task"):
        dmc_kernel_counter("cheetah-run", 6, 64)
