"""Learners by name, for ``frugalrl train`` and :func:`frugalrl.loop.train`.

``sac``, ``td3``, ``ddqn``: the agent alone. ``deep-sac`` / ``deep-ddqn``: DEEP (thesis
Alg. 2) around SAC / DDQN; ``bbe-sac`` / ``bbe-ddqn``: bonus-based exploration (Alg. 1);
``sac2q``: SAC with a separate bonus critic (App. 3.F); ``dyne-td3``: TD3 in a saved
DynE action space (§5.3.2, ``embedding`` names its folder). The exploration learners count
with a :class:`~frugalrl.explore.KernelCounter` whose key bounds are the observation
space's when finite, else the stored per-task bounds of the DMC explore tasks
(:func:`frugalrl.envs.dmc_explore.obs_bounds`); a discrete action is one key dimension
with a kernel narrow enough that two actions never share counts.

A learner built here is rebuilt from its run directory's ``config.json`` (name, options
and env), which is what lets :func:`frugalrl.loop.load_trained_agent` reload it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.loop.learner import AgentLearner, Learner

AGENT_NAMES = ("sac", "td3", "ddqn")
"""Learners that are an agent alone."""


@dataclass(frozen=True)
class LearnerOptions:
    """What a named learner can be given (each learner reads the options it has)."""

    preset: str = "default"
    """The (task) agent's preset, e.g. SAC's ``deep-paper``."""
    explore_preset: str = "paper"
    """DEEP's preset (``paper``, ``fast``, ``gridworld``)."""
    bonus_scale: float = 1.0
    """BBE's bonus scale and SAC 2Q's weight of the exploration value (thesis: 1)."""
    embedding: str | None = None
    """``dyne-td3``: the folder of a saved DynE embedding
    (:func:`frugalrl.dyne.save_embedding`)."""
    overrides: Mapping[str, Any] = field(default_factory=dict)
    """``frugalrl train --set`` values (parsed, :mod:`frugalrl.loop.overrides`) applied to
    the task agent's preset; ``explore.KEY`` ones to DEEP's ``DEEPConfig``."""

    def __post_init__(self) -> None:
        if not isinstance(self.overrides, Mapping) or not all(
            isinstance(k, str) for k in self.overrides
        ):
            raise InputError(f"overrides: must map names to values, got {self.overrides!r}")
        if self.embedding is not None and not (isinstance(self.embedding, str) and self.embedding):
            raise InputError(f"embedding: must be a folder path, got {self.embedding!r}")
        if not (isinstance(self.bonus_scale, int | float) and math.isfinite(self.bonus_scale)):
            raise InputError(f"bonus_scale: must be a finite number, got {self.bonus_scale!r}")
        if not self.bonus_scale > 0:
            raise InputError(f"bonus_scale: must be positive, got {self.bonus_scale!r}")

    def to_dict(self) -> dict[str, Any]:
        """The JSON form stored in ``config.json`` (no ``overrides`` key when there are
        none, as before they existed)."""
        data = asdict(self)
        data["overrides"] = dict(self.overrides)
        if not data["overrides"]:
            del data["overrides"]
        if data["embedding"] is None:  # as before the option existed
            del data["embedding"]
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> LearnerOptions:
        """Inverse of :meth:`to_dict` (unknown keys are refused)."""
        unknown = sorted(set(data) - set(cls.__dataclass_fields__))
        if unknown:
            raise InputError(f"options: unknown learner options {', '.join(unknown)}")
        return cls(**dict(data))


def _counter(env_id: str, env: Any) -> Any:
    """A kernel counter over ``[s, a]`` with the env's key bounds (see the module doc)."""
    from gymnasium import spaces

    from frugalrl.explore import KernelCounter

    obs_space = env.observation_space
    low, high = np.ravel(obs_space.low), np.ravel(obs_space.high)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        from frugalrl.envs.dmc_explore import obs_bounds

        try:
            low, high = obs_bounds(env_id)
        except InputError:
            raise InputError(
                f"env: {env_id} has unbounded observations and no stored count bounds; "
                "build the learner in Python with a KernelCounter(obs_low, obs_high, ...)"
            ) from None
    act = env.action_space
    if isinstance(act, spaces.Discrete):
        n = int(act.n)
        return KernelCounter(tuple(low), tuple(high), (-0.5,), (n - 0.5,), action_bandwidth=0.1 / n)
    return KernelCounter(
        tuple(low), tuple(high), tuple(np.ravel(act.low)), tuple(np.ravel(act.high))
    )


