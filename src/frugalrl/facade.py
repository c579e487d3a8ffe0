"""One object per online agent, in the shape Stable-Baselines3 and d3rlpy users know.

``frugalrl.SAC(env, **overrides).learn(steps).predict(obs)``; likewise :class:`TD3`,
:class:`DDQN`, :class:`DEEP` and :class:`BBE` (``task="sac"`` or ``"ddqn"``) and
:class:`SAC2Q`. Each is a
thin shell over the functional core: the agent's config is its preset with the given
fields replaced (:mod:`frugalrl.loop.overrides` checks them), training is the one online
loop :func:`frugalrl.loop.train` runs (:class:`~frugalrl.loop.online.OnlineLoop`, the same
run config, run folder and exact resume), and the agent object keeps that loop between
:meth:`OnlineAgent.learn` calls, so a second call continues the same run.

What is saved:

- :meth:`OnlineAgent.save` writes the policy only (the acting network's parameters, the
  agent's config and the spaces) to one small ``.npz`` file; :meth:`OnlineAgent.load`
  gives an agent that predicts exactly as the saved one and cannot train further.
- :meth:`OnlineAgent.save_checkpoint` writes a run folder (``config.json`` and the
  loop's ``checkpoint.npz``: parameters, optimiser states, replay, counters);
  :meth:`OnlineAgent.resume` continues it; ``learn(..., out=DIR)`` writes one as it
  trains, as :func:`frugalrl.loop.train` does.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import jax
import numpy as np

from frugalrl._version import __version__
from frugalrl.core.errors import InputError
from frugalrl.core.io import atomic_write_json
from frugalrl.core.types import EnvSpec
from frugalrl.loop import checkpoint as ckpt
from frugalrl.loop.environments import check_fit, resolve_env
from frugalrl.loop.resolve import MAX_SEED, check_integer, check_schedule, resolve_run
from frugalrl.loop.run_config import config_from_dict
from frugalrl.loop.run_folder import (
    CONFIG_FILE,
    finished_metrics,
    locked_run_dir,
    precheck_run_dir,
    prepare_run_dir,
    read_run_config,
)

A = TypeVar("A", bound="OnlineAgent")

POLICY_FORMAT = "frugalrl-policy/1"
_POLICY_FIELD = {"sac": "actor", "td3": "actor", "ddqn": "q"}
"""The field of each agent's state that its ``act`` reads (all it needs to act)."""
_PREDICT_KEY = 5
"""``fold_in(PRNGKey(seed), 5)`` starts :meth:`OnlineAgent.predict`'s stochastic keys
(the loop uses 0 to 3)."""


_FLAGS = (("--set: ", ""), ("--set ", ""), ("--explore-preset:", "explore_preset:"),
          ("--preset:", "preset:"))  # fmt: skip


def _python_message(err: InputError) -> InputError:
    """An error in the words of a Python call (``hidden: ...``, not ``--set hidden``)."""
    text = str(err)
    for flag, arg in _FLAGS:
        if text.startswith(flag):
            text = arg + text[len(flag) :]
            break
    return InputError(text)


def _check_fields(overrides: Mapping[str, Any], cls: type, what: str) -> None:
    """Refuse a key that is not a field of ``cls``, naming it and its close matches."""
    fields = [f.name for f in dataclasses.fields(cls) if f.init]
    for key in overrides:
        if key not in fields:
            close = difflib.get_close_matches(key, fields, n=3, cutoff=0.6)
            hint = f"close matches: {', '.join(close)}" if close else f"known: {', '.join(fields)}"
            raise InputError(f"{key}: {what} has no hyperparameter {key!r}; {hint}")


def _space_doc(space: Any) -> dict[str, Any]:
    """The JSON form of an observation or action space (what :meth:`predict` needs)."""
    from gymnasium import spaces

    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.Box):
        doc: dict[str, Any] = {
            "type": "Box",
            "shape": list(space.shape),
            "dtype": np.dtype(space.dtype).name,
        }
        if np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)):
            doc["low"] = np.asarray(space.low, np.float64).ravel().tolist()
            doc["high"] = np.asarray(space.high, np.float64).ravel().tolist()
        return doc
    return {"type": type(space).__name__, "flat_dim": int(spaces.flatdim(space))}


