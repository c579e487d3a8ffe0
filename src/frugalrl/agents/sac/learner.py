"""SAC learner: one immutable state and a fused critic -> actor -> temperature step.

Each gradient step (:func:`update_step`), in one jitted program:

1. critic: one Adam step on ``J_Q`` (eq. 5), with the current alpha;
2. actor: one Adam step on ``J_pi`` (eq. 7) through the *updated* critics;
3. temperature: one Adam step on ``J(alpha)`` (eq. 18), reusing the actor's log-probs (no
   second policy pass);
4. target critics: Polyak step (tau) when ``step % target_update_period == 0``.

This is the order of pytorch_sac and jaxrl. Randomness: one draw
``noise = jax.random.normal(key, (2, B, |A|))`` per step; ``noise[0]`` gives
``a' ~ pi(.|s')`` in the critic target, ``noise[1]`` the reparameterised ``a~ ~ pi(.|s)`` of
the actor (one PRNG kernel instead of two: cheaper to run and to compile). Both twin
critics are evaluated in one vmapped pass on parameters stacked on a leading axis of size 2,
every layer one batched matmul over the pair (``frugalrl.agents.common.apply_ensemble``:
the shared input is broadcast to both members, which keeps XLA from merging their first
layers into one matmul and transposing its output; same math, values equal to the
shared-input pass up to float32 rounding, a few 1e-6 relative).
"""

from __future__ import annotations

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
from frugalrl.agents.sac.config import SACConfig
from frugalrl.agents.sac.losses import actor_loss, critic_loss, policy_outputs, temperature_loss
from frugalrl.core.distributions import tanh_gaussian_mode
from frugalrl.core.networks import MLPParams, mlp_init
from frugalrl.core.targets import periodic_update
from frugalrl.core.types import EnvSpec, Transition


class SACState(struct.PyTreeNode):
    """Everything SAC learns; a pytree (``config`` and ``spec`` are static metadata)."""

    actor: MLPParams
    """Policy MLP ``obs -> (mean, raw log-std)``."""
    critic: MLPParams
    """Twin Q MLPs on ``[s, a]``, stacked on a leading axis of size 2."""
    target_critic: MLPParams
    """Polyak-averaged copy of ``critic``."""
    log_alpha: jax.Array
    """Scalar log temperature."""
    actor_opt_state: Any
    """Adam state of the policy."""
    critic_opt_state: Any
    """Adam state of the critics."""
    temperature_opt_state: Any
    """Adam state of ``log_alpha``."""
    step: jax.Array
    """int32 number of gradient steps done."""
    config: SACConfig = struct.field(pytree_node=False)
    """Hyperparameters (static)."""
    spec: EnvSpec = struct.field(pytree_node=False)
    """Environment spaces (static)."""


def target_entropy(config: SACConfig, spec: EnvSpec) -> float:
    """``Hbar``: ``config.target_entropy`` or the paper's ``-|A|`` (Haarnoja et al. 2018b, §5)."""
    if config.target_entropy is not None:
        return float(config.target_entropy)
    assert spec.action_dim is not None
    return -float(spec.action_dim)


def _optimizers(
    config: SACConfig,
) -> tuple[
    optax.GradientTransformation, optax.GradientTransformation, optax.GradientTransformation
]:
    return (
        optax.adam(config.actor_lr),
        optax.adam(config.critic_lr),
        optax.adam(config.temperature_lr),
    )


def init(key: jax.Array, spec: EnvSpec, config: SACConfig | None = None) -> SACState:
    """Initial SAC state: LeCun-normal MLPs, target critics = critics, ``alpha = init_temperature``.

    Args:
      key: PRNG key (split into actor and critic keys).
      spec: environment spaces; must be continuous.
      config: hyperparameters (``SAC_PRESETS["default"]`` if ``None``).

    Returns:
      A :class:`SACState` with ``step = 0``.

    Raises:
      InputError: ``spec`` is discrete (names ``spec``) or ``config`` is not a SACConfig.
    """
    config = SACConfig() if config is None else config
    check_config(config, SACConfig, "SAC")
    check_spec(spec, discrete=False, agent="SAC")
    return _init(key, spec, config)


