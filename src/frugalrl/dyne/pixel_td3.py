"""TD3 on raw frame stacks with convolutional actor and critics, and a TD3 loop for any env
(thesis §5.6.2, Fig 5.6: the "TD3 from pixels" baseline and TD3 on learned representations).

Pixel TD3: the actor and each of the twin critics has its own DCGAN-style convolutional
encoder (:func:`~frugalrl.core.conv.init_conv_encoder`, the state encoder of the
pixel models; its mean head gives ``feature_dim`` features), followed by the TD3 MLP
(``actor_hidden`` / ``critic_hidden``). Frames are uint8 ``(size, size, 3F)`` stacks
(:class:`~frugalrl.dyne.PixelStack`) scaled to [0, 1] inside the networks. Separate
encoders per network follow DDPG's pixel experiments (Lillicrap et al. 2015). The update
is the TD3 step (Fujimoto et al. 2018) with the same pieces as
:mod:`frugalrl.agents.td3`: smoothed clipped double-Q critic loss, delayed actor loss
``-Q_1(s, π(s))`` and Polyak targets (:func:`~frugalrl.agents.td3.learner.
delayed_actor_update`).

:class:`PixelTD3Learner` runs pixel TD3 on the one online loop
(:class:`~frugalrl.loop.online.OnlineLoop`): uniform random actions for ``warmup_steps``,
then ``clip(π(s) + N(0, σ²), -1, 1)``; ``updates_per_step`` gradient steps per
environment step once warm. Its replay (a :class:`~frugalrl.core.replay.FieldReplay`)
keeps frames uint8. :func:`train_td3_env` trains it, or plain TD3, on an env object.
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
from gymnasium import spaces

from frugalrl.agents.common import Info, make_update_fns
from frugalrl.agents.td3.config import TD3Config
from frugalrl.agents.td3.learner import fresh_learned_fields, td3_gradient_step
from frugalrl.agents.td3.losses import clipped_double_q_target, smoothed_target_action
from frugalrl.core.conv import check_size, conv_encoder_apply, init_conv_encoder
from frugalrl.core.errors import InputError
from frugalrl.core.networks import mlp_apply, mlp_init
from frugalrl.core.replay import FieldReplay
from frugalrl.core.types import EnvSpec, Transition
from frugalrl.loop.learner import AgentLearner, Carry, FusedUpdateLearner, Learner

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


# ---------------------------------------------------------------- on the online loop


@dataclass(frozen=True, eq=False)
class PixelTD3Learner(FusedUpdateLearner):
    """Pixel TD3 as a learner of :class:`~frugalrl.loop.online.OnlineLoop`.

    It keeps its own replay (:meth:`make_replay`: frames stay uint8) and otherwise
    learns as :class:`~frugalrl.loop.learner.AgentLearner` does: after ``warmup_steps``
    uniform random actions, ``clip(π(s) + N(0, σ²), -1, 1)``, and once the replay holds
    a batch ``updates_per_step`` gradient steps per env step fused in one call.

    Args:
      obs_shape: ``(size, size, 3F)`` frame stacks.
      config: TD3 hyperparameters.
      encoder: each network's convolutional encoder.
    """

    obs_shape: tuple[int, int, int]
    config: TD3Config
    encoder: PixelEncoderConfig = PixelEncoderConfig()

    def __post_init__(self) -> None:
        if not isinstance(self.config, TD3Config):
            raise InputError(f"config: expected a TD3Config, got {type(self.config).__name__}")
        if len(self.obs_shape) != 3:
            raise InputError(f"obs_shape: expected (size, size, channels), got {self.obs_shape}")

    @property
    def name(self) -> str:
        """``pixel-td3``."""
        return "pixel-td3"

    def spec(self, action_dim: int) -> EnvSpec:
        """The loop's :class:`EnvSpec` (``obs_dim`` is the number of pixels)."""
        return EnvSpec(obs_dim=int(np.prod(self.obs_shape)), action_dim=int(action_dim))

    def init(self, key: jax.Array, spec: EnvSpec) -> PixelTD3State:
        """Fresh networks for ``spec``'s action dimension."""
        return init_pixel_td3(
            key, self.obs_shape, int(spec.action_dim or 0), self.config, self.encoder
        )

    def act(
        self, state: PixelTD3State, obs: Any, key: Any, deterministic: bool = False
    ) -> jax.Array:
        """:func:`pixel_act`."""
        return pixel_act(state, obs, key, deterministic)

    def make_replay(self, spec: EnvSpec, capacity: int) -> FieldReplay:
        """Transitions with uint8 frame stacks."""
        shape = tuple(int(s) for s in self.obs_shape)
        return FieldReplay(
            capacity,
            {
                "obs": (shape, np.uint8),
                "action": ((int(spec.action_dim or 0),), np.float32),
                "reward": ((), np.float32),
                "next_obs": (shape, np.uint8),
                "terminated": ((), np.float32),
                "truncated": ((), np.float32),
            },
            Transition,
        )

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
        """One transition, as it came."""
        replay.add_rows(
            {
                "obs": np.asarray(obs)[None],
                "action": np.asarray(action, np.float32)[None],
                "reward": np.asarray([reward], np.float32),
                "next_obs": np.asarray(next_obs)[None],
                "terminated": np.asarray([terminated], np.float32),
                "truncated": np.asarray([truncated], np.float32),
            }
        )
        return carry

    def update_many(
        self, state: PixelTD3State, batch: Transition, key: jax.Array
    ) -> tuple[PixelTD3State, Info]:
        """:func:`pixel_update_many`."""
        return pixel_update_many(state, batch, key)

    def ready(self, replay: FieldReplay, step: int) -> bool:
        """Whether the warm-up is over and the replay holds a whole batch (a replay smaller
        than a batch never does)."""
        c = self.config
        return step >= int(c.warmup_steps) and len(replay) >= int(c.batch_size)


