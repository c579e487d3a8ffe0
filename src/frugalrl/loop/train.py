"""``train``: run an off-policy agent online, with a run directory, checkpoints and exact resume.

The loop itself is :class:`frugalrl.loop.online.OnlineLoop` (its module doc gives one
env step, the key schedule and how resuming reproduces an uninterrupted run exactly);
this module resolves the agent, its config and the run directory around it.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import jax
import numpy as np

from frugalrl._version import __version__
from frugalrl.core.errors import DamagedFileError, InputError
from frugalrl.core.io import atomic_write_json, read_json, to_jsonable
from frugalrl.core.paths import check_output_dir
from frugalrl.core.progress import interactive
from frugalrl.envs import env_spec, make_env
from frugalrl.envs.make import Float32Observation
from frugalrl.loop import checkpoint as ckpt
from frugalrl.loop.learner import AgentLearner, Learner
from frugalrl.loop.learners import AGENT_NAMES, LEARNERS, LearnerOptions, build_learner
from frugalrl.loop.online import SUMMARY_FILE, OnlineLoop

CONFIG_FILE = "config.json"
TIMING_KEYS = ("wall_s", "env_steps_per_s")
"""Keys of :func:`train`'s result that measure time (not reproducible); all others are."""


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


def _check_positive(name: str, value: Any, minimum: int = 1, maximum: int | None = None) -> int:
    if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < minimum:
        raise InputError(f"{name}: must be an integer >= {minimum}, got {value!r}")
    if maximum is not None and value > maximum:
        raise InputError(f"{name}: must be an integer in [{minimum}, {maximum}], got {value!r}")
    return int(value)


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


def _read_run_config(cfg: Path, flag: str) -> dict[str, Any]:
    """The ``run`` section of a training run's ``config.json``; refuses a damaged one."""
    try:
        header = read_json(cfg)
    except (OSError, ValueError) as err:
        why = err.detail if isinstance(err, DamagedFileError) else err
        raise InputError(
            f"{flag}: {cfg} cannot be read ({why}); the run in {cfg.parent} cannot be "
            "continued: choose another --out"
        ) from None
    run = header.get("run") if isinstance(header, dict) else None
    if not isinstance(run, dict) or header.get("kind") != "train":
        raise InputError(
            f"{flag}: {cfg} is not a frugalrl training config (no 'run' section); "
            "choose another --out"
        )
    return run


def _config_diff(old: dict[str, Any], run: dict[str, Any]) -> list[str]:
    diff = sorted(k for k in set(old) | set(run) if old.get(k) != to_jsonable(run.get(k)))
    if "agent_config" in diff and isinstance(old.get("agent_config"), dict):
        new_cfg = to_jsonable(run["agent_config"])
        fields = sorted(
            f"agent_config.{k}"
            for k in set(old["agent_config"]) | set(new_cfg)
            if old["agent_config"].get(k) != new_cfg.get(k)
        )
        diff = [d for d in diff if d != "agent_config"] + fields
    return diff


def _ours(path: Path) -> bool:
    """Files a run directory holds before its config exists: its lock, a torn temp file."""
    return path.name == ".lock" or (path.name.startswith(".") and path.name.endswith(".tmp"))


def _clean_temp_files(out: Path) -> None:
    # writes cut short by a kill; only called with the run directory's lock held
    for stale in out.glob(".*.tmp"):
        if stale.is_file():
            stale.unlink(missing_ok=True)


def prepare_run_dir(out: Path, run: dict[str, Any], resume: bool) -> bool:
    """Create or reopen the run directory; returns whether a checkpoint should be loaded.

    Called with the directory's lock held (:func:`train`). A run killed before its first
    checkpoint (``config.json`` and nothing to resume from) starts again from step 0 with
    the same arguments, with or without ``resume``; its earlier tables are rewritten.

    Raises:
      InputError: ``out`` holds another run, a damaged ``config.json``, unrelated files,
        or (``resume``) no run at all.
    """
    cfg = out / CONFIG_FILE
    if cfg.is_file():
        flag = "--resume" if resume else "--out"
        old = _read_run_config(cfg, flag)
        same = old == to_jsonable(run)
        started = (out / ckpt.CHECKPOINT_FILE).exists() or (out / SUMMARY_FILE).exists()
        if not started and same:
            _clean_temp_files(out)
            return False
        if not resume:
            raise InputError(
                f"--out: {out} already holds a training run; pass --resume to continue it "
                "or choose another --out"
            )
        if not same:
            raise InputError(
                f"--resume: {out} holds a run with a different config "
                f"({', '.join(_config_diff(old, run))} differ); resume with the same "
                "arguments or choose another --out"
            )
        _clean_temp_files(out)
        return True
    if resume:
        raise InputError(f"--resume: {out} holds no training run to resume")
    if out.exists() and any(not _ours(p) for p in out.iterdir()):
        raise InputError(f"--out: {out} is not empty and is not a frugalrl training run")
    out.mkdir(parents=True, exist_ok=True)
    _clean_temp_files(out)
    atomic_write_json(cfg, {"kind": "train", "version": __version__, "run": run})
    return False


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
    steps, eval_every, eval_episodes, checkpoint_every = _check_schedule(
        steps, eval_every, eval_episodes, checkpoint_every, stop_at_return, out, resume
    )
    seed = _check_positive("seed", seed, 0, MAX_SEED)
    what = _resolve(agent, config, preset, options, overrides, skip_warmup_evals)
    root = check_output_dir(out, "--out") if out is not None else None
    name, env, evaluation_env, owned = resolve_env(env_id, eval_env)
    try:
        learner = what.learner(name, env)
        run = what.run(learner, name, steps, seed, eval_every, eval_episodes, stop_at_return)
        spec = check_fit(learner, env, name)
        if root is not None:
            _precheck(root, resume)  # refuse a foreign folder before the lock writes into it
        with _locked(root):
            loop = _open_loop(
                learner, spec, env, evaluation_env, run, root, checkpoint_every, resume
            )
            if isinstance(loop, dict):
                return loop
            return loop.run(progress=_watched(progress), tensorboard=tensorboard)
    finally:
        for made in owned:
            made.close()


