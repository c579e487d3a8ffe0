"""Tiny agent configs so loop tests take seconds."""

import dataclasses

import pytest

from frugalrl.agents import get_agent

TINY = {
    "sac": {"actor_hidden": (32, 32), "critic_hidden": (32, 32)},
    "td3": {"actor_hidden": (32, 32), "critic_hidden": (32, 32)},
    "ddqn": {"hidden": (32, 32)},
}


def tiny_config(name, **overrides):
    """The agent's default preset with 2x32 networks, batch 32 and 100 warm-up steps."""
    base = get_agent(name).presets["default"]
    fields = {"batch_size": 32, "warmup_steps": 100, "buffer_size": 10_000, **TINY[name]}
    return dataclasses.replace(base, **{**fields, **overrides})


@pytest.fixture
def tiny():
    return tiny_config
