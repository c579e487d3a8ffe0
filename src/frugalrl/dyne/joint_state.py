"""A Gymnasium wrapper whose observation is every joint angle and velocity of a MuJoCo env.

DynE's state on the Reacher and 7-DoF tasks is ``[qpos, qvel]`` (App. 5.B), not the
task's own observation (which adds targets and fingertip positions): an action space
trained on one task's joint states then transfers to every task of its family.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces


class JointState(gymnasium.ObservationWrapper):  # type: ignore[type-arg]
    """Observation = every joint angle and velocity ``[qpos, qvel]`` (DynE's state, App. 5.B)."""

    def __init__(self, env: gymnasium.Env) -> None:  # type: ignore[type-arg]
        super().__init__(env)
        data = env.unwrapped.data  # type: ignore[attr-defined]
        n = int(data.qpos.shape[0] + data.qvel.shape[0])
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)

    def observation(self, observation: Any) -> np.ndarray:
        """``[qpos, qvel]`` of the simulator after the step."""
        data = self.env.unwrapped.data  # type: ignore[attr-defined]
        return np.concatenate([data.qpos, data.qvel]).astype(np.float32)
