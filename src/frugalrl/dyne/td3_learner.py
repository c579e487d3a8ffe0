"""DynE-TD3 as a learner of the one online loop (§5.3.2), and its two plain functions.

:class:`DynETD3Learner` is a :class:`~frugalrl.loop.learner.PlanLearner`: at the start
of each plan it picks an embedded action ``u`` (uniform random during the warm-up, then
``clip(π(s) + N(0, σ²), -1, 1)``), decodes it to ``k`` raw actions and runs them
open-loop, one per environment step of :class:`~frugalrl.loop.online.OnlineLoop`. Its
carry (the plan, its position, the states and rewards seen so far) is checkpointed with
the run, so a resume mid-plan is exact. When a plan ends (all ``k`` steps run, or the
episode ended inside it) its steps go to the replay as :class:`PlanBatch` rows with the
eq. 5.5 target pieces of :func:`~frugalrl.dyne.td3_losses.plan_targets`, and the learner
owes one gradient step per raw step (``updates_per_step`` of them): they run fused in
chunks of ``k * updates_per_step`` (one compiled shape), a remainder carried to the next
plan. A plan still running at the end of the budget is never stored.

So the run gets what every learner of the loop gets: a run folder, CSV, TensorBoard,
evaluation, checkpoints and exact resume (:func:`frugalrl.loop.train` with a
``DynETD3Learner`` or ``frugalrl train dyne-td3 --embedding DIR``). Randomness follows
the loop's: step ``t``'s (act, sample, update) keys; the act key of a plan's first step
draws its ``u``.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from typing import Any

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from frugalrl.agents.common import check_config
from frugalrl.agents.td3.config import TD3Config
from frugalrl.core.errors import InputError
from frugalrl.core.io import to_jsonable
from frugalrl.core.replay import FieldReplay
from frugalrl.core.types import EnvSpec
from frugalrl.dyne.decoder import ActionEmbedding
from frugalrl.dyne.storage import check_compatible
from frugalrl.dyne.td3 import (
    DYNE_TD3_PRESETS,
    DynETD3State,
    Planner,
    act,
    behaviour,
    init_dyne_td3,
    update_many,
)
from frugalrl.dyne.td3_losses import PlanBatch, check_step_encoding, plan_targets
from frugalrl.loop.learner import Carry, ConfiguredLearner, Learned


class DynETD3LearnerState(struct.PyTreeNode):
    """The learner's state: DynE-TD3's networks and the count of owed updates."""

    td3: DynETD3State
    """Networks, targets, optimisers (:class:`~frugalrl.dyne.td3.DynETD3State`)."""
    owed: jax.Array
    """int32 gradient steps owed to stored raw steps, not yet run (less than a chunk)."""
    seen: jax.Array
    """int32 replay rows already counted (the replay's ``added`` at the last update)."""


def _positive(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise InputError(f"{name}: must be a positive integer, got {value!r}")
    return int(value)


@dataclass(frozen=True, eq=False)
class DynETD3Learner(ConfiguredLearner):
    """DynE-TD3 in a trained DynE action space, as a loop learner (see the module doc).

    Args:
      embedding: the action space (:func:`~frugalrl.dyne.train_decoder`).
      config: TD3 hyperparameters (``DYNE_TD3_PRESETS["paper"]`` by default).
      step_encoding: the critic's plan-step input, ``"one_hot"`` or the authors'
        ``"authors"`` (:func:`~frugalrl.dyne.td3.init_dyne_td3`).
    """

    embedding: ActionEmbedding
    config: TD3Config = field(default_factory=lambda: DYNE_TD3_PRESETS["paper"])
    step_encoding: str = "one_hot"

    def __post_init__(self) -> None:
        if not isinstance(self.embedding, ActionEmbedding):
            raise InputError(f"embedding: expected an ActionEmbedding, got {type(self.embedding)}")
        check_config(self.config, TD3Config, "DynE-TD3")
        check_step_encoding(self.step_encoding)
        object.__setattr__(self, "_planner", Planner(self.embedding))

    def describe(self) -> dict[str, Any]:
        """The run config's description: the embedding by its sizes and a digest of its
        arrays (not the arrays), the TD3 config and the step encoding."""
        e = self.embedding
        digest = hashlib.sha256()
        for leaf in jax.tree.leaves((e.encoder, e.decoder, e.z_mean, e.z_std)):
            digest.update(np.ascontiguousarray(leaf, np.float32).tobytes())
        return {
            "embedding": {
                "k": e.k,
                "embed_dim": e.embed_dim,
                "action_dim": e.action_dim,
                "max_embedding": float(e.max_embedding),
                "sha256": digest.hexdigest(),
            },
            "config": to_jsonable(dataclasses.asdict(self.config)),
            "step_encoding": self.step_encoding,
        }

    # -- what the loop reads ---------------------------------------------------------
    @property
    def name(self) -> str:
        """``dyne-td3``."""
        return "dyne-td3"

    def _check_spec(self, spec: EnvSpec) -> None:
        if spec.discrete or spec.action_dim != self.embedding.action_dim:
            raise InputError(
                f"env: the embedding was trained for {self.embedding.action_dim}-d continuous "
                f"actions, the env has {spec}"
            )

    def init(self, key: jax.Array, spec: EnvSpec) -> DynETD3LearnerState:
        """Fresh networks for ``spec`` (no update owed)."""
        self._check_spec(spec)
        e = self.embedding
        td3 = init_dyne_td3(
            key, spec.obs_dim, e.embed_dim, e.k, self.config, step_encoding=self.step_encoding
        )
        return DynETD3LearnerState(td3=td3, owed=jnp.int32(0), seen=jnp.int32(0))

    def act(
        self, state: DynETD3LearnerState, obs: Any, key: Any, deterministic: bool = False
    ) -> jax.Array:
        """The embedded action ``u`` (a plan's choice; :meth:`act_in_plan` runs plans)."""
        return act(state.td3, jnp.asarray(obs, jnp.float32), key, deterministic)

    # -- plans -----------------------------------------------------------------------
    def start_episode(self, spec: EnvSpec) -> Carry:
        """No plan running; room for one plan's states and rewards."""
        e = self.embedding
        return {
            "plan": np.zeros((e.k, e.action_dim), np.float32),
            "u": np.zeros((e.embed_dim,), np.float32),
            "left": np.zeros((), np.int32),
            "taken": np.zeros((), np.int32),
            "plan_obs": np.zeros((e.k, spec.obs_dim), np.float32),
            # float64: the targets sum the rewards as the env gave them
            "plan_rewards": np.zeros((e.k,), np.float64),
        }

    def act_in_plan(
        self,
        state: DynETD3LearnerState,
        carry: Carry,
        obs: Any,
        key: Any,
        *,
        deterministic: bool,
        explore_randomly: bool,
    ) -> tuple[np.ndarray, Carry]:
        """The plan's next raw action; a new plan when none is running."""
        k = self.embedding.k
        if int(carry["left"]) == 0:
            flat = jnp.asarray(np.asarray(obs, np.float32).reshape(-1))
            if deterministic:
                u = act(state.td3, flat, key, True)
            else:
                u = behaviour(
                    state.td3,
                    flat,
                    key,
                    np.bool_(explore_randomly),
                    embed_dim=self.embedding.embed_dim,
                )
            u = np.asarray(u, np.float32)
            planner: Planner = self._planner  # type: ignore[attr-defined]
            carry = {**carry, "u": u, "plan": planner.plan(u), "left": np.int32(k)}
        left = int(carry["left"])
        action = np.asarray(carry["plan"][k - left], np.float32)
        return action, {**carry, "left": np.int32(left - 1)}

    def make_replay(self, spec: EnvSpec, capacity: int) -> FieldReplay:
        """A replay of :class:`PlanBatch` rows."""
        self._check_spec(spec)
        s, za = spec.obs_dim, self.embedding.embed_dim
        fields = {
            "obs": ((s,), np.float32),
            "z": ((za,), np.float32),
            "index": ((), np.int32),
            "ret": ((), np.float32),
            "next_obs": ((s,), np.float32),
            "discount": ((), np.float32),
            "next_index": ((), np.int32),
        }
        return FieldReplay(capacity, fields, PlanBatch)

    def store(
        self,
        replay: FieldReplay,
        carry: Carry,
        obs: Any,
        action: Any,
        reward: float,
        next_obs: Any,
        terminated: bool,
        truncated: bool,
    ) -> Carry:
        """Keep the step; when the plan ends (``k`` steps or the episode's end) store its
        rows with their targets."""
        i = int(carry["taken"])
        plan_obs, rewards = carry["plan_obs"].copy(), carry["plan_rewards"].copy()
        plan_obs[i], rewards[i] = np.asarray(obs, np.float32).reshape(-1), float(reward)
        n = i + 1
        if not (terminated or truncated or n == self.embedding.k):
            return {**carry, "plan_obs": plan_obs, "plan_rewards": rewards, "taken": np.int32(n)}
        ret, discount, next_index = plan_targets(
            rewards[:n], self.config.gamma, self.embedding.k, terminated
        )
        final = np.asarray(next_obs, np.float32).reshape(-1)
        replay.add_rows(
            {
                "obs": plan_obs[:n],
                "z": np.broadcast_to(carry["u"], (n, self.embedding.embed_dim)),
                "index": np.arange(n, dtype=np.int32),
                "ret": ret,
                "next_obs": np.broadcast_to(final, (n, final.shape[0])),
                "discount": discount,
                "next_index": next_index,
            }
        )
        return {
            **carry,
            "plan_obs": plan_obs,
            "plan_rewards": rewards,
            "taken": np.int32(0),
            "left": np.int32(0),  # an episode's end ends its plan
        }

    def learn(
        self,
        state: DynETD3LearnerState,
        replay: FieldReplay,
        sample_key: Any,
        update_key: Any,
        *,
        step: int,
        episodes_done: int = 0,
    ) -> Learned:
        """The updates owed to newly stored rows, in whole chunks (see the module doc)."""
        new = replay.added - int(state.seen)
        if new == 0:
            return Learned(state, {}, 0)
        c = self.config
        owed, td3, info, updates = int(state.owed), state.td3, {}, 0
        if step >= int(c.warmup_steps) and len(replay) >= int(c.batch_size):
            owed += new * int(c.updates_per_step)
            chunk = self.embedding.k * int(c.updates_per_step)
            if owed >= chunk:
                updates = owed // chunk * chunk
                batch = replay.sample_many(sample_key, updates, int(c.batch_size))
                td3, info = update_many(td3, batch, update_key)
                owed %= chunk
        new_state = DynETD3LearnerState(td3=td3, owed=jnp.int32(owed), seen=jnp.int32(replay.added))
        return Learned(new_state, info, updates)


@dataclass(frozen=True)
class DynETD3History:
    """What :func:`train_dyne_td3` measured.

    Attributes:
      episode_returns: ``(E,)`` undiscounted return of each finished training episode.
      episode_end_steps: ``(E,)`` environment steps done when each one ended.
      eval_steps: ``(V,)`` environment steps at each evaluation.
      eval_returns: ``(V,)`` mean return of the deterministic policy at each evaluation.
    """

    episode_returns: np.ndarray
    episode_end_steps: np.ndarray
    eval_steps: np.ndarray
    eval_returns: np.ndarray


def _spec(env: Any, embedding: ActionEmbedding) -> EnvSpec:
    check_compatible(embedding, env.action_space)
    shape = getattr(env.observation_space, "shape", None)
    if not shape:
        raise InputError(f"env: needs a Box observation space, got {env.observation_space}")
    return EnvSpec(obs_dim=int(np.prod(shape)), action_dim=embedding.action_dim)


def evaluate_dyne_td3(
    state: DynETD3State,
    env: gymnasium.Env,  # type: ignore[type-arg]
    embedding: ActionEmbedding,
    *,
    episodes: int = 10,
    seed: int = 0,
) -> np.ndarray:
    """Returns of the deterministic policy, plans decoded and run open-loop.

    Args:
      state: a DynE-TD3 state.
      env: the raw env (the embedding's action space); episodes must end by themselves.
      embedding: the action space the policy acts in.
      episodes: number of episodes (>= 1).
      seed: episode ``j`` resets with ``episode_seed(seed, EVAL, j)``.

    Returns:
      ``(episodes,)`` undiscounted returns.
    """
    from frugalrl.loop.evaluate import evaluate_learner

    _positive("episodes", episodes)
    spec = _spec(env, embedding)
    learner = DynETD3Learner(embedding, state.config, state.step_encoding)
    wrapped = DynETD3LearnerState(td3=state, owed=jnp.int32(0), seen=jnp.int32(0))
    key = jax.random.PRNGKey(0)  # unused: the policy is deterministic
    result = evaluate_learner(
        learner, wrapped, env, key, spec, episodes=int(episodes), seed=seed, env_id="env"
    )
    return np.asarray(result.returns)


def train_dyne_td3(
    env: gymnasium.Env,  # type: ignore[type-arg]
    embedding: ActionEmbedding,
    seed: int = 0,
    config: TD3Config | None = None,
    steps: int = 100_000,
    *,
    eval_env: gymnasium.Env | None = None,  # type: ignore[type-arg]
    eval_every: int = 5_000,
    eval_episodes: int = 10,
    progress: bool = False,
    step_encoding: str = "one_hot",
) -> tuple[DynETD3State, DynETD3History]:
    """Train DynE-TD3 for ``steps`` raw environment steps (§5.3.2) on the online loop.

    No run folder (use :func:`frugalrl.loop.train` with a :class:`DynETD3Learner` for one,
    with checkpoints and resume). Randomness is the loop's: networks from
    ``fold_in(PRNGKey(seed), 0)``, step ``t``'s keys ``split(fold_in(fold_in(PRNGKey(seed),
    1), t), 3)``, training episode ``e`` reset with ``episode_seed(seed, TRAIN, e)``.

    Args:
      env: a Gymnasium env with a flat Box observation and the action space the
        embedding was trained for; episodes must end (time limit or termination).
      embedding: a trained DynE action space (:func:`~frugalrl.dyne.train_decoder`).
      seed: the run's seed.
      config: TD3 hyperparameters (``DYNE_TD3_PRESETS["paper"]`` if ``None``).
      steps: raw environment steps (a plan still running at the end is dropped).
      eval_env: a separate env for evaluation; ``None`` = no evaluation.
      eval_every: evaluate every this many steps (and at the end).
      eval_episodes: episodes per evaluation.
      progress: show a progress bar (stderr).
      step_encoding: the critic's plan-step input, ``"one_hot"`` (default) or the authors'
        ``"authors"`` (:func:`~frugalrl.dyne.td3.init_dyne_td3`).

    Returns:
      ``(state, history)``.
    """
    from frugalrl.loop.online import OnlineLoop

    config = DYNE_TD3_PRESETS["paper"] if config is None else config
    learner = DynETD3Learner(embedding, config, step_encoding)
    spec = _spec(env, embedding)
    if eval_env is not None:
        check_compatible(embedding, eval_env.action_space)
    run = {
        "seed": int(seed),
        "env": "env",
        "steps": _positive("steps", steps),
        "eval_every": _positive("eval_every", eval_every) if eval_env is not None else 0,
        "eval_episodes": _positive("eval_episodes", eval_episodes),
    }
    loop = OnlineLoop(learner, spec, env, eval_env, run, None, 0)
    loop.run(progress=progress, tensorboard=False)
    history = DynETD3History(
        episode_returns=np.asarray([e["return"] for e in loop.episodes], np.float64),
        episode_end_steps=np.asarray([e["step"] for e in loop.episodes], np.int64),
        eval_steps=np.asarray([e["step"] for e in loop.evals], np.int64),
        eval_returns=np.asarray([e["eval_return"] for e in loop.evals], np.float64),
    )
    return loop.state.td3, history
