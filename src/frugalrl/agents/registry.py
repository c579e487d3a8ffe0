"""Agent registry: ``get_agent(name)`` returns the functions an environment loop needs.

An :class:`Agent` bundles pure functions; the loop owns the mutable parts (env, replay).
``update``/``update_many`` donate their input state: always continue from the returned one.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import jax

from frugalrl.agents.ddqn import learner as _ddqn
from frugalrl.agents.ddqn.config import DDQN_PRESETS, DDQNConfig
from frugalrl.agents.sac import learner as _sac
from frugalrl.agents.sac.config import SAC_PRESETS, SACConfig
from frugalrl.agents.td3 import learner as _td3
from frugalrl.agents.td3.config import TD3_PRESETS, TD3Config
from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec, Transition

State = Any
Info = dict[str, jax.Array]


@dataclass(frozen=True)
class Agent:
    """The interface an environment loop sees."""

    name: str
    """Registry name: ``"sac"``, ``"td3"`` or ``"ddqn"``."""
    discrete: bool
    """True if the agent needs a discrete action space."""
    config_cls: type
    """The agent's frozen config dataclass."""
    presets: Mapping[str, Any]
    """Named configurations; always has ``"default"``."""
    init: Callable[[jax.Array, EnvSpec, Any], State]
    """``init(key, spec, config) -> state``; raises InputError on a mismatched spec."""
    update: Callable[[State, Transition, jax.Array], tuple[State, Info]]
    """One jitted gradient step on a ``(B,)`` batch (donates the state)."""
    update_many: Callable[[State, Transition, jax.Array], tuple[State, Info]]
    """``U`` fused steps on a ``(U, B)`` batch in one ``lax.scan`` (donates the state)."""
    act: Callable[..., jax.Array]
    """``act(state, obs, key, deterministic) -> action``, jitted."""
    update_step: Callable[[State, Transition, jax.Array], tuple[State, Info]]
    """The pure gradient step ``update`` jits (for wrappers that fuse it into their own
    programs, e.g. DEEP's task updates)."""
    log_probs: Callable[[State, jax.Array], jax.Array] | None = None
    """Discrete agents: ``log pi(. | s)`` of the acting policy over all actions,
    ``(..., A)`` (DDQN: its Boltzmann policy); ``None`` for continuous agents."""

    def preset(self, name: str) -> Any:
        """The config of preset ``name``; InputError listing the presets if unknown."""
        if name not in self.presets:
            raise InputError(
                f"preset: {self.name} has no preset {name!r}; choose from {sorted(self.presets)}"
            )
        return self.presets[name]


AGENTS: dict[str, Agent] = {
    "sac": Agent(
        "sac",
        False,
        SACConfig,
        SAC_PRESETS,
        _sac.init,
        _sac.update,
        _sac.update_many,
        _sac.act,
        _sac.update_step,
    ),
    "td3": Agent(
        "td3",
        False,
        TD3Config,
        TD3_PRESETS,
        _td3.init,
        _td3.update,
        _td3.update_many,
        _td3.act,
        _td3.update_step,
    ),
    "ddqn": Agent(
        "ddqn",
        True,
        DDQNConfig,
        DDQN_PRESETS,
        _ddqn.init,
        _ddqn.update,
        _ddqn.update_many,
        _ddqn.act,
        _ddqn.update_step,
        _ddqn.log_probs,
    ),
}
"""Every registered agent by name."""


def get_agent(name: str) -> Agent:
    """Look up an agent by name.

    Args:
      name: ``"sac"``, ``"td3"`` or ``"ddqn"`` (case-insensitive).

    Returns:
      The :class:`Agent`.

    Raises:
      InputError: unknown name (the message lists close matches and all agents).
    """
    key = str(name).lower()
    if key not in AGENTS:
        close = difflib.get_close_matches(key, list(AGENTS), n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise InputError(f"agent: unknown agent {name!r}{hint}; choose from {sorted(AGENTS)}")
    return AGENTS[key]
