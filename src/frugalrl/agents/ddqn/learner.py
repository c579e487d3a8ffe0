"""DDQN learner: one Adam step on the soft-DoubleDQN loss, hard target copy every N steps.

Behaviour: ``a ~ softmax(Q(s, .)/temperature)`` (Boltzmann, thesis eq. 3.11); evaluation:
``argmax_a Q(s, a)``. The update uses no randomness (the key is accepted for a uniform
agent interface).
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
    make_update_fns,
)
from frugalrl.agents.ddqn.config import DDQNConfig
from frugalrl.agents.ddqn.losses import q_loss, q_values_all
from frugalrl.core.distributions import boltzmann_log_probs, boltzmann_sample
from frugalrl.core.networks import MLPParams, mlp_init
from frugalrl.core.targets import periodic_update
from frugalrl.core.types import EnvSpec, Transition


class DDQNState(struct.PyTreeNode):
    """Everything DDQN learns; a pytree (``config`` and ``spec`` are static metadata)."""

    q: MLPParams
    """Online Q MLP on ``[s, one_hot(a)]``."""
    target_q: MLPParams
    """Target copy of ``q``."""
    opt_state: Any
    """Adam state of ``q``."""
    step: jax.Array
    """int32 number of gradient steps done."""
    config: DDQNConfig = struct.field(pytree_node=False)
    """Hyperparameters (static)."""
    spec: EnvSpec = struct.field(pytree_node=False)
    """Environment spaces (static)."""


def init(key: jax.Array, spec: EnvSpec, config: DDQNConfig | None = None) -> DDQNState:
    """Initial DDQN state; the target is a copy of the online Q.

    Args:
      key: PRNG key.
      spec: environment spaces; must be discrete.
      config: hyperparameters (``DDQN_PRESETS["default"]`` if ``None``).

    Returns:
      A :class:`DDQNState` with ``step = 0``.

    Raises:
      InputError: ``spec`` is continuous (names ``spec``) or ``config`` is not a DDQNConfig.
    """
    config = DDQNConfig() if config is None else config
    check_config(config, DDQNConfig, "DDQN")
    check_spec(spec, discrete=True, agent="DDQN")
    return _init(key, spec, config)


@partial(jax.jit, static_argnums=(1, 2))
def _init(key: jax.Array, spec: EnvSpec, config: DDQNConfig) -> DDQNState:
    assert spec.num_actions is not None
    q = mlp_init(key, (spec.obs_dim + spec.num_actions, *config.hidden, 1))
    return DDQNState(
        q=q,
        target_q=copy_tree(q),
        opt_state=optax.adam(config.learning_rate).init(q),
        step=jnp.zeros((), jnp.int32),
        config=config,
        spec=spec,
    )


def update_step(state: DDQNState, batch: Transition, key: jax.Array) -> tuple[DDQNState, Info]:
    """One DDQN gradient step and, every ``target_update_period`` steps, a hard target copy.

    Args:
      state: current state.
      batch: ``(B,)`` transitions with int actions.
      key: unused (the soft-DoubleDQN target is an exact expectation over actions).

    Returns:
      ``(new_state, info)`` with ``q_loss``, ``q_mean``, ``target_mean``.
    """
    del key
    config = state.config
    check_batch(batch, state.spec, "DDQN")
    batch = Transition(*(jnp.asarray(x) for x in batch))
    opt = optax.adam(config.learning_rate)
    grads, info = jax.grad(q_loss, has_aux=True)(state.q, state.target_q, batch, config)
    updates, opt_state = opt.update(grads, state.opt_state, state.q)
    q = optax.apply_updates(state.q, updates)
    step = state.step + 1
    target_q = periodic_update(state.target_q, q, step, config.target_update_period)
    return state.replace(q=q, target_q=target_q, opt_state=opt_state, step=step), info


update, update_many = make_update_fns(update_step)
"""``update(state, batch (B,), key)`` and ``update_many(state, batch (U, B), key)``, jitted,
state donated (use the returned state)."""


@partial(jax.jit, static_argnames=("deterministic",))
def act(state: DDQNState, obs: jax.Array, key: jax.Array, deterministic: bool = False) -> jax.Array:
    """Boltzmann action ``a ~ softmax(Q(s,.)/tau)`` or, if ``deterministic``, ``argmax Q(s,.)``.

    Args:
      state: DDQN state.
      obs: ``(obs_dim,)`` or ``(B, obs_dim)``.
      key: PRNG key (unused when deterministic).
      deterministic: evaluation mode (greedy).

    Returns:
      int32 action(s), shape ``()`` or ``(B,)``.
    """
    check_obs(obs, state.spec)
    q = q_values_all(state.q, jnp.asarray(obs, jnp.float32), state.config)
    if deterministic:
        return jnp.argmax(q, axis=-1).astype(jnp.int32)
    return boltzmann_sample(key, q, state.config.temperature)


def log_probs(state: DDQNState, obs: jax.Array) -> jax.Array:
    """``log pi(.|s)`` of the Boltzmann policy :func:`act` samples: ``(..., A)``.

    Args:
      state: DDQN state.
      obs: ``(obs_dim,)`` or ``(B, obs_dim)``.

    Returns:
      Log-probabilities over all actions, ``log softmax(Q(s,.)/tau)``.
    """
    q = q_values_all(state.q, jnp.asarray(obs, jnp.float32), state.config)
    return boltzmann_log_probs(q, state.config.temperature)
