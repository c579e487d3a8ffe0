"""Twin Delayed DDPG (Fujimoto et al. 2018)."""

from frugalrl.agents.td3.config import TD3_PRESETS, TD3Config
from frugalrl.agents.td3.learner import TD3State, act, init, update, update_many, update_step

__all__ = [
    "TD3_PRESETS",
    "TD3Config",
    "TD3State",
    "act",
    "init",
    "update",
    "update_many",
    "update_step",
]
