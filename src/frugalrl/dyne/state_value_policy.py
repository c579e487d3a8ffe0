"""The TD3 policy whose values Fig 5.4 colours states by (thesis §5.5.2).

:func:`train_td3_policy` trains TD3 (:func:`frugalrl.loop.train`) with a
:data:`~frugalrl.dyne.DYNE_TD3_PRESETS` preset on an environment's own observations and
loads the final agent, ready for :func:`~frugalrl.dyne.collect_reacher_states`,
:func:`~frugalrl.dyne.reacher_policy_values` and :func:`~frugalrl.dyne.td3_state_values`.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path
from typing import Any

from frugalrl.core.errors import InputError
from frugalrl.dyne.td3 import DYNE_TD3_PRESETS
from frugalrl.loop import load_trained_agent, train


def train_td3_policy(
    env_id: str,
    preset: str,
    *,
    steps: int,
    warmup: int,
    seed: int,
    out: Path,
    evaluations: int = 4,
    eval_episodes: int = 5,
) -> tuple[Any, dict[str, Any]]:
    """Train TD3 on ``env_id`` into ``out`` and load the final agent.

    Args:
      env_id: a registered environment id.
      preset: a :data:`~frugalrl.dyne.DYNE_TD3_PRESETS` entry.
      steps: environment steps of training.
      warmup: random-action steps before TD3 learns.
      seed: the run's seed.
      out: the run directory; an existing one (an interrupted run) is removed first.
      evaluations: evaluations over the run (every ``max(steps // evaluations, 1)`` steps).
      eval_episodes: episodes per evaluation.

    Returns:
      The trained TD3 state and :func:`~frugalrl.loop.train`'s metrics.

    Raises:
      InputError: unknown ``preset`` or ``evaluations`` below 1.
    """
    if preset not in DYNE_TD3_PRESETS:
        raise InputError(f"preset: must be one of {sorted(DYNE_TD3_PRESETS)}, got {preset!r}")
    if evaluations < 1:
        raise InputError(f"evaluations: must be >= 1, got {evaluations}")
    td3 = dataclasses.replace(DYNE_TD3_PRESETS[preset], warmup_steps=int(warmup))
    out = Path(out)
    if out.exists():
        shutil.rmtree(out)
    metrics = train(
        "td3", td3, env_id, steps=steps, seed=seed, out=out,
        eval_every=max(steps // evaluations, 1), eval_episodes=eval_episodes,
        progress=False, tensorboard=False,
    )  # fmt: skip
    _, _, state = load_trained_agent(out)
    return state, metrics
