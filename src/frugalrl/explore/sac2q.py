"""SAC 2Q: SAC + BBE with a second, bonus-trained Q function (thesis App. 3.F, Fig 3.8).

The ablation that checks whether DEEP's gains come merely from learning two Q functions:
SAC + BBE modified to learn one twin Q on the *task* reward and one twin Q on the
*exploration* reward, with one policy trained to maximise their sum. Following the
authors' code (their ``sac_qex`` agent):

* the bonus ``R+ = min(1, N^-1/2)`` is computed when the transition is collected, from
  the count *before* the visit (as in BBE, Alg. 1), and logged beside the transition;
  the replay keeps the task reward;
* both critics are SAC twin critics with soft targets
  ``y = r + gamma (1 - d) (min_j Qbar_j(s', a') - alpha log pi(a'|s'))``, ``a' ~ pi`` (the
  bonus critic uses ``r = R+`` and its own target network, same widths, learning rate and
  Polyak schedule as the task critic); no optimism, no update-time bonus;
* the actor minimises ``E[alpha log pi(a~|s) - (min_j Q_j(s, a~) + scale min_j Qe_j(s, a~))]``
  and the temperature follows the usual SAC rule; acting samples the policy, evaluation
  takes its mean.

Departure, documented: the authors kept the bonus transitions in a second replay sampled
independently; here the bonus of each replay slot sits in a ring (``bonuses``, aligned with
the replay's slots because both are written once per transition in the same order), and
both critics train on the same sampled indices (each critic's batch has the same law).
The ring's capacity must equal the replay's (``buffer_size``; checked in :meth:`train`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import optax
from flax import struct

from frugalrl.agents.common import Info, copy_tree, critic_values, init_ensemble
from frugalrl.agents.sac import learner as sac_learner
from frugalrl.agents.sac.config import SACConfig
from frugalrl.agents.sac.losses import critic_loss, sample_policy, temperature_loss
from frugalrl.core.errors import InputError
from frugalrl.core.networks import MLPParams
from frugalrl.core.replay import ReplayBuffer
from frugalrl.core.targets import periodic_update
from frugalrl.core.types import EnvSpec, Transition
from frugalrl.explore.bonuses import Bonus, count_bonus
from frugalrl.loop.learner import Learned

Array = jax.Array


def sum_q_actor_loss(
    actor: MLPParams,
    critic: MLPParams,
    explore_critic: MLPParams,
    alpha: Array,
    obs: Array,
    noise: Array,
    config: SACConfig,
    scale: float,
) -> tuple[Array, Info]:
    """SAC 2Q policy loss ``mean_B [alpha log pi(a~|s) - (min_j Q_j + scale min_j Qe_j)(s, a~)]``.

    SAC's eq. 7 with the task and exploration twin critics summed (App. 3.F); both critics
    and ``alpha`` are held fixed.

    Args:
      actor: policy parameters (differentiated).
      critic: stacked task twin critics.
      explore_critic: stacked exploration twin critics.
      alpha: temperature.
      obs: ``(B, obs_dim)`` states.
      noise: ``(B, |A|)`` standard normal draws for the reparameterised ``a~``.
      config: SAC configuration.
      scale: weight of the exploration value.

    Returns:
      ``(loss, info)`` with ``actor_loss``, ``entropy``, ``explore_value`` and ``log_prob``.
    """
    action, log_prob = sample_policy(actor, obs, noise, config)
    q = critic_values(jax.lax.stop_gradient(critic), obs, action, config.activation)
    qe = critic_values(jax.lax.stop_gradient(explore_critic), obs, action, config.activation)
    value = jnp.min(q, axis=0) + scale * jnp.min(qe, axis=0)
    loss = jnp.mean(jax.lax.stop_gradient(alpha) * log_prob - value)
    return loss, {
        "actor_loss": loss,
        "entropy": -jnp.mean(log_prob),
        "explore_value": jnp.mean(jnp.min(qe, axis=0)),
        "log_prob": log_prob,
    }


class SAC2QState(struct.PyTreeNode):
    """Everything SAC 2Q learns (a pytree)."""

    sac: sac_learner.SACState
    """The SAC state: actor, *task* twin critics and targets, temperature."""
    explore_critic: MLPParams
    """Exploration twin critics on ``[s, a]`` (stacked, leading axis 2)."""
    explore_target: MLPParams
    """Polyak copy of ``explore_critic``."""
    explore_opt_state: Any
    """Adam state of the exploration critics."""
    counts: Any
    """The counter's state."""
    bonuses: Array
    """``(buffer_size,)`` bonus logged for each replay slot."""
    inserted: Array
    """int32 number of transitions observed (the next ring slot is ``inserted % size``)."""


