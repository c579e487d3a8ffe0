"""The learners of ``control-explore``: SAC, SAC + BBE, SAC + DEEP and SAC 2Q around the
same task SAC, with kernel counts on ``[s, a]`` per task (see
:mod:`frugalrl.experiments.control_explore`)."""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

from frugalrl.core.errors import InputError
from frugalrl.explore.dmc_counts import dmc_kernel_counter

SAC2Q_MODULE = "frugalrl.explore.sac2q"
"""Where the App. 3.F ablation lives; ``sac_2q`` is added only if it imports."""


def sac2q_available() -> bool:
    """Whether the SAC 2Q ablation module can be imported."""
    try:
        return importlib.util.find_spec(SAC2Q_MODULE) is not None
    except (ImportError, ValueError):
        return False


def sac_config(config: Any) -> Any:
    """The task SAC's config: the preset with the overrides."""
    from frugalrl.agents.sac.config import SAC_PRESETS
    from frugalrl.loop.overrides import apply_overrides

    return apply_overrides(
        SAC_PRESETS[config.sac_preset], config.sac_overrides, "sac", flag="sac_overrides"
    )


def deep_config(config: Any) -> Any:
    """DEEP's exploration-side config: the preset with the overrides."""
    from frugalrl.explore import DEEP_PRESETS
    from frugalrl.loop.overrides import apply_overrides

    return apply_overrides(
        DEEP_PRESETS[config.deep_preset], config.deep_overrides, "DEEP", flag="deep_overrides"
    )


def counter_for(config: Any, task: str, action_dim: int) -> Any:
    """Kernel counts on ``[s, a]`` with the task's observation bounds and tolerance."""
    return dmc_kernel_counter(
        task, action_dim, config.count_capacity, config.count_bandwidth_samples
    )


_METHODS: dict[tuple[str, str, str, int], Any] = {}


def make_method(config: Any, name: str, task: str, action_dim: int) -> Any:
    """``sac``, ``sac_bbe``, ``sac_deep`` or ``sac_2q`` for one task.

    The method objects hold no learned state (that lives in the state pytree), so one
    object is reused by every cell of this process with the same config, method and
    domain (a task and its explore variant share bounds and tolerance): their jitted
    programs compile once.
    """
    key = (repr(config), name, task.split("-")[0], action_dim)
    if key not in _METHODS:
        _METHODS[key] = _new_method(config, name, task, action_dim)
    return _METHODS[key]


def _new_method(config: Any, name: str, task: str, action_dim: int) -> Any:
    from frugalrl.explore import bbe, deep, plain

    sc = sac_config(config)
    if name == "sac":
        return plain("sac", config=sc)
    counter = counter_for(config, task, action_dim)
    if name == "sac_bbe":
        return bbe("sac", counter, config=sc, scale=config.bbe_scale)
    if name == "sac_deep":
        return deep("sac", counter, task_config=sc, config=deep_config(config))
    if name == "sac_2q":
        mod = importlib.import_module(SAC2Q_MODULE)
        return mod.sac2q(counter, config=sc, scale=config.bbe_scale, buffer_size=config.buffer_size)
    raise InputError(f"method: unknown method {name!r}")
