"""One in-memory offline dataset: flat transition arrays, episode boundaries, metadata.

Whichever file it came from (D4RL flat layout, Minari episode groups, the local
generator), a dataset is an :class:`OfflineDataset`. Step ``i`` is the transition
``(observations[i], actions[i], rewards[i], next_observations[i])``.

Terminals versus time-outs (the bootstrap mask is derived from ``terminals`` only):

- ``terminals[i]``: the episode *ended* in an absorbing state; the TD target is ``r``.
- ``timeouts[i]``: the episode was *cut off* after step ``i`` (time limit, or the end of
  the file); the TD target still bootstraps from ``next_observations[i]`` -- when it is
  known. A D4RL file without ``next_observations`` does not know the state after a
  time-out (``observations[i + 1]`` already belongs to the next episode), so such steps
  are left out of TD training, as D4RL's own ``qlearning_dataset`` does.
- The SARSA target of ``Q^beta`` needs the *logged next action*, which exists only
  inside an episode; steps at a time-out are left out of SARSA training (terminal steps
  stay: their target does not bootstrap).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from frugalrl.core.errors import InputError

_REPR_META = ("env_id", "source")
"""Metadata keys :meth:`OfflineDataset.__repr__` shows: where the data came from."""


@dataclass(frozen=True, repr=False)
class OfflineDataset:
    """Logged transitions of a behaviour policy, ready for offline learning.

    Attributes:
      observations: ``(N, obs_dim)`` float32, the state of each step.
      actions: ``(N, act_dim)`` float32 in ``[-1, 1]``.
      rewards: ``(N,)`` float32.
      next_observations: ``(N, obs_dim)`` float32; meaningful where ``has_next_obs``.
      terminals: ``(N,)`` bool, absorbing end of an episode (no bootstrap).
      timeouts: ``(N,)`` bool, episode cut off after this step (bootstrap if known).
      has_next_obs: ``(N,)`` bool, whether ``next_observations[i]`` is known.
      metadata: free-form facts (source file, env id, policy, seed, action rescaling,
        observation normalisation statistics, ...).
      extras: per-step arrays of length ``N`` beyond the transition (e.g. D4RL's
        ``infos/qpos`` and ``infos/qvel``, which let diagnostics restore a simulator state).
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_observations: np.ndarray
    terminals: np.ndarray
    timeouts: np.ndarray
    has_next_obs: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)
    extras: dict[str, np.ndarray] = field(default_factory=dict)

    def __repr__(self) -> str:
        """One line of sizes, shapes and provenance (the generated one printed every array).

        E.g. ``OfflineDataset(N=1000 transitions, obs (17,) float32, action (6,) float32,
        5 episodes, env_id='Hopper-v5')``.
        """
        parts = [
            f"N={self.size} transitions",
            f"obs {tuple(self.observations.shape[1:])} {self.observations.dtype}",
            f"action {tuple(self.actions.shape[1:])} {self.actions.dtype}",
            f"{self.num_episodes} episodes",
        ]
        if self.extras:
            parts.append(f"extras={sorted(self.extras)}")
        parts += [f"{k}={self.metadata[k]!r}" for k in _REPR_META if k in self.metadata]
        return f"{type(self).__name__}({', '.join(parts)})"

    @property
    def size(self) -> int:
        """Number of steps ``N``."""
        return int(self.rewards.shape[0])

    @property
    def obs_dim(self) -> int:
        """Observation dimension."""
        return int(self.observations.shape[1])

    @property
    def act_dim(self) -> int:
        """Action dimension."""
        return int(self.actions.shape[1])

    @property
    def episode_ends(self) -> np.ndarray:
        """Exclusive end index of every episode (after a terminal or a time-out)."""
        ends = np.flatnonzero(self.terminals | self.timeouts) + 1
        if ends.size == 0 or ends[-1] != self.size:
            ends = np.append(ends, self.size)
        return ends.astype(np.int64)

    @property
    def episode_starts(self) -> np.ndarray:
        """Start index of every episode."""
        return np.concatenate([[0], self.episode_ends[:-1]]).astype(np.int64)

    @property
    def num_episodes(self) -> int:
        """Number of episodes."""
        return int(self.episode_ends.size)

    def episode_returns(self) -> np.ndarray:
        """Undiscounted return of every episode, shape ``(num_episodes,)``."""
        sums = np.add.reduceat(self.rewards.astype(np.float64), self.episode_starts)
        return sums.astype(np.float64)

    def next_actions(self) -> tuple[np.ndarray, np.ndarray]:
        """The logged next action of every step and whether it exists.

        Returns:
          ``(next_actions (N, act_dim), valid (N,))``; ``valid[i]`` is false at the last
          step of an episode (time-out or terminal), where the action is zeros.
          Terminal steps do not need one.
        """
        nxt = np.zeros_like(self.actions)
        nxt[:-1] = self.actions[1:]
        valid = ~(self.terminals | self.timeouts)
        valid[-1] = False
        nxt[~valid] = 0.0
        return nxt, valid

    def td_mask(self, sarsa: bool) -> np.ndarray:
        """Steps usable for a TD target.

        Args:
          sarsa: ``True`` for the SARSA target of ``Q^beta`` (needs the logged next
            action), ``False`` for a target policy's next action (needs the next state).

        Returns:
          ``(N,)`` bool mask.
        """
        if sarsa:
            _, valid = self.next_actions()
            return valid | self.terminals
        return self.has_next_obs | self.terminals

    def normalized(
        self, mean: np.ndarray | None = None, std: np.ndarray | None = None
    ) -> OfflineDataset:
        """A copy with observations standardised (``(s - mean) / std``).

        Args:
          mean: per-dimension mean; the dataset's own when ``None``.
          std: per-dimension standard deviation; the dataset's own (+1e-3) when ``None``.

        Returns:
          A new dataset; ``metadata["obs_mean"]``/``["obs_std"]`` record the statistics so
          a policy can standardise the states it sees at evaluation.
        """
        mean = self.observations.mean(0) if mean is None else np.asarray(mean, np.float32)
        std = self.observations.std(0) + 1e-3 if std is None else np.asarray(std, np.float32)
        if mean.shape != (self.obs_dim,) or std.shape != (self.obs_dim,):
            raise InputError(f"mean/std: expected shape ({self.obs_dim},)")
        if np.any(std <= 0):
            raise InputError("std: must be positive")
        meta = dict(self.metadata, obs_mean=mean.tolist(), obs_std=std.tolist())
        return replace(
            self,
            observations=((self.observations - mean) / std).astype(np.float32),
            next_observations=((self.next_observations - mean) / std).astype(np.float32),
            metadata=meta,
        )