def _agent(name: str, options: LearnerOptions) -> tuple[Any, Any]:
    from frugalrl.agents import get_agent
    from frugalrl.loop.overrides import apply_overrides, split_overrides

    agent = get_agent(name)
    if options.preset not in agent.presets:
        known = ", ".join(sorted(agent.presets))
        raise InputError(f"--preset: {agent.name} has no preset {options.preset!r}; known: {known}")
    task, _ = split_overrides(options.overrides)
    return agent, apply_overrides(agent.presets[options.preset], task, agent.name)


def _no_explore_overrides(name: str, options: LearnerOptions) -> None:
    from frugalrl.loop.overrides import EXPLORE_PREFIX, FLAG, split_overrides

    _, explore = split_overrides(options.overrides)
    if explore:
        key = EXPLORE_PREFIX + next(iter(explore))
        raise InputError(
            f"{FLAG} {key}: only deep-* learners have an exploration config, not {name}"
        )


def _plain(name: str) -> Callable[[str, Any, LearnerOptions], Learner]:
    def build(env_id: str, env: Any, options: LearnerOptions) -> Learner:
        _no_explore_overrides(name, options)
        return AgentLearner(*_agent(name, options))

    return build


def _deep(task: str) -> Callable[[str, Any, LearnerOptions], Learner]:
    def build(env_id: str, env: Any, options: LearnerOptions) -> Learner:
        from frugalrl.explore import DEEP_PRESETS, deep

        if options.explore_preset not in DEEP_PRESETS:
            raise InputError(
                f"--explore-preset: DEEP has no preset {options.explore_preset!r}; "
                f"known: {', '.join(sorted(DEEP_PRESETS))}"
            )
        from frugalrl.loop.overrides import apply_overrides, split_overrides

        agent, config = _agent(task, options)
        _, explore = split_overrides(options.overrides)
        explore_config = apply_overrides(DEEP_PRESETS[options.explore_preset], explore, "DEEP")
        return deep(agent, _counter(env_id, env), task_config=config, config=explore_config)

    return build


def _bbe(task: str) -> Callable[[str, Any, LearnerOptions], Learner]:
    def build(env_id: str, env: Any, options: LearnerOptions) -> Learner:
        from frugalrl.explore import bbe

        _no_explore_overrides(f"bbe-{task}", options)
        agent, config = _agent(task, options)
        return bbe(agent, _counter(env_id, env), config=config, scale=options.bonus_scale)

    return build


def _sac2q(env_id: str, env: Any, options: LearnerOptions) -> Learner:
    from frugalrl.explore import sac2q

    _no_explore_overrides("sac2q", options)
    _, config = _agent("sac", options)
    return sac2q(
        _counter(env_id, env),
        config=config,
        scale=options.bonus_scale,
        buffer_size=int(config.buffer_size),
    )


def _dyne_td3(env_id: str, env: Any, options: LearnerOptions) -> Learner:
    from frugalrl.dyne import DYNE_TD3_PRESETS, DynETD3Learner, load_embedding
    from frugalrl.loop.overrides import apply_overrides, split_overrides

    _no_explore_overrides("dyne-td3", options)
    if options.embedding is None:
        raise InputError(
            "--embedding: dyne-td3 needs the folder of a saved DynE embedding "
            "(frugalrl.dyne.save_embedding)"
        )
    preset = "paper" if options.preset == "default" else options.preset
    if preset not in DYNE_TD3_PRESETS:
        known = ", ".join(sorted(DYNE_TD3_PRESETS))
        raise InputError(f"--preset: dyne-td3 has no preset {options.preset!r}; known: {known}")
    task, _ = split_overrides(options.overrides)
    config = apply_overrides(DYNE_TD3_PRESETS[preset], task, "dyne-td3")
    embedding = load_embedding(options.embedding, action_space=env.action_space)
    return DynETD3Learner(embedding, config)


LEARNERS: dict[str, Callable[[str, Any, LearnerOptions], Learner]] = {
    "sac": _plain("sac"),
    "td3": _plain("td3"),
    "ddqn": _plain("ddqn"),
    "deep-sac": _deep("sac"),
    "deep-ddqn": _deep("ddqn"),
    "bbe-sac": _bbe("sac"),
    "bbe-ddqn": _bbe("ddqn"),
    "sac2q": _sac2q,
    "dyne-td3": _dyne_td3,
}
"""Learner name -> ``build(env_id, env, options)``."""


def build_learner(name: str, env_id: str, env: Any, options: LearnerOptions) -> Learner:
    """The learner ``name`` for ``env`` (made from ``env_id``).

    Raises:
      InputError: an unknown name (lists the known ones) or option.
    """
    if name not in LEARNERS:
        raise InputError(f"agent: unknown learner {name!r}; choose from {', '.join(LEARNERS)}")
    return LEARNERS[name](env_id, env, options)
