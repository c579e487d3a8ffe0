"""A Gymnasium wrapper exposing the k-step DynE action space (thesis §5.3), for any agent.

An action ``u ∈ [-1, 1]^{z_a}`` is the whitened embedding ``z = u * max_embedding``;
it is decoded to k raw actions, which run open-loop. The step returns the observation
after the last of them, the **sum** of their rewards, and ``info["rewards"]`` (the
per-step rewards), ``info["raw_actions"]`` (those executed) and ``info["steps"]``. The
plan stops early when the episode ends inside it. Observations are unchanged. This is
the "new MDP" view of §5.3.2; DynE-TD3, which learns from every raw step, reads the
per-step rewards from ``info``.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError
from frugalrl.dyne.decoder import ActionEmbedding
from frugalrl.dyne.storage import check_compatible


class DynEActionWrapper(gymnasium.Wrapper):  # type: ignore[type-arg]
    """Embedded k-step actions in ``[-1, 1]^{z_a}``.

    Args:
      env: an env with the Box action space the embedding was trained for.
      embedding: a trained (or loaded) :class:`ActionEmbedding`.
    """

    def __init__(self, env: gymnasium.Env, embedding: ActionEmbedding) -> None:  # type: ignore[type-arg]
        if not isinstance(embedding, ActionEmbedding):
            raise InputError(f"embedding: expected an ActionEmbedding, got {type(embedding)}")
        check_compatible(embedding, env.action_space)
        super().__init__(env)
        self.embedding = embedding
        self.action_space = spaces.Box(-1.0, 1.0, shape=(embedding.embed_dim,), dtype=np.float32)

    def plan(self, action: Any) -> np.ndarray:
        """The k raw actions ``(k, |A|)`` an embedded action decodes to."""
        u = np.asarray(action, np.float32)
        if u.shape != self.action_space.shape:
            raise InputError(f"action: expected shape {self.action_space.shape}, got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise InputError("action: contains NaN or inf")
        z = np.clip(u, -1.0, 1.0) * self.embedding.max_embedding
        raw = self.embedding.decode(z)
        return np.asarray(raw, dtype=self.env.action_space.dtype)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Run the decoded plan open-loop; rewards summed, per-step rewards in ``info``."""
        raw = self.plan(action)
        rewards: list[float] = []
        info: dict[str, Any] = {}
        obs: Any = None
        terminated = truncated = False
        for a in raw:
            obs, r, terminated, truncated, info = self.env.step(a)
            rewards.append(float(r))
            if terminated or truncated:
                break
        info = dict(info)
        info["rewards"] = rewards
        info["raw_actions"] = raw[: len(rewards)]
        info["steps"] = len(rewards)
        return obs, float(sum(rewards)), bool(terminated), bool(truncated), info