def make_dataset(
    observations: np.ndarray,
    actions: np.ndarray,
    rewards: np.ndarray,
    terminals: np.ndarray,
    timeouts: np.ndarray,
    *,
    next_observations: np.ndarray | None = None,
    metadata: dict[str, Any] | None = None,
    extras: dict[str, np.ndarray] | None = None,
) -> OfflineDataset:
    """Build an :class:`OfflineDataset` from flat D4RL-style arrays (copied, validated).

    Without ``next_observations`` the next state of step ``i`` is ``observations[i+1]``
    inside an episode and unknown at a time-out (see the module docstring). The last step
    of the arrays is treated as a time-out when it is neither terminal nor a time-out.

    Args:
      observations: ``(N, obs_dim)``.
      actions: ``(N, act_dim)`` in ``[-1, 1]``.
      rewards: ``(N,)``.
      terminals: ``(N,)`` 0/1 or bool.
      timeouts: ``(N,)`` 0/1 or bool.
      next_observations: optional ``(N, obs_dim)``.
      metadata: facts to keep with the data.
      extras: per-step arrays (length ``N``) kept beside the transitions.

    Returns:
      The dataset.

    Raises:
      InputError: naming the array that is missing, mis-shaped, non-finite or outside
        ``[-1, 1]`` (actions).
    """
    from frugalrl.offline._validate import validate_flat

    arrays = validate_flat(
        {
            "observations": observations,
            "actions": actions,
            "rewards": rewards,
            "terminals": terminals,
            "timeouts": timeouts,
            **({} if next_observations is None else {"next_observations": next_observations}),
        }
    )
    obs = arrays["observations"]
    term = arrays["terminals"]
    tout = arrays["timeouts"].copy()
    if not (term[-1] or tout[-1]):
        tout[-1] = True
    if "next_observations" in arrays:
        nxt = arrays["next_observations"]
        has_next = np.ones(obs.shape[0], bool)
    else:
        nxt = np.zeros_like(obs)
        nxt[:-1] = obs[1:]
        has_next = ~tout
        has_next[-1] = False
        nxt[~has_next] = 0.0
    return OfflineDataset(
        observations=obs,
        actions=arrays["actions"],
        rewards=arrays["rewards"],
        next_observations=nxt,
        terminals=term,
        timeouts=tout,
        has_next_obs=has_next,
        metadata=dict(metadata or {}),
        extras=_check_extras(extras, obs.shape[0]),
    )


