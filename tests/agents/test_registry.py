import dataclasses

import pytest

import frugalrl.agents as agents
from frugalrl.agents import AGENTS, DDQNConfig, SACConfig, TD3Config, get_agent
from frugalrl.core.errors import InputError
from frugalrl.core.types import EnvSpec


def test_registry_lists_the_three_agents():
    assert sorted(AGENTS) == ["ddqn", "sac", "td3"]
    assert get_agent("SAC") is AGENTS["sac"]
    assert [AGENTS[n].discrete for n in ("sac", "td3", "ddqn")] == [False, False, True]
    for name, agent in AGENTS.items():
        assert agent.name == name
        assert "default" in agent.presets
        for preset in agent.presets.values():
            assert isinstance(preset, agent.config_cls)
            for field in ("gamma", "batch_size", "warmup_steps", "updates_per_step", "buffer_size"):
                assert getattr(preset, field) >= 0
        assert callable(agent.init) and callable(agent.update_many) and callable(agent.act)
    assert set(AGENTS["sac"].presets) == {"default", "deep-paper"}
    assert AGENTS["sac"].config_cls is SACConfig and AGENTS["td3"].config_cls is TD3Config
    assert AGENTS["ddqn"].config_cls is DDQNConfig


def test_unknown_names_raise_input_error():
    with pytest.raises(InputError, match="agent.*did you mean sac"):
        get_agent("sacc")
    with pytest.raises(InputError, match="preset.*deep-paper"):
        get_agent("sac").preset("deep")
    assert get_agent("sac").preset("deep-paper").batch_size == 1024


def test_configs_are_frozen_and_documented():
    for cls in (SACConfig, TD3Config, DDQNConfig):
        with pytest.raises(dataclasses.FrozenInstanceError):
            cls().gamma = 0.5  # type: ignore[misc]
        assert cls.__doc__
    with pytest.raises(InputError, match="config.gamma"):
        SACConfig(gamma=1.5)
    with pytest.raises(InputError, match="config.actor_hidden"):
        TD3Config(actor_hidden=(0,))
    with pytest.raises(InputError, match="config.activation"):
        DDQNConfig(activation="swish!")


def test_env_spec_validation():
    assert EnvSpec(3, action_dim=2).action_shape == (2,)
    assert EnvSpec(3, num_actions=4).discrete and EnvSpec(3, num_actions=4).action_shape == ()
    with pytest.raises(InputError, match="exactly one"):
        EnvSpec(3)
    with pytest.raises(InputError, match="exactly one"):
        EnvSpec(3, action_dim=1, num_actions=2)
    with pytest.raises(InputError, match="obs_dim"):
        EnvSpec(0, action_dim=1)
    with pytest.raises(InputError, match="num_actions"):
        EnvSpec(2, num_actions=0)


def test_public_api_imports():
    for name in agents.__all__:
        assert hasattr(agents, name)
