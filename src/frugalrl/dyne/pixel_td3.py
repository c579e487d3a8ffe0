"""TD3 on raw frame stacks with convolutional actor and critics, and a TD3 loop for any env
(thesis §5.6.2, Fig 5.6: the "TD3 from pixels" baseline and TD3 on learned representations).

Pixel TD3: the actor and each of the twin critics has its own DCGAN-style convolutional
encoder (:func:`~frugalrl.dyne.pixel_model.init_conv_encoder`, the state encoder of the
pixel models; its mean head gives ``feature_dim`` features), followed by the TD3 MLP
(``actor_hidden`` / ``critic_hidden``). Frames are uint8 ``(size, size, 3F)`` stacks
(:class:`~frugalrl.dyne.PixelStack`) scaled to [0, 1] inside the networks. Separate
encoders per network follow DDPG's pixel experiments (Lillicrap et al. 2015). The update
is the TD3 step (Fujimoto et al. 2018) with the same pieces as
:mod:`frugalrl.agents.td3`: smoothed clipped double-Q critic loss, delayed actor loss
``-Q_1(s, π(s))`` and Polyak targets (:func:`~frugalrl.agents.td3.learner.
delayed_actor_update`).

:func:`train_td3_env` is a small online TD3 loop for a Gymnasium env object (the runner's
:func:`frugalrl.loop.train` takes registered ids): uniform random actions for
``warmup_steps``, then ``clip(π(s) + N(0, σ²), -1, 1)``; ``updates_per_step`` gradient
steps per environment step once warm; a deterministic evaluation every ``eval_every``
steps and at the end. Its replay keeps observations in their own dtype, so pixel stacks
stay uint8.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from gymnasium import spaces

from frugalrl.agents.common import Info, make_update_fns
from frugalrl.agents.td3.config import TD3Config
from frugalrl.agents.td3.learner import fresh_learned_fields, td3_gradient_step
from frugalrl.agents.td3.losses import clipped_double_q_target, smoothed_target_action
from frugalrl.core.errors import InputError
from frugalrl.core.networks import mlp_apply, mlp_init
from frugalrl.core.types import Transition
from frugalrl.dyne.pixel_model import check_size, conv_encoder_apply, init_conv_encoder
from frugalrl.loop.evaluate import EVAL, TRAIN, episode_seed
from frugalrl.loop.online import StepKeys

Params = dict[str, Any]


@dataclass(frozen=True)
class PixelEncoderConfig:
    """The convolutional encoder of each pixel-TD3 network."""

    base_channels: int = 32
    """Channels of the first 4x4 stride-2 convolution, doubled at every halving."""
    hidden: int = 400
    """Width of the dense layer after the convolutions."""
    feature_dim: int = 100
    """Features handed to the TD3 MLP."""


class PixelTD3State(struct.PyTreeNode):
    """Everything pixel TD3 learns; a pytree (configs and sizes are static)."""

    actor: Params
    """``{"enc", "mlp"}``: conv encoder and policy MLP (tanh on its output)."""
    target_actor: Params
    """Polyak-averaged copy of ``actor``."""
    critic: Params
    """Twin ``{"enc", "mlp"}`` critics stacked on a leading axis of size 2."""
    target_critic: Params
    """Polyak-averaged copy of ``critic``."""
    actor_opt_state: Any
    """Adam state of the policy."""
    critic_opt_state: Any
    """Adam state of the critics."""
    step: jax.Array
    """int32 number of gradient (critic) steps done."""
    config: TD3Config = struct.field(pytree_node=False)
    """TD3 hyperparameters (static)."""
    encoder: PixelEncoderConfig = struct.field(pytree_node=False)
    """Encoder sizes (static)."""
    obs_shape: tuple[int, int, int] = struct.field(pytree_node=False)
    """``(size, size, 3F)``."""
    action_dim: int = struct.field(pytree_node=False)
    """|A|."""


def _net_init(
    key: jax.Array, obs_shape: tuple[int, int, int], enc: PixelEncoderConfig, sizes: tuple[int, ...]
) -> Params:
    k_enc, k_mlp = jax.random.split(key)
    size, _, channels = obs_shape
    return {
        "enc": init_conv_encoder(
            k_enc, size, channels, enc.feature_dim, enc.base_channels, enc.hidden
        ),
        "mlp": mlp_init(k_mlp, sizes),
    }


def features(enc: Params, obs: jax.Array) -> jax.Array:
    """Encoder features of ``(B, H, W, C)`` uint8 (or [0, 255] float) frame stacks."""
    mu, _ = conv_encoder_apply(enc, jnp.asarray(obs, jnp.float32) / 255.0)
    return mu


def pixel_policy(actor: Params, obs: jax.Array, activation: str = "relu") -> jax.Array:
    """``π(s) = tanh(MLP(enc(s)))`` in ``(-1, 1)^|A|`` for ``(B, H, W, C)`` stacks."""
    return jnp.tanh(mlp_apply(actor["mlp"], features(actor["enc"], obs), activation))


def pixel_q(
    critic: Params, obs: jax.Array, action: jax.Array, activation: str = "relu"
) -> jax.Array:
    """Twin critics ``Q_j(s, a)`` on ``[enc_j(s), a]``: shape ``(2, B)``."""

    def one(p: Params) -> jax.Array:
        x = jnp.concatenate([features(p["enc"], obs), action], axis=-1)
        return mlp_apply(p["mlp"], x, activation)[..., 0]

    return jax.vmap(one)(critic)


def pixel_critic_loss(
    critic: Params,
    target_critic: Params,
    target_actor: Params,
    batch: Transition,
    noise: jax.Array,
    config: TD3Config,
) -> tuple[jax.Array, Info]:
    """TD3's twin critic loss ``Σ_j mean_B (Q_j(s, a) - y)²`` on frame stacks.

    ``y = r + γ (1 - d) min_j Q'_j(s', a')``, ``a' = clip(π'(s') + clip(σ noise, -c, c),
    -1, 1)`` (TD3 eqs. 10, 14), under ``stop_gradient``.
    """
    act = config.activation
    next_action = smoothed_target_action(
        pixel_policy(target_actor, batch.next_obs, act),
        config.target_noise * noise,
        config.target_noise_clip,
    )
    next_q = pixel_q(target_critic, batch.next_obs, next_action, act)
    target = jax.lax.stop_gradient(
        clipped_double_q_target(batch.reward, batch.terminated, next_q, config.gamma)
    )
    q = pixel_q(critic, batch.obs, batch.action, act)
    loss = jnp.sum(jnp.mean((q - target[None]) ** 2, axis=-1))
    return loss, {"critic_loss": loss, "q_mean": jnp.mean(q), "target_mean": jnp.mean(target)}


def pixel_actor_loss(
    actor: Params, critic: Params, obs: jax.Array, config: TD3Config
) -> tuple[jax.Array, Info]:
    """Deterministic policy-gradient loss ``-mean_B Q_1(s, π(s))`` (critic held fixed)."""
    q1 = jax.tree.map(lambda x: x[:1], jax.lax.stop_gradient(critic))
    q = pixel_q(q1, obs, pixel_policy(actor, obs, config.activation), config.activation)[0]
    loss = -jnp.mean(q)
    return loss, {"actor_loss": loss}


def init_pixel_td3(
    key: jax.Array,
    obs_shape: tuple[int, int, int],
    action_dim: int,
    config: TD3Config,
    encoder: PixelEncoderConfig = PixelEncoderConfig(),
) -> PixelTD3State:
    """Initial pixel-TD3 state; targets are copies of the online networks.

    Args:
      key: PRNG key.
      obs_shape: ``(size, size, 3F)`` with ``size`` a power of two >= 8.
      action_dim: |A|.
      config: TD3 hyperparameters (MLP widths, learning rates, noise, delay).
      encoder: conv encoder sizes.
    """
    if not isinstance(config, TD3Config):
        raise InputError(f"config: expected a TD3Config, got {type(config).__name__}")
    shape = tuple(int(s) for s in obs_shape)
    if len(shape) != 3 or shape[0] != shape[1] or shape[2] < 1:
        raise InputError(f"obs_shape: expected (size, size, channels), got {obs_shape!r}")
    check_size(shape[0])
    if isinstance(action_dim, bool) or int(action_dim) != action_dim or action_dim < 1:
        raise InputError(f"action_dim: must be a positive integer, got {action_dim!r}")
    for name in ("base_channels", "hidden", "feature_dim"):
        if int(getattr(encoder, name)) < 1:
            raise InputError(f"encoder.{name}: must be >= 1, got {getattr(encoder, name)!r}")
    return _init(key, (shape[0], shape[1], shape[2]), int(action_dim), config, encoder)


@partial(jax.jit, static_argnums=(1, 2, 3, 4))
def _init(
    key: jax.Array,
    obs_shape: tuple[int, int, int],
    action_dim: int,
    config: TD3Config,
    encoder: PixelEncoderConfig,
) -> PixelTD3State:
    k_actor, k_critic = jax.random.split(key)
    f = encoder.feature_dim
    actor = _net_init(k_actor, obs_shape, encoder, (f, *config.actor_hidden, action_dim))
    critic = jax.vmap(
        lambda k: _net_init(k, obs_shape, encoder, (f + action_dim, *config.critic_hidden, 1))
    )(jax.random.split(k_critic, 2))
    return PixelTD3State(
        **fresh_learned_fields(actor, critic, config),
        config=config,
        encoder=encoder,
        obs_shape=obs_shape,
        action_dim=action_dim,
    )


def pixel_update_step(
    state: PixelTD3State, batch: Transition, key: jax.Array
) -> tuple[PixelTD3State, Info]:
    """One TD3 gradient step on a ``(B,)`` batch of frame stacks; pure, not jitted.

    ``jax.random.normal(key, (B, |A|))`` is the target smoothing noise.
    """
    noise_shape = (*jnp.shape(batch.reward), state.action_dim)
    return td3_gradient_step(state, batch, key, noise_shape, pixel_critic_loss, pixel_actor_loss)


pixel_update, pixel_update_many = make_update_fns(pixel_update_step)
"""Jitted :func:`pixel_update_step` (state donated) and its ``U``-step ``lax.scan``."""


@partial(jax.jit, static_argnames=("deterministic",))
def pixel_act(
    state: PixelTD3State, obs: jax.Array, key: jax.Array, deterministic: bool = False
) -> jax.Array:
    """``π(s)`` or ``clip(π(s) + N(0, exploration_noise²), -1, 1)`` for one stack or a batch."""
    x = jnp.asarray(obs)
    single = x.ndim == 3
    a = pixel_policy(state.actor, x[None] if single else x, state.config.activation)
    a = a[0] if single else a
    if deterministic:
        return a
    noise = state.config.exploration_noise * jax.random.normal(key, a.shape, a.dtype)
    return jnp.clip(a + noise, -1.0, 1.0)


# ---------------------------------------------------------------- the loop


@dataclass(frozen=True)
class TD3Learner:
    """The functions :func:`train_td3_env` calls.

    Attributes:
      init: ``key -> state``.
      act: ``(state, obs, key, deterministic) -> action`` in ``[-1, 1]^|A|``.
      update_many: ``(state, batch (U, B), key) -> (state, info)``.
    """

    init: Callable[[jax.Array], Any]
    act: Callable[..., jax.Array]
    update_many: Callable[[Any, Transition, jax.Array], tuple[Any, Info]]


def pixel_learner(
    obs_shape: tuple[int, int, int],
    action_dim: int,
    config: TD3Config,
    encoder: PixelEncoderConfig = PixelEncoderConfig(),
) -> TD3Learner:
    """Pixel TD3 as a :class:`TD3Learner`."""
    return TD3Learner(
        init=lambda key: init_pixel_td3(key, obs_shape, action_dim, config, encoder),
        act=pixel_act,
        update_many=pixel_update_many,
    )


def flat_learner(obs_dim: int, action_dim: int, config: TD3Config) -> TD3Learner:
    """:mod:`frugalrl.agents.td3` (MLP actor and critics) as a :class:`TD3Learner`."""
    from frugalrl.agents import get_agent
    from frugalrl.core.types import EnvSpec

    agent = get_agent("td3")
    spec = EnvSpec(obs_dim=int(obs_dim), action_dim=int(action_dim))
    return TD3Learner(
        init=lambda key: agent.init(key, spec, config),
        act=agent.act,
        update_many=agent.update_many,
    )


@partial(jax.jit, static_argnums=1)
def _draw(key: jax.Array, shape: tuple[int, ...], size: jax.Array) -> jax.Array:
    return jax.random.randint(key, shape, 0, size, dtype=jnp.int32)


class _Replay:
    """A numpy ring buffer keeping observations in their own dtype (uint8 frames stay uint8)."""

    def __init__(self, capacity: int, obs: np.ndarray, action_dim: int) -> None:
        c = self.capacity = int(capacity)
        self.size, self._next = 0, 0
        self.obs = np.zeros((c, *obs.shape), obs.dtype)
        self.next_obs = np.zeros((c, *obs.shape), obs.dtype)
        self.action = np.zeros((c, action_dim), np.float32)
        self.reward = np.zeros((c,), np.float32)
        self.terminated = np.zeros((c,), np.float32)

    def add(self, obs: Any, action: Any, reward: float, next_obs: Any, terminated: bool) -> None:
        i = self._next
        self.obs[i], self.action[i], self.reward[i] = obs, action, reward
        self.next_obs[i], self.terminated[i] = next_obs, float(terminated)
        self._next = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, key: jax.Array, shape: tuple[int, ...]) -> Transition:
        idx = np.asarray(_draw(key, shape, np.int32(self.size)))
        zeros = np.zeros(idx.shape, np.float32)
        return Transition(
            self.obs[idx],
            self.action[idx],
            self.reward[idx],
            self.next_obs[idx],
            self.terminated[idx],
            zeros,
        )


@dataclass(frozen=True)
class TD3EnvHistory:
    """What :func:`train_td3_env` measured.

    Attributes:
      eval_steps: ``(V,)`` environment steps at each evaluation.
      eval_returns: ``(V,)`` mean return of the deterministic policy at each evaluation.
      episode_returns: ``(E,)`` undiscounted return of each finished training episode.
    """

    eval_steps: np.ndarray
    eval_returns: np.ndarray
    episode_returns: np.ndarray


def evaluate_learner(
    learner: TD3Learner,
    state: Any,
    env: gymnasium.Env,  # type: ignore[type-arg]
    *,
    episodes: int,
    seed: int,
) -> np.ndarray:
    """Returns of ``episodes`` deterministic episodes (episode ``j`` resets with
    ``episode_seed(seed, EVAL, j)``)."""
    key = jax.random.PRNGKey(0)  # unused: deterministic
    out = []
    for ep in range(int(episodes)):
        obs, _ = env.reset(seed=episode_seed(seed, EVAL, ep))
        total, done = 0.0, False
        while not done:
            a = np.asarray(learner.act(state, obs, key, deterministic=True))
            obs, r, term, trunc, _ = env.step(a)
            total += float(r)
            done = bool(term or trunc)
        out.append(total)
    return np.asarray(out)


def train_td3_env(
    env: gymnasium.Env,  # type: ignore[type-arg]
    learner: TD3Learner,
    config: TD3Config,
    *,
    steps: int,
    seed: int = 0,
    eval_env: gymnasium.Env | None = None,  # type: ignore[type-arg]
    eval_every: int = 5_000,
    eval_episodes: int = 10,
) -> tuple[Any, TD3EnvHistory]:
    """Train TD3 online on an env object for ``steps`` environment steps.

    Randomness: ``key = PRNGKey(seed)``; the learner is initialised from ``fold_in(key,
    0)``, step ``t`` uses ``split(fold_in(fold_in(key, 1), t), 3)`` (act, sample, update);
    training episode ``e`` resets with ``episode_seed(seed, TRAIN, e)``.

    Args:
      env: a Gymnasium env with actions in ``[-1, 1]^|A|``; episodes must end.
      learner: :func:`pixel_learner` or :func:`flat_learner`.
      config: TD3 hyperparameters (``warmup_steps``, ``batch_size``, ``buffer_size``,
        ``updates_per_step`` are read here).
      steps: environment steps (>= 1).
      seed: the run's seed.
      eval_env: a separate env for evaluation; ``None`` = no evaluation.
      eval_every: steps between evaluations (and one at the end).
      eval_episodes: episodes per evaluation.

    Returns:
      ``(state, history)``.
    """
    for name, v in (("steps", steps), ("eval_every", eval_every), ("eval_episodes", eval_episodes)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
            raise InputError(f"{name}: must be a positive integer, got {v!r}")
    if not isinstance(config, TD3Config):
        raise InputError(f"config: expected a TD3Config, got {type(config).__name__}")
    space = env.action_space
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        raise InputError(f"env: needs a 1-D Box action space, got {space}")
    action_dim = int(space.shape[0])
    base = jax.random.PRNGKey(seed)
    state = learner.init(jax.random.fold_in(base, 0))
    step_keys = jax.random.fold_in(base, 1)
    obs, _ = env.reset(seed=episode_seed(seed, TRAIN, 0))
    obs = np.asarray(obs)
    replay = _Replay(min(config.buffer_size, int(steps)), obs, action_dim)
    keys = StepKeys(step_keys)
    ev_steps: list[int] = []
    ev_returns: list[float] = []
    ep_returns: list[float] = []
    episode, ep_ret = 0, 0.0
    upd = int(config.updates_per_step)
    for t in range(int(steps)):
        k_act, k_sample, k_update = keys(t)
        if t < config.warmup_steps:
            a = np.asarray(jax.random.uniform(k_act, (action_dim,), minval=-1.0, maxval=1.0))
        else:
            a = np.asarray(learner.act(state, obs, k_act, deterministic=False))
        nxt, r, term, trunc, _ = env.step(a.astype(np.float32))
        nxt = np.asarray(nxt)
        replay.add(obs, a, float(r), nxt, bool(term))
        ep_ret += float(r)
        obs = nxt
        if t + 1 >= config.warmup_steps and replay.size >= config.batch_size:
            batch = replay.sample(k_sample, (upd, config.batch_size))
            state, _ = learner.update_many(state, batch, k_update)
        if term or trunc:
            ep_returns.append(ep_ret)
            episode, ep_ret = episode + 1, 0.0
            obs = np.asarray(env.reset(seed=episode_seed(seed, TRAIN, episode))[0])
        if eval_env is not None and ((t + 1) % eval_every == 0 or t + 1 == steps):
            rets = evaluate_learner(learner, state, eval_env, episodes=eval_episodes, seed=seed)
            ev_steps.append(t + 1)
            ev_returns.append(float(rets.mean()))
    history = TD3EnvHistory(
        eval_steps=np.asarray(ev_steps, np.int64),
        eval_returns=np.asarray(ev_returns, np.float64),
        episode_returns=np.asarray(ep_returns, np.float64),
    )
    return state, history
