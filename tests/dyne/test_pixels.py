"""PixelStack (App. 5.A.1): frame layout, info["state"], resizing, window collection, errors.

The layout tests use a fake env whose frames encode the time step, so nothing renders.
One test renders PointMass through EGL in a fresh interpreter (MUJOCO_GL is fixed when
mujoco is first imported, and other test modules may import it with GL disabled); it is
skipped when EGL is unavailable.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

from frugalrl.core.errors import InputError
from frugalrl.dyne.pixel_data import WINDOW_ARRAYS, cached_pixel_windows
from frugalrl.dyne.pixels import (
    PixelStack,
    PixelWindowDataset,
    collect_pixel_windows,
    resize_frame,
    split_frames,
)


class CounterEnv(gymnasium.Env):  # type: ignore[type-arg]
    """Frames filled with the step count t (red), 10 + t (green), 20 + t (blue)."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, render_mode: str | None = "rgb_array", side: int = 16, horizon: int = 7):
        self.render_mode = render_mode
        self.side, self.horizon = side, horizon
        self.observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.t = 0

    def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
        super().reset(seed=seed)
        self.t = 0
        return np.array([0.0], np.float32), {}

    def step(self, action: Any) -> Any:
        self.t += 1
        return np.array([self.t], np.float32), 0.0, False, self.t >= self.horizon, {}

    def render(self) -> Any:
        if self.render_mode != "rgb_array":
            return None
        frame = np.empty((self.side, self.side, 3), np.uint8)
        frame[..., 0], frame[..., 1], frame[..., 2] = self.t, 10 + self.t, 20 + self.t
        return frame


def test_layout_oldest_first_and_state_in_info():
    env = PixelStack(CounterEnv(), size=8, frames=3)
    assert env.observation_space.shape == (8, 8, 9)
    assert env.observation_space.dtype == np.uint8
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.uint8 and obs.shape == (8, 8, 9)
    np.testing.assert_array_equal(obs[0, 0], [0, 10, 20] * 3)  # first frame repeated
    np.testing.assert_array_equal(info["state"], [0.0])
    for _ in range(4):
        obs, _, _, _, info = env.step(np.zeros(2, np.float32))
    np.testing.assert_array_equal(obs[3, 5], [2, 12, 22, 3, 13, 23, 4, 14, 24])
    np.testing.assert_array_equal(info["state"], [4.0])
    frames = split_frames(obs)
    assert frames.shape == (3, 8, 8, 3)
    np.testing.assert_array_equal(frames[-1, 0, 0], [4, 14, 24])


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
def test_check_env():
    check_env(PixelStack(CounterEnv(), size=8, frames=2), skip_render_check=True)


def test_resize_box_average_and_bilinear():
    frame = np.zeros((4, 4, 3), np.uint8)
    frame[:2, :2] = 100  # top-left 2x2 block
    frame[0, 2] = 40
    small = resize_frame(frame, 2)
    np.testing.assert_array_equal(small[..., 0], [[100, 10], [0, 0]])
    assert resize_frame(frame, 4) is frame
    odd = resize_frame(np.full((5, 7, 3), 77, np.uint8), 3)
    assert odd.shape == (3, 3, 3) and np.all(odd == 77)


def test_bad_input():
    with pytest.raises(InputError, match="size"):
        PixelStack(CounterEnv(), size=4)
    with pytest.raises(InputError, match="frames"):
        PixelStack(CounterEnv(), frames=0)
    with pytest.raises(InputError, match="env: PixelStack needs .*rgb_array"):
        PixelStack(CounterEnv(render_mode=None))
    with pytest.raises(InputError, match="env"):
        PixelStack("not an env")  # type: ignore[arg-type]


def test_renderer_failure_names_the_gl_backends():
    class Broken(CounterEnv):
        def render(self) -> Any:
            raise RuntimeError("no OpenGL context")

    env = PixelStack(Broken(), size=8)
    with pytest.raises(RuntimeError, match="MUJOCO_GL=egl.*osmesa"):
        env.reset(seed=0)