@dataclass(frozen=True, eq=False)
class SAC2Q:
    """SAC with a task critic and a bonus critic, one policy on their sum (App. 3.F).

    Build it with :func:`sac2q`. Same loop interface as :class:`~frugalrl.explore.BBE`:
    ``init / act / observe_transition / learn``.
    """

    config: SACConfig
    """SAC hyperparameters (shared by both critics)."""
    counter: Any
    """A :class:`KernelCounter` or :class:`TabularCounter` (continuous actions)."""
    scale: float = 1.0
    """Weight of the exploration value in the actor's objective (authors: bonus scale 1)."""
    buffer_size: int = 100_000
    """Capacity of the bonus ring and of the replay the loop gives it."""
    bonus: Bonus = count_bonus
    """Counts to novelty rewards (eq. 3.1, clipped: ``min(1, N^-1/2)``)."""
    name = "sac2q"
    discrete = False

    def init(self, key: Array, spec: EnvSpec) -> SAC2QState:
        """SAC state, fresh exploration critics (target = copy), empty counts and ring."""
        if not isinstance(spec, EnvSpec):
            raise InputError(f"spec: expected an EnvSpec, got {type(spec).__name__}")
        if spec.discrete:
            raise InputError("spec: SAC 2Q needs a continuous action space")
        assert spec.action_dim is not None
        k_sac, k_q = jax.random.split(key)
        sac = sac_learner.init(k_sac, spec, self.config)
        ecritic = init_ensemble(
            k_q, (spec.obs_dim + spec.action_dim, *self.config.critic_hidden, 1), 2
        )
        return SAC2QState(
            sac=sac,
            explore_critic=ecritic,
            explore_target=copy_tree(ecritic),
            explore_opt_state=optax.adam(self.config.critic_lr).init(ecritic),
            counts=self.counter.init(),
            bonuses=jnp.zeros((self.buffer_size,), jnp.float32),
            inserted=jnp.zeros((), jnp.int32),
        )

    def act(self, state: SAC2QState, obs: Array, key: Array, deterministic: bool = False) -> Array:
        """The policy's sample (or its mean if ``deterministic``)."""
        return sac_learner.act(state.sac, obs, key, deterministic)

    @partial(jax.jit, static_argnums=0)
    def _observe(
        self, state: SAC2QState, obs: Array, action: Array, key: Array
    ) -> tuple[SAC2QState, Array]:
        n = self.counter.pairs(state.counts, obs[None], action[None])[0]
        bonus = self.bonus(n)
        counts = self.counter.insert(state.counts, obs, action, key)
        bonuses = state.bonuses.at[state.inserted % self.buffer_size].set(bonus)
        return state.replace(counts=counts, bonuses=bonuses, inserted=state.inserted + 1), bonus

    def observe_transition(
        self, state: SAC2QState, obs: Any, action: Any, reward: float, key: Array
    ) -> tuple[SAC2QState, float]:
        """Log the bonus of the count *before* this visit, then count it; the replay keeps
        the task reward (returned unchanged)."""
        state, _ = self._observe(
            state, jnp.asarray(obs, jnp.float32), jnp.asarray(action, jnp.float32), key
        )
        return state, reward

    def update_step(
        self, state: SAC2QState, batch: Transition, bonus: Array, key: Array
    ) -> tuple[SAC2QState, Info]:
        """One gradient step: task critic, bonus critic, actor on the sum, temperature,
        then both targets (pure, not jitted).

        Args:
          state: current state.
          batch: ``(B,)`` transitions with the *task* reward.
          bonus: ``(B,)`` logged bonuses of the same transitions.
          key: PRNG key.

        Returns:
          ``(new_state, info)``.
        """
        sac = state.sac
        cfg, spec = sac.config, sac.spec
        assert spec.action_dim is not None
        noise = jax.random.normal(key, (3, *jnp.shape(batch.reward), spec.action_dim))
        alpha = jnp.exp(sac.log_alpha)
        critic_opt = optax.adam(cfg.critic_lr)

        grads, info_t = jax.grad(critic_loss, has_aux=True)(
            sac.critic, sac.target_critic, sac.actor, alpha, batch, noise[0], cfg
        )
        updates, critic_opt_state = critic_opt.update(grads, sac.critic_opt_state, sac.critic)
        critic = optax.apply_updates(sac.critic, updates)

        ebatch = batch._replace(reward=jnp.asarray(bonus, jnp.float32))
        grads, info_e = jax.grad(critic_loss, has_aux=True)(
            state.explore_critic, state.explore_target, sac.actor, alpha, ebatch, noise[1], cfg
        )
        updates, explore_opt_state = critic_opt.update(
            grads, state.explore_opt_state, state.explore_critic
        )
        ecritic = optax.apply_updates(state.explore_critic, updates)

        grads, info_a = jax.grad(sum_q_actor_loss, has_aux=True)(
            sac.actor, critic, ecritic, alpha, batch.obs, noise[2], cfg, self.scale
        )
        actor_opt = optax.adam(cfg.actor_lr)
        updates, actor_opt_state = actor_opt.update(grads, sac.actor_opt_state, sac.actor)
        actor = optax.apply_updates(sac.actor, updates)

        log_alpha, temp_opt_state = sac.log_alpha, sac.temperature_opt_state
        log_prob = info_a.pop("log_prob")
        if cfg.learn_temperature:
            grad, _ = jax.grad(temperature_loss, has_aux=True)(
                sac.log_alpha, log_prob, sac_learner.target_entropy(cfg, spec)
            )
            temp_opt = optax.adam(cfg.temperature_lr)
            updates, temp_opt_state = temp_opt.update(grad, temp_opt_state, log_alpha)
            log_alpha = optax.apply_updates(log_alpha, updates)

        step = sac.step + 1
        period = cfg.target_update_period
        new_sac = sac.replace(
            actor=actor,
            critic=critic,
            target_critic=periodic_update(sac.target_critic, critic, step, period, cfg.tau),
            log_alpha=log_alpha,
            actor_opt_state=actor_opt_state,
            critic_opt_state=critic_opt_state,
            temperature_opt_state=temp_opt_state,
            step=step,
        )
        new_state = state.replace(
            sac=new_sac,
            explore_critic=ecritic,
            explore_target=periodic_update(state.explore_target, ecritic, step, period, cfg.tau),
            explore_opt_state=explore_opt_state,
        )
        info = {
            **info_t,
            **info_a,
            "explore_critic_loss": info_e["critic_loss"],
            "explore_q_mean": info_e["q_mean"],
            "bonus": jnp.mean(bonus),
            "alpha": alpha,
        }
        return new_state, info

    @partial(jax.jit, static_argnums=0)
    def update_many(
        self, state: SAC2QState, batch: Transition, idx: Array, key: Array
    ) -> tuple[SAC2QState, Info]:
        """``U`` fused steps on ``(U, B)`` batches drawn at replay slots ``idx (U, B)``."""
        batch = Transition(*(jnp.asarray(x) for x in batch))
        bonus = state.bonuses[idx]
        keys = jax.random.split(key, idx.shape[0])

        def body(s: SAC2QState, xs: tuple[Transition, Array, Array]) -> tuple[Any, Info]:
            return self.update_step(s, xs[0], xs[1], xs[2])

        state, infos = jax.lax.scan(body, state, (batch, bonus, keys))
        return state, jax.tree.map(lambda x: jnp.mean(x, axis=0), infos)

    @property
    def random_steps(self) -> int:
        """Env steps acted uniformly at random at the start (the config's ``warmup_steps``)."""
        return int(self.config.warmup_steps)

    def learn(
        self,
        state: SAC2QState,
        replay: ReplayBuffer,
        sample_key: Array,
        update_key: Array,
        *,
        step: int,
        episodes_done: int = 0,
    ) -> Learned:
        """``updates_per_step`` fused steps once the replay holds its warm-up.

        Raises:
          InputError: the replay is not the one this method's ring is aligned with
            (another capacity whose slots wrap, or transitions added without
            :meth:`observe_transition`).
        """
        inserted = int(state.inserted)
        cap = replay.capacity
        if cap != self.buffer_size and inserted > min(cap, self.buffer_size):
            raise InputError(
                f"replay: capacity {cap} differs from SAC 2Q's buffer_size "
                f"{self.buffer_size}; run it with a replay of the same capacity"
            )
        if len(replay) != min(inserted, cap) or replay.pointer != inserted % cap:
            raise InputError(
                f"replay: holds {len(replay)} transitions but SAC 2Q observed {inserted}; every "
                "added transition must go through observe_transition first"
            )
        c = self.config
        if step < c.warmup_steps or len(replay) < min(c.batch_size, cap):
            return Learned(state, {}, 0)
        u, b = c.updates_per_step, c.batch_size
        idx = replay.sample_indices(sample_key, u * b).reshape(u, b)
        batch = replay.gather(idx)  # the slots are needed to look up the logged bonuses
        new_state, info = self.update_many(state, batch, jnp.asarray(idx), update_key)
        return Learned(new_state, info, u)


