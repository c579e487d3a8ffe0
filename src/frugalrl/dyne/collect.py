"""Training data for DynE: windows of a uniform random policy (thesis §5.2.2, App. 5.B).

The behaviour policy is ``Unif(A)``; no reward is used. Every episode of length T gives
the ``T - k + 1`` overlapping windows ``(s_t, a_t..a_{t+k-1}, s_{t+k})``; windows never
cross an episode boundary.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError


@dataclass(frozen=True)
class WindowDataset:
    """k-step windows of transitions.

    Attributes:
      states: ``(N, S)`` float32, ``s_t``.
      actions: ``(N, k, |A|)`` float32, ``a_t..a_{t+k-1}`` in the action space's units.
      next_states: ``(N, S)`` float32, ``s_{t+k}``.
      action_low, action_high: ``(|A|,)`` bounds of one raw action.
    """

    states: np.ndarray
    actions: np.ndarray
    next_states: np.ndarray
    action_low: np.ndarray
    action_high: np.ndarray

    @property
    def k(self) -> int:
        """Window length."""
        return int(self.actions.shape[1])

    @property
    def state_dim(self) -> int:
        """S."""
        return int(self.states.shape[1])

    @property
    def action_dim(self) -> int:
        """|A|."""
        return int(self.actions.shape[2])

    def __len__(self) -> int:
        return int(self.states.shape[0])


def check_k(k: object) -> int:
    """Validate the sequence length ``k`` (an integer >= 1)."""
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or int(k) < 1:
        raise InputError(f"k: must be an integer >= 1, got {k!r}")
    return int(k)


def box_action_space(env: gymnasium.Env) -> spaces.Box:  # type: ignore[type-arg]
    """The env's action space, which must be a bounded 1-D Box."""
    space = env.action_space
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        raise InputError(f"env: DynE needs a 1-D Box action space, got {space}")
    if not (np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
        raise InputError("env: DynE needs a bounded action space")
    return space


def collect_random_windows(
    env: gymnasium.Env,  # type: ignore[type-arg]
    *,
    num_steps: int,
    k: int = 4,
    seed: int = 0,
) -> WindowDataset:
    """Roll a uniform random policy and cut its episodes into k-step windows.

    Args:
      env: a Gymnasium env with a flat Box observation and a bounded 1-D Box action space.
      num_steps: environment steps to take in total (episodes are reset as they end).
      k: window length (>= 1).
      seed: seeds the env's resets and the policy (numpy generator, environment side).

    Returns:
      The windows of every episode.
    """
    k = check_k(k)
    if int(num_steps) != num_steps or num_steps < k:
        raise InputError(f"num_steps: must be an integer >= k={k}, got {num_steps!r}")
    space = box_action_space(env)
    rng = np.random.default_rng(seed)
    low, high = np.asarray(space.low, np.float32), np.asarray(space.high, np.float32)
    s_out, a_out, n_out = [], [], []
    taken, episode = 0, 0
    while taken < num_steps:
        obs, _ = env.reset(seed=int(seed) * 100003 + episode)
        episode += 1
        states = [np.asarray(obs, np.float32).reshape(-1)]
        actions = []
        done = False
        while not done and taken < num_steps:
            a = rng.uniform(low, high).astype(np.float32)
            obs, _, terminated, truncated, _ = env.step(a)
            states.append(np.asarray(obs, np.float32).reshape(-1))
            actions.append(a)
            taken += 1
            done = bool(terminated or truncated)
        t_len = len(actions)
        if t_len < k:
            continue
        st, ac = np.stack(states), np.stack(actions)
        idx = np.arange(t_len - k + 1)
        s_out.append(st[idx])
        n_out.append(st[idx + k])
        a_out.append(ac[idx[:, None] + np.arange(k)[None, :]])
    if not s_out:
        raise InputError(f"num_steps: no episode was at least k={k} steps long")
    return WindowDataset(
        states=np.concatenate(s_out),
        actions=np.concatenate(a_out),
        next_states=np.concatenate(n_out),
        action_low=low,
        action_high=high,
    )
