"""DynE-TD3 targets and losses (thesis §5.3.2, eq. 5.5-5.6), pure functions.

The critic ``Q(s, z, i)`` scores being at step ``i`` (``0 <= i < k``) of the embedded
action ``z`` in state ``s``; ``i`` enters the critic as a one-hot vector of length k,
concatenated to ``[s, z]`` (``step_encoding="one_hot"``, the default). The authors' code
appends ``i`` as one scalar and repeats ``[z, i]`` ``r = max(1, ⌊S/2 / (z_a + 1)⌋)`` times
so the action is not drowned by a high-dimensional state: ``[s, [z, i] × r]``
(``step_encoding="authors"``). For a stored raw step at plan step ``i`` the target is
eq. 5.5:

    y = r_i + γ r_{i+1} + ... + γ^(n-i-1) r_{n-1}  +  γ^(n-i) (1 - d) min_j Q'_j(s_n, z', i')

where ``n`` is the number of plan steps actually executed (``k`` unless the episode
ended inside the plan) and ``s_n`` the state where the plan stopped:

* plan completed (``n = k``): ``s_n`` is the replan state, ``z' = clip(π'(s_n) + clip(ε,
  -c, c), -1, 1)`` (TD3's target smoothing) and ``i' = 0``;
* a terminal state inside the plan: ``d = 1``, no bootstrap;
* a time-out inside the plan (``n < k``, not terminal): the state is not terminal, so the
  target still bootstraps, from finishing the *same* plan: ``z' = z`` and ``i' = n``
  (eq. 5.5 applied at step ``n``), without smoothing noise.

The actor follows eq. 5.6: ``-mean_B Q_1(s, π(s), 0)``, plans always start at ``i = 0``.
Embedded actions live in ``[-1, 1]^{z_a}`` as in :class:`~frugalrl.dyne.DynEActionWrapper`
(``z = u * max_embedding`` before decoding).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.agents.common import Info, critic_values
from frugalrl.agents.td3.config import TD3Config
from frugalrl.agents.td3.losses import policy, smoothed_target_action
from frugalrl.core.errors import InputError
from frugalrl.core.networks import MLPParams


class PlanBatch(NamedTuple):
    """Stored raw steps (or a batch of them) with their in-plan targets precomputed.

    Fields:
      obs: ``(..., S)`` state ``s_t`` at the step.
      z: ``(..., z_a)`` the plan's embedded action in ``[-1, 1]``.
      index: ``(...,)`` int32 step ``i`` of the plan at ``s_t``.
      ret: ``(...,)`` float32 discounted in-plan rewards ``Σ_{j<n-i} γ^j r_{t+j}``.
      next_obs: ``(..., S)`` the state ``s_n`` where the plan stopped.
      discount: ``(...,)`` float32 ``γ^(n-i) (1 - terminated)``.
      next_index: ``(...,)`` int32 ``i'``: 0 when the plan completed (replan with π'),
        ``n`` when a time-out cut it (finish the same plan).
    """

    obs: Any
    z: Any
    index: Any
    ret: Any
    next_obs: Any
    discount: Any
    next_index: Any


def plan_targets(
    rewards: Any, gamma: float, k: int, terminated: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-step target pieces for one executed plan (eq. 5.5).

    Args:
      rewards: ``(n,)`` rewards of the ``n`` executed steps (``1 <= n <= k``).
      gamma: discount.
      k: plan length.
      terminated: whether the last executed step reached a terminal state. When
        ``n < k`` and not terminated, the plan was cut by a time-out.

    Returns:
      ``(ret, discount, next_index)`` each ``(n,)``: ``ret[i] = Σ_{j=i}^{n-1} γ^(j-i) r_j``,
      ``discount[i] = γ^(n-i) (1 - terminated)``, ``next_index[i] = 0 if n == k else n``.
    """
    r = np.asarray(rewards, np.float64).reshape(-1)
    n = r.shape[0]
    if int(k) != k or k < 1:
        raise InputError(f"k: must be an integer >= 1, got {k!r}")
    if not 1 <= n <= k:
        raise InputError(f"rewards: a plan executes 1..k={k} steps, got {n}")
    if not 0.0 <= gamma <= 1.0:
        raise InputError(f"gamma: must be in [0, 1], got {gamma!r}")
    ret = np.zeros(n)
    acc = 0.0
    for i in range(n - 1, -1, -1):
        acc = r[i] + gamma * acc
        ret[i] = acc
    discount = gamma ** (n - np.arange(n, dtype=np.float64)) * (0.0 if terminated else 1.0)
    next_index = np.full(n, 0 if n == k else n, np.int32)
    return ret.astype(np.float32), discount.astype(np.float32), next_index


STEP_ENCODINGS = ("one_hot", "authors")
"""How the critic sees ``(z, i)``: ``[z, one_hot(i)]`` or the authors' ``[z, i] × r``."""


def check_step_encoding(step_encoding: Any) -> str:
    """``step_encoding`` if it is one of :data:`STEP_ENCODINGS`, else InputError naming it."""
    if not isinstance(step_encoding, str) or step_encoding not in STEP_ENCODINGS:
        raise InputError(f"step_encoding: must be one of {STEP_ENCODINGS}, got {step_encoding!r}")
    return step_encoding


