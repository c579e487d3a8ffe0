"""``train``: run an off-policy agent online, with a run directory, checkpoints and exact resume.

The loop itself is :class:`frugalrl.loop.online.OnlineLoop` (its module doc gives one
env step, the key schedule and how resuming reproduces an uninterrupted run exactly);
:func:`train` and :func:`train_seeds` build it around what the other modules resolve:
the learner and the counts (:mod:`frugalrl.loop.resolve`), the environments
(:mod:`frugalrl.loop.environments`), the run config (:mod:`frugalrl.loop.run_config`)
and the run directory (:mod:`frugalrl.loop.run_folder`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from frugalrl.core.errors import InputError
from frugalrl.core.paths import check_output_dir
from frugalrl.core.progress import interactive
from frugalrl.envs import make_env

# tests reach the checkpoint module through this one (they patch ckpt.save_checkpoint)
from frugalrl.loop import checkpoint as ckpt  # noqa: F401
from frugalrl.loop.environments import check_fit, env_name, resolve_env
from frugalrl.loop.learner import AgentLearner
from frugalrl.loop.learners import LearnerOptions
from frugalrl.loop.load import load_trained_agent
from frugalrl.loop.online import SUMMARY_FILE, OnlineLoop
from frugalrl.loop.resolve import (
    MAX_SEED,
    check_integer,
    check_schedule,
    check_seeds,
    resolve_agent,
    resolve_config,
    resolve_run,
)
from frugalrl.loop.run_config import config_from_dict, describe, learner_run_config, run_config
from frugalrl.loop.run_folder import (
    CONFIG_FILE,
    finished_metrics,
    locked_run_dir,
    precheck_group_dir,
    precheck_run_dir,
    prepare_run_dir,
    seed_dir,
)

__all__ = [
    "TIMING_KEYS",
    "train",
    "train_seeds",
    # re-exported from their modules, so that ``from frugalrl.loop.train import X`` works
    "CONFIG_FILE",
    "MAX_SEED",
    "check_fit",
    "check_seeds",
    "config_from_dict",
    "describe",
    "env_name",
    "learner_run_config",
    "load_trained_agent",
    "prepare_run_dir",
    "resolve_agent",
    "resolve_config",
    "resolve_env",
    "run_config",
    "seed_dir",
]

TIMING_KEYS = ("wall_s", "env_steps_per_s")
"""Keys of :func:`train`'s result that measure time (not reproducible); all others are."""


def _watched(progress: bool) -> bool:
    """``progress``, but only where someone sees the bar.

    On by default, so a script or a job under a scheduler must not fill its log with a
    bar nobody watches.
    """
    return bool(progress) and interactive()


