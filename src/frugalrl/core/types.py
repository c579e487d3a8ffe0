"""Data types shared by agents, replay buffers and environment loops.

A :class:`Transition` is one step ``(s, a, r, s', terminated, truncated)`` (or a batch of
them: every field has the same leading axes). The bootstrap mask of a TD target is
derived from ``terminated`` *only*: a time-limit truncation is not a terminal state of the
MDP, so its target still bootstraps from ``s'`` (Pardo et al. 2018, "Time Limits in
Reinforcement Learning"). ``truncated`` is kept for bookkeeping (episode ends) and is never
used as a discount.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import jax.numpy as jnp

from frugalrl.core.errors import InputError


class Transition(NamedTuple):
    """A transition or a batch of transitions; leading axes are batch (or (updates, batch)).

    Fields:
      obs: observations ``s_t``, shape ``(..., obs_dim)`` float32.
      action: actions ``a_t``: ``(..., action_dim)`` float32 in ``[-1, 1]`` (continuous) or
        ``(...,)`` int32 in ``[0, num_actions)`` (discrete).
      reward: rewards ``r_t``, shape ``(...,)`` float32.
      next_obs: observations ``s_{t+1}`` actually reached (the final observation of an
        episode, never the reset observation of the next one).
      terminated: ``(...,)`` float32 1.0 where ``s_{t+1}`` is terminal (no bootstrap).
      truncated: ``(...,)`` float32 1.0 where the episode was cut by a time limit at
        ``s_{t+1}`` (the target still bootstraps).
    """

    obs: Any
    action: Any
    reward: Any
    next_obs: Any
    terminated: Any
    truncated: Any


def bootstrap_mask(terminated: Any) -> Any:
    """Discount mask of the TD target, ``1 - terminated`` (truncation still bootstraps).

    The one-step target is ``y = r + gamma * (1 - terminated) * V(s')`` (Sutton & Barto
    2018, eq. 6.2, with the time-limit correction of Pardo et al. 2018).

    Args:
      terminated: array of 0/1 flags (any numeric or bool dtype).

    Returns:
      float32 array of the same shape, 0 where the next state is terminal, else 1.
    """
    return 1.0 - jnp.asarray(terminated, jnp.float32)


@dataclass(frozen=True)
class EnvSpec:
    """What an agent needs to know about an environment's spaces.

    Exactly one of ``action_dim`` (continuous) and ``num_actions`` (discrete) is set.
    """

    obs_dim: int
    """Length of the flattened float32 observation vector."""
    action_dim: int | None = None
    """Continuous actions: their dimension; actions live in ``[-1, 1]^action_dim`` (the env
    wrapper rescales the env's own bounds)."""
    num_actions: int | None = None
    """Discrete actions: their number; actions are ints in ``[0, num_actions)``."""

    def __post_init__(self) -> None:
        if not isinstance(self.obs_dim, int) or isinstance(self.obs_dim, bool) or self.obs_dim < 1:
            raise InputError(f"obs_dim: must be a positive integer, got {self.obs_dim!r}")
        if (self.action_dim is None) == (self.num_actions is None):
            raise InputError(
                "action_dim/num_actions: exactly one must be set (continuous or discrete), got "
                f"action_dim={self.action_dim!r}, num_actions={self.num_actions!r}"
            )
        for name in ("action_dim", "num_actions"):
            value = getattr(self, name)
            if value is not None and (
                not isinstance(value, int) or isinstance(value, bool) or value < 1
            ):
                raise InputError(f"{name}: must be a positive integer, got {value!r}")

    @property
    def discrete(self) -> bool:
        """True for a discrete action space (``num_actions`` set)."""
        return self.num_actions is not None

    @property
    def action_shape(self) -> tuple[int, ...]:
        """Shape of one action: ``()`` for discrete, ``(action_dim,)`` for continuous."""
        return () if self.action_dim is None else (self.action_dim,)