def sac2q(
    counter: Any,
    *,
    config: SACConfig | None = None,
    scale: float = 1.0,
    buffer_size: int = 100_000,
    bonus: Bonus = count_bonus,
) -> SAC2Q:
    """The SAC 2Q ablation of App. 3.F (SAC + BBE with a separate bonus critic).

    Args:
      counter: a :class:`KernelCounter` (or :class:`TabularCounter`) over ``[s, a]``.
      config: SAC hyperparameters (``SACConfig()`` if ``None``), shared by both critics.
      scale: weight ``> 0`` of the exploration value in the policy objective.
      buffer_size: capacity of the replay the method is run with (default 100000).
      bonus: counts to novelty rewards (:class:`~frugalrl.explore.bonuses.Bonus`; the
        thesis's ``min(1, N^-1/2)`` by default).

    Returns:
      A :class:`SAC2Q` with ``init / act / observe_transition / learn``.
    """
    config = SACConfig() if config is None else config
    if not isinstance(config, SACConfig):
        raise InputError(f"config: SAC 2Q expects a SACConfig, got {type(config).__name__}")
    if not scale > 0:
        raise InputError(f"scale: must be positive, got {scale!r}")
    if not isinstance(buffer_size, int) or isinstance(buffer_size, bool) or buffer_size < 1:
        raise InputError(f"buffer_size: must be a positive integer, got {buffer_size!r}")
    if not all(hasattr(counter, m) for m in ("init", "insert", "pairs")):
        raise InputError(f"counter: expected a KernelCounter or TabularCounter, got {counter!r}")
    if not callable(bonus):
        raise InputError(f"bonus: expected a function of the counts, got {bonus!r}")
    return SAC2Q(config, counter, float(scale), buffer_size, bonus)