def train(
    agent: Any,
    config: Any = None,
    env_id: Any = "Pendulum-v1",
    steps: int = 10_000,
    seed: int = 0,
    out: str | Path | None = None,
    eval_every: int = 5000,
    eval_episodes: int = 10,
    checkpoint_every: int = 0,
    resume: bool = False,
    progress: bool = True,
    *,
    preset: str | None = None,
    tensorboard: bool = True,
    stop_at_return: float | None = None,
    options: LearnerOptions | None = None,
    overrides: Mapping[str, Any] | None = None,
    skip_warmup_evals: bool = False,
    eval_env: Any = None,
) -> dict[str, Any]:
    """Train a learner online; optionally write a run directory and checkpoints.

    Args:
      agent: ``"sac"``, ``"td3"``, ``"ddqn"`` or an ``Agent`` (``frugalrl.agents``); or an
        exploration learner by name: ``"deep-sac"``, ``"deep-ddqn"``, ``"bbe-sac"``,
        ``"bbe-ddqn"``, ``"sac2q"`` (:mod:`frugalrl.loop.learners`); or any
        :class:`~frugalrl.loop.learner.Learner` object (e.g. ``deep("sac", counter, ...)``).
      config: the agent's config; ``None`` uses ``preset`` (default ``"default"``).
      env_id: Gymnasium id or ``"dmc:DOMAIN-TASK"`` (:func:`frugalrl.envs.make_env`),
        or a ``gymnasium.Env`` object, wrapped as ``make_env`` wraps (flat float32
        observations, actions in ``[-1, 1]``), stepped but never closed; the run records
        ``env`` as :func:`env_name` names it (its ``spec.id``, with changed ``make``
        arguments and added wrappers; else its class name). Resuming with an object
        replays the saved episode on it and refuses an env that does not reproduce it.
      steps: environment steps to train for.
      seed: seeds the agent's initialisation, every key and every episode's reset.
      out: run directory (``config.json``, ``metrics.csv``, ``episodes.csv``,
        ``checkpoint.npz``, ``summary.json``, ``plots/learning_curve.png``, ``report.md``);
        ``None`` writes nothing.
      eval_every: evaluate every this many steps (and after the last step).
      eval_episodes: deterministic episodes per evaluation.
      checkpoint_every: checkpoint every this many steps (``0``: only at the end); needs
        ``out``.
      resume: continue the run in ``out`` from its checkpoint (same arguments required).
      progress: show a progress bar with env-steps/s (default) while a person is
        watching: a terminal on stderr or a notebook; a pipe, a log file or a test gets
        none. ``False``: no bar.
      preset: name of one of ``agent.presets`` (when ``config`` is ``None``).
      tensorboard: also log evaluation rows to ``out/tb`` when ``tensorboardX`` is installed.
      stop_at_return: stop at the first evaluation whose mean return is at least this
        (``None``: always run ``steps``); ``steps`` in the result says where it stopped.
      options: an exploration learner's :class:`~frugalrl.loop.learners.LearnerOptions`
        (its task agent's preset, DEEP's preset, the bonus scale); ``preset`` alone sets
        the task agent's preset.
      overrides: hyperparameters replaced in the agent's config (field -> value, as
        :mod:`frugalrl.loop.overrides` parses ``frugalrl train --set``); recorded preset
        ``"<preset>+overrides"``. For an exploration learner they go into its options
        (``explore.KEY``: DEEP's ``DEEPConfig``).
      skip_warmup_evals: no evaluation before the learner's ``random_steps`` (its
        policy is not acting yet), except at the last step; recorded as the run key
        ``eval_from``. The evaluations that remain are the same numbers either way.
      eval_env: with an env object, the environment evaluations run on (``None``: a copy
        of ``env_id``, :func:`resolve_env`); an id makes its own.

    Returns:
      Flat metrics: ``steps`` (taken), ``stopped_early``, ``episodes``, ``updates``,
      ``final_eval_return``, ``best_eval_return``, ``final_train_return`` (mean of the
      last 10 training episodes), lists ``eval_step``/``eval_return``/
      ``eval_return_std``, the last update's info (``train/<name>``), and the timings
      ``wall_s``/``env_steps_per_s`` (the only keys that differ between a resumed run
      and an uninterrupted one).

    Raises:
      InputError: unknown agent/preset/env, an agent that does not fit the action space,
        bad counts, an ``out`` holding something else, ``resume`` without a checkpoint or
        with different arguments, a non-finite observation or reward (names the step).
    """
    steps, eval_every, eval_episodes, checkpoint_every = check_schedule(
        steps, eval_every, eval_episodes, checkpoint_every, stop_at_return, out, resume
    )
    seed = check_integer("seed", seed, 0, MAX_SEED)
    what = resolve_run(agent, config, preset, options, overrides, skip_warmup_evals)
    root = check_output_dir(out, "--out") if out is not None else None
    name, env, evaluation_env, owned = resolve_env(env_id, eval_env)
    try:
        learner = what.learner(name, env)
        run = what.run(learner, name, steps, seed, eval_every, eval_episodes, stop_at_return)
        spec = check_fit(learner, env, name)
        if root is not None:
            precheck_run_dir(root, resume)  # refuse a foreign folder before the lock writes into it
        with locked_run_dir(root):
            loop = _open_loop(
                learner, spec, env, evaluation_env, run, root, checkpoint_every, resume
            )
            if isinstance(loop, dict):
                return loop
            return loop.run(progress=_watched(progress), tensorboard=tensorboard)
    finally:
        for made in owned:
            made.close()


def _open_loop(
    learner: Any,
    spec: Any,
    env: Any,
    eval_env: Any,
    run: dict[str, Any],
    root: Path | None,
    checkpoint_every: int,
    resume: bool,
) -> OnlineLoop | dict[str, Any]:
    """With the lock held: the run directory prepared and the loop built (restored from
    its checkpoint when resuming), or a finished run's metrics."""
    load = root is not None and prepare_run_dir(root, run, resume)
    if load and root is not None and (root / SUMMARY_FILE).is_file():
        finished = finished_metrics(root / SUMMARY_FILE)
        if finished is not None:
            return finished
    loop = OnlineLoop(learner, spec, env, eval_env, run, root, checkpoint_every)
    if load:
        loop.restore()
    return loop


