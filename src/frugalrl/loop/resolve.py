"""What a run is asked to do, checked: the learner to train and the counts of its schedule.

:func:`resolve_run` turns ``train``'s ``agent``, ``config``, ``preset``, ``options`` and
``overrides`` into a :class:`ResolvedRun` (a learner object, a named exploration learner
or an agent with its config), which builds the learner and its run config;
:func:`check_schedule` and :func:`check_seeds` check the counts and seeds. Nothing here
touches an environment or the disk.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.loop.learner import AgentLearner, Learner
from frugalrl.loop.learners import AGENT_NAMES, LEARNERS, LearnerOptions, build_learner
from frugalrl.loop.run_config import learner_run_config, run_config


def resolve_agent(agent: Any) -> Any:
    """An ``Agent`` from a name (``"sac"``, ``"td3"``, ``"ddqn"``) or an ``Agent`` itself."""
    if isinstance(agent, str):
        from frugalrl.agents import get_agent

        return get_agent(agent)
    return agent


def resolve_config(agent: Any, config: Any, preset: str | None) -> tuple[Any, str]:
    """The agent config to use and the preset name recorded for it (``"custom"`` if given).

    Raises:
      InputError: unknown preset (lists the agent's presets), or both given.
    """
    if config is not None and preset is not None:
        raise InputError("preset: give a preset name or a config, not both")
    if config is not None:
        return config, "custom"
    name = preset or "default"
    if name not in agent.presets:
        known = ", ".join(sorted(agent.presets))
        raise InputError(f"--preset: {agent.name} has no preset {name!r}; known: {known}")
    return agent.presets[name], name


MAX_SEED = 2**31 - 1
"""The largest seed: every seed fits a 32-bit PRNG key (larger ones would alias or overflow)."""


def check_integer(name: str, value: Any, minimum: int = 1, maximum: int | None = None) -> int:
    """``value`` as an ``int``, if it is an integer (not a bool) in ``[minimum, maximum]``.

    Raises:
      InputError: naming ``name``, otherwise.
    """
    if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < minimum:
        raise InputError(f"{name}: must be an integer >= {minimum}, got {value!r}")
    if maximum is not None and value > maximum:
        raise InputError(f"{name}: must be an integer in [{minimum}, {maximum}], got {value!r}")
    return int(value)


def check_schedule(
    steps: Any,
    eval_every: Any,
    eval_episodes: Any,
    checkpoint_every: Any,
    stop_at_return: float | None,
    out: Any,
    resume: bool,
) -> tuple[int, int, int, int]:
    """A run's counts as ints: ``(steps, eval_every, eval_episodes, checkpoint_every)``.

    Raises:
      InputError: naming the argument: a count that is not a positive integer
        (``checkpoint_every``: not negative), a non-finite ``stop_at_return``, or
        checkpoints or ``resume`` without an ``out`` run directory.
    """
    steps = check_integer("steps", steps)
    eval_every = check_integer("eval_every", eval_every)
    eval_episodes = check_integer("eval_episodes", eval_episodes)
    checkpoint_every = check_integer("checkpoint_every", checkpoint_every, 0)
    if stop_at_return is not None and not math.isfinite(float(stop_at_return)):
        raise InputError(f"stop_at_return: must be a finite number, got {stop_at_return!r}")
    if (checkpoint_every or resume) and out is None:
        raise InputError("out: checkpoints and --resume need a run directory (--out)")
    return steps, eval_every, eval_episodes, checkpoint_every


@dataclasses.dataclass(frozen=True)
class ResolvedRun:
    """What :func:`~frugalrl.loop.train.train` was asked to train: a learner object, a
    named exploration learner (with its options) or an agent (with its config)."""

    agent: Any
    config: Any
    preset_name: str
    options: LearnerOptions | None
    built: bool
    named: bool
    skip_warmup_evals: bool = False

    def learner(self, env_id: str, env: Any) -> Any:
        """The learner to run on ``env`` (a named one is built for it)."""
        if self.built:
            return self.agent
        if self.named:
            assert self.options is not None
            return build_learner(str(self.agent), env_id, env, self.options)
        return AgentLearner(self.agent, self.config)

    def run(
        self,
        learner: Any,
        env_id: str,
        steps: int,
        seed: int,
        eval_every: int,
        eval_episodes: int,
        stop_at_return: float | None,
    ) -> dict[str, Any]:
        """The run config of ``learner`` (:mod:`frugalrl.loop.run_config`) for this
        schedule."""
        if self.built or self.named:
            name = learner.name if self.built else str(self.agent)
            run = learner_run_config(
                name, self.options, learner, env_id, steps, seed, eval_every, eval_episodes,
                stop_at_return,
            )  # fmt: skip
        else:
            run = run_config(
                self.agent, self.config, self.preset_name, env_id, steps, seed, eval_every,
                eval_episodes, stop_at_return,
            )  # fmt: skip
        if self.skip_warmup_evals:  # absent otherwise: older runs keep their config hash
            run["eval_from"] = int(learner.random_steps)
        return run


def resolve_run(
    agent: Any,
    config: Any,
    preset: str | None,
    options: Any,
    overrides: Mapping[str, Any] | None = None,
    skip_warmup_evals: bool = False,
) -> ResolvedRun:
    """What to train, from :func:`~frugalrl.loop.train.train`'s arguments of those names.

    ``agent`` is an agent (or its name), a learner's name (configured by ``options``,
    ``preset`` and ``overrides``) or a learner object (configured already).

    Raises:
      InputError: naming the argument: a configuration a learner object or a named
        learner does not take, one given twice, an unknown preset or override.
    """
    from frugalrl.loop.overrides import FLAG, apply_overrides, split_overrides

    named = isinstance(agent, str) and agent in LEARNERS and agent not in AGENT_NAMES
    built = isinstance(agent, Learner) and not named  # a learner built in Python
    preset_name = ""
    overrides = dict(overrides or {})
    if built:
        if config is not None or options is not None or preset is not None or overrides:
            raise InputError("config: a learner object carries its own configuration")
    elif named:
        if config is not None:
            raise InputError(f"config: {agent} is configured by options, not an agent config")
        options = options or LearnerOptions(preset=preset or "default")
        if preset is not None and options.preset != preset:
            raise InputError("preset: give the preset in options or as preset, not both")
        if overrides:
            if options.overrides:
                raise InputError("overrides: give them in options or as overrides, not both")
            options = dataclasses.replace(options, overrides=overrides)
    else:
        if options is not None:
            raise InputError(f"options: only the exploration learners take options, not {agent}")
        agent = resolve_agent(agent)
        config, preset_name = resolve_config(agent, config, preset)
        task, explore = split_overrides(overrides)
        if explore:
            key = next(iter(explore))
            raise InputError(
                f"{FLAG} explore.{key}: only deep-* learners have an exploration config, "
                f"not {agent.name}"
            )
        if task:
            config = apply_overrides(config, task, agent.name)
            preset_name = f"{preset_name}+overrides"
    return ResolvedRun(agent, config, preset_name, options, built, named, skip_warmup_evals)


def check_seeds(seeds: Any, name: str = "seeds") -> list[int]:
    """A seed group's seeds as a list; InputError naming ``name`` unless they are 1 to
    :data:`~frugalrl.loop.seeds.MAX_GROUP` distinct integers in ``[0, MAX_SEED]``."""
    from frugalrl.loop.seeds import MAX_GROUP

    if isinstance(seeds, str | bytes) or not isinstance(seeds, Sequence):
        raise InputError(f"{name}: must be a list of seeds, got {seeds!r}")
    values = [check_integer(name, s, 0, MAX_SEED) for s in seeds]
    if not values:
        raise InputError(f"{name}: give at least one seed")
    if len(values) > MAX_GROUP:
        raise InputError(f"{name}: at most {MAX_GROUP} seeds in one process, got {len(values)}")
    repeated = sorted({s for s in values if values.count(s) > 1})
    if repeated:
        raise InputError(f"{name}: each seed once, got {', '.join(map(str, repeated))} twice")
    return values
