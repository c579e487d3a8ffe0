"""Pieces shared by the agents: twin critics, validation, and the jitted update wrappers.

``make_update_fns(step)`` turns one pure gradient step ``step(state, batch, key) ->
(state, info)`` into

* ``update``: ``step`` jitted whole, the state buffers donated;
* ``update_many``: ``U`` steps fused in one jitted ``lax.scan`` over a ``(U, B, ...)``
  batch, the ``u``-th step using ``jax.random.split(key, U)[u]``; info is the mean over
  the ``U`` steps. ``update_many(s, b, k)`` equals ``U`` calls ``update(s, b[u], ks[u])``.

Both *donate* the input state (``jax.jit(..., donate_argnums=0)``): its buffers are reused
for the output, so the caller must use the returned state and never touch the old one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import jax
import jax.numpy as jnp

from frugalrl.core.errors import InputError
from frugalrl.core.networks import ACTIVATIONS, MLPParams, mlp_apply, mlp_init
from frugalrl.core.types import EnvSpec, Transition

S = TypeVar("S")
Info = dict[str, jax.Array]
StepFn = Callable[[S, Transition, jax.Array], tuple[S, Info]]


def init_ensemble(key: jax.Array, sizes: Sequence[int], n: int) -> MLPParams:
    """``n`` independently initialised MLPs stacked on a leading axis (vmapped ``mlp_init``)."""
    return jax.vmap(lambda k: mlp_init(k, sizes))(jax.random.split(key, n))


def apply_ensemble(params: MLPParams, x: jax.Array, activation: str = "relu") -> jax.Array:
    """Apply stacked MLPs with scalar output to shared inputs in one batched pass.

    Every layer is one batched matmul over the ``n`` members (``(n, B, d) @ (n, d, h)``).
    The shared input is first broadcast to ``(n, ..., d_in)`` behind an
    ``optimization_barrier``: left shared, XLA merges the members' first layers into one
    ``(B, d_in) @ (d_in, n h)`` matmul whose ``(B, n h)`` output (and, backwards, the
    gradient) it then transposes to and from ``(n, B, h)`` for the next layer, two copies
    of every first-layer activation per pass. The broadcast copies only the small input
    instead (measured ~5% faster for the 2x256 SAC update on HalfCheetah shapes, see
    ``benchmarks/agents.py``). Each member computes exactly the products
    :func:`apply_ensemble_shared` does; the values agree with it to float32 rounding
    (a few 1e-6 relative, from the different matmul kernels), the math is unchanged.

    Args:
      params: stacked parameters with leading ensemble axis ``n``.
      x: inputs ``(..., d_in)``, shared by every member.
      activation: hidden activation.

    Returns:
      ``(n, ...)`` outputs (the last, size-1 axis squeezed).
    """
    n = jax.tree.leaves(params)[0].shape[0]
    xs = jax.lax.optimization_barrier(jnp.broadcast_to(x, (n, *jnp.shape(x))))
    out = jax.vmap(lambda p, xi: mlp_apply(p, xi, activation))(params, xs)
    return out[..., 0]


def apply_ensemble_shared(params: MLPParams, x: jax.Array, activation: str = "relu") -> jax.Array:
    """:func:`apply_ensemble` as it was before the broadcast input: ``vmap`` over the
    members with ``x`` shared (unbatched). Same outputs; kept as the reference the tests
    and ``benchmarks/agents.py`` compare against."""
    out = jax.vmap(lambda p: mlp_apply(p, x, activation))(params)
    return out[..., 0]


def critic_values(
    params: MLPParams, obs: jax.Array, action: jax.Array, activation: str = "relu"
) -> jax.Array:
    """Twin (ensemble) critics ``Q_j(s, a)`` on concatenated ``[s, a]``: shape ``(n, ...)``."""
    return apply_ensemble(params, jnp.concatenate([obs, action], axis=-1), activation)


def copy_tree(tree: Any) -> Any:
    """A copy with fresh buffers (so online and target params can be donated together)."""
    return jax.tree.map(lambda x: jnp.array(x, copy=True), tree)


def check_spec(spec: Any, *, discrete: bool, agent: str) -> EnvSpec:
    """Raise InputError unless ``spec`` is an EnvSpec with the right kind of action space."""
    if not isinstance(spec, EnvSpec):
        raise InputError(f"spec: expected an EnvSpec, got {type(spec).__name__}")
    if spec.discrete != discrete:
        if discrete:
            raise InputError(
                f"spec: {agent} needs a discrete action space (num_actions), got a continuous "
                f"EnvSpec with action_dim={spec.action_dim}"
            )
        raise InputError(
            f"spec: {agent} needs a continuous action space (action_dim), got a discrete "
            f"EnvSpec with num_actions={spec.num_actions}"
        )
    return spec


def check_config(config: Any, cls: type, agent: str) -> None:
    """Raise InputError unless ``config`` is an instance of ``cls``."""
    if not isinstance(config, cls):
        raise InputError(f"config: {agent} expects a {cls.__name__}, got {type(config).__name__}")


def check_common_config(config: Any) -> None:
    """Validate the fields every agent config has; messages name ``config.FIELD``."""
    for name in ("batch_size", "updates_per_step", "buffer_size"):
        value = getattr(config, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise InputError(f"config.{name}: must be a positive integer, got {value!r}")
    if not isinstance(config.warmup_steps, int) or config.warmup_steps < 0:
        raise InputError(
            f"config.warmup_steps: must be a non-negative integer, got {config.warmup_steps!r}"
        )
    if not 0.0 <= config.gamma <= 1.0:
        raise InputError(f"config.gamma: must be in [0, 1], got {config.gamma!r}")
    for name in ("hidden", "actor_hidden", "critic_hidden"):
        hidden = getattr(config, name, None)
        if hidden is not None and (
            len(hidden) == 0 or any(not isinstance(h, int) or h < 1 for h in hidden)
        ):
            raise InputError(f"config.{name}: must be positive integer widths, got {hidden!r}")
    if config.activation not in ACTIVATIONS:
        raise InputError(
            f"config.activation: must be one of {sorted(ACTIVATIONS)}, got {config.activation!r}"
        )
    for name in ("learning_rate", "actor_lr", "critic_lr", "temperature_lr"):
        value = getattr(config, name, None)
        if value is not None and not value > 0:
            raise InputError(f"config.{name}: must be positive, got {value!r}")


def check_batch(batch: Transition, spec: EnvSpec, agent: str) -> None:
    """Trace-time shape check of a batch (leading axes ``(B,)``); raises InputError."""
    if not isinstance(batch, Transition):
        raise InputError(f"batch: {agent} expects a Transition, got {type(batch).__name__}")
    b = jnp.shape(batch.reward)
    expected = {
        "obs": (*b, spec.obs_dim),
        "next_obs": (*b, spec.obs_dim),
        "action": (*b, *spec.action_shape),
        "terminated": b,
        "truncated": b,
    }
    if len(b) != 1:
        raise InputError(f"batch.reward: expected shape (batch,), got {b}")
    for name, shape in expected.items():
        got = jnp.shape(getattr(batch, name))
        if got != shape:
            raise InputError(f"batch.{name}: expected shape {shape}, got {got}")


def check_obs(obs: jax.Array, spec: EnvSpec) -> None:
    """Trace-time check that ``obs`` is ``(obs_dim,)`` or ``(B, obs_dim)``."""
    shape = jnp.shape(obs)
    if len(shape) not in (1, 2) or shape[-1] != spec.obs_dim:
        raise InputError(
            f"obs: expected shape ({spec.obs_dim},) or (B, {spec.obs_dim}), got {shape}"
        )


def make_update_fns(step: StepFn) -> tuple[StepFn, StepFn]:
    """Jitted ``update`` (one step) and ``update_many`` (``U`` steps in one ``lax.scan``).

    Args:
      step: pure ``(state, batch, key) -> (state, info)``.

    Returns:
      ``(update, update_many)``; both donate their input state.
    """

    def many(state: Any, batch: Transition, key: jax.Array) -> tuple[Any, Info]:
        updates = jnp.shape(batch.reward)[0]
        keys = jax.random.split(key, updates)

        def body(carry: Any, xs: tuple[Transition, jax.Array]) -> tuple[Any, Info]:
            return step(carry, xs[0], xs[1])

        state, infos = jax.lax.scan(body, state, (batch, keys))
        return state, jax.tree.map(lambda x: jnp.mean(x, axis=0), infos)

    return jax.jit(step, donate_argnums=0), jax.jit(many, donate_argnums=0)
