"""The learners of the hallway experiments (``hallway``, ``deep-presets``): plain SAC, or
SAC + DEEP with kernel counts on ``[s, a]`` in the unit box of the rescaled hallway."""

from __future__ import annotations

import functools
from typing import Any

from frugalrl.agents import SACConfig
from frugalrl.explore import DEEPConfig, KernelCounter, deep, plain


@functools.lru_cache(maxsize=8)
def hallway_method(
    sac: SACConfig,
    deep_config: DEEPConfig | None,
    capacity: int = 0,
    bandwidth: float = 0.0,
    merge: float = 0.0,
) -> Any:
    """Plain SAC when ``deep_config`` is ``None``; else SAC + DEEP with a kernel counter on
    ``[-1, 1]^2 x [-1, 1]^2`` (``capacity`` entries, ``bandwidth`` std per state dim,
    duplicate tolerance ``merge``).

    Cached on its arguments: the methods are immutable, and reusing one keeps its jitted
    programs compiled across the cells a worker runs.
    """
    if deep_config is None:
        return plain("sac", config=sac)
    counter = KernelCounter(
        (-1.0, -1.0),
        (1.0, 1.0),
        (-1.0, -1.0),
        (1.0, 1.0),
        capacity=capacity,
        state_bandwidth=bandwidth,
        merge_threshold=merge,
    )
    return deep("sac", counter, task_config=sac, config=deep_config)