def _raw_spaces(env: Any) -> tuple[Any, Any]:
    """The observation and action spaces of the environment inside the wrappers
    :func:`~frugalrl.loop.environments.resolve_env` (or ``make_env``) added: what a user's own
    environment gives and takes."""
    import gymnasium
    from gymnasium.wrappers import FlattenObservation, RescaleAction

    from frugalrl.envs.make import Float32Observation

    e, act = env, env.action_space
    if isinstance(e, RescaleAction):
        act, e = e.env.action_space, e.env
    if isinstance(e, Float32Observation):
        e = e.env
    if isinstance(e, FlattenObservation):
        e = e.env
    assert isinstance(e, gymnasium.Env)
    return e.observation_space, act


class OnlineAgent:
    """An online off-policy agent: construct with an env, :meth:`learn`, :meth:`predict`,
    :meth:`save` / :meth:`load` the policy, :meth:`save_checkpoint` / :meth:`resume` the
    whole training state. Use :class:`SAC`, :class:`TD3`, :class:`DDQN`, :class:`DEEP` or
    :class:`BBE`.
    """

    kind: ClassVar[str] = ""
    """The class's name in messages (``SAC``)."""
    _spaces: dict[str, Any]
    """A loaded policy's recorded spaces (a trained agent reads its env's)."""

    # -- construction ----------------------------------------------------------------
    def _setup(
        self,
        env: Any,
        eval_env: Any,
        learner: str,
        preset: str,
        overrides: Mapping[str, Any],
        options: Any,
    ) -> None:
        """Resolve the env, the config (overrides checked) and the learner now, so that a
        bad argument fails here rather than at :meth:`learn`."""
        try:
            self._what = resolve_run(
                learner, None, None if options is not None else preset, options, overrides
            )
        except InputError as err:
            raise _python_message(err) from None
        self._env_name, self._env, self._eval_env, self._owned = resolve_env(env, eval_env)
        try:
            try:
                self._learner = self._what.learner(self._env_name, self._env)
            except InputError as err:
                raise _python_message(err) from None
            self._spec = check_fit(self._learner, self._env, self._env_name)
        except BaseException:
            self.close()
            raise
        self._obs_space, self._action_space = _raw_spaces(self._env)
        self._task_agent, self._task_config = _task_of(self._learner)
        self._loop: Any = None
        self._loaded_state: Any = None
        self._root: Path | None = None
        self._seed: int | None = None
        self._predict_calls = 0
        self.metrics: dict[str, Any] | None = None
        """The metrics of the last :meth:`learn` (as :func:`frugalrl.loop.train` returns)."""

    # -- training --------------------------------------------------------------------
    def learn(
        self: A,
        total_steps: int,
        *,
        progress: bool = True,
        eval_every: int | None = None,
        eval_episodes: int = 10,
        out: str | os.PathLike[str] | None = None,
        seed: int | None = None,
        checkpoint_every: int = 0,
        resume: bool = False,
        tensorboard: bool = False,
    ) -> A:
        """Train for ``total_steps`` environment steps; returns ``self``.

        The first call starts the run (:func:`frugalrl.loop.train` with the same
        arguments gives the same numbers and run folder). A later call continues it for
        ``total_steps`` more steps: same parameters, optimiser states, replay, episode
        in progress and key schedule, so ``learn(a)`` then ``learn(b)`` ends in the state
        ``learn(a + b)`` does (the replay grows to its capacity as an ``a + b`` run's
        would); the only difference is the extra evaluation at step ``a``.

        Args:
          total_steps: environment steps to take in this call.
          progress: show a progress bar with env-steps/s.
          eval_every: evaluate the deterministic policy every this many steps (``None``:
            only after the last step).
          eval_episodes: episodes per evaluation.
          out: run folder (first call only; later calls keep writing into it, its
            ``config.json`` then records the longer budget).
          seed: seeds initialisation, every key and every episode's reset (first call;
            ``None``: 0); a later call accepts only the same seed.
          checkpoint_every: checkpoint into ``out`` every this many steps (0: at the end).
          resume: continue the run in ``out`` (first call, same arguments).
          tensorboard: also log to ``out/tb`` when ``tensorboardX`` is installed.

        Raises:
          InputError: naming the argument (bad counts, ``out`` or ``resume`` on a later
            call, another seed), and as :func:`frugalrl.loop.train`.
        """
        from frugalrl.core.paths import check_output_dir

        if self._loaded_state is not None:
            raise InputError(
                f"agent: this {self.kind} was loaded from a policy file and only predicts; "
                f"to keep training, resume a checkpoint ({self.kind}.resume(folder))"
            )
        first = self._loop is None
        done = 0 if first else int(self._loop.t)
        budget = done + check_integer("total_steps", total_steps)
        every = budget if eval_every is None else check_integer("eval_every", eval_every)
        if first:
            if resume and out is None:
                raise InputError("resume: give the run folder to continue as out")
            seed = check_integer("seed", 0 if seed is None else seed, 0, MAX_SEED)
            root = check_output_dir(out, "out") if out is not None else None
        else:
            self._check_continuation(out, seed, resume)
            root = self._root
        check_schedule(budget, every, eval_episodes, checkpoint_every, None, root, False)
        if first and root is not None:
            precheck_run_dir(root, resume)  # refuse a foreign folder before the lock writes into it
        with locked_run_dir(root):
            if first:
                assert seed is not None
                self._start(budget, every, int(eval_episodes), root, seed, resume)
            else:
                self._extend(budget, every, int(eval_episodes))
                if root is not None:
                    self._write_config()
            loop = self._loop
            loop.checkpoint_every = int(checkpoint_every)
            if loop.finished:  # a finished run resumed: nothing left to train
                self.metrics = loop.metrics() if self._summary_ok() else loop.finish()
            else:
                from frugalrl.core.progress import interactive

                # a bar only where someone watches (a terminal or a notebook), as train's
                shown = bool(progress) and interactive()
                self.metrics = loop.run(progress=shown, tensorboard=tensorboard)
        return self

    def _start(
        self, steps: int, eval_every: int, eval_episodes: int, root: Path | None, seed: int,
        resume: bool,
    ) -> None:  # fmt: skip
        """With the run folder's lock held: the loop, restored when resuming."""
        from frugalrl.loop.online import OnlineLoop

        run = self._what.run(
            self._learner, self._env_name, steps, seed, eval_every, eval_episodes, None
        )
        load = root is not None and prepare_run_dir(root, run, resume)
        loop = OnlineLoop(self._learner, self._spec, self._env, self._eval_env, run, root, 0)
        if load:
            loop.restore()
        self._loop, self._root, self._seed = loop, root, seed

    def _check_continuation(self, out: Any, seed: Any, resume: bool) -> None:
        if resume:
            raise InputError("resume: only the first learn call continues a run folder")
        if out is not None and (self._root is None or Path(out).resolve() != self._root.resolve()):
            where = f"writes into {self._root}" if self._root is not None else "has no run folder"
            raise InputError(
                f"out: this agent's run {where}; give out on the first learn call, or copy "
                "its state with save_checkpoint(folder)"
            )
        if seed is not None and seed != self._seed:
            raise InputError(f"seed: this agent's run has seed {self._seed}, got {seed!r}")

    def _extend(self, steps: int, eval_every: int, eval_episodes: int) -> None:
        """Give the loop a longer budget; the replay grows to what a run of ``steps``
        steps would have (its rows stay where they are)."""
        from frugalrl.core.replay import ReplayBuffer

        loop = self._loop
        run = dict(loop.run_cfg, steps=steps, eval_every=eval_every, eval_episodes=eval_episodes)
        size = int(run.get("buffer_size", loop.learner.buffer_size))
        capacity = max(1, min(size, steps))
        if capacity != loop.buffer.capacity:
            state = loop.buffer.state_dict()
            # the smaller buffer was capped at the earlier budget, so it never wrapped:
            # the next row goes after the last, as in one longer run
            assert state["added"] == state["size"] == loop.buffer.capacity
            state.update(capacity=capacity, pointer=state["size"])
            bigger = ReplayBuffer.for_spec(loop.spec, capacity)
            bigger.load_state_dict(state)
            loop.buffer = bigger
        loop.run_cfg, loop.steps, loop.eval_every = run, steps, eval_every

    def _write_config(self) -> None:
        """The run folder's ``config.json`` for the longer budget, and a checkpoint that
        matches it (a kill before the next one resumes from here)."""
        assert self._root is not None
        doc = {"kind": "train", "version": __version__, "run": self._loop.run_cfg}
        atomic_write_json(self._root / CONFIG_FILE, doc)
        self._loop.save()

    def _summary_ok(self) -> bool:
        from frugalrl.loop.online import SUMMARY_FILE

        root = self._root
        return root is not None and finished_metrics(root / SUMMARY_FILE) is not None

    # -- acting ----------------------------------------------------------------------
    @property
    def _state(self) -> Any:
        if self._loaded_state is not None:
            return self._loaded_state
        if self._loop is None:
            raise InputError(f"agent: this {self.kind} has not been trained; call learn() first")
        return _task_state(self._loop.learner, self._loop.state)

    def predict(self, obs: Any, deterministic: bool = True) -> np.ndarray:
        """The policy's action for one observation or a batch (numpy in, numpy out).

        Args:
          obs: an observation of the environment's own observation space, or a batch of
            them stacked on a leading axis (Box spaces); ``(B, flat_dim)`` for others.
          deterministic: the evaluated policy (SAC: ``tanh`` of the mean; TD3: ``pi(s)``;
            DDQN: ``argmax Q``; DEEP and BBE: their task agent's); ``False``: a sample of
            the task agent's exploration policy (keys drawn in turn from the seed).

        Returns:
          Actions in the environment's own action space (continuous ones rescaled from
          ``[-1, 1]`` to its bounds, as ``env.step`` takes them): ``(action_dim,)`` or
          ``(B, action_dim)`` in the space's dtype; discrete ones int64, ``()`` or ``(B,)``.

        Raises:
          InputError: an untrained agent, or ``obs`` of the wrong shape (names ``obs``).
        """
        state = self._state
        x, single = self._flat_obs(obs)
        key = jax.random.fold_in(jax.random.PRNGKey(self._seed or 0), _PREDICT_KEY)
        if not deterministic:
            key = jax.random.fold_in(key, self._predict_calls)
            self._predict_calls += 1
        action = np.asarray(self._task_agent.act(state, x, key, bool(deterministic)))
        action = action[0] if single else action
        if self._spec.discrete:
            return np.asarray(action, np.int64)
        return self._rescale(action)

    def _flat_obs(self, obs: Any) -> tuple[np.ndarray, bool]:
        """``obs`` as a ``(B, obs_dim)`` float32 batch, and whether it was one observation."""
        doc = self._obs_doc()
        dim = self._spec.obs_dim
        if doc["type"] == "Discrete":
            idx = np.asarray(obs)
            if not np.issubdtype(idx.dtype, np.integer) or idx.ndim > 1:
                raise InputError(f"obs: expected an integer state or a (B,) batch, got {obs!r}")
            single = idx.ndim == 0
            onehot = np.eye(doc["n"], dtype=np.float32)[np.atleast_1d(idx) - doc["start"]]
            return onehot, single
        shape = tuple(doc["shape"]) if doc["type"] == "Box" else (dim,)
        x = np.asarray(obs, np.float32)
        if x.shape == shape:
            return x.reshape(1, dim), True
        if x.ndim == len(shape) + 1 and x.shape[1:] == shape:
            return x.reshape(len(x), dim), False
        raise InputError(f"obs: expected shape {shape} or (B, *{shape}), got {x.shape}")

    def _obs_doc(self) -> dict[str, Any]:
        if getattr(self, "_obs_space", None) is not None:
            return _space_doc(self._obs_space)
        return dict(self._spaces["observation"])

    def _rescale(self, action: np.ndarray) -> np.ndarray:
        doc = (
            _space_doc(self._action_space)
            if getattr(self, "_action_space", None) is not None
            else self._spaces["action"]
        )
        low, high = np.asarray(doc["low"]), np.asarray(doc["high"])
        a = np.clip(action.astype(np.float64), -1.0, 1.0)
        return np.asarray(low + (a + 1.0) * (high - low) / 2.0, np.dtype(doc["dtype"]))

    # -- saving ----------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the policy alone to the ``.npz`` file ``path`` (atomically): the acting
        network's parameters, the agent's config and the spaces; returns the path.

        :meth:`load` reads it back. Training state (critics, optimisers, replay) is not
        in it: :meth:`save_checkpoint` keeps that.
        """
        from frugalrl.core.io import to_jsonable
        from frugalrl.core.paths import check_output_file

        state = self._state
        target = check_output_file(path, "path")
        name = self._task_agent.name
        doc = {
            "format": POLICY_FORMAT,
            "version": __version__,
            "kind": self.kind,
            "agent": name,
            "config": to_jsonable(dataclasses.asdict(self._task_config)),
            "spec": dataclasses.asdict(self._spec),
            "spaces": {"observation": self._obs_doc(), "action": self._action_doc()},
            "env": self._env_name,
        }
        params = getattr(state, _POLICY_FIELD[name])
        # the doc as one string: checkpoint metadata turns null into NaN when read back
        ckpt.save_checkpoint(target, params, {}, {}, {"policy": json.dumps(doc)})
        return target

    def _action_doc(self) -> dict[str, Any]:
        if getattr(self, "_action_space", None) is not None:
            return _space_doc(self._action_space)
        return dict(self._spaces["action"])

    @classmethod
    def load(cls: type[A], path: str | os.PathLike[str]) -> A:
        """An agent that predicts as the one :meth:`save` wrote ``path`` (and cannot train).

        Raises:
          InputError: naming ``path``: a missing or damaged file, not a policy file, or a
            policy of another class (a DDQN file given to ``SAC.load``).
        """
        from frugalrl.agents import get_agent

        p = Path(path)
        if not p.is_file():
            raise InputError(f"path: no policy file at {p}")
        try:
            c = ckpt.load_checkpoint(p)
            doc = json.loads(c.meta["policy"])
            if doc.get("format") != POLICY_FORMAT:
                raise ValueError(f"format {doc.get('format')!r}")
        except (InputError, KeyError, TypeError, ValueError) as err:
            raise InputError(f"path: {p} is not a readable frugalrl policy file ({err})") from None
        if doc["kind"] != cls.kind and cls.kind:
            raise InputError(f"path: {p} holds a {doc['kind']} policy; use {doc['kind']}.load")
        agent = get_agent(doc["agent"])
        config = config_from_dict(agent, doc["config"])
        spec = EnvSpec(**doc["spec"])
        template = agent.init(jax.random.PRNGKey(0), spec, config)
        field = _POLICY_FIELD[agent.name]
        try:
            params = ckpt.restore_agent_state(getattr(template, field), c.agent_leaves)
        except InputError as err:
            raise InputError(f"path: {p} does not fit its recorded config ({err})") from None
        self = cls.__new__(cls)
        self._loaded_state = template.replace(**{field: params})
        self._task_agent, self._task_config, self._spec = agent, config, spec
        self._spaces = doc["spaces"]
        self._obs_space = self._action_space = None
        self._env_name, self._seed, self._predict_calls = doc["env"], 0, 0
        self._owned, self._loop, self._root, self.metrics = [], None, None, None
        return self

    def save_checkpoint(self, folder: str | os.PathLike[str]) -> Path:
        """Write the whole training state as a run folder (``config.json``,
        ``checkpoint.npz``, the metric tables) that :meth:`resume` continues; returns it.

        Into the agent's own run folder (``learn(out=...)``) it writes a checkpoint now;
        any other folder must be new or empty.
        """
        from frugalrl.core.paths import check_output_dir
        from frugalrl.loop import outputs

        if self._loop is None:
            raise InputError(f"agent: nothing to checkpoint; this {self.kind} has not trained")
        root = check_output_dir(folder, "folder")
        loop = self._loop
        if self._root is not None and root.resolve() == self._root.resolve():
            with locked_run_dir(root):
                loop.save()
            return root
        precheck_run_dir(root, False)
        with locked_run_dir(root):
            prepare_run_dir(root, loop.run_cfg, False)
            own = loop.root
            loop.root = root  # the loop writes its checkpoint into its root
            try:
                loop.save()
            finally:
                loop.root = own
            outputs.write_tables(root, loop.evals, loop.episodes)
        return root

    @classmethod
    def resume(
        cls: type[A],
        folder: str | os.PathLike[str],
        env: Any = None,
        *,
        eval_env: Any = None,
        progress: bool = False,
    ) -> A:
        """The agent of the run folder ``folder`` (:meth:`save_checkpoint` or
        ``learn(out=...)``), restored from its checkpoint and trained to the end of its
        budget if it was cut short; :meth:`learn` then continues it.

        Args:
          folder: the run folder.
          env: the environment (``None``: the id the run records); an env object must
            reproduce the saved episode from its reset seed (checked).
          eval_env: with an env object, the evaluation environment.
          progress: show a progress bar for the steps left.

        Raises:
          InputError: naming ``folder``: not a run folder, a run of another class, or a
            checkpoint that does not match.
        """
        root = Path(folder)
        if not (root / CONFIG_FILE).is_file():
            raise InputError(f"folder: {root} is not a frugalrl run folder (no {CONFIG_FILE})")
        run = read_run_config(root / CONFIG_FILE, "folder")
        kwargs = cls._kwargs_of(run, root)
        make: Any = cls  # the subclasses take the env and their own keywords
        try:
            agent: A = make(run["env"] if env is None else env, eval_env=eval_env, **kwargs)
        except InputError as err:
            if env is not None or not str(err).startswith("env:"):
                raise
            raise InputError(
                f"env: the run in {root} trained on {run['env']!r}, which make_env cannot "
                "make again (an env object's run); pass the environment as env"
            ) from None
        return agent.learn(
            int(run["steps"]),
            out=root,
            resume=True,
            seed=int(run["seed"]),
            eval_every=int(run["eval_every"]),
            eval_episodes=int(run["eval_episodes"]),
            progress=progress,
        )

    @classmethod
    def _kwargs_of(cls, run: Mapping[str, Any], root: Path) -> dict[str, Any]:
        """The constructor arguments that rebuild ``run``'s learner (overridden here)."""
        raise NotImplementedError

    # -- the rest --------------------------------------------------------------------
    @property
    def env(self) -> Any:
        """The training environment (the given one inside frugalrl's wrappers)."""
        return getattr(self, "_env", None)

    @property
    def steps_done(self) -> int:
        """Environment steps trained so far."""
        return 0 if self._loop is None else int(self._loop.t)

    def close(self) -> None:
        """Close the environments this agent made (never the caller's own)."""
        for made in getattr(self, "_owned", []):
            made.close()
        self._owned = []

    def __enter__(self: A) -> A:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        env = getattr(self, "_env_name", "?")
        return f"{self.kind}(env={env!r}, steps_done={self.steps_done})"


