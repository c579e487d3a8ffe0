"""TD3 hyperparameters shared by TD3 and DynE-TD3: a preset with a few overrides.

The DynE experiments train TD3 on raw actions and DynE-TD3 in an embedded action space
with the SAME hyperparameters (App. 5.B: the TD3 code's defaults); :class:`TD3Settings`
names a :data:`~frugalrl.dyne.DYNE_TD3_PRESETS` entry and the fields an experiment shrinks,
and :func:`td3_config` resolves it to the one :class:`~frugalrl.agents.td3.config.TD3Config`
both methods use.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from frugalrl.agents.td3.config import TD3Config
from frugalrl.core.errors import InputError
from frugalrl.dyne.td3 import DYNE_TD3_PRESETS


@dataclass(frozen=True)
class TD3Settings:
    """The TD3 hyperparameters shared by TD3 and DynE-TD3 (App. 5.B: the TD3 defaults)."""

    preset: str = "quick"
    """``frugalrl.dyne.DYNE_TD3_PRESETS`` entry: ``paper`` = the TD3 code's defaults."""
    hidden: tuple[int, ...] | None = None
    """Actor and critic widths; ``None`` keeps the preset's."""
    warmup_steps: int | None = None
    """Random-action steps before learning; ``None`` keeps the preset's."""
    batch_size: int | None = None
    """Minibatch size; ``None`` keeps the preset's."""


def td3_config(settings: TD3Settings) -> TD3Config:
    """The :class:`TD3Config` of ``settings`` (same object for both methods).

    Args:
      settings: a preset name and the overrides.

    Returns:
      The preset with ``hidden`` (actor and critic), ``warmup_steps`` and ``batch_size``
      replaced where set.

    Raises:
      InputError: ``settings.preset`` is not a preset.
    """
    if settings.preset not in DYNE_TD3_PRESETS:
        raise InputError(
            f"td3.preset: must be one of {sorted(DYNE_TD3_PRESETS)}, got {settings.preset!r}"
        )
    cfg = DYNE_TD3_PRESETS[settings.preset]
    changes: dict[str, Any] = {}
    if settings.hidden is not None:
        changes.update(actor_hidden=tuple(settings.hidden), critic_hidden=tuple(settings.hidden))
    if settings.warmup_steps is not None:
        changes["warmup_steps"] = int(settings.warmup_steps)
    if settings.batch_size is not None:
        changes["batch_size"] = int(settings.batch_size)
    return dataclasses.replace(cfg, **changes)