def _check_schedule(
    steps: Any,
    eval_every: Any,
    eval_episodes: Any,
    checkpoint_every: Any,
    stop_at_return: float | None,
    out: Any,
    resume: bool,
) -> tuple[int, int, int, int]:
    steps = _check_positive("steps", steps)
    eval_every = _check_positive("eval_every", eval_every)
    eval_episodes = _check_positive("eval_episodes", eval_episodes)
    checkpoint_every = _check_positive("checkpoint_every", checkpoint_every, 0)
    if stop_at_return is not None and not math.isfinite(float(stop_at_return)):
        raise InputError(f"stop_at_return: must be a finite number, got {stop_at_return!r}")
    if (checkpoint_every or resume) and out is None:
        raise InputError("out: checkpoints and --resume need a run directory (--out)")
    return steps, eval_every, eval_episodes, checkpoint_every


@dataclasses.dataclass(frozen=True)
class _Resolved:
    """What :func:`train` was asked to train: a learner object, a named exploration
    learner (with its options) or an agent (with its config)."""

    agent: Any
    config: Any
    preset_name: str
    options: LearnerOptions | None
    built: bool
    named: bool
    skip_warmup_evals: bool = False

    def learner(self, env_id: str, env: Any) -> Any:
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


def _resolve(
    agent: Any,
    config: Any,
    preset: str | None,
    options: Any,
    overrides: Mapping[str, Any] | None = None,
    skip_warmup_evals: bool = False,
) -> _Resolved:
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
    return _Resolved(agent, config, preset_name, options, built, named, skip_warmup_evals)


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
        finished = _finished_metrics(root / SUMMARY_FILE)
        if finished is not None:
            return finished
    loop = OnlineLoop(learner, spec, env, eval_env, run, root, checkpoint_every)
    if load:
        loop.restore()
    return loop


def check_seeds(seeds: Any, name: str = "seeds") -> list[int]:
    """A seed group's seeds as a list; InputError naming ``name`` unless they are 1 to
    :data:`~frugalrl.loop.seeds.MAX_GROUP` distinct integers in ``[0, MAX_SEED]``."""
    from frugalrl.loop.seeds import MAX_GROUP

    if isinstance(seeds, str | bytes) or not isinstance(seeds, Sequence):
        raise InputError(f"{name}: must be a list of seeds, got {seeds!r}")
    values = [_check_positive(name, s, 0, MAX_SEED) for s in seeds]
    if not values:
        raise InputError(f"{name}: give at least one seed")
    if len(values) > MAX_GROUP:
        raise InputError(f"{name}: at most {MAX_GROUP} seeds in one process, got {len(values)}")
    repeated = sorted({s for s in values if values.count(s) > 1})
    if repeated:
        raise InputError(f"{name}: each seed once, got {', '.join(map(str, repeated))} twice")
    return values


