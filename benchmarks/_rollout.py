"""Count-key bounds for benchmarks on tasks whose observations are unbounded."""

from __future__ import annotations

import numpy as np

from frugalrl.envs import make_env


def observation_bounds(
    env_id: str, steps: int = 2000, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """The range of ``steps`` uniform-random steps' observations, with a 10% margin."""
    env = make_env(env_id)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    seen = [obs]
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        seen.append(obs)
        if term or trunc:
            obs, _ = env.reset()
    env.close()
    arr = np.asarray(seen)
    lo, hi = arr.min(0), arr.max(0)
    pad = 0.1 * np.maximum(hi - lo, 1e-3)
    return lo - pad, hi + pad