def train_seeds(
    agent: Any,
    config: Any = None,
    env_id: str = "Pendulum-v1",
    steps: int = 10_000,
    seeds: Sequence[int] = (0,),
    out: str | Path | None = None,
    eval_every: int = 5000,
    eval_episodes: int = 10,
    checkpoint_every: int = 0,
    resume: bool = False,
    progress: bool = True,
    *,
    preset: str | None = None,
    tensorboard: bool = True,
    stop_at_return: float | None = None,
    options: LearnerOptions | None = None,
    strategy: str = "auto",
    overrides: Mapping[str, Any] | None = None,
    skip_warmup_evals: bool = False,
    blocks: int | None = None,
) -> dict[int, dict[str, Any]]:
    """:func:`train` for several seeds in one process, in lock-step (a seed group).

    Every argument but ``seeds`` and ``strategy`` is :func:`train`'s. Seed ``s`` writes
    ``out/seed<s>/``, the run directory :func:`train` with ``seed=s`` writes (same files,
    same ``config.json``), and checkpoints at the same steps as every other seed;
    ``resume`` continues every seed from its own checkpoint. ``strategy`` chooses how
    the learners run (:mod:`frugalrl.loop.seeds`): ``"calls"`` gives each seed exactly
    the numbers of ``train(..., seed=s)``, ``"vmap"`` (agents only) the same within
    :data:`~frugalrl.loop.seeds.VMAP_RTOL`; ``"auto"`` picks ``"vmap"`` for an agent
    whose widest layer is at most :data:`~frugalrl.loop.seeds.VMAP_MAX_CPU_WIDTH` (or on
    an accelerator) and ``"calls"`` otherwise.
    ``blocks`` (``"vmap"`` only) cuts the seeds into that many vmapped blocks
    (:func:`~frugalrl.loop.seeds.resolve_blocks`).
    The progress bar (on by default, shown as :func:`train` shows it) counts the env
    steps of the whole group.

    Returns:
      Each seed's :func:`train` metrics, by seed (in the order given).

    Raises:
      InputError: as :func:`train`; seeds that are not 1 to 64 distinct integers in
        ``[0, 2**31 - 1]``; an ``out`` holding a single-seed run; an unknown strategy or
        ``"vmap"`` for a learner that is not an agent.
    """
    from frugalrl.loop.seeds import SeedGroup, agents_only, resolve_blocks, resolve_strategy

    if not isinstance(env_id, str):
        raise InputError(
            "env_id: a seed group makes one environment per seed: give an environment id"
        )
    steps, eval_every, eval_episodes, checkpoint_every = check_schedule(
        steps, eval_every, eval_episodes, checkpoint_every, stop_at_return, out, resume
    )
    seed_list = check_seeds(seeds)
    resolve_blocks(blocks)
    if strategy not in ("auto", "calls", "vmap"):
        resolve_strategy(strategy, [])  # the one message for an unknown strategy
    what = resolve_run(agent, config, preset, options, overrides, skip_warmup_evals)
    if strategy == "vmap" and (what.named or (what.built and not isinstance(agent, AgentLearner))):
        name = str(agent) if what.named else agent.name  # refused before any env is built
        raise InputError(f"--strategy: vmap {agents_only(name)}; use calls")
    root = check_output_dir(out, "--out") if out is not None else None
    if root is not None:
        precheck_group_dir(root, seed_list, resume)
    envs = []
    try:
        for _ in seed_list:
            envs.append((make_env(env_id), make_env(env_id)))
        learner = what.learner(env_id, envs[0][0])
        spec = check_fit(learner, envs[0][0], env_id)
        runs = [
            what.run(learner, env_id, steps, s, eval_every, eval_episodes, stop_at_return)
            for s in seed_list
        ]
        roots = [None if root is None else seed_dir(root, s) for s in seed_list]
        for r in roots:
            if r is not None:
                precheck_run_dir(r, resume)
        results: dict[int, dict[str, Any]] = {}
        with contextlib.ExitStack() as locks:
            loops = []
            for s, r, run, (env, eval_env) in zip(seed_list, roots, runs, envs, strict=True):
                locks.enter_context(locked_run_dir(r))
                loop = _open_loop(learner, spec, env, eval_env, run, r, checkpoint_every, resume)
                if isinstance(loop, dict):
                    results[s] = loop
                else:
                    loops.append(loop)
            if loops:
                group = SeedGroup(loops, strategy, blocks)
                metrics = group.run(progress=_watched(progress), tensorboard=tensorboard)
                results.update((loop.seed, m) for loop, m in zip(loops, metrics, strict=True))
        return {s: results[s] for s in seed_list}
    finally:
        for env, eval_env in envs:
            env.close()
            eval_env.close()