def _task_of(learner: Any) -> tuple[Any, Any]:
    """The agent (SAC, TD3, DDQN) whose policy ``learner`` evaluates, and its config."""
    if getattr(learner, "name", None) == "sac2q":  # SAC 2Q acts with its SAC part
        from frugalrl.agents import get_agent

        return get_agent("sac"), learner.config
    if hasattr(learner, "task_agent"):  # DEEP
        return learner.task_agent, learner.task_config
    return learner.agent, learner.config  # an AgentLearner, BBE


def _task_state(learner: Any, state: Any) -> Any:
    """The task agent's part of ``learner``'s state."""
    if getattr(learner, "name", None) == "sac2q":
        return state.sac
    if hasattr(learner, "task_agent"):
        return state.task
    if hasattr(learner, "counter"):  # BBE
        return state.agent
    return state


def _agent_kwargs(run: Mapping[str, Any], name: str, root: Path) -> dict[str, Any]:
    """``preset`` and overrides that give ``run``'s agent config (and its recorded
    preset name) again."""
    if run.get("agent") != name:
        what = run.get("agent") or run.get("learner")
        raise InputError(f"folder: {root} holds a {what} run, not {name}")
    base, _, plus = str(run["preset"]).partition("+")
    if base == "custom":
        raise InputError(f"folder: {root} was trained with a config object; resume it with train()")
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in run["agent_config"].items()}
    return {"preset": base, **(fields if plus else {})}


