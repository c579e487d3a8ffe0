"""The online training loop: act, step, store, update; evaluate; checkpoint; resume exactly.

One environment step ``t`` (0-based) of :func:`train`:

1. action: uniform random for ``t < warmup_steps`` (drawn from the step's JAX key), else
   ``agent.act(state, obs, key, deterministic=False)``; continuous actions are clipped to
   ``[-1, 1]``;
2. ``env.step``; a non-finite observation or reward stops the run with an error naming
   the step; the transition goes to the replay buffer with ``terminated`` and
   ``truncated`` kept apart (a time-limit end still bootstraps);
3. once ``t + 1 >= warmup_steps`` (and the buffer holds a batch): ``updates_per_step``
   gradient steps fused in one ``agent.update_many`` call on a ``(U, B)`` batch;
4. every ``eval_every`` steps (and at the end): deterministic evaluation over
   ``eval_episodes`` episodes on a separate environment; one row of ``metrics.csv``;
5. every ``checkpoint_every`` steps: an atomic checkpoint.

**Randomness is a function of (seed, counters) only**, which is what makes resume exact:
the keys of step ``t`` are ``split(fold_in(fold_in(PRNGKey(seed), 1), t), 3)`` (act,
sample, update); training episode ``k`` resets with ``episode_seed(seed, TRAIN, k)`` and
evaluation episode ``j`` with ``episode_seed(seed, EVAL, j)``. A checkpoint (at any step,
mid-episode included) stores the agent state (parameters, targets, optimiser states,
counters), the replay buffer, the loop counters, the metric rows so far and the actions
taken since the current episode's reset. Resuming re-creates the environment, resets it
with the episode's seed and replays those actions, then checks that the observation
reached is bit-identical to the one saved (a non-deterministic environment is reported,
not silently resumed). From there every input of every step is the same as in the
uninterrupted run, so the final metrics are exactly equal (same machine, same versions).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import jax
import numpy as np

from frugalrl._version import __version__
from frugalrl.core.distributions import uniform_action
from frugalrl.core.errors import DamagedFileError, InputError
from frugalrl.core.io import atomic_write_json, read_json, to_jsonable
from frugalrl.core.paths import check_output_dir
from frugalrl.core.replay import ReplayBuffer
from frugalrl.envs import env_spec, make_env
from frugalrl.loop import checkpoint as ckpt
from frugalrl.loop import outputs
from frugalrl.loop.evaluate import TRAIN, check_finite, episode_seed, evaluate

CONFIG_FILE = "config.json"
SUMMARY_FILE = "summary.json"
KEY_CHUNK = 1024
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


def config_hash(run: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of a run config."""
    return hashlib.sha256(json.dumps(to_jsonable(run), sort_keys=True).encode()).hexdigest()


def check_fit(agent: Any, env: Any, env_id: str) -> Any:
    """The env's :class:`EnvSpec`; raises InputError naming ``agent`` if it cannot act there."""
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


@jax.jit
def _key_table(base: jax.Array, steps: jax.Array) -> jax.Array:
    return jax.vmap(lambda t: jax.random.split(jax.random.fold_in(base, t), 3))(steps)


class StepKeys:
    """``keys(t)``: the three keys ``split(fold_in(base, t), 3)`` of step ``t`` (act, sample,
    update), computed ``KEY_CHUNK`` steps at a time as one numpy table; shared by every
    online loop (TD3/SAC/DDQN here, DynE-TD3 per plan, pixel TD3)."""

    def __init__(self, base: jax.Array) -> None:
        self._base = base
        self._start = -1
        self._table = np.zeros((0, 3, 2), np.uint32)

    def __call__(self, t: int) -> np.ndarray:
        if not self._start <= t < self._start + len(self._table):
            self._start = t
            steps = np.arange(t, t + KEY_CHUNK, dtype=np.uint32)
            self._table = np.asarray(_key_table(self._base, steps))
        return self._table[t - self._start]


def _env_action(action: np.ndarray, discrete: bool) -> Any:
    return int(action) if discrete else np.clip(action, -1.0, 1.0).astype(np.float32)


