"""Exploration (thesis ch. 3): pseudo-counts, bonuses, BBE and DEEP.

- :class:`TabularCounter`, :class:`KernelCounter`: visit counts and kernel pseudo-counts
  (App. 3.B) as pure-JAX pytree states with jittable ``insert`` and queries.
- :func:`count_bonus`, :func:`optimism_weight`, :func:`optimistic_value` (eq. 3.1, 3.3).
- :func:`bbe` (Alg. 1), :func:`deep` (Alg. 2), :func:`plain`, :func:`sac2q`: learners of
  the one online loop; :func:`frugalrl.loop.run_online` runs any of them for a number of
  episodes on a Gymnasium env, :func:`frugalrl.loop.train` for a number of steps.
- :func:`cell_indices`, :func:`coverage_curve`, :func:`max_distance_curve`: how much of a
  bounded observation space a behaviour has covered (Fig 3.3, §3.5.1).
"""

from frugalrl.explore.bbe import BBE, BBE_SCALES, BBEState, bbe, plain
from frugalrl.explore.bonuses import Bonus, count_bonus, optimism_weight, optimistic_value
from frugalrl.explore.counts import (
    KernelCounter,
    KernelCountState,
    TabularCounter,
    TabularCountState,
    brute_force_counts,
    rule_of_thumb_bandwidth,
)
from frugalrl.explore.coverage import cell_indices, coverage_curve, max_distance_curve
from frugalrl.explore.deep import (
    DEEP,
    DEEP_PRESETS,
    DEEPBatch,
    DEEPConfig,
    DEEPState,
    ExploreQState,
    deep,
    exploration_target,
)
from frugalrl.explore.sac2q import SAC2Q, SAC2QState, sac2q

__all__ = [
    "BBE",
    "BBE_SCALES",
    "Bonus",
    "DEEP",
    "DEEP_PRESETS",
    "BBEState",
    "DEEPBatch",
    "DEEPConfig",
    "DEEPState",
    "ExploreQState",
    "KernelCountState",
    "KernelCounter",
    "SAC2Q",
    "SAC2QState",
    "TabularCountState",
    "TabularCounter",
    "bbe",
    "brute_force_counts",
    "cell_indices",
    "count_bonus",
    "coverage_curve",
    "deep",
    "exploration_target",
    "max_distance_curve",
    "optimism_weight",
    "optimistic_value",
    "plain",
    "rule_of_thumb_bandwidth",
    "sac2q",
]
