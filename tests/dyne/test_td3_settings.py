"""TD3Settings -> TD3Config: a preset with hidden widths, warm-up and batch overridden."""

from __future__ import annotations

import pytest

from frugalrl.core.errors import InputError
from frugalrl.dyne import DYNE_TD3_PRESETS
from frugalrl.dyne.td3_settings import TD3Settings, td3_config


def test_defaults_keep_the_preset():
    assert td3_config(TD3Settings()) == DYNE_TD3_PRESETS["quick"]
    assert td3_config(TD3Settings(preset="paper")) == DYNE_TD3_PRESETS["paper"]


def test_overrides_replace_only_their_fields():
    got = td3_config(TD3Settings(preset="paper", hidden=(8, 4), warmup_steps=7, batch_size=3))
    base = DYNE_TD3_PRESETS["paper"]
    assert got.actor_hidden == (8, 4) and got.critic_hidden == (8, 4)
    assert got.warmup_steps == 7 and got.batch_size == 3
    assert got.gamma == base.gamma and got.buffer_size == base.buffer_size


def test_unknown_preset_names_the_argument():
    with pytest.raises(InputError, match="^td3.preset"):
        td3_config(TD3Settings(preset="fast"))
