"""The pixel representations of Fig 5.6: their pixel-model configs and bad input.

:func:`td3_from_pixels` itself renders MuJoCo frames; it runs end to end in
tests/experiments/test_dyne_pixels.py (a fresh interpreter, as MUJOCO_GL needs).
"""

from __future__ import annotations

import pytest

from frugalrl.agents.td3.config import TD3Config
from frugalrl.core.errors import InputError
from frugalrl.dyne.pixel_representations import (
    MODEL_OF,
    REPRESENTATIONS,
    PixelModelSettings,
    pixel_model_config,
    td3_from_pixels,
)
from frugalrl.dyne.pixel_td3 import PixelEncoderConfig


def test_every_representation_but_raw_pixels_has_a_pixel_model():
    assert set(MODEL_OF) == set(REPRESENTATIONS) - {"pixel-td3"}
    settings = PixelModelSettings(state_embed_dim=5, hidden=7, steps=3)
    for method, (kind, deterministic) in MODEL_OF.items():
        cfg = pixel_model_config(settings, method)
        assert (cfg.method, cfg.deterministic) == (kind, deterministic)
        assert (cfg.state_embed_dim, cfg.hidden, cfg.steps) == (5, 7, 3)
    with pytest.raises(InputError, match="^method"):
        pixel_model_config(settings, "pixel-td3")


def test_unknown_representation_fails_before_any_env_is_made():
    def no_env() -> None:
        raise AssertionError("no env should be made")

    with pytest.raises(InputError, match="^method"):
        td3_from_pixels(
            "darla", no_env, no_env, 0, td3=TD3Config(), model=PixelModelSettings(),
            pixel_encoder=PixelEncoderConfig(), pixel_replay=10, steps=1, eval_every=1,
            eval_episodes=1,
        )  # fmt: skip
