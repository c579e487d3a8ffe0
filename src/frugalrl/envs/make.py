"""Create any Gymnasium or DeepMind Control environment with the interface agents expect.

``make_env(id)`` accepts every registered Gymnasium id (classic control, MuJoCo v5, ...)
and DeepMind Control Suite tasks written ``"dmc:DOMAIN-TASK"`` (e.g.
``"dmc:cartpole-swingup"``), which go through Farama's maintained adapter ``shimmy``
(``DmControlCompatibilityV0``, registered as ``dm_control/DOMAIN-TASK-v0``); the
chapter-3 explore variants (``"dmc:ball_in_cup-catch_explore"``, ...) come from
:mod:`frugalrl.envs.dmc_explore`. Every environment comes out with

- observations flattened to a float32 vector (``gymnasium.wrappers.FlattenObservation``;
  dm_control's dict of arrays becomes one vector, a discrete observation a one-hot);
- continuous actions rescaled to ``[-1, 1]`` (``gymnasium.wrappers.RescaleAction``), so
  agents never see an environment's own bounds.

:func:`env_spec` reads the :class:`~frugalrl.core.types.EnvSpec` agents are built from.
"""

from __future__ import annotations

import difflib
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import FlattenObservation, RescaleAction

from frugalrl.core.errors import InputError
from frugalrl.core.extras import MissingExtraError, missing_extra, require
from frugalrl.core.types import EnvSpec
from frugalrl.envs._dmc import DMC_PREFIX, GYM_IDS, explore_ids, headless_gl
from frugalrl.envs.registration import register_envs

_SHIMMY_NAMESPACE = "dm_control/"


class Float32Observation(gymnasium.ObservationWrapper):  # type: ignore[type-arg]
    """Cast a flat Box observation to float32 (the space's bounds too, without warnings)."""

    def __init__(self, env: gymnasium.Env) -> None:  # type: ignore[type-arg]
        super().__init__(env)
        space = env.observation_space
        assert isinstance(space, spaces.Box) and len(space.shape) == 1
        self.observation_space = spaces.Box(
            low=np.asarray(space.low, np.float32),
            high=np.asarray(space.high, np.float32),
            dtype=np.float32,
        )

    def observation(self, observation: Any) -> np.ndarray:
        """The observation as a float32 vector."""
        return np.asarray(observation, dtype=np.float32)


def dmc_ids() -> list[str]:
    """Every DeepMind Control Suite task and explore variant as a ``"dmc:DOMAIN-TASK"`` id."""
    with headless_gl({}):
        suite = require("dm_control.suite", "dmc", what="listing the DeepMind Control ids")
    return sorted([f"{DMC_PREFIX}{d}-{t}" for d, t in suite.ALL_TASKS] + explore_ids())


def gymnasium_ids() -> list[str]:
    """Every id in Gymnasium's registry, except shimmy's ``dm_control/`` aliases (sorted)."""
    register_envs()
    return sorted(k for k in gymnasium.registry if not k.startswith(_SHIMMY_NAMESPACE))


def _unknown(env_id: str, candidates: list[str], why: str = "unknown environment id") -> InputError:
    close = difflib.get_close_matches(env_id, candidates, n=5, cutoff=0.5)
    hint = f"; close matches: {', '.join(close)}" if close else ""
    return InputError(
        f"env: {why} {env_id!r}{hint} (see `frugalrl envs`; DeepMind Control: dmc:DOMAIN-TASK)"
    )


def _make_dmc(env_id: str, kwargs: dict[str, Any]) -> gymnasium.Env:  # type: ignore[type-arg]
    with headless_gl(kwargs):
        suite = require("dm_control.suite", "dmc", what=f"env: {env_id!r}")
        shimmy = require("shimmy", "dmc", what=f"env: {env_id!r}")
    name = env_id[len(DMC_PREFIX) :]
    domain, _, task = name.partition("-")

    if (domain, task) in GYM_IDS:  # the chapter-3 explore variants (App. 3.D)
        register_envs()
        return gymnasium.make(GYM_IDS[domain, task], **kwargs)
    if (domain, task) not in set(suite.ALL_TASKS):
        raise _unknown(env_id, dmc_ids(), "unknown DeepMind Control task")
    gymnasium.register_envs(shimmy)
    return gymnasium.make(f"{_SHIMMY_NAMESPACE}{domain}-{task}-v0", **kwargs)


