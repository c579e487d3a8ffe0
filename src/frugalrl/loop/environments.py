"""The environments of a run: an id or a ``gymnasium.Env``, and whether a learner fits it.

:func:`resolve_env` gives a run its training and evaluation environments, wrapped as
:func:`~frugalrl.envs.make_env` wraps (flat float32 observations, actions in
``[-1, 1]``), and the ``env`` name its ``config.json`` records (:func:`env_name`).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.envs import env_spec, make_env
from frugalrl.envs.make import Float32Observation
from frugalrl.loop import checkpoint as ckpt


def check_fit(agent: Any, env: Any, env_id: str) -> Any:
    """The env's :class:`EnvSpec`; raises InputError naming ``agent`` (an agent or a
    learner) if it cannot act there."""
    spec = env_spec(env)
    if spec.discrete != bool(agent.discrete):
        need = "discrete (Discrete(n))" if agent.discrete else "continuous (Box)"
        raise InputError(
            f"agent: {agent.name} needs {need} actions, but {env_id} has {env.action_space}"
        )
    return spec


def _adapt(env: Any, name: str) -> Any:
    """``env`` (not modified) inside the wrappers :func:`~frugalrl.envs.make_env` adds:
    flat float32 observations, continuous actions in ``[-1, 1]``."""
    import gymnasium
    from gymnasium import spaces
    from gymnasium.wrappers import FlattenObservation, RescaleAction

    if not isinstance(env, gymnasium.Env):
        raise InputError(f"env: must be an environment id or a gymnasium.Env, got {env!r}")
    obs = env.observation_space
    if not isinstance(obs, spaces.Box) or len(obs.shape) != 1:
        env = FlattenObservation(env)
    env = Float32Observation(env)
    act = env.action_space
    if isinstance(act, spaces.Box):
        if not (np.all(np.isfinite(act.low)) and np.all(np.isfinite(act.high))):
            raise InputError(f"env: {name} has unbounded actions {act}; cannot rescale")
        if len(act.shape) != 1:
            raise InputError(f"env: {name} has non-vector actions {act}; need shape (d,)")
        # an env made by make_env already acts in [-1, 1]: rescaling again could round
        if not (np.all(act.low == -1.0) and np.all(act.high == 1.0)):
            ones = np.ones(act.shape, act.dtype)
            env = RescaleAction(env, -ones, ones)
    return env


def env_name(env: Any) -> str:
    """What a run records as ``env`` for an environment object: its registered id
    (``env.spec.id``), with the ``make`` arguments that differ from the registered ones
    and the wrappers added since (``"Pendulum-v1(g=5.0)+TimeAwareObservation"``), so that
    a changed environment never passes for its id; else its class name."""
    import gymnasium

    spec = getattr(env, "spec", None)
    if spec is None or not getattr(spec, "id", None):
        return type(getattr(env, "unwrapped", env)).__name__
    name = str(spec.id)
    try:
        registered = gymnasium.spec(name)
    except gymnasium.error.Error:
        registered = None
    missing = object()
    ref = dict(registered.kwargs) if registered is not None else {}
    changed = {k: v for k, v in spec.kwargs.items() if ref.get(k, missing) != v}
    if registered is not None and spec.max_episode_steps != registered.max_episode_steps:
        changed["max_episode_steps"] = spec.max_episode_steps
    if changed:
        name += "(" + ", ".join(f"{k}={v!r}" for k, v in sorted(changed.items())) + ")"
    return name + "".join(f"+{w.name}" for w in spec.additional_wrappers)


def resolve_env(env: Any, eval_env: Any = None) -> tuple[str, Any, Any, list[Any]]:
    """The run's ``env`` name, its training and evaluation environments, and those of
    them to close when the run ends.

    ``env`` is an id (:func:`~frugalrl.envs.make_env` makes both environments) or a
    ``gymnasium.Env``: it is wrapped as ``make_env`` would wrap it (never closed here:
    it is the caller's), and evaluation runs on ``eval_env`` or, without one, on a copy
    of ``env`` (``copy.deepcopy``, else ``gymnasium.make(env.spec)``), closed at the end.

    Raises:
      InputError: naming ``env`` or ``eval_env``: neither an id nor an environment, an
        ``eval_env`` beside an id, an environment that cannot be copied.
    """
    if isinstance(env, str):
        if eval_env is not None:
            raise InputError(
                "eval_env: an environment id makes its own; give eval_env with an env object"
            )
        made = make_env(env)
        try:
            twin = make_env(env)
        except BaseException:
            made.close()
            raise
        return env, made, twin, [made, twin]
    import gymnasium

    if not isinstance(env, gymnasium.Env):
        raise InputError(f"env: must be an environment id or a gymnasium.Env, got {env!r}")
    name = env_name(env)
    train_env = _adapt(env, name)
    if eval_env is not None:
        if not isinstance(eval_env, gymnasium.Env):
            raise InputError(f"eval_env: must be a gymnasium.Env, got {eval_env!r}")
        return name, train_env, _adapt(eval_env, name), []
    try:
        twin = copy.deepcopy(env)
    except Exception as err:  # e.g. a simulator handle that cannot be copied
        if env.spec is None:
            raise InputError(
                f"eval_env: {name} cannot be copied for evaluation ({ckpt.describe(err)}); "
                "pass eval_env, a second environment like it"
            ) from None
        twin = gymnasium.make(env.spec)
    return name, train_env, _adapt(twin, name), [twin]