@partial(jax.jit, static_argnums=(1, 2))
def _init(key: jax.Array, spec: EnvSpec, config: SACConfig) -> SACState:
    assert spec.action_dim is not None
    actor_key, critic_key = jax.random.split(key)
    actor = mlp_init(actor_key, (spec.obs_dim, *config.actor_hidden, 2 * spec.action_dim))
    critic = init_ensemble(
        critic_key, (spec.obs_dim + spec.action_dim, *config.critic_hidden, 1), 2
    )
    log_alpha = jnp.asarray(jnp.log(config.init_temperature), jnp.float32)
    actor_opt, critic_opt, temp_opt = _optimizers(config)
    return SACState(
        actor=actor,
        critic=critic,
        target_critic=copy_tree(critic),
        log_alpha=log_alpha,
        actor_opt_state=actor_opt.init(actor),
        critic_opt_state=critic_opt.init(critic),
        temperature_opt_state=temp_opt.init(log_alpha),
        step=jnp.zeros((), jnp.int32),
        config=config,
        spec=spec,
    )


def update_step(state: SACState, batch: Transition, key: jax.Array) -> tuple[SACState, Info]:
    """One SAC gradient step (critic, actor, temperature, target); pure, not jitted.

    Args:
      state: current state.
      batch: ``(B,)`` transitions.
      key: PRNG key for this step.

    Returns:
      ``(new_state, info)`` with scalar ``critic_loss``, ``actor_loss``,
      ``temperature_loss``, ``alpha``, ``entropy``, ``q_mean``, ``target_mean``.
    """
    config, spec = state.config, state.spec
    check_batch(batch, spec, "SAC")
    batch = Transition(*(jnp.asarray(x) for x in batch))
    actor_opt, critic_opt, temp_opt = _optimizers(config)
    # one normal draw per step: [0] -> a' ~ pi(.|s') (critic), [1] -> a~ ~ pi(.|s) (actor)
    assert spec.action_dim is not None
    noise = jax.random.normal(key, (2, *jnp.shape(batch.reward), spec.action_dim), jnp.float32)
    alpha = jnp.exp(state.log_alpha)

    grads, critic_info = jax.grad(critic_loss, has_aux=True)(
        state.critic, state.target_critic, state.actor, alpha, batch, noise[0], config
    )
    updates, critic_opt_state = critic_opt.update(grads, state.critic_opt_state, state.critic)
    critic = optax.apply_updates(state.critic, updates)

    grads, actor_info = jax.grad(actor_loss, has_aux=True)(
        state.actor, critic, alpha, batch.obs, noise[1], config
    )
    updates, actor_opt_state = actor_opt.update(grads, state.actor_opt_state, state.actor)
    actor = optax.apply_updates(state.actor, updates)

    log_alpha, temp_opt_state = state.log_alpha, state.temperature_opt_state
    temp_info: Info = {}
    if config.learn_temperature:
        grad, temp_info = jax.grad(temperature_loss, has_aux=True)(
            state.log_alpha, actor_info["log_prob"], target_entropy(config, spec)
        )
        updates, temp_opt_state = temp_opt.update(grad, temp_opt_state, log_alpha)
        log_alpha = optax.apply_updates(log_alpha, updates)

    step = state.step + 1
    target_critic = periodic_update(
        state.target_critic, critic, step, config.target_update_period, config.tau
    )
    new_state = state.replace(
        actor=actor,
        critic=critic,
        target_critic=target_critic,
        log_alpha=log_alpha,
        actor_opt_state=actor_opt_state,
        critic_opt_state=critic_opt_state,
        temperature_opt_state=temp_opt_state,
        step=step,
    )
    info = {**critic_info, **actor_info, **temp_info}
    info.pop("log_prob")
    info.setdefault("temperature_loss", jnp.zeros(()))
    info["alpha"] = alpha
    return new_state, info


update, update_many = make_update_fns(update_step)
"""``update(state, batch (B,), key)`` and ``update_many(state, batch (U, B), key)``, jitted,
state donated (use the returned state). ``update_many`` uses ``jax.random.split(key, U)``."""


@partial(jax.jit, static_argnames=("deterministic",))
def act(state: SACState, obs: jax.Array, key: jax.Array, deterministic: bool = False) -> jax.Array:
    """Policy action: ``tanh(mean + std * eps)`` or, if ``deterministic``, ``tanh(mean)``.

    Args:
      state: SAC state.
      obs: ``(obs_dim,)`` or ``(B, obs_dim)``.
      key: PRNG key (unused when deterministic).
      deterministic: evaluation mode.

    Returns:
      Actions in ``(-1, 1)``, shape ``(action_dim,)`` or ``(B, action_dim)``.
    """
    check_obs(obs, state.spec)
    mean, log_std = policy_outputs(state.actor, jnp.asarray(obs, jnp.float32), state.config)
    if deterministic:
        return tanh_gaussian_mode(mean)
    return jnp.tanh(mean + jnp.exp(log_std) * jax.random.normal(key, mean.shape, mean.dtype))