def _make_gymnasium(env_id: str, kwargs: dict[str, Any]) -> gymnasium.Env:  # type: ignore[type-arg]
    register_envs()
    if env_id.startswith(_SHIMMY_NAMESPACE):
        raise InputError(
            f"env: write DeepMind Control tasks as dmc:DOMAIN-TASK, not {env_id!r} "
            f"(e.g. dmc:{env_id[len(_SHIMMY_NAMESPACE) :].removesuffix('-v0')})"
        )
    try:
        return gymnasium.make(env_id, **kwargs)
    except MissingExtraError as err:  # frugalrl's own MuJoCo envs: name the id, not the module
        raise err.needed_by(f"env: {env_id!r}") from None
    except (
        gymnasium.error.NameNotFound,
        gymnasium.error.NamespaceNotFound,
        gymnasium.error.VersionNotFound,
        gymnasium.error.DeprecatedEnv,
        gymnasium.error.UnregisteredEnv,
    ) as err:
        raise _unknown(env_id, gymnasium_ids()) from err
    except gymnasium.error.DependencyNotInstalled as err:
        if "mujoco" in str(err).lower():  # Gymnasium's MuJoCo tasks (HalfCheetah-v5, ...)
            raise missing_extra(f"env: {env_id!r}", "mujoco") from None
        raise InputError(f"env: {env_id!r} needs a package that is not installed: {err}") from err
    except gymnasium.error.Error as err:  # a malformed id ("Cart Pole") and the like
        close = difflib.get_close_matches(env_id, gymnasium_ids(), n=5, cutoff=0.5)
        hint = f"; close matches: {', '.join(close)}" if close else ""
        raise InputError(f"env: {env_id!r} is not a valid environment id ({err}){hint}") from None


def make_env(env_id: str, seed: int | None = None, **kwargs: Any) -> gymnasium.Env:  # type: ignore[type-arg]
    """Create an environment with flat float32 observations and actions in ``[-1, 1]``.

    Args:
      env_id: a Gymnasium id (``"Pendulum-v1"``, ``"HalfCheetah-v5"``, ``"frugalrl/..."``)
        or a DeepMind Control task ``"dmc:DOMAIN-TASK"`` (``"dmc:cheetah-run"``).
      seed: if given, the first ``reset`` uses it and the action space is seeded with it.
        Loops that need exact reproducibility pass a seed to every ``reset`` instead.
      **kwargs: passed to ``gymnasium.make`` (e.g. ``render_mode="rgb_array"``).

    Returns:
      The wrapped environment. A continuous action ``a`` in ``[-1, 1]^d`` is mapped affinely
      to the environment's ``[low, high]`` before it is applied.

    Raises:
      InputError: unknown id (the message lists close matches), a missing optional
        dependency, or a continuous action space with infinite bounds.
    """
    if not isinstance(env_id, str) or not env_id:
        raise InputError(f"env: must be a non-empty string, got {env_id!r}")
    if env_id.startswith(DMC_PREFIX):
        env = _make_dmc(env_id, kwargs)
    else:
        env = _make_gymnasium(env_id, kwargs)
    if not isinstance(env.observation_space, spaces.Box) or len(env.observation_space.shape) != 1:
        env = FlattenObservation(env)
    env = Float32Observation(env)
    act = env.action_space
    if isinstance(act, spaces.Box):
        if not (np.all(np.isfinite(act.low)) and np.all(np.isfinite(act.high))):
            env.close()
            raise InputError(f"env: {env_id!r} has unbounded actions {act}; cannot rescale")
        if len(act.shape) != 1:
            env.close()
            raise InputError(f"env: {env_id!r} has non-vector actions {act}; need shape (d,)")
        ones = np.ones(act.shape, act.dtype)
        env = RescaleAction(env, -ones, ones)
    if seed is not None:
        env.reset(seed=int(seed))
        env.action_space.seed(int(seed))
    return env


def env_spec(env: gymnasium.Env) -> EnvSpec:  # type: ignore[type-arg]
    """The :class:`EnvSpec` of an environment made by :func:`make_env`.

    Args:
      env: the environment.

    Returns:
      ``EnvSpec(obs_dim, action_dim=d)`` for a ``Box`` action space,
      ``EnvSpec(obs_dim, num_actions=n)`` for ``Discrete(n)``.

    Raises:
      InputError: any other action space (e.g. ``MultiDiscrete``), or ``Discrete`` with a
        non-zero ``start``.
    """
    obs_space = env.observation_space
    if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1:
        raise InputError(f"env: observations must be flat vectors (use make_env), got {obs_space}")
    obs_dim = int(obs_space.shape[0])
    act = env.action_space
    if isinstance(act, spaces.Box) and len(act.shape) == 1:
        return EnvSpec(obs_dim=obs_dim, action_dim=int(act.shape[0]))
    if isinstance(act, spaces.Discrete) and int(act.start) == 0:
        return EnvSpec(obs_dim=obs_dim, num_actions=int(act.n))
    raise InputError(f"env: unsupported action space {act} (need Box(d,) or Discrete(n))")