def test_collect_windows_indices():
    env = PixelStack(CounterEnv(horizon=7), size=8, frames=4)
    data = collect_pixel_windows(env, num_steps=14, k=3, predict_frames=2, seed=1)
    # two episodes of 7 steps -> 5 windows each
    assert len(data) == 10 and data.k == 3 and data.stack == 4 and data.size == 8
    obs, tgt = data.obs(), data.targets()
    assert obs.shape == (10, 8, 8, 12) and tgt.shape == (10, 8, 8, 6)
    # window t=1 of the first episode: stack (0, 0, 0, 1), targets frames 3 and 4
    np.testing.assert_array_equal(obs[1, 0, 0, 0::3], [0, 0, 0, 1])
    np.testing.assert_array_equal(tgt[1, 0, 0, 0::3], [3, 4])
    # last window of the second episode: t=4, stack (1, 2, 3, 4), targets (6, 7)
    np.testing.assert_array_equal(obs[9, 0, 0, 0::3], [1, 2, 3, 4])
    np.testing.assert_array_equal(tgt[9, 0, 0, 0::3], [6, 7])
    assert data.actions.shape == (10, 3, 2)
    assert np.all(np.abs(data.actions) <= 1.0)
    with pytest.raises(InputError, match="predict_frames"):
        collect_pixel_windows(env, num_steps=14, k=3, predict_frames=5)
    with pytest.raises(InputError, match="env"):
        collect_pixel_windows(CounterEnv(), num_steps=14)  # type: ignore[arg-type]


def test_dataset_from_arrays_round_trip_and_errors():
    rng = np.random.default_rng(0)
    obs = rng.integers(0, 256, (3, 8, 8, 12), dtype=np.uint8)
    tgt = rng.integers(0, 256, (3, 8, 8, 6), dtype=np.uint8)
    acts = rng.uniform(-1, 1, (3, 4, 2)).astype(np.float32)
    data = PixelWindowDataset.from_arrays(obs, acts, tgt, -np.ones(2), np.ones(2))
    np.testing.assert_array_equal(data.obs(), obs)
    np.testing.assert_array_equal(data.targets(), tgt)
    with pytest.raises(InputError, match="actions"):
        PixelWindowDataset.from_arrays(obs, acts[:2], tgt, -np.ones(2), np.ones(2))
    bad = acts.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(InputError, match="actions: contains NaN"):
        PixelWindowDataset.from_arrays(obs, bad, tgt, -np.ones(2), np.ones(2))
    with pytest.raises(InputError, match="action_low"):
        PixelWindowDataset.from_arrays(obs, acts, tgt, np.ones(2), -np.ones(2))


RENDER_SCRIPT = textwrap.dedent(
    """
    import numpy as np
    from gymnasium.utils.env_checker import check_env
    from frugalrl.dyne.pixels import PixelStack
    from frugalrl.envs.pointmass import PointMassEnv
    try:
        env = PixelStack(PointMassEnv(render_mode="rgb_array"), size=64, frames=4)
        obs, info = env.reset(seed=0)
    except RuntimeError as err:
        assert "MUJOCO_GL" in str(err), err
        print("NO-EGL")
        raise SystemExit(0)
    assert obs.shape == (64, 64, 12) and obs.dtype == np.uint8
    assert info["state"].shape == (4,)
    for _ in range(3):
        obs, *_ = env.step(np.array([1.0, 1.0], np.float32))
    assert not np.array_equal(obs[..., :3], obs[..., -3:]), "the point did not move"
    check_env(env, skip_render_check=True)
    print("OK")
    """
)


def test_pointmass_renders_through_egl():
    env = {**os.environ, "MUJOCO_GL": "egl"}
    out = subprocess.run(
        [sys.executable, "-c", RENDER_SCRIPT], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    if "NO-EGL" in out.stdout:
        pytest.skip("EGL rendering is unavailable here (set MUJOCO_GL=egl or osmesa)")
    assert out.stdout.strip().endswith("OK")


# Pixel window data sets cached on disk: collected once, loaded identically after.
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
