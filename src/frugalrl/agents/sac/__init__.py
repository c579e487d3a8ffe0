"""Soft Actor-Critic with learned temperature (Haarnoja et al. 2018)."""

from frugalrl.agents.sac.config import SAC_PRESETS, SACConfig
from frugalrl.agents.sac.learner import SACState, act, init, update, update_many, update_step

__all__ = [
    "SAC_PRESETS",
    "SACConfig",
    "SACState",
    "act",
    "init",
    "update",
    "update_many",
    "update_step",
]
