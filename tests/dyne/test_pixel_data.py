"""Pixel window data sets cached on disk: collected once, loaded identically after."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from frugalrl.dyne.pixel_data import WINDOW_ARRAYS, cached_pixel_windows
from frugalrl.dyne.pixels import PixelStack, collect_pixel_windows


class CounterEnv(gymnasium.Env):  # type: ignore[type-arg]
    """Frames filled with the step count t, so nothing renders; episodes of 7 steps."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self) -> None:
        self.render_mode = "rgb_array"
        self.observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.t = 0

    def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
        super().reset(seed=seed)
        self.t = 0
        return np.array([0.0], np.float32), {}

    def step(self, action: Any) -> Any:
        self.t += 1
        return np.array([self.t], np.float32), 0.0, False, self.t >= 7, {}

    def render(self) -> Any:
        return np.full((16, 16, 3), self.t, np.uint8)


def test_windows_are_collected_once_and_match_a_direct_collection(tmp_path):
    made = []

    def make_env() -> PixelStack:
        made.append(1)
        return PixelStack(CounterEnv(), size=8, frames=3)

    sizes = {"num_steps": 14, "k": 2, "predict_frames": 2, "seed": 3}
    first = cached_pixel_windows(tmp_path / "data", make_env, **sizes)
    second = cached_pixel_windows(tmp_path / "data", make_env, **sizes)
    direct = collect_pixel_windows(PixelStack(CounterEnv(), size=8, frames=3), **sizes)
    assert len(made) == 1 and (tmp_path / "data" / "windows.npz").is_file()
    for name in WINDOW_ARRAYS:
        np.testing.assert_array_equal(getattr(first, name), getattr(direct, name))
        np.testing.assert_array_equal(getattr(second, name), getattr(direct, name))
    assert len(second) == len(direct) == 12  # two episodes of 7 steps, 6 windows of k = 2 each
