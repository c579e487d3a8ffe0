"""Collect offline datasets locally with any policy; the random-policy generator.

Benchmark downloads are not reachable, so datasets are generated on the installed
simulators . :func:`collect` runs any ``policy(obs, key) -> action`` in an
environment created by :func:`frugalrl.envs.make_env` (actions in ``[-1, 1]``) and
returns an :class:`~frugalrl.offline.dataset.OfflineDataset` with terminals and
time-outs kept apart; :func:`generate_random` is the ``random`` kind. The SAC-based
kinds (``medium``, ``medium-replay``, ``expert``, ``medium-expert``, mixtures) plug a
trained agent's policy into :func:`collect`.

Datasets are cached under :func:`default_data_dir` (``$FRUGALRL_DATA`` or
``$XDG_DATA_HOME/frugalrl/datasets``, by default ``~/.local/share/frugalrl/datasets``),
never in the repository.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.offline.dataset import OfflineDataset, make_dataset

Policy = Callable[[np.ndarray, jax.Array], np.ndarray]


def default_data_dir() -> Path:
    """Where generated datasets are cached (``$FRUGALRL_DATA`` overrides)."""
    if os.environ.get("FRUGALRL_DATA"):
        return Path(os.environ["FRUGALRL_DATA"])
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(Path.home(), ".local", "share")
    return Path(base) / "frugalrl" / "datasets"


def _make(env_id: str, seed: int) -> Any:
    try:
        from frugalrl.envs import make_env
    except ImportError:  # pragma: no cover - envs not installed
        import gymnasium

        return gymnasium.make(env_id)
    return make_env(env_id, seed=seed)


def collect(
    env_id: str,
    policy: Policy,
    steps: int,
    seed: int,
    *,
    metadata: dict[str, Any] | None = None,
) -> OfflineDataset:
    """Run ``policy`` for ``steps`` environment steps and log every transition.

    Args:
      env_id: Gymnasium/frugalrl id (``"Hopper-v5"``).
      policy: ``(obs, key) -> action`` in ``[-1, 1]``.
      steps: number of transitions to log (the last episode is cut off as a time-out).
      seed: seeds the environment resets and the policy's keys.
      metadata: extra facts (policy name, training steps of the agent, ...).

    Returns:
      The dataset, with ``metadata`` ``env_id``, ``seed``, ``steps``.
    """
    if steps < 2:
        raise InputError(f"steps: need at least 2, got {steps}")
    env = _make(env_id, seed)
    key = jax.random.PRNGKey(seed)
    obs_l, act_l, rew_l, nxt_l, term_l, tout_l = [], [], [], [], [], []
    obs, _ = env.reset(seed=seed)
    sim: Any = getattr(env.unwrapped, "data", None)  # MuJoCo: log qpos/qvel like D4RL's infos/
    has_state = sim is not None and hasattr(sim, "qpos") and hasattr(sim, "qvel")
    qpos_l, qvel_l = [], []
    episode = 0
    for t in range(steps):
        if has_state:
            qpos_l.append(np.array(sim.qpos))
            qvel_l.append(np.array(sim.qvel))
        key, k = jax.random.split(key)
        a = np.clip(np.asarray(policy(np.asarray(obs, np.float32), k), np.float32), -1, 1)
        nxt, r, term, trunc, _ = env.step(a)
        obs_l.append(obs)
        act_l.append(a)
        rew_l.append(r)
        nxt_l.append(nxt)
        term_l.append(bool(term))
        tout_l.append(bool(trunc) and not term or (t == steps - 1 and not term))
        if term or trunc:
            episode += 1
            obs, _ = env.reset(seed=seed + 7919 * episode)
        else:
            obs = nxt
    env.close()
    meta = {"env_id": env_id, "seed": seed, "steps": steps, **(metadata or {})}
    return make_dataset(
        np.asarray(obs_l, np.float32),
        np.asarray(act_l, np.float32).reshape(steps, -1),
        np.asarray(rew_l, np.float32),
        np.asarray(term_l),
        np.asarray(tout_l),
        next_observations=np.asarray(nxt_l, np.float32),
        metadata=meta,
        extras={"infos/qpos": np.asarray(qpos_l), "infos/qvel": np.asarray(qvel_l)}
        if has_state
        else None,
    )


def generate_random(
    env_id: str, steps: int, seed: int, *, path: str | os.PathLike[str] | None = None
) -> OfflineDataset:
    """The ``random`` dataset kind: uniform actions in ``[-1, 1]^d`` (D4RL's random).

    Args:
      env_id: environment id.
      steps: transitions to log (D4RL uses 1M).
      seed: seed.
      path: if given, also write the D4RL-layout file there (replacing a previous one).

    Returns:
      The dataset (``metadata["policy"] == "random"``).
    """
    env = _make(env_id, seed)
    act_dim = int(np.prod(env.action_space.shape))
    env.close()

    def uniform(obs: np.ndarray, key: jax.Array) -> np.ndarray:
        return np.asarray(jax.random.uniform(key, (act_dim,), minval=-1.0, maxval=1.0))

    ds = collect(env_id, uniform, steps, seed, metadata={"policy": "random", "kind": "random"})
    if path is not None:
        from frugalrl.offline.writer import write_d4rl

        write_d4rl(path, ds, overwrite=True)
    return ds