def action_repeat(obs_dim: int, embed_dim: int) -> int:
    """The authors' critic repeats ``[z, i]`` ``max(1, ⌊S/2 / (z_a + 1)⌋)`` times."""
    return max(1, int(0.5 * obs_dim // (embed_dim + 1)))


def critic_action_dim(obs_dim: int, embed_dim: int, k: int, step_encoding: str = "one_hot") -> int:
    """Width of the critic's non-state input (what :func:`critic_action` returns)."""
    if check_step_encoding(step_encoding) == "authors":
        return (embed_dim + 1) * action_repeat(obs_dim, embed_dim)
    return embed_dim + k


def step_features(index: jax.Array, k: int) -> jax.Array:
    """The critic's default encoding of the plan step: ``one_hot(i, k)``, shape ``(..., k)``."""
    return jax.nn.one_hot(index, k, dtype=jnp.float32)


def critic_action(
    obs_dim: int, z: jax.Array, index: jax.Array, k: int, step_encoding: str = "one_hot"
) -> jax.Array:
    """The critic's action input: ``[z, one_hot(i)]`` or the authors' ``[z, i] × r``."""
    if check_step_encoding(step_encoding) == "authors":
        zi = jnp.concatenate([z, jnp.asarray(index, z.dtype)[..., None]], axis=-1)
        reps = action_repeat(obs_dim, z.shape[-1])
        return jnp.tile(zi, (*([1] * (zi.ndim - 1)), reps))
    return jnp.concatenate([z, step_features(index, k)], axis=-1)


def q_values(
    critic: MLPParams,
    obs: jax.Array,
    z: jax.Array,
    index: jax.Array,
    k: int,
    activation: str,
    step_encoding: str = "one_hot",
) -> jax.Array:
    """Twin critics ``Q_j(s, z, i)`` on ``[s, critic_action(z, i)]``: shape ``(2, ...)``."""
    u = critic_action(obs.shape[-1], z, index, k, step_encoding)
    return critic_values(critic, obs, u, activation)


def critic_target(
    target_critic: MLPParams,
    target_actor: MLPParams,
    batch: PlanBatch,
    noise: jax.Array,
    config: TD3Config,
    k: int,
    step_encoding: str = "one_hot",
) -> jax.Array:
    """Stop-gradiented eq. 5.5 target ``ret + discount * min_j Q'_j(s_n, z', i')``.

    Args:
      target_critic: stacked target critics.
      target_actor: target policy.
      batch: ``(B,)`` plan steps.
      noise: ``(B, z_a)`` standard normal draws (scaled by ``config.target_noise``).
      config: TD3 hyperparameters.
      k: plan length.
      step_encoding: the critic's encoding of ``(z, i)`` (:data:`STEP_ENCODINGS`).

    Returns:
      ``(B,)`` targets.
    """
    next_z = policy(target_actor, batch.next_obs, config)
    next_z = smoothed_target_action(next_z, config.target_noise * noise, config.target_noise_clip)
    replan = (batch.next_index == 0)[..., None]
    next_z = jnp.where(replan, next_z, batch.z)
    next_q = q_values(
        target_critic,
        batch.next_obs,
        next_z,
        batch.next_index,
        k,
        config.activation,
        step_encoding,
    )
    return jax.lax.stop_gradient(batch.ret + batch.discount * jnp.min(next_q, axis=0))


def critic_loss(
    critic: MLPParams,
    target_critic: MLPParams,
    target_actor: MLPParams,
    batch: PlanBatch,
    noise: jax.Array,
    config: TD3Config,
    k: int,
    step_encoding: str = "one_hot",
) -> tuple[jax.Array, Info]:
    """Twin critic loss ``Σ_j mean_B (Q_j(s, z, i) - y)²`` with ``y`` from :func:`critic_target`.

    Returns:
      ``(loss, {"critic_loss", "q_mean", "target_mean"})``.
    """
    target = critic_target(target_critic, target_actor, batch, noise, config, k, step_encoding)
    q = q_values(critic, batch.obs, batch.z, batch.index, k, config.activation, step_encoding)
    loss = jnp.sum(jnp.mean((q - target[None]) ** 2, axis=-1))
    return loss, {"critic_loss": loss, "q_mean": jnp.mean(q), "target_mean": jnp.mean(target)}


def actor_loss(
    actor: MLPParams,
    critic: MLPParams,
    obs: jax.Array,
    config: TD3Config,
    k: int,
    step_encoding: str = "one_hot",
) -> tuple[jax.Array, Info]:
    """Eq. 5.6: ``-mean_B Q_1(s, π(s), 0)`` (a new plan starts at step 0).

    Returns:
      ``(loss, {"actor_loss"})``.
    """
    q1 = jax.tree.map(lambda x: x[:1], jax.lax.stop_gradient(critic))
    index = jnp.zeros(obs.shape[:-1], jnp.int32)
    z = policy(actor, obs, config)
    q = q_values(q1, obs, z, index, k, config.activation, step_encoding)[0]
    loss = -jnp.mean(q)
    return loss, {"actor_loss": loss}