def _check_extras(extras: dict[str, Any] | None, n: int) -> dict[str, np.ndarray]:
    out = {}
    for k, v in (extras or {}).items():
        x = np.array(v)
        if x.ndim == 0 or x.shape[0] != n:
            raise InputError(f"{k}: length {x.shape[:1]} differs from observations' length {n}")
        out[k] = x
    return out


def concatenate(datasets: list[OfflineDataset], metadata: dict[str, Any] | None = None):
    """Concatenate whole-episode datasets (e.g. the §7.7 random/medium mixtures).

    Args:
      datasets: datasets with equal observation and action dimensions.
      metadata: metadata of the result.

    Returns:
      One :class:`OfflineDataset`.
    """
    if not datasets:
        raise InputError("datasets: empty list")
    dims = {(d.obs_dim, d.act_dim) for d in datasets}
    if len(dims) != 1:
        raise InputError(f"datasets: different (obs_dim, act_dim): {sorted(dims)}")
    cat = {
        name: np.concatenate([getattr(d, name) for d in datasets])
        for name in (
            "observations",
            "actions",
            "rewards",
            "next_observations",
            "terminals",
            "timeouts",
            "has_next_obs",
        )
    }
    common = set.intersection(*(set(d.extras) for d in datasets))
    extras = {k: np.concatenate([d.extras[k] for d in datasets]) for k in sorted(common)}
    return OfflineDataset(**cat, metadata=dict(metadata or {}), extras=extras)


def episode(ds: OfflineDataset, i: int) -> OfflineDataset:
    """Episode ``i`` of ``ds`` as its own dataset (same metadata)."""
    s, e = int(ds.episode_starts[i]), int(ds.episode_ends[i])
    return OfflineDataset(
        observations=ds.observations[s:e],
        actions=ds.actions[s:e],
        rewards=ds.rewards[s:e],
        next_observations=ds.next_observations[s:e],
        terminals=ds.terminals[s:e],
        timeouts=ds.timeouts[s:e],
        has_next_obs=ds.has_next_obs[s:e],
        metadata=dict(ds.metadata),
        extras={k: v[s:e] for k, v in ds.extras.items()},
    )


def mix_episodes(
    first: OfflineDataset, second: OfflineDataset, p_second: float, seed: int
) -> OfflineDataset:
    """The §7.7 / App. 7.C.5 mixture: each trajectory comes from ``second`` with
    probability ``p_second`` (else from ``first``), until the size of ``first`` is reached.

    Episodes are drawn without replacement from each source (with replacement once a
    source runs out), so ``p_second = 0`` gives ``first``'s episodes and ``1`` gives
    ``second``'s. The last episode is cut to the target size (a time-out).

    Args:
      first: e.g. the random dataset (``p_m = 0``).
      second: e.g. the medium dataset (``p_m = 1``).
      p_second: ``p_m`` in ``[0, 1]``.
      seed: numpy seed of the draw (pure data preparation, no JAX).

    Returns:
      A dataset of ``first.size`` steps, ``metadata["p_m"] = p_second``.
    """
    if not 0.0 <= p_second <= 1.0:
        raise InputError(f"p_second: must lie in [0, 1], got {p_second}")
    rng = np.random.default_rng(seed)
    orders = [rng.permutation(d.num_episodes) for d in (first, second)]
    used = [0, 0]
    parts: list[OfflineDataset] = []
    total = 0
    while total < first.size:
        src = int(rng.random() < p_second)
        d = (first, second)[src]
        order = orders[src]
        idx = order[used[src]] if used[src] < order.size else rng.integers(order.size)
        used[src] += 1
        ep = episode(d, int(idx))
        parts.append(ep)
        total += ep.size
    mixed = concatenate(parts, metadata={"p_m": p_second, "mix_seed": seed})
    n = first.size
    tout = mixed.timeouts[:n].copy()
    if not (mixed.terminals[n - 1] or tout[n - 1]):
        tout[n - 1] = True
    return replace(
        mixed,
        observations=mixed.observations[:n],
        actions=mixed.actions[:n],
        rewards=mixed.rewards[:n],
        next_observations=mixed.next_observations[:n],
        terminals=mixed.terminals[:n],
        timeouts=tout,
        has_next_obs=mixed.has_next_obs[:n],
        extras={k: v[:n] for k, v in mixed.extras.items()},
    )
