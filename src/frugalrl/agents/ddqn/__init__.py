"""Double DQN on ``[s, one_hot(a)]`` with Boltzmann policy and soft-DoubleDQN targets."""

from frugalrl.agents.ddqn.config import DDQN_PRESETS, DDQNConfig
from frugalrl.agents.ddqn.learner import DDQNState, act, init, update, update_many, update_step

__all__ = [
    "DDQN_PRESETS",
    "DDQNConfig",
    "DDQNState",
    "act",
    "init",
    "update",
    "update_many",
    "update_step",
]
