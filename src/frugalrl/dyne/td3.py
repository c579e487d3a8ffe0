"""DynE-TD3: TD3 acting in a k-step DynE action space, learning from every step (§5.3.2).

This module holds the learning state and its pure updates; the acting and storing of
plans on the online loop is :class:`frugalrl.dyne.td3_learner.DynETD3Learner`.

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
and ``0.5 / max_embedding`` in ``u`` units; :func:`authors_target_smoothing` makes a
config with theirs). The two gave the same quick-scale learning curves within seed noise;
docs/dyne.md has what they give at 100k steps. Hyperparameters are a
:class:`~frugalrl.agents.td3.TD3Config`;
``DYNE_TD3_PRESETS["paper"]`` is the TD3 code's defaults that App. 5.B uses (400-300
actor and critics, Adam 1e-3, batch 100, 10k random steps).
"""

from __future__ import annotations

import dataclasses
from functools import partial
from typing import Any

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
from frugalrl.dyne.td3_losses import (
    PlanBatch,
    actor_loss,
    check_step_encoding,
    critic_action_dim,
    critic_loss,
)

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


TARGET_SMOOTHINGS = ("td3", "authors")
"""Target-policy smoothing of DynE-TD3: TD3's noise in ``u`` units, or the authors' code's
(:func:`authors_target_smoothing`)."""


def check_target_smoothing(target_smoothing: Any) -> str:
    """``target_smoothing`` if it is one of :data:`TARGET_SMOOTHINGS`, else InputError."""
    if not isinstance(target_smoothing, str) or target_smoothing not in TARGET_SMOOTHINGS:
        raise InputError(
            f"target_smoothing: must be one of {TARGET_SMOOTHINGS}, got {target_smoothing!r}"
        )
    return target_smoothing


def authors_target_smoothing(config: TD3Config, k: int, max_embedding: float) -> TD3Config:
    """``config`` with the authors' code's target smoothing, restated in ``u`` units.

    Their DynE-TD3 scales TD3's ``policy_noise`` by ``max_embedding / k`` and keeps
    ``noise_clip`` in embedding (z) units. DynE-TD3 here acts in ``u = z / max_embedding``,
    so that is ``target_noise / k`` clipped at ``target_noise_clip / max_embedding``
    (0.05 and 0.5 / max_embedding with TD3's 0.2 and 0.5, k = 4): a narrower smoothing
    than TD3's own values taken in ``u`` units.

    Args:
      config: TD3 hyperparameters (its ``target_noise``, ``target_noise_clip``).
      k: plan length.
      max_embedding: the embedding's ``max_embedding`` (> 0).

    Returns:
      A copy of ``config`` with the two smoothing fields replaced.

    Raises:
      InputError: ``k`` is not a positive integer or ``max_embedding`` not positive and
        finite.
    """
    check_config(config, TD3Config, "DynE-TD3")
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise InputError(f"k: must be a positive integer, got {k!r}")
    scale = float(max_embedding)
    if not np.isfinite(scale) or scale <= 0:
        raise InputError(f"max_embedding: must be positive and finite, got {max_embedding!r}")
    return dataclasses.replace(
        config,
        target_noise=config.target_noise / int(k),
        target_noise_clip=config.target_noise_clip / scale,
    )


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


class Planner:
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


@partial(jax.jit, static_argnames=("embed_dim",))
def behaviour(
    state: DynETD3State, obs: jax.Array, key: jax.Array, warm: jax.Array, embed_dim: int
) -> jax.Array:
    random_u = jax.random.uniform(key, (embed_dim,), minval=-1.0, maxval=1.0)
    u = policy(state.actor, obs, state.config)
    noise = state.config.exploration_noise * jax.random.normal(key, u.shape, u.dtype)
    """A plan's embedded action: uniform in ``[-1, 1]^{z_a}`` if ``warm``, else
    ``clip(π(s) + N(0, σ²), -1, 1)`` (both from ``key``)."""
    return jnp.where(warm, random_u, jnp.clip(u + noise, -1.0, 1.0))
