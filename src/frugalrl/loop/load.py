"""Loading a trained agent back from its run directory's checkpoint."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import jax

from frugalrl.core.errors import InputError
from frugalrl.core.io import read_json
from frugalrl.envs import env_spec, make_env
from frugalrl.loop import checkpoint as ckpt
from frugalrl.loop.learners import LearnerOptions, build_learner
from frugalrl.loop.resolve import resolve_agent
from frugalrl.loop.run_config import config_from_dict
from frugalrl.loop.run_folder import CONFIG_FILE


def load_trained_agent(out: str | Path) -> tuple[Any, Any, Any]:
    """The agent, its config and its state from a training run directory's checkpoint.

    Args:
      out: a directory written by :func:`~frugalrl.loop.train.train` (or ``frugalrl train``).

    Returns:
      ``(agent, config, state)``; e.g. ``agent.act(state, obs, key, True)`` acts greedily.
      For an exploration learner's run (``deep-sac``, ...): ``(learner, options, state)``,
      and ``learner.act(state, obs, key, True)`` is its evaluated policy (DEEP: the task
      policy alone).

    Raises:
      InputError: ``out`` is not a training run or has no checkpoint.
    """
    root = Path(out)
    if not (root / CONFIG_FILE).is_file():
        raise InputError(f"out: {root} is not a frugalrl training run (no {CONFIG_FILE})")
    run = read_json(root / CONFIG_FILE)["run"]
    env = make_env(run["env"])
    try:
        spec = env_spec(env)
        if "learner" in run:
            if run.get("options") is None:
                raise InputError(
                    f"out: the learner of {root} was built in Python; rebuild it and restore "
                    "its state with load_checkpoint and restore_agent_state"
                )
            options = LearnerOptions.from_dict(run["options"])
            learner = build_learner(run["learner"], run["env"], env, options)
            template = learner.init(jax.random.PRNGKey(0), spec)
            c = ckpt.load_checkpoint(root / ckpt.CHECKPOINT_FILE)
            return learner, options, ckpt.restore_agent_state(template, c.agent_leaves)
    finally:
        env.close()
    agent = resolve_agent(run["agent"])
    config = config_from_dict(agent, run["agent_config"])
    template = agent.init(jax.random.PRNGKey(0), spec, config)
    c = ckpt.load_checkpoint(root / ckpt.CHECKPOINT_FILE)
    return agent, config, ckpt.restore_agent_state(template, c.agent_leaves)
