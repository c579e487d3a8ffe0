"""DynE-TD3: TD3 acting in a k-step DynE action space, learning from every step (§5.3.2).

The policy ``π(s)`` picks an embedded action ``u ∈ [-1, 1]^{z_a}`` at the start of each
plan; it is decoded (``z = u * max_embedding``, :class:`~frugalrl.dyne.ActionEmbedding`)
to k raw actions run open-loop. Every raw step is stored with its plan step ``i`` and the
eq. 5.5 target pieces of :func:`~frugalrl.dyne.td3_losses.plan_targets` (computed when the
plan ends), and one gradient step is done per environment step: the ``n`` updates of a
plan of ``n`` steps run, fused in one jitted ``lax.scan``, once that plan's steps are in
the buffer (acting inside a plan never reads the networks, so this only changes which
buffer the updates sample from). Updates run in chunks of ``k`` (one compiled shape): a
plan cut short by the end of an episode leaves its updates owed to the next chunk.
The critic sees ``[s, z, one_hot(i)]``, or with ``step_encoding="authors"`` the
authors' code's ``[s, [z, i] × r]`` (:mod:`frugalrl.dyne.td3_losses`).

Each gradient step is the TD3 step (Fujimoto et al. 2018; official ``TD3.py``): twin
critics every step; every ``policy_delay`` steps the actor on eq. 5.6 and Polyak updates
of all targets. Exploration: ``clip(π(s) + N(0, σ²), -1, 1)`` once per plan; the first
``warmup_steps`` environment steps use uniform random embedded actions (random DynE
plans). Both noise scales are in ``u`` units: exploration ``σ`` is the authors'
``expl_noise · max_embedding`` in z units; the target smoothing ``target_noise`` (clip
``target_noise_clip``) is TD3's value in ``u`` units, where the authors' code uses
``policy_noise · max_embedding / k`` clipped at ``noise_clip`` in z units (``0.2 / k``
and ``0.5 / max_embedding`` in ``u`` units); the two gave the same quick-scale learning
curves within seed noise (docs/experiments.md, ``dyne-td3``). Hyperparameters are a
:class:`~frugalrl.agents.td3.TD3Config`;
``DYNE_TD3_PRESETS["paper"]`` is the TD3 code's defaults that App. 5.B uses (400-300
actor and critics, Adam 1e-3, batch 100, 10k random steps).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from frugalrl.agents.common import Info, check_config, init_ensemble
from frugalrl.agents.td3.config import TD3_PRESETS, TD3Config
from frugalrl.agents.td3.learner import fresh_learned_fields, td3_gradient_step
from frugalrl.agents.td3.losses import policy
from frugalrl.core.errors import InputError
from frugalrl.core.networks import MLPParams, mlp_apply, mlp_init
from frugalrl.dyne.decoder import ActionEmbedding
from frugalrl.dyne.storage import check_compatible
from frugalrl.dyne.td3_losses import (
    PlanBatch,
    actor_loss,
    check_step_encoding,
    critic_action_dim,
    critic_loss,
    plan_targets,
)
from frugalrl.loop.evaluate import EVAL, TRAIN, episode_seed
from frugalrl.loop.online import StepKeys
from frugalrl.loop.outputs import ProgressBar

DYNE_TD3_PRESETS: dict[str, TD3Config] = {
    "paper": TD3_PRESETS["paper"],
    "quick": TD3Config(
        batch_size=100,
        buffer_size=100_000,
        warmup_steps=1_000,
        actor_hidden=(64, 64),
        critic_hidden=(64, 64),
        actor_lr=1e-3,
        critic_lr=1e-3,
    ),
}
"""``paper``: the TD3 code's defaults (App. 5.B; actor and critics 400-300); ``quick``:
64-64 networks and 1k random steps, for CPU-sized runs."""


class DynETD3State(struct.PyTreeNode):
    """Everything DynE-TD3 learns; a pytree (config and sizes are static metadata)."""

    actor: MLPParams
    """Policy MLP ``S -> z_a`` (tanh applied to its output)."""
    target_actor: MLPParams
    """Polyak-averaged copy of ``actor``."""
    critic: MLPParams
    """Twin Q MLPs on ``[s, z, one_hot(i)]`` (or ``[s, [z, i] × r]``), stacked on a leading
    axis of size 2."""
    target_critic: MLPParams
    """Polyak-averaged copy of ``critic``."""
    actor_opt_state: Any
    """Adam state of the policy."""
    critic_opt_state: Any
    """Adam state of the critics."""
    step: jax.Array
    """int32 number of gradient (critic) steps done."""
    config: TD3Config = struct.field(pytree_node=False)
    """TD3 hyperparameters (static)."""
    obs_dim: int = struct.field(pytree_node=False)
    """State dimension S."""
    embed_dim: int = struct.field(pytree_node=False)
    """Embedded action dimension z_a."""
    k: int = struct.field(pytree_node=False)
    """Raw actions per plan."""
    step_encoding: str = struct.field(pytree_node=False, default="one_hot")
    """The critic's encoding of the plan step (:data:`~frugalrl.dyne.td3_losses.STEP_ENCODINGS`)."""