def train(
    agent: Any,
    config: Any = None,
    env_id: str = "Pendulum-v1",
    steps: int = 10_000,
    seed: int = 0,
    out: str | Path | None = None,
    eval_every: int = 5000,
    eval_episodes: int = 10,
    checkpoint_every: int = 0,
    resume: bool = False,
    progress: bool = False,
    *,
    preset: str | None = None,
    tensorboard: bool = True,
    stop_at_return: float | None = None,
) -> dict[str, Any]:
    """Train an off-policy agent online; optionally write a run directory and checkpoints.

    Args:
      agent: ``"sac"``, ``"td3"``, ``"ddqn"`` or an ``Agent`` (``frugalrl.agents``).
      config: the agent's config; ``None`` uses ``preset`` (default ``"default"``).
      env_id: Gymnasium id or ``"dmc:DOMAIN-TASK"`` (:func:`frugalrl.envs.make_env`).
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
      progress: show a progress bar with env-steps/s.
      preset: name of one of ``agent.presets`` (when ``config`` is ``None``).
      tensorboard: also log evaluation rows to ``out/tb`` when ``tensorboardX`` is installed.
      stop_at_return: stop at the first evaluation whose mean return is at least this
        (``None``: always run ``steps``); ``steps`` in the result says where it stopped.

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
    agent = resolve_agent(agent)
    config, preset_name = resolve_config(agent, config, preset)
    steps = _check_positive("steps", steps)
    eval_every = _check_positive("eval_every", eval_every)
    eval_episodes = _check_positive("eval_episodes", eval_episodes)
    checkpoint_every = _check_positive("checkpoint_every", checkpoint_every, 0)
    seed = _check_positive("seed", seed, 0, MAX_SEED)
    if stop_at_return is not None and not math.isfinite(float(stop_at_return)):
        raise InputError(f"stop_at_return: must be a finite number, got {stop_at_return!r}")
    if (checkpoint_every or resume) and out is None:
        raise InputError("out: checkpoints and --resume need a run directory (--out)")
    root = check_output_dir(out, "--out") if out is not None else None
    run = run_config(
        agent, config, preset_name, env_id, steps, seed, eval_every, eval_episodes, stop_at_return
    )
    env = make_env(env_id)
    eval_env = make_env(env_id)
    try:
        spec = check_fit(agent, env, env_id)
        if root is not None:
            _precheck(root, resume)  # refuse a foreign folder before the lock writes into it
        with _locked(root):
            load = root is not None and prepare_run_dir(root, run, resume)
            if load and root is not None and (root / SUMMARY_FILE).is_file():
                finished = _finished_metrics(root / SUMMARY_FILE)
                if finished is not None:
                    return finished
            loop = TrainLoop(agent, config, spec, env, eval_env, run, root, checkpoint_every)
            if load:
                loop.restore()
            return loop.run(progress=progress, tensorboard=tensorboard)
    finally:
        env.close()
        eval_env.close()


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


class TrainLoop:
    """The mutable edge of a training run (env, buffer, counters); see :func:`train`."""

    def __init__(
        self,
        agent: Any,
        config: Any,
        spec: Any,
        env: Any,
        eval_env: Any,
        run: dict[str, Any],
        root: Path | None,
        checkpoint_every: int,
        on_evaluate: Callable[[TrainLoop, dict[str, Any]], None] | None = None,
    ) -> None:
        self.agent, self.config, self.spec = agent, config, spec
        self.env, self.eval_env, self.run_cfg, self.root = env, eval_env, run, root
        self.seed, self.steps = int(run["seed"]), int(run["steps"])
        self.env_id = str(run["env"])
        self.checkpoint_every = checkpoint_every
        self.on_evaluate = on_evaluate  # called after each evaluation with (loop, row)
        base = jax.random.PRNGKey(self.seed)
        self.keys = StepKeys(jax.random.fold_in(base, 1))
        self.eval_key = jax.random.fold_in(base, 2)
        self.state = agent.init(jax.random.fold_in(base, 0), spec, config)
        capacity = max(1, min(int(config.buffer_size), self.steps))
        self.buffer = ReplayBuffer.for_spec(spec, capacity)
        self.t = 0
        self.stopped = False
        self.episode = 0
        self.updates = 0
        self.ep_return = 0.0
        self.ep_actions: list[np.ndarray] = []
        self.episodes: list[dict[str, Any]] = []
        self.evals: list[dict[str, Any]] = []
        self.last_info: dict[str, float] = {}
        self.wall_s = 0.0
        self._info: Any = {}
        self._info_fresh = False
        self.obs, _ = env.reset(seed=episode_seed(self.seed, TRAIN, 0))

    # -- checkpointing ---------------------------------------------------------------
    def _meta(self) -> dict[str, Any]:
        return {
            "config_hash": config_hash(self.run_cfg),
            "t": self.t,
            "stopped": self.stopped,
            "episode": self.episode,
            "updates": self.updates,
            "ep_return": self.ep_return,
            "episodes": self.episodes,
            "evals": self.evals,
            "last_info": self.last_info,
            "wall_s": self.wall_s,
        }

    def save(self) -> None:
        """Write the checkpoint (atomic)."""
        assert self.root is not None
        shape = (len(self.ep_actions), *self.buffer.action_shape)
        actions = (
            np.stack(self.ep_actions) if self.ep_actions else np.zeros(shape, np.float32)
        ).astype(self.buffer.action_dtype)
        ckpt.save_checkpoint(
            self.root / ckpt.CHECKPOINT_FILE,
            self.state,
            self.buffer.state_dict(),
            {"obs": self.obs, "ep_actions": actions},
            self._meta(),
        )

    def restore(self) -> None:
        """Load the checkpoint and rebuild the environment by replaying the episode."""
        assert self.root is not None
        path = self.root / ckpt.CHECKPOINT_FILE
        c = ckpt.load_checkpoint(path)
        m = c.meta
        if m.get("config_hash") != config_hash(self.run_cfg):
            raise InputError(
                f"--resume: the checkpoint in {self.root} was written by a different config"
            )
        try:
            self.state = ckpt.restore_agent_state(self.state, c.agent_leaves)
            self.buffer.load_state_dict(c.buffer)
            self.t, self.episode, self.updates = int(m["t"]), int(m["episode"]), int(m["updates"])
            self.stopped = bool(m.get("stopped", False))
            self.ep_return = float(m["ep_return"])
            self.episodes, self.evals = list(m["episodes"]), list(m["evals"])
            self.last_info = {k: float(v) for k, v in m["last_info"].items()}
            self.wall_s = float(m["wall_s"])
            actions = c.arrays["ep_actions"]
            if not 0 <= self.t <= self.steps or len(actions) > self.t:
                raise ValueError(f"step {self.t} and {len(actions)} episode actions")
        except InputError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise InputError(
                f"--resume: {path} is damaged ({ckpt.describe(err)}); cannot resume from it: "
                "delete it to restart the run from step 0, or choose another --out"
            ) from None
        obs, _ = self.env.reset(seed=episode_seed(self.seed, TRAIN, self.episode))
        self.ep_actions = [a.copy() for a in actions]
        for action in self.ep_actions:
            obs, *_ = self.env.step(_env_action(action, self.spec.discrete))
        if not np.array_equal(obs, c.arrays["obs"]):
            raise InputError(
                f"--resume: {self.env_id} did not reproduce its state from the episode seed "
                "and actions (the environment is not deterministic); cannot resume exactly"
            )
        self.obs = obs

    # -- the loop --------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """All ``steps`` taken, or an evaluation reached ``stop_at_return``."""
        return self.stopped or self.t >= self.steps

    def _act(self, key: np.ndarray) -> np.ndarray:
        if self.t < int(self.config.warmup_steps):
            return uniform_action(self.spec, key)
        return np.asarray(self.agent.act(self.state, self.obs, key, False))

    def step(self) -> None:
        """One environment step (act, env.step, store) and, after warm-up, its updates."""
        k_act, k_sample, k_update = self.keys(self.t)
        action = self._act(k_act)
        env_action = _env_action(action, self.spec.discrete)
        next_obs, reward, terminated, truncated, _ = self.env.step(env_action)
        check_finite(next_obs, reward, step=self.t, env_id=self.env_id)
        stored = np.asarray(env_action, self.buffer.action_dtype)
        self.buffer.add(self.obs, stored, reward, next_obs, terminated, truncated)
        self.ep_actions.append(stored)
        self.ep_return += float(reward)
        self.t += 1
        if terminated or truncated:
            self.episodes.append(
                {
                    "episode": self.episode,
                    "step": self.t,
                    "return": self.ep_return,
                    "length": len(self.ep_actions),
                }
            )
            self.episode += 1
            self.ep_return, self.ep_actions = 0.0, []
            next_obs, _ = self.env.reset(seed=episode_seed(self.seed, TRAIN, self.episode))
        self.obs = next_obs
        batch = int(self.config.batch_size)
        if self.t >= int(self.config.warmup_steps) and len(self.buffer) >= min(batch, self.steps):
            u = int(self.config.updates_per_step)
            sample = self.buffer.sample_many(k_sample, u, batch)
            self.state, self._info = self.agent.update_many(self.state, sample, k_update)
            self.updates += u
            self._info_fresh = True

    def _evaluate(self) -> dict[str, Any]:
        key = self.eval_key

        def act(state: Any, obs: np.ndarray) -> Any:
            return self.agent.act(state, obs, key, True)

        result = evaluate(
            act,
            self.state,
            self.eval_env,
            episodes=int(self.run_cfg["eval_episodes"]),
            seed=self.seed,
            env_id=self.env_id,
        )
        if self._info_fresh:
            self.last_info = {k: float(v) for k, v in jax.device_get(self._info).items()}
            self._info_fresh = False
        last_eval = self.evals[-1]["step"] if self.evals else 0
        recent = [e["return"] for e in self.episodes if e["step"] > last_eval]
        row = {
            "step": self.t,
            "episodes": self.episode,
            "updates": self.updates,
            **result.summary(),
            "train_return": float(np.mean(recent)) if recent else math.nan,
            **{f"train/{k}": v for k, v in sorted(self.last_info.items())},
        }
        self.evals.append(row)
        return row

    def run(self, *, progress: bool, tensorboard: bool) -> dict[str, Any]:
        """Train until ``steps`` env steps, evaluating and checkpointing on the way."""
        writer = outputs.tensorboard_writer(self.root) if tensorboard and self.root else None
        eval_every = int(self.run_cfg["eval_every"])
        stop_at = self.run_cfg.get("stop_at_return")
        bar = outputs.ProgressBar(self.steps, self.t, enabled=progress, title=self.run_cfg["agent"])
        try:
            start = time.perf_counter()
            while not self.finished:
                self.step()
                bar.advance(self.t)
                if self.t % eval_every == 0 or self.t == self.steps:
                    row = self._evaluate()
                    if self.on_evaluate is not None:
                        self.on_evaluate(self, row)
                    bar.set_eval(row["eval_return"])
                    if self.root is not None:
                        outputs.write_tables(self.root, self.evals, self.episodes)
                    if writer is not None:
                        outputs.log_tensorboard(writer, row)
                    if stop_at is not None and row["eval_return"] >= float(stop_at):
                        self.stopped = True
                at_checkpoint = self.checkpoint_every and self.t % self.checkpoint_every == 0
                if self.root is not None and (at_checkpoint or self.finished):
                    now = time.perf_counter()
                    self.wall_s += now - start
                    start = now
                    self.save()
            self.wall_s += time.perf_counter() - start
        finally:
            bar.close()
            if writer is not None:
                writer.close()
        metrics = self.metrics()
        if self.root is not None:
            atomic_write_json(self.root / SUMMARY_FILE, {"metrics": metrics})
            outputs.write_report(self.root, self.run_cfg, self.evals, self.episodes, metrics)
        return metrics

    def metrics(self) -> dict[str, Any]:
        """The flat result of the run (see :func:`train`)."""
        evals = self.evals
        returns = [e["eval_return"] for e in evals]
        last_train = [e["return"] for e in self.episodes[-10:]]
        return {
            "steps": self.t,
            "stopped_early": self.stopped,
            "episodes": self.episode,
            "updates": self.updates,
            "final_eval_return": returns[-1] if returns else math.nan,
            "best_eval_return": max(returns) if returns else math.nan,
            "final_train_return": float(np.mean(last_train)) if last_train else math.nan,
            "eval_step": [e["step"] for e in evals],
            "eval_return": returns,
            "eval_return_std": [e["eval_return_std"] for e in evals],
            **{f"train/{k}": v for k, v in sorted(self.last_info.items())},
            "wall_s": self.wall_s,
            "env_steps_per_s": self.t / self.wall_s if self.wall_s > 0 else math.nan,
        }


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

    Raises:
      InputError: ``out`` is not a training run or has no checkpoint.
    """
    root = Path(out)
    if not (root / CONFIG_FILE).is_file():
        raise InputError(f"out: {root} is not a frugalrl training run (no {CONFIG_FILE})")
    run = read_json(root / CONFIG_FILE)["run"]
    agent = resolve_agent(run["agent"])
    config = config_from_dict(agent, run["agent_config"])
    env = make_env(run["env"])
    try:
        spec = env_spec(env)
    finally:
        env.close()
    template = agent.init(jax.random.PRNGKey(0), spec, config)
    c = ckpt.load_checkpoint(root / ckpt.CHECKPOINT_FILE)
    return agent, config, ckpt.restore_agent_state(template, c.agent_leaves)
