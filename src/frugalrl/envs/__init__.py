"""Environments: any Gymnasium id or DeepMind Control task, flat float32 observations,
continuous actions in ``[-1, 1]``; frugalrl's own ids live in the ``frugalrl/`` namespace.

Importing this package registers frugalrl's environments with Gymnasium.
"""

from frugalrl.envs.make import DMC_PREFIX, dmc_ids, env_spec, gymnasium_ids, make_env
from frugalrl.envs.registration import FRUGALRL_ENVS, NAMESPACE, EnvEntry, register_envs

register_envs()

__all__ = [
    "DMC_PREFIX",
    "FRUGALRL_ENVS",
    "NAMESPACE",
    "EnvEntry",
    "dmc_ids",
    "env_spec",
    "gymnasium_ids",
    "make_env",
    "register_envs",
]