def init_dyne_td3(
    key: jax.Array,
    obs_dim: int,
    embed_dim: int,
    k: int,
    config: TD3Config | None = None,
    *,
    step_encoding: str = "one_hot",
) -> DynETD3State:
    """Initial DynE-TD3 state; targets are copies of the online networks.

    Args:
      key: PRNG key.
      obs_dim: S.
      embed_dim: z_a (the embedding's ``embed_dim``).
      k: plan length (the embedding's ``k``).
      config: TD3 hyperparameters (``DYNE_TD3_PRESETS["paper"]`` if ``None``).
      step_encoding: the critic's plan-step input, ``"one_hot"`` (``[s, z, one_hot(i)]``)
        or ``"authors"`` (their code's ``[s, [z, i] × r]``).

    Returns:
      A :class:`DynETD3State` with ``step = 0``.
    """
    config = DYNE_TD3_PRESETS["paper"] if config is None else config
    check_config(config, TD3Config, "DynE-TD3")
    for name, v in (("obs_dim", obs_dim), ("embed_dim", embed_dim), ("k", k)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
            raise InputError(f"{name}: must be a positive integer, got {v!r}")
    check_step_encoding(step_encoding)
    return _init(key, int(obs_dim), int(embed_dim), int(k), config, step_encoding)


@partial(jax.jit, static_argnums=(1, 2, 3, 4, 5))
def _init(
    key: jax.Array, obs_dim: int, embed_dim: int, k: int, config: TD3Config, step_encoding: str
) -> DynETD3State:
    actor_key, critic_key = jax.random.split(key)
    actor = mlp_init(actor_key, (obs_dim, *config.actor_hidden, embed_dim))
    width = obs_dim + critic_action_dim(obs_dim, embed_dim, k, step_encoding)
    critic = init_ensemble(critic_key, (width, *config.critic_hidden, 1), 2)
    return DynETD3State(
        **fresh_learned_fields(actor, critic, config),
        config=config,
        obs_dim=obs_dim,
        embed_dim=embed_dim,
        k=k,
        step_encoding=step_encoding,
    )


def update_step(state: DynETD3State, batch: PlanBatch, key: jax.Array) -> tuple[DynETD3State, Info]:
    """One DynE-TD3 gradient step (critic; delayed actor and targets); pure, not jitted.

    Args:
      state: current state.
      batch: ``(B,)`` plan steps.
      key: PRNG key; ``jax.random.normal(key, (B, z_a))`` is the target smoothing noise.

    Returns:
      ``(new_state, info)``: ``critic_loss``, ``q_mean``, ``target_mean``, ``actor_loss``
      (0 on steps without an actor update), ``actor_updated`` (0/1).
    """
    noise_shape = (*jnp.shape(batch.ret), state.embed_dim)
    return td3_gradient_step(
        state, batch, key, noise_shape, critic_loss, actor_loss, state.k, state.step_encoding
    )


def _many(state: DynETD3State, batch: PlanBatch, key: jax.Array) -> tuple[DynETD3State, Info]:
    keys = jax.random.split(key, jnp.shape(batch.ret)[0])

    def body(carry: DynETD3State, xs: tuple[PlanBatch, jax.Array]) -> tuple[Any, Info]:
        return update_step(carry, xs[0], xs[1])

    state, infos = jax.lax.scan(body, state, (batch, keys))
    return state, jax.tree.map(lambda x: jnp.mean(x, axis=0), infos)


update = jax.jit(update_step, donate_argnums=0)
"""``update(state, batch (B,), key)``: :func:`update_step` jitted, state donated."""
update_many = jax.jit(_many, donate_argnums=0)
"""``update_many(state, batch (U, B), key)``: ``U`` steps in one ``lax.scan`` with keys
``jax.random.split(key, U)``; state donated; info averaged over the steps."""


@partial(jax.jit, static_argnames=("deterministic",))
def act(
    state: DynETD3State, obs: jax.Array, key: jax.Array, deterministic: bool = False
) -> jax.Array:
    """Embedded action ``π(s)`` or ``clip(π(s) + N(0, exploration_noise²), -1, 1)``.

    Args:
      state: DynE-TD3 state.
      obs: ``(S,)`` or ``(B, S)``.
      key: PRNG key for the exploration noise (unused when deterministic).
      deterministic: evaluation mode.

    Returns:
      ``u`` in ``[-1, 1]^{z_a}``, shape ``(z_a,)`` or ``(B, z_a)``.
    """
    u = policy(state.actor, jnp.asarray(obs, jnp.float32), state.config)
    if deterministic:
        return u
    noise = state.config.exploration_noise * jax.random.normal(key, u.shape, u.dtype)
    return jnp.clip(u + noise, -1.0, 1.0)


@partial(jax.jit, static_argnames=("activation", "k"))
def _decode(
    decoder: MLPParams,
    u: jax.Array,
    max_embedding: jax.Array,
    low: jax.Array,
    high: jax.Array,
    activation: str,
    k: int,
) -> jax.Array:
    out = jnp.tanh(mlp_apply(decoder, jnp.clip(u, -1.0, 1.0) * max_embedding, activation))
    unit = out.reshape((*out.shape[:-1], k, -1))
    return low + (unit + 1.0) * 0.5 * (high - low)


class _Planner:
    """Decodes embedded actions of one embedding with a jitted decoder."""

    def __init__(self, embedding: ActionEmbedding) -> None:
        self.embedding = embedding
        self._args = (
            jax.tree.map(jnp.asarray, embedding.decoder),
            jnp.float32(embedding.max_embedding),
            jnp.asarray(embedding.action_low),
            jnp.asarray(embedding.action_high),
        )

    def plan(self, u: Any) -> np.ndarray:
        """``(k, |A|)`` raw actions for ``u ∈ [-1, 1]^{z_a}`` (same map as the wrapper)."""
        raw = _decode(
            self._args[0],
            jnp.asarray(u, jnp.float32),
            *self._args[1:],
            activation=self.embedding.activation,
            k=self.embedding.k,
        )
        return np.asarray(raw)


@partial(jax.jit, static_argnums=1)
def _draw(key: jax.Array, shape: tuple[int, ...], size: jax.Array) -> jax.Array:
    return jax.random.randint(key, shape, 0, size, dtype=jnp.int32)


@partial(jax.jit, static_argnames=("embed_dim",))
def _behaviour(
    state: DynETD3State, obs: jax.Array, key: jax.Array, warm: jax.Array, embed_dim: int
) -> jax.Array:
    random_u = jax.random.uniform(key, (embed_dim,), minval=-1.0, maxval=1.0)
    u = policy(state.actor, obs, state.config)
    noise = state.config.exploration_noise * jax.random.normal(key, u.shape, u.dtype)
    return jnp.where(warm, random_u, jnp.clip(u + noise, -1.0, 1.0))


class _PlanReplay:
    """A numpy ring buffer of :class:`PlanBatch` rows, sampled with JAX keys."""

    def __init__(self, capacity: int, obs_dim: int, embed_dim: int) -> None:
        self.capacity, self.size, self._next = int(capacity), 0, 0
        c = self.capacity
        self.data = PlanBatch(
            obs=np.zeros((c, obs_dim), np.float32),
            z=np.zeros((c, embed_dim), np.float32),
            index=np.zeros((c,), np.int32),
            ret=np.zeros((c,), np.float32),
            next_obs=np.zeros((c, obs_dim), np.float32),
            discount=np.zeros((c,), np.float32),
            next_index=np.zeros((c,), np.int32),
        )

    def add(self, rows: PlanBatch) -> None:
        n = int(np.shape(rows.ret)[0])
        idx = (self._next + np.arange(n)) % self.capacity
        for store, value in zip(self.data, rows, strict=True):
            store[idx] = value
        self._next = int((self._next + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)

    def sample(self, key: Any, shape: tuple[int, ...]) -> PlanBatch:
        idx = np.asarray(_draw(key, shape, np.int32(self.size)))
        return PlanBatch(*(x[idx] for x in self.data))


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


def _flat_obs(obs: Any, obs_dim: int | None = None) -> np.ndarray:
    o = np.asarray(obs, np.float32).reshape(-1)
    if obs_dim is not None and o.shape[0] != obs_dim:
        raise InputError(f"env: observation of size {o.shape[0]}, expected {obs_dim}")
    return o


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
    if int(episodes) != episodes or episodes < 1:
        raise InputError(f"episodes: must be an integer >= 1, got {episodes!r}")
    check_compatible(embedding, env.action_space)
    planner = _Planner(embedding)
    key = jax.random.PRNGKey(0)  # unused: the policy is deterministic
    out = []
    for ep in range(int(episodes)):
        obs, _ = env.reset(seed=episode_seed(seed, EVAL, ep))
        total, done = 0.0, False
        while not done:
            u = act(state, _flat_obs(obs, state.obs_dim), key, deterministic=True)
            for a in planner.plan(u):
                obs, r, term, trunc, _ = env.step(a)
                total += float(r)
                done = bool(term or trunc)
                if done:
                    break
        out.append(total)
    return np.asarray(out)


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
    """Train DynE-TD3 for ``steps`` raw environment steps (§5.3.2).

    Randomness: with ``key = PRNGKey(seed)``, the networks are initialised from
    ``fold_in(key, 0)`` and plan ``p`` (counted from 0) uses ``split(fold_in(fold_in(key,
    1), p), 3)`` as its (act, sample, update) keys;
    training episode ``e`` resets with ``episode_seed(seed, TRAIN, e)``. The same seed
    gives the same run.

    Args:
      env: a Gymnasium env with a flat Box observation and the action space the
        embedding was trained for; episodes must end (time limit or termination).
      embedding: a trained DynE action space (:func:`~frugalrl.dyne.train_decoder`).
      seed: the run's seed.
      config: TD3 hyperparameters (``DYNE_TD3_PRESETS["paper"]`` if ``None``).
      steps: raw environment steps (a plan still running at the end is dropped).
      eval_env: a separate env for evaluation; ``None`` = no evaluation.
      eval_every: evaluate after the plan that crosses each multiple of this many steps
        (and at the end).
      eval_episodes: episodes per evaluation.
      progress: show a progress bar (stderr).
      step_encoding: the critic's plan-step input, ``"one_hot"`` (default) or the authors'
        ``"authors"`` (:func:`init_dyne_td3`).

    Returns:
      ``(state, history)``.
    """
    config = DYNE_TD3_PRESETS["paper"] if config is None else config
    check_config(config, TD3Config, "DynE-TD3")
    if not isinstance(embedding, ActionEmbedding):
        raise InputError(f"embedding: expected an ActionEmbedding, got {type(embedding)}")
    check_compatible(embedding, env.action_space)
    if eval_env is not None:
        check_compatible(embedding, eval_env.action_space)
    check_step_encoding(step_encoding)
    for name, v in (("steps", steps), ("eval_every", eval_every), ("eval_episodes", eval_episodes)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
            raise InputError(f"{name}: must be a positive integer, got {v!r}")
    obs, _ = env.reset(seed=episode_seed(seed, TRAIN, 0))
    obs = _flat_obs(obs)
    obs_dim, k, za = obs.shape[0], embedding.k, embedding.embed_dim
    base = jax.random.PRNGKey(seed)
    state = init_dyne_td3(
        jax.random.fold_in(base, 0), obs_dim, za, k, config, step_encoding=step_encoding
    )
    plan_keys = jax.random.fold_in(base, 1)
    keys = StepKeys(plan_keys)
    planner = _Planner(embedding)
    replay = _PlanReplay(min(config.buffer_size, steps), obs_dim, za)
    gamma = config.gamma
    ep_returns: list[float] = []
    ep_ends: list[int] = []
    ev_steps: list[int] = []
    ev_returns: list[float] = []
    episode, ep_ret, t, plan_no, next_eval = 0, 0.0, 0, 0, eval_every
    # Gradient steps run in fused chunks of k * updates_per_step (one compiled shape); a
    # plan cut short leaves the remainder owed to the next plan's chunk.
    chunk, owed = k * config.updates_per_step, 0
    bar = ProgressBar(steps, 0, enabled=progress, title="dyne-td3")

    def run_eval() -> None:
        assert eval_env is not None
        rets = evaluate_dyne_td3(state, eval_env, embedding, episodes=eval_episodes, seed=seed)
        ev_steps.append(t)
        ev_returns.append(float(rets.mean()))
        bar.set_eval(ev_returns[-1])

    try:
        while t < steps:
            k_act, k_sample, k_update = keys(plan_no)
            plan_no += 1
            warm = np.bool_(t < config.warmup_steps)
            u = np.asarray(_behaviour(state, obs, k_act, warm, embed_dim=za))
            s_list, r_list = [], []
            terminated = done = False
            for a in planner.plan(u):
                if t >= steps:
                    break
                s_list.append(obs)
                nxt, r, term, trunc, _ = env.step(a)
                nxt = _flat_obs(nxt, obs_dim)
                r_list.append(float(r))
                ep_ret += float(r)
                t += 1
                obs = nxt
                terminated, done = bool(term), bool(term or trunc)
                if done:
                    break
            complete = done or len(r_list) == k
            if complete and r_list:
                ret, disc, nidx = plan_targets(r_list, gamma, k, terminated)
                n = len(r_list)
                replay.add(
                    PlanBatch(
                        obs=np.stack(s_list),
                        z=np.broadcast_to(u, (n, za)),
                        index=np.arange(n, dtype=np.int32),
                        ret=ret,
                        next_obs=np.broadcast_to(obs, (n, obs_dim)),
                        discount=disc,
                        next_index=nidx,
                    )
                )
                if t >= config.warmup_steps and replay.size >= config.batch_size:
                    owed += n * config.updates_per_step
                    if owed >= chunk:
                        batch = replay.sample(k_sample, (owed // chunk * chunk, config.batch_size))
                        state, _ = update_many(state, batch, k_update)
                        owed %= chunk
            if done:
                ep_returns.append(ep_ret)
                ep_ends.append(t)
                episode, ep_ret = episode + 1, 0.0
                obs = _flat_obs(env.reset(seed=episode_seed(seed, TRAIN, episode))[0], obs_dim)
            if eval_env is not None and (t >= next_eval or t >= steps):
                run_eval()
                next_eval = (t // eval_every + 1) * eval_every
            bar.advance(t)
    finally:
        bar.close()
    history = DynETD3History(
        episode_returns=np.asarray(ep_returns, np.float64),
        episode_end_steps=np.asarray(ep_ends, np.int64),
        eval_steps=np.asarray(ev_steps, np.int64),
        eval_returns=np.asarray(ev_returns, np.float64),
    )
    return state, history