def seed_dir(out: str | Path, seed: int) -> Path:
    """The run directory of ``seed`` in a seed group's ``out``: ``out/seed<seed>``."""
    return Path(out) / f"seed{seed}"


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
) -> dict[int, dict[str, Any]]:
    """:func:`train` for several seeds in one process, in lock-step (a seed group).

    Every argument but ``seeds`` and ``strategy`` is :func:`train`'s. Seed ``s`` writes
    ``out/seed<s>/``, the run directory :func:`train` with ``seed=s`` writes (same files,
    same ``config.json``), and checkpoints at the same steps as every other seed;
    ``resume`` continues every seed from its own checkpoint. ``strategy`` chooses how
    the learners run (:mod:`frugalrl.loop.seeds`): ``"calls"`` gives each seed exactly
    the numbers of ``train(..., seed=s)``, ``"vmap"`` (agents only) the same within
    :data:`~frugalrl.loop.seeds.VMAP_RTOL`; ``"auto"`` picks ``"calls"`` on the CPU.
    The progress bar (on by default, shown as :func:`train` shows it) counts the env
    steps of the whole group.

    Returns:
      Each seed's :func:`train` metrics, by seed (in the order given).

    Raises:
      InputError: as :func:`train`; seeds that are not 1 to 64 distinct integers in
        ``[0, 2**31 - 1]``; an ``out`` holding a single-seed run; an unknown strategy or
        ``"vmap"`` for a learner that is not an agent.
    """
    from frugalrl.loop.seeds import SeedGroup, agents_only, resolve_strategy

    if not isinstance(env_id, str):
        raise InputError(
            "env_id: a seed group makes one environment per seed: give an environment id"
        )
    steps, eval_every, eval_episodes, checkpoint_every = _check_schedule(
        steps, eval_every, eval_episodes, checkpoint_every, stop_at_return, out, resume
    )
    seed_list = check_seeds(seeds)
    if strategy not in ("auto", "calls", "vmap"):
        resolve_strategy(strategy, [])  # the one message for an unknown strategy
    what = _resolve(agent, config, preset, options, overrides, skip_warmup_evals)
    if strategy == "vmap" and (what.named or (what.built and not isinstance(agent, AgentLearner))):
        name = str(agent) if what.named else agent.name  # refused before any env is built
        raise InputError(f"--strategy: vmap {agents_only(name)}; use calls")
    root = check_output_dir(out, "--out") if out is not None else None
    if root is not None:
        _precheck_group(root, seed_list, resume)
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
                _precheck(r, resume)
        results: dict[int, dict[str, Any]] = {}
        with contextlib.ExitStack() as locks:
            loops = []
            for s, r, run, (env, eval_env) in zip(seed_list, roots, runs, envs, strict=True):
                locks.enter_context(_locked(r))
                loop = _open_loop(learner, spec, env, eval_env, run, r, checkpoint_every, resume)
                if isinstance(loop, dict):
                    results[s] = loop
                else:
                    loops.append(loop)
            if loops:
                group = SeedGroup(loops, strategy)
                metrics = group.run(progress=_watched(progress), tensorboard=tensorboard)
                results.update((loop.seed, m) for loop, m in zip(loops, metrics, strict=True))
        return {s: results[s] for s in seed_list}
    finally:
        for env, eval_env in envs:
            env.close()
            eval_env.close()


def _precheck_group(root: Path, seeds: list[int], resume: bool) -> None:
    """Refuse a group ``out`` that holds a single-seed run or unrelated files."""
    if (root / CONFIG_FILE).is_file():
        raise InputError(
            f"--out: {root} holds a single-seed training run; a seed group writes one "
            "sub-folder per seed: choose another --out"
        )
    if resume and not any(seed_dir(root, s).is_dir() for s in seeds):
        raise InputError(f"--resume: {root} holds no seed group to resume")
    foreign = [
        p for p in _entries(root)
        if not (p.is_dir() and p.name.startswith("seed") and p.name[4:].isdigit()) and not _ours(p)
    ]  # fmt: skip
    if foreign:
        raise InputError(
            f"--out: {root} is not empty and is not a frugalrl seed group ({foreign[0].name})"
        )


def _precheck(root: Path, resume: bool) -> None:
    """:func:`prepare_run_dir`'s refusals that need no lock (it checks again under it)."""
    if (root / CONFIG_FILE).is_file():
        return
    if resume:
        raise InputError(f"--resume: {root} holds no training run to resume")
    if any(not _ours(p) for p in _entries(root)):
        raise InputError(f"--out: {root} is not empty and is not a frugalrl training run")


def _entries(root: Path) -> list[Path]:
    return list(root.iterdir()) if root.is_dir() else []


def _locked(root: Path | None) -> contextlib.AbstractContextManager[None]:
    """The run directory's advisory lock for the run's life (nothing without a directory).

    A second process on the same directory is refused with the holder's PID; the kernel
    drops the lock when its holder dies, so a killed run never blocks the next one.
    """
    if root is None:
        return contextlib.nullcontext()
    from frugalrl.runner.rundir import locked

    return locked(root, arg="--out")


def _finished_metrics(path: Path) -> dict[str, Any] | None:
    """A finished run's metrics; ``None`` when ``summary.json`` is damaged (the final
    checkpoint is then restored and the summary written again)."""
    try:
        metrics = read_json(path).get("metrics")
    except (OSError, ValueError, AttributeError):
        return None
    return dict(metrics) if isinstance(metrics, dict) else None


def config_from_dict(agent: Any, fields: Mapping[str, Any]) -> Any:
    """Rebuild an agent config from its ``config.json`` form (lists become tuples again)."""
    cls = type(agent.presets["default"])
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name in fields:
            value = fields[f.name]
            kwargs[f.name] = tuple(value) if isinstance(value, list) else value
    return cls(**kwargs)


def load_trained_agent(out: str | Path) -> tuple[Any, Any, Any]:
    """The agent, its config and its state from a training run directory's checkpoint.

    Args:
      out: a directory written by :func:`train` (or ``frugalrl train``).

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