def pixel_learner(
    obs_shape: tuple[int, int, int],
    action_dim: int,
    config: TD3Config,
    encoder: PixelEncoderConfig = PixelEncoderConfig(),
) -> PixelTD3Learner:
    """Pixel TD3 (:class:`PixelTD3Learner`; ``action_dim`` is read from the env)."""
    return PixelTD3Learner(tuple(int(s) for s in obs_shape), config, encoder)  # type: ignore[arg-type]


def flat_learner(obs_dim: int, action_dim: int, config: TD3Config) -> Learner:
    """:mod:`frugalrl.agents.td3` (MLP actor and critics) as a loop learner."""
    from frugalrl.agents import get_agent

    return AgentLearner(get_agent("td3"), config)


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


def train_td3_env(
    env: gymnasium.Env,  # type: ignore[type-arg]
    learner: Learner,
    config: TD3Config | None = None,
    *,
    steps: int,
    seed: int = 0,
    eval_env: gymnasium.Env | None = None,  # type: ignore[type-arg]
    eval_every: int = 5_000,
    eval_episodes: int = 10,
) -> tuple[Any, TD3EnvHistory]:
    """Train TD3 (:func:`pixel_learner` or :func:`flat_learner`) on an env object for
    ``steps`` environment steps, on the online loop without a run folder.

    Randomness is the loop's: ``key = PRNGKey(seed)``; the learner is initialised from
    ``fold_in(key, 0)``, step ``t`` uses ``split(fold_in(fold_in(key, 1), t), 3)`` (act,
    sample, update); training episode ``e`` resets with ``episode_seed(seed, TRAIN, e)``.

    Args:
      env: a Gymnasium env with actions in ``[-1, 1]^|A|``; episodes must end.
      learner: :func:`pixel_learner` or :func:`flat_learner`.
      config: the learner's TD3 config, if given (it must be the learner's own).
      steps: environment steps (>= 1).
      seed: the run's seed.
      eval_env: a separate env for evaluation; ``None`` = no evaluation.
      eval_every: steps between evaluations (and one at the end).
      eval_episodes: episodes per evaluation.

    Returns:
      ``(state, history)``.
    """
    from frugalrl.loop.online import OnlineLoop

    for name, v in (("steps", steps), ("eval_every", eval_every), ("eval_episodes", eval_episodes)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
            raise InputError(f"{name}: must be a positive integer, got {v!r}")
    own = getattr(learner, "config", None)
    if config is not None and not isinstance(config, TD3Config):
        raise InputError(f"config: expected a TD3Config, got {type(config).__name__}")
    if config is not None and config != own:
        raise InputError("config: differs from the learner's own config (give it to the learner)")
    space = env.action_space
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        raise InputError(f"env: needs a 1-D Box action space, got {space}")
    action_dim = int(space.shape[0])
    obs_shape = tuple(int(s) for s in env.observation_space.shape or ())
    spec = EnvSpec(obs_dim=int(np.prod(obs_shape)), action_dim=action_dim)
    run = {
        "seed": int(seed),
        "env": "env",
        "steps": int(steps),
        "eval_every": int(eval_every) if eval_env is not None else 0,
        "eval_episodes": int(eval_episodes),
    }
    loop = OnlineLoop(learner, spec, env, eval_env, run, None, 0)
    loop.run(progress=False, tensorboard=False)
    history = TD3EnvHistory(
        eval_steps=np.asarray([e["step"] for e in loop.evals], np.int64),
        eval_returns=np.asarray([e["eval_return"] for e in loop.evals], np.float64),
        episode_returns=np.asarray([e["return"] for e in loop.episodes], np.float64),
    )
    return loop.state, history