class SAC(OnlineAgent):
    """Soft actor-critic (:mod:`frugalrl.agents.sac`), like ``stable_baselines3.SAC``.

    Args:
      env: a Gymnasium id (``"Pendulum-v1"``, ``"dmc:cheetah-run"``) or a
        ``gymnasium.Env`` with a ``Box`` action space (stepped, never closed here).
      preset: one of ``SAC_PRESETS`` (``"default"``, ...).
      eval_env: with an env object, the environment evaluations run on (``None``: a
        copy of ``env``).
      **overrides: fields of :class:`~frugalrl.agents.SACConfig` replaced in the preset
        (``actor_hidden=(64, 64)``, ``lr=1e-3``, ...).

    Raises:
      InputError: an unknown field (with close matches), a value of the wrong type, an
        unknown preset or env, an env with discrete actions.
    """

    kind = "SAC"
    _name: ClassVar[str] = "sac"

    def __init__(
        self, env: Any, *, preset: str = "default", eval_env: Any = None, **overrides: Any
    ) -> None:
        from frugalrl.agents import get_agent

        _check_fields(overrides, get_agent(self._name).config_cls, self.kind)
        self._setup(env, eval_env, self._name, preset, overrides, None)

    @classmethod
    def _kwargs_of(cls, run: Mapping[str, Any], root: Path) -> dict[str, Any]:
        return _agent_kwargs(run, cls._name, root)


