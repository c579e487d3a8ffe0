"""The ``run`` section of a run's ``config.json``: what determines the run's numbers.

Resuming requires it to be identical (:func:`~frugalrl.loop.run_folder.prepare_run_dir`),
and :func:`~frugalrl.loop.load.load_trained_agent` rebuilds the agent from it. A key
added here for a new option is left out when the option is off, so that older runs keep
their config hash.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from frugalrl.core.io import to_jsonable
from frugalrl.loop.learners import LearnerOptions


def run_config(
    agent: Any,
    config: Any,
    preset: str,
    env_id: str,
    steps: int,
    seed: int,
    eval_every: int,
    eval_episodes: int,
    stop_at_return: float | None = None,
) -> dict[str, Any]:
    """What determines a run's numbers; resuming requires it to be identical."""
    run = {
        "agent": agent.name,
        "preset": preset,
        "agent_config": to_jsonable(dataclasses.asdict(config)),
        "env": env_id,
        "steps": steps,
        "seed": seed,
        "eval_every": eval_every,
        "eval_episodes": eval_episodes,
    }
    if stop_at_return is not None:  # absent otherwise: older runs keep their config hash
        run["stop_at_return"] = float(stop_at_return)
    return run


def describe(obj: Any) -> Any:
    """The JSON form of a learner's configuration (hashed into its run's config).

    Dataclasses field by field, an agent by its name, a function by its qualified name;
    an object with a ``describe()`` method (a learner holding arrays) by what it returns.
    """
    own = getattr(obj, "describe", None)
    if callable(own) and not isinstance(obj, type):
        return own()
    if hasattr(obj, "presets") and hasattr(obj, "name") and hasattr(obj, "update_many"):
        return obj.name  # an Agent: its code is named, its config described beside it
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: describe(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init}
    if callable(obj):
        return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', repr(obj))}"
    return to_jsonable(obj)


def learner_run_config(
    name: str,
    options: LearnerOptions | None,
    learner: Any,
    env_id: str,
    steps: int,
    seed: int,
    eval_every: int,
    eval_episodes: int,
    stop_at_return: float | None = None,
) -> dict[str, Any]:
    """:func:`run_config` of a learner built by name (with its ``options``) or in Python
    (``options=None``: the run cannot be rebuilt from its directory alone)."""
    run = {
        "learner": name,
        "options": None if options is None else options.to_dict(),
        "learner_config": describe(learner),
        "env": env_id,
        "steps": steps,
        "seed": seed,
        "eval_every": eval_every,
        "eval_episodes": eval_episodes,
    }
    if stop_at_return is not None:
        run["stop_at_return"] = float(stop_at_return)
    return run


def config_from_dict(agent: Any, fields: Mapping[str, Any]) -> Any:
    """Rebuild an agent config from its ``config.json`` form (lists become tuples again)."""
    cls = type(agent.presets["default"])
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name in fields:
            value = fields[f.name]
            kwargs[f.name] = tuple(value) if isinstance(value, list) else value
    return cls(**kwargs)
