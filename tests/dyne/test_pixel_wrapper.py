"""PixelEmbeddingWrapper (App. 5.B): pixel stacks -> the pixel model's state embedding.

A fake env draws a bright square at its (x, y) state, so nothing renders; the model is
trained for two steps on that env's frames.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import jax
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

from frugalrl.core.errors import InputError
from frugalrl.dyne import (
    PixelDynEConfig,
    PixelEmbeddingWrapper,
    PixelStack,
    collect_pixel_windows,
    encode_pixels,
    train_pixel_model,
)
from frugalrl.dyne.pixel_wrapper import find_pixel_stack

TINY = PixelDynEConfig(
    method="s-dyne", state_embed_dim=3, base_channels=2, hidden=8, batch_size=4, steps=2
)


class SquareEnv(gymnasium.Env):  # type: ignore[type-arg]
    """A point in [0, 1]^2 moved by the action; frames show a white square at the point."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, render_mode: str | None = "rgb_array", side: int = 8) -> None:
        self.render_mode = render_mode
        self.side = side
        self.observation_space = spaces.Box(0.0, 1.0, (2,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.pos = np.zeros(2, np.float32)
        self.t = 0

    def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
        super().reset(seed=seed)
        self.pos = self.np_random.uniform(0.0, 1.0, 2).astype(np.float32)
        self.t = 0
        return self.pos.copy(), {}

    def step(self, action: Any) -> Any:
        self.pos = np.clip(self.pos + 0.1 * np.asarray(action, np.float32), 0.0, 1.0)
        self.t += 1
        return self.pos.copy(), float(-self.pos.sum()), False, self.t >= 10, {}

    def render(self) -> Any:
        frame = np.zeros((self.side, self.side, 3), np.uint8)
        i, j = np.minimum((self.pos * self.side).astype(int), self.side - 2)
        frame[i : i + 2, j : j + 2] = 255
        return frame


@pytest.fixture(scope="module")
def model() -> Any:
    data = collect_pixel_windows(PixelStack(SquareEnv(), size=8, frames=2), num_steps=30, k=2)
    trained, _ = train_pixel_model(data, jax.random.key(0), TINY, log_every=2)
    return trained


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
def test_observations_are_the_embedding(model):
    stack = PixelStack(SquareEnv(), size=8, frames=2)
    env = PixelEmbeddingWrapper(stack, model)
    assert env.observation_space.shape == (3,) and env.observation_space.dtype == np.float32
    obs, info = env.reset(seed=3)
    frames, _ = PixelStack(SquareEnv(), size=8, frames=2).reset(seed=3)
    np.testing.assert_allclose(obs, encode_pixels(model, frames), rtol=1e-6)
    assert obs.dtype == np.float32 and info["state"].shape == (2,)
    nxt, reward, _, _, info = env.step(np.ones(2, np.float32))
    assert nxt.shape == (3,) and np.isfinite(nxt).all() and np.isclose(reward, -info["state"].sum())
    assert not np.allclose(nxt, obs)  # the square moved, so the embedding input changed
    check_env(env, skip_render_check=True)


def test_finds_the_stack_inside_other_wrappers(model):
    stack = PixelStack(SquareEnv(), size=8, frames=2)
    outer = gymnasium.wrappers.RecordEpisodeStatistics(stack)
    assert find_pixel_stack(outer) is stack
    assert find_pixel_stack(SquareEnv()) is None
    assert PixelEmbeddingWrapper(outer, model).reset(seed=0)[0].shape == (3,)


def test_bad_input(model):
    with pytest.raises(InputError, match="^env: expected a PixelStack"):
        PixelEmbeddingWrapper(SquareEnv(), model)
    with pytest.raises(InputError, match="^model: trained on 8x8 frames stacked 2"):
        PixelEmbeddingWrapper(PixelStack(SquareEnv(side=16), size=16, frames=2), model)
    with pytest.raises(InputError, match="^model: trained on 8x8 frames stacked 2"):
        PixelEmbeddingWrapper(PixelStack(SquareEnv(), size=8, frames=3), model)
    with pytest.raises(InputError, match="^model: expected a PixelModel"):
        PixelEmbeddingWrapper(PixelStack(SquareEnv(), size=8, frames=2), object())  # type: ignore[arg-type]
    with pytest.raises(InputError, match="^env: expected a gymnasium.Env"):
        PixelEmbeddingWrapper("CartPole-v1", model)  # type: ignore[arg-type]