class TD3(SAC):
    """Twin delayed DDPG (:mod:`frugalrl.agents.td3`), like ``stable_baselines3.TD3``;
    arguments as :class:`SAC`'s, ``**overrides`` fields of
    :class:`~frugalrl.agents.TD3Config`."""

    kind = "TD3"
    _name = "td3"


class DDQN(SAC):
    """Double DQN with a Boltzmann behaviour policy (:mod:`frugalrl.agents.ddqn`), like
    ``stable_baselines3.DQN``; for ``Discrete`` action spaces; ``**overrides`` fields of
    :class:`~frugalrl.agents.DDQNConfig` (``hidden=(64, 64)``, ...)."""

    kind = "DDQN"
    _name = "ddqn"


_TASKS = ("sac", "ddqn")


def _check_task(task: Any, kind: str) -> str:
    if task not in _TASKS:
        close = difflib.get_close_matches(str(task), _TASKS, n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise InputError(f"task: {kind} wraps sac or ddqn, got {task!r}{hint}")
    return str(task)


def _learner_kwargs(run: Mapping[str, Any], prefix: str, root: Path) -> tuple[str, Any]:
    from frugalrl.loop.learners import LearnerOptions

    learner = str(run.get("learner", ""))
    if not learner.startswith(prefix) or run.get("options") is None:
        what = run.get("agent") or learner
        raise InputError(f"folder: {root} holds a {what} run, not {prefix}*")
    return learner[len(prefix) :], LearnerOptions.from_dict(run["options"])


class DEEP(OnlineAgent):
    """A task agent exploring with DEEP (thesis Alg. 2, :mod:`frugalrl.explore.deep`).

    Args:
      env: as :class:`SAC`'s (observation bounds come from the space, or the stored
        bounds of the DMC explore tasks).
      task: ``"sac"`` (``Box`` actions) or ``"ddqn"`` (``Discrete``).
      preset: the task agent's preset (SAC's ``"deep-paper"`` is the thesis's).
      explore_preset: DEEP's preset (``"paper"``, ``"fast"``, ``"gridworld"``).
      explore: fields of :class:`~frugalrl.explore.DEEPConfig` replaced in it.
      eval_env: as :class:`SAC`'s.
      **overrides: fields of the task agent's config.

    :meth:`predict` is the task policy (what DEEP is evaluated by).
    """

    kind = "DEEP"

    def __init__(
        self,
        env: Any,
        task: str = "sac",
        *,
        preset: str = "default",
        explore_preset: str = "paper",
        explore: Mapping[str, Any] | None = None,
        eval_env: Any = None,
        **overrides: Any,
    ) -> None:
        from frugalrl.agents import get_agent
        from frugalrl.explore import DEEPConfig
        from frugalrl.loop.learners import LearnerOptions
        from frugalrl.loop.overrides import EXPLORE_PREFIX

        task = _check_task(task, self.kind)
        _check_fields(overrides, get_agent(task).config_cls, task.upper())
        explore = dict(explore or {})
        _check_fields(explore, DEEPConfig, "DEEP")
        merged = {**overrides, **{EXPLORE_PREFIX + k: v for k, v in explore.items()}}
        options = LearnerOptions(preset=preset, explore_preset=explore_preset, overrides=merged)
        self._setup(env, eval_env, f"deep-{task}", preset, {}, options)

    @classmethod
    def _kwargs_of(cls, run: Mapping[str, Any], root: Path) -> dict[str, Any]:
        from frugalrl.loop.overrides import split_overrides

        task, options = _learner_kwargs(run, "deep-", root)
        overrides, explore = split_overrides(options.overrides)
        return {
            "task": task,
            "preset": options.preset,
            "explore_preset": options.explore_preset,
            "explore": explore,
            **overrides,
        }


class BBE(OnlineAgent):
    """A task agent trained on count-bonus rewards (thesis Alg. 1, :mod:`frugalrl.explore.bbe`).

    Args:
      env, task, preset, eval_env, **overrides: as :class:`DEEP`'s.
      bonus_scale: the bonus's weight beside the task reward (thesis: 1).
    """

    kind = "BBE"

    def __init__(
        self,
        env: Any,
        task: str = "sac",
        *,
        preset: str = "default",
        bonus_scale: float = 1.0,
        eval_env: Any = None,
        **overrides: Any,
    ) -> None:
        from frugalrl.agents import get_agent
        from frugalrl.loop.learners import LearnerOptions

        task = _check_task(task, self.kind)
        _check_fields(overrides, get_agent(task).config_cls, task.upper())
        options = LearnerOptions(preset=preset, bonus_scale=bonus_scale, overrides=overrides)
        self._setup(env, eval_env, f"bbe-{task}", preset, {}, options)

    @classmethod
    def _kwargs_of(cls, run: Mapping[str, Any], root: Path) -> dict[str, Any]:
        task, options = _learner_kwargs(run, "bbe-", root)
        return {
            "task": task,
            "preset": options.preset,
            "bonus_scale": options.bonus_scale,
            **dict(options.overrides),
        }


class SAC2Q(OnlineAgent):
    """SAC with a second critic for the count bonus (thesis App. 3.F,
    :mod:`frugalrl.explore.sac2q`); continuous actions.

    Args:
      env, preset, eval_env, **overrides: as :class:`SAC`'s.
      bonus_scale: the weight of the exploration value beside the task value (thesis: 1).

    :meth:`predict` is its SAC policy.
    """

    kind = "SAC2Q"

    def __init__(
        self,
        env: Any,
        *,
        preset: str = "default",
        bonus_scale: float = 1.0,
        eval_env: Any = None,
        **overrides: Any,
    ) -> None:
        from frugalrl.agents import get_agent
        from frugalrl.loop.learners import LearnerOptions

        _check_fields(overrides, get_agent("sac").config_cls, "SAC")
        options = LearnerOptions(preset=preset, bonus_scale=bonus_scale, overrides=overrides)
        self._setup(env, eval_env, "sac2q", preset, {}, options)

    @classmethod
    def _kwargs_of(cls, run: Mapping[str, Any], root: Path) -> dict[str, Any]:
        from frugalrl.loop.learners import LearnerOptions

        if run.get("learner") != "sac2q" or run.get("options") is None:
            what = run.get("agent") or run.get("learner")
            raise InputError(f"folder: {root} holds a {what} run, not sac2q")
        options = LearnerOptions.from_dict(run["options"])
        return {
            "preset": options.preset,
            "bonus_scale": options.bonus_scale,
            **dict(options.overrides),
        }
