"""Online off-policy agents (SAC, TD3, DDQN): pure JAX, one immutable state per agent.

Each agent exposes ``init(key, spec, config) -> state``, ``update(state, batch, key) ->
(state, info)`` (one jitted gradient step), ``update_many`` (``U`` steps fused in one
``lax.scan`` over a ``(U, B, ...)`` batch) and ``act(state, obs, key, deterministic)``.
``get_agent(name)`` returns them bundled as an :class:`Agent`.
"""

from frugalrl.agents.ddqn import DDQN_PRESETS, DDQNConfig, DDQNState
from frugalrl.agents.registry import AGENTS, Agent, get_agent
from frugalrl.agents.sac import SAC_PRESETS, SACConfig, SACState
from frugalrl.agents.td3 import TD3_PRESETS, TD3Config, TD3State

__all__ = [
    "AGENTS",
    "DDQN_PRESETS",
    "SAC_PRESETS",
    "TD3_PRESETS",
    "Agent",
    "DDQNConfig",
    "DDQNState",
    "SACConfig",
    "SACState",
    "TD3Config",
    "TD3State",
    "get_agent",
]
