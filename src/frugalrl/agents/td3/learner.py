"""TD3 learner: twin critics every step; actor and all targets every ``policy_delay`` steps.

Each gradient step (:func:`update_step`), one jitted program following the official code
(``TD3.py`` ``train``):

1. critic: one Adam step on the smoothed clipped double-Q loss (key: smoothing noise);
2. if ``step % policy_delay == 0`` (``step`` counting this update, so the first actor
   update is the 2nd step, as ``total_it`` in the official code): one Adam step of the
   actor on ``-Q_1(s, pi(s))`` through the *updated* critic, then Polyak updates of the
   target actor and target critics. Done under ``lax.cond`` so skipped steps cost nothing.

Behaviour actions: ``clip(pi(s) + N(0, exploration_noise^2), -1, 1)``; evaluation: ``pi(s)``.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import optax
from flax import struct

from frugalrl.agents.common import (
    Info,
    check_batch,
    check_config,
    check_obs,
    check_spec,
    copy_tree,
    init_ensemble,
    make_update_fns,
)
from frugalrl.agents.td3.config import TD3Config
from frugalrl.agents.td3.losses import actor_loss, critic_loss, policy
from frugalrl.core.networks import MLPParams, mlp_init
from frugalrl.core.targets import soft_update
from frugalrl.core.types import EnvSpec, Transition


class TD3State(struct.PyTreeNode):
    """Everything TD3 learns; a pytree (``config`` and ``spec`` are static metadata)."""

    actor: MLPParams
    """Deterministic policy MLP (tanh applied to its output)."""
    target_actor: MLPParams
    """Polyak-averaged copy of ``actor``."""
    critic: MLPParams
    """Twin Q MLPs on ``[s, a]`` stacked on a leading axis of size 2."""
    target_critic: MLPParams
    """Polyak-averaged copy of ``critic``."""
    actor_opt_state: Any
    """Adam state of the policy."""
    critic_opt_state: Any
    """Adam state of the critics."""
    step: jax.Array
    """int32 number of gradient (critic) steps done."""
    config: TD3Config = struct.field(pytree_node=False)
    """Hyperparameters (static)."""
    spec: EnvSpec = struct.field(pytree_node=False)
    """Environment spaces (static)."""


def optimizers(config: TD3Config) -> tuple[optax.GradientTransformation, ...]:
    """The actor's and the critics' Adam optimisers (shared with DynE-TD3)."""
    return optax.adam(config.actor_lr), optax.adam(config.critic_lr)


def init(key: jax.Array, spec: EnvSpec, config: TD3Config | None = None) -> TD3State:
    """Initial TD3 state; targets are copies of the online networks.

    Args:
      key: PRNG key.
      spec: environment spaces; must be continuous.
      config: hyperparameters (``TD3_PRESETS["default"]`` if ``None``).

    Returns:
      A :class:`TD3State` with ``step = 0``.

    Raises:
      InputError: ``spec`` is discrete (names ``spec``) or ``config`` is not a TD3Config.
    """
    config = TD3Config() if config is None else config
    check_config(config, TD3Config, "TD3")
    check_spec(spec, discrete=False, agent="TD3")
    return _init(key, spec, config)


@partial(jax.jit, static_argnums=(1, 2))
def _init(key: jax.Array, spec: EnvSpec, config: TD3Config) -> TD3State:
    assert spec.action_dim is not None
    actor_key, critic_key = jax.random.split(key)
    actor = mlp_init(actor_key, (spec.obs_dim, *config.actor_hidden, spec.action_dim))
    critic = init_ensemble(
        critic_key, (spec.obs_dim + spec.action_dim, *config.critic_hidden, 1), 2
    )
    return TD3State(**fresh_learned_fields(actor, critic, config), config=config, spec=spec)


def fresh_learned_fields(actor: Any, critic: Any, config: TD3Config) -> dict[str, Any]:
    """The learned fields of a new TD3-shaped state (TD3, DynE-TD3, pixel TD3): targets
    copied from the networks, fresh Adam states, ``step`` 0."""
    actor_opt, critic_opt = optimizers(config)
    return {
        "actor": actor,
        "target_actor": copy_tree(actor),
        "critic": critic,
        "target_critic": copy_tree(critic),
        "actor_opt_state": actor_opt.init(actor),
        "critic_opt_state": critic_opt.init(critic),
        "step": jnp.zeros((), jnp.int32),
    }


def delayed_actor_update(
    state: Any,
    critic: Any,
    critic_opt_state: Any,
    step: jax.Array,
    actor_grads: Any,
    actor_opt: optax.GradientTransformation,
    config: TD3Config,
) -> tuple[Any, jax.Array, jax.Array]:
    """TD3's delayed half of an update: every ``policy_delay`` steps one actor step and a
    Polyak move of both targets; the new critic is stored either way.

    Shared by TD3 and DynE-TD3, whose states have the same actor/critic fields.

    Args:
      state: the state before the update (``actor``, ``target_actor``, ``target_critic``,
        ``actor_opt_state`` are read).
      critic: the critic after this step's critic update.
      critic_opt_state: its optimiser state.
      step: the new update count.
      actor_grads: ``actor -> (grads, {"actor_loss": ...})`` of the actor loss.
      actor_opt: the actor's optimiser.
      config: ``policy_delay`` and ``tau`` are read.

    Returns:
      ``(new_state, actor_loss, actor_updated)`` (loss 0 on steps without an actor update).
    """

    def actor_and_targets(args: tuple[Any, ...]) -> tuple[Any, ...]:
        actor, actor_opt_state, target_actor, target_critic = args
        grads, actor_info = actor_grads(actor)
        updates, actor_opt_state = actor_opt.update(grads, actor_opt_state, actor)
        actor = optax.apply_updates(actor, updates)
        target_actor = soft_update(target_actor, actor, config.tau)
        target_critic = soft_update(target_critic, critic, config.tau)
        return actor, actor_opt_state, target_actor, target_critic, actor_info["actor_loss"]

    def skip(args: tuple[Any, ...]) -> tuple[Any, ...]:
        return (*args, jnp.zeros((), jnp.float32))

    args = (state.actor, state.actor_opt_state, state.target_actor, state.target_critic)
    do_actor = step % config.policy_delay == 0
    if config.policy_delay == 1:
        out = actor_and_targets(args)
    else:
        out = jax.lax.cond(do_actor, actor_and_targets, skip, args)
    actor, actor_opt_state, target_actor, target_critic, a_loss = out
    new_state = state.replace(
        actor=actor,
        target_actor=target_actor,
        critic=critic,
        target_critic=target_critic,
        actor_opt_state=actor_opt_state,
        critic_opt_state=critic_opt_state,
        step=step,
    )
    return new_state, a_loss, jnp.asarray(do_actor)


def update_step(state: TD3State, batch: Transition, key: jax.Array) -> tuple[TD3State, Info]:
    """One TD3 gradient step (critic; delayed actor and targets); pure, not jitted.

    Args:
      state: current state.
      batch: ``(B,)`` transitions.
      key: PRNG key; ``jax.random.normal(key, (B, |A|))`` is the target smoothing noise.

    Returns:
      ``(new_state, info)``: ``critic_loss``, ``q_mean``, ``target_mean``, ``actor_loss``
      (0 on steps without an actor update) and ``actor_updated`` (0/1).
    """
    check_batch(batch, state.spec, "TD3")
    batch = Transition(*(jnp.asarray(x) for x in batch))
    assert state.spec.action_dim is not None
    noise_shape = (*jnp.shape(batch.reward), state.spec.action_dim)
    return td3_gradient_step(state, batch, key, noise_shape, critic_loss, actor_loss)


def td3_gradient_step(
    state: Any,
    batch: Any,
    key: jax.Array,
    noise_shape: tuple[int, ...],
    critic_loss_fn: Callable[..., Any],
    actor_loss_fn: Callable[..., Any],
    *loss_args: Any,
) -> tuple[Any, Info]:
    """The TD3 gradient step that TD3, DynE-TD3 and pixel TD3 share; pure, not jitted.

    One critic step on ``critic_loss_fn(critic, target_critic, target_actor, batch, noise,
    config, *loss_args)`` with ``noise = jax.random.normal(key, noise_shape)`` (the target
    smoothing noise), then the delayed actor and target update of
    :func:`delayed_actor_update` on ``actor_loss_fn(actor, critic, batch.obs, config,
    *loss_args)``. ``state`` is any TD3-shaped state (``actor``, ``critic``, their targets
    and optimiser states, ``step``, ``config``).

    Returns:
      ``(new_state, info)``: the critic loss's info plus ``actor_loss`` (0 on steps
      without an actor update) and ``actor_updated`` (0/1).
    """
    config = state.config
    actor_opt, critic_opt = optimizers(config)
    noise = jax.random.normal(key, noise_shape, jnp.float32)
    grads, info = jax.grad(critic_loss_fn, has_aux=True)(
        state.critic, state.target_critic, state.target_actor, batch, noise, config, *loss_args
    )
    updates, critic_opt_state = critic_opt.update(grads, state.critic_opt_state, state.critic)
    critic = optax.apply_updates(state.critic, updates)
    step = state.step + 1

    def actor_grads(actor: Any) -> Any:
        return jax.grad(actor_loss_fn, has_aux=True)(actor, critic, batch.obs, config, *loss_args)

    new_state, a_loss, do_actor = delayed_actor_update(
        state, critic, critic_opt_state, step, actor_grads, actor_opt, config
    )
    return new_state, {**info, "actor_loss": a_loss, "actor_updated": do_actor.astype(jnp.float32)}


update, update_many = make_update_fns(update_step)
"""``update(state, batch (B,), key)`` and ``update_many(state, batch (U, B), key)``, jitted,
state donated (use the returned state). ``update_many`` uses ``jax.random.split(key, U)``."""


@partial(jax.jit, static_argnames=("deterministic",))
def act(state: TD3State, obs: jax.Array, key: jax.Array, deterministic: bool = False) -> jax.Array:
    """``pi(s)`` if ``deterministic`` else ``clip(pi(s) + N(0, exploration_noise^2), -1, 1)``.

    Args:
      state: TD3 state.
      obs: ``(obs_dim,)`` or ``(B, obs_dim)``.
      key: PRNG key for the exploration noise (unused when deterministic).
      deterministic: evaluation mode.

    Returns:
      Actions in ``[-1, 1]``, shape ``(action_dim,)`` or ``(B, action_dim)``.
    """
    check_obs(obs, state.spec)
    action = policy(state.actor, jnp.asarray(obs, jnp.float32), state.config)
    if deterministic:
        return action
    noise = state.config.exploration_noise * jax.random.normal(key, action.shape, action.dtype)
    return jnp.clip(action + noise, -1.0, 1.0)
