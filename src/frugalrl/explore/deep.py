"""DEEP: decoupled exploration and exploitation policies (thesis Alg. 2, §3.4.2-3.4.4,
App. 3.C, 3.E).

``deep(task_agent, counter)`` wraps an off-policy agent (SAC for continuous actions, DDQN
+ Boltzmann for discrete ones) and adds

* the **task policy**, trained by the wrapped agent on the *task* reward only (logged in
  the replay) — it is what :meth:`DEEP.act` returns with ``deterministic=True``;
* a **fast-adapting exploration Q** on ``[s, a]`` (one-hot ``a`` if discrete), trained on
  the *current* bonus ``R+ = min(1, N^-1/2)`` recomputed at update time, with
  soft-DoubleDQN targets over uniformly drawn candidate actions, optimism ``Q+ = w Q +
  (1 - w)/(1 - gamma)`` on both target networks (eq. 3.3) and targets clipped to
  ``[0, 1/(1-gamma)]`` (eq. 3.12);
* the **behaviour policy** ``beta ∝ pi_task * pi_explore`` (eq. 3.4), sampled by
  self-normalised importance sampling: ``K`` candidates from ``pi_task`` (continuous) or
  uniform (discrete, then weighted by ``pi_task``), one drawn from
  ``softmax(log w_task + Q+/tau)``.

Departures, documented: the uniform candidates of one exploration update are drawn once
and shared by all transitions of the batch (each row's estimate has the same law as with
per-row draws; only rows become correlated) so that the counts at ``B x K`` next-state /
action pairs are one matmul (:meth:`KernelCounter.grid`). With ``update_candidates=None``
on a discrete task the expectation is over all actions exactly (the ``K -> inf`` limit).
The discrete behaviour samples in one stage (weights ``pi_task pi_explore`` on uniform
candidates) instead of first resampling from ``pi_task``; both target eq. 3.4.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax
from flax import struct

from frugalrl.core.distributions import softmax_expectation
from frugalrl.core.errors import InputError
from frugalrl.core.networks import ACTIVATIONS, MLPParams, mlp_apply, mlp_init
from frugalrl.core.replay import ReplayBuffer
from frugalrl.core.types import EnvSpec, Transition, bootstrap_mask
from frugalrl.explore.bonuses import OPTIMISM_FORMS, Bonus, count_bonus, optimistic_value
from frugalrl.loop.learner import Learned

Array = jax.Array


WARMUP_SCHEDULES = ("agent", "authors")
"""DEEP's warm-up schedules (:attr:`DEEPConfig.warmup`)."""


@dataclass(frozen=True)
class DEEPConfig:
    """Hyperparameters of DEEP's exploration side (thesis App. 3.C, 3.E)."""

    gamma: float = 0.99
    """Discount of the bonus MDP (App. 3.E.3)."""
    hidden: tuple[int, ...] = (512, 512)
    """Hidden widths of the exploration Q on ``[s, a]`` (App. 3.E.2: 2x512 ReLU)."""
    activation: str = "relu"
    """Hidden activation."""
    learning_rate: float = 1e-3
    """Adam learning rate of the exploration Q (App. 3.E.2)."""
    batch_size: int = 128
    """Transitions per exploration update (App. 3.E.2)."""
    updates_per_step: int = 2
    """Exploration updates per env step (2 on DMC, 10 on the grid-world)."""
    warmup_steps: int = 128
    """Env steps before exploration updates start (the authors' code: 128)."""
    warmup: str = "agent"
    """Warm-up schedule. ``"agent"``: act uniformly at random for the task agent's
    ``warmup_steps`` (5000 with the ``deep-paper`` SAC preset, pytorch_sac's seed steps)
    and start its updates there, as every other learner does.
    ``"authors"``: the authors' ``main.py`` -- uniform actions only while the replay holds
    fewer than ``warmup_steps`` (128) transitions, task-agent updates from the end of
    the first episode."""
    target_update_period: int = 1
    """Copy the exploration Q into its target every this many env steps (App. 3.E.2: 1)."""
    update_candidates: int | None = 64
    """Uniform candidate next actions in the soft-DoubleDQN target (App. 3.E.3: 64);
    ``None`` on a discrete task = all actions exactly."""
    behaviour_candidates: int = 64
    """Candidates of the SNIS behaviour sampler (App. 3.E.3: 64)."""
    temperature: float = 0.1
    """Boltzmann temperature of ``pi_explore`` in the behaviour (App. 3.E.3)."""
    target_temperature: float = 0.1
    """Softmax temperature of the soft-DoubleDQN target (App. 3.C)."""
    prior_count: float = 1e-3
    """``c`` of the optimism weight (eq. 3.3; authors' code: 1e-3)."""
    optimism: str = "thesis"
    """``"thesis"``: ``w = sqrt(N)/(sqrt(N)+c)`` (eq. 3.3); ``"code"``: ``sqrt(N)/sqrt(N+c)``."""
    optimistic_targets: bool = True
    """Apply optimism to the target's next-state values (App. 3.C)."""
    optimistic_actions: bool = True
    """Apply optimism to the behaviour's ``pi_explore`` (§3.4.3)."""
    normalize_inputs: bool = True
    """Feed the exploration Q states rescaled to ``[-1, 1]`` with the counter's per-task
    bounds (eq. 3.7), as the authors' code does (the thesis is silent); a counter
    without bounds (tabular) sees the raw observation either way."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma < 1.0:
            raise InputError(f"config.gamma: must be in [0, 1), got {self.gamma!r}")
        for name in (
            "batch_size",
            "updates_per_step",
            "target_update_period",
            "behaviour_candidates",
        ):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise InputError(f"config.{name}: must be a positive integer, got {v!r}")
        if not isinstance(self.warmup_steps, int) or self.warmup_steps < 0:
            raise InputError(f"config.warmup_steps: must be >= 0, got {self.warmup_steps!r}")
        if self.warmup not in WARMUP_SCHEDULES:
            raise InputError(
                f"config.warmup: must be one of {WARMUP_SCHEDULES}, got {self.warmup!r}"
            )
        if self.update_candidates is not None and (
            not isinstance(self.update_candidates, int) or self.update_candidates < 1
        ):
            raise InputError(
                f"config.update_candidates: must be None or >= 1, got {self.update_candidates!r}"
            )
        for name in ("learning_rate", "temperature", "target_temperature", "prior_count"):
            if not getattr(self, name) > 0:
                raise InputError(f"config.{name}: must be positive, got {getattr(self, name)!r}")
        if self.optimism not in OPTIMISM_FORMS:
            raise InputError(
                f"config.optimism: must be one of {OPTIMISM_FORMS}, got {self.optimism!r}"
            )
        if not self.hidden or any(not isinstance(h, int) or h < 1 for h in self.hidden):
            raise InputError(f"config.hidden: must be positive integer widths, got {self.hidden!r}")

    @property
    def max_value(self) -> float:
        """``1/(1-gamma)``: the largest discounted value of the bonus MDP."""
        return 1.0 / (1.0 - self.gamma)


DEEP_PRESETS: dict[str, DEEPConfig] = {
    "paper": DEEPConfig(),
    "fast": DEEPConfig(hidden=(128, 128), update_candidates=16, behaviour_candidates=32),
    "gridworld": DEEPConfig(updates_per_step=10, update_candidates=None),
}
"""``paper``: the thesis's settings. ``fast``: a CPU-friendly exploration Q (2x128, 16
update candidates, 32 behaviour candidates; everything else as ``paper``). ``gridworld``:
10 updates per step and an exact expectation over the 4 actions (App. 3.E)."""

# hidden activations of one block of the grid values (float32 entries, ~2 MiB), and the
# fewest (state, candidate) rows a block may have: below ~64 rows XLA's CPU matmuls take
# another path whose sums differ in the last bits from the one-pass values
_GRID_BLOCK_ENTRIES = 2**19
_GRID_BLOCK_MIN_PAIRS = 256


def grid_block_rows(states: int, candidates: int, width: int) -> int:
    """States per block of :meth:`DEEP._grid_values`: the largest divisor of ``states``
    with ``rows x candidates x width <= _GRID_BLOCK_ENTRIES`` and at least
    ``_GRID_BLOCK_MIN_PAIRS`` pairs a block, or ``states`` (one pass) if there is none."""
    for rows in range(min(states, _GRID_BLOCK_ENTRIES // max(candidates * width, 1)), 0, -1):
        if rows * candidates < _GRID_BLOCK_MIN_PAIRS:
            break
        if states % rows == 0:
            return rows
    return states


def exploration_target(
    bonus: Array,
    terminated: Array,
    next_q_online: Array,
    next_q_target: Array,
    next_counts: Array | None,
    *,
    gamma: float,
    temperature: float,
    prior_count: float = 1e-3,
    optimism: str = "thesis",
) -> Array:
    """Target of the exploration Q (thesis eq. 3.12).

    ``y = clip(R+ + gamma (1 - d) sum_k softmax(Q+_on(s', a_k)/tau) Q+_tg(s', a_k),
    0, 1/(1-gamma))``
    with ``Q+`` of eq. 3.3 (or plain ``Q`` when ``next_counts`` is ``None``).

    Args:
      bonus: ``(B,)`` current bonuses ``R+(s, a)``.
      terminated: ``(B,)`` terminal flags (truncation still bootstraps).
      next_q_online: ``(B, K)`` online values at ``(s', a_k)`` (choose the weights).
      next_q_target: ``(B, K)`` target-network values (evaluated).
      next_counts: ``(B, K)`` counts at ``(s', a_k)`` for optimism, or ``None``.
      gamma: discount.
      temperature: softmax temperature.
      prior_count: ``c`` of eq. 3.3.
      optimism: ``"thesis"`` or ``"code"``.

    Returns:
      ``(B,)`` targets.
    """
    if next_counts is not None:
        next_q_online = optimistic_value(next_q_online, next_counts, gamma, prior_count, optimism)
        next_q_target = optimistic_value(next_q_target, next_counts, gamma, prior_count, optimism)
    value = softmax_expectation(next_q_online, next_q_target, temperature)
    y = bonus + gamma * bootstrap_mask(terminated) * value
    return jnp.clip(y, 0.0, 1.0 / (1.0 - gamma))


class ExploreQState(struct.PyTreeNode):
    """The exploration Q-learner."""

    q: MLPParams
    """Online Q MLP on ``[s, a]``."""
    target_q: MLPParams
    """Target copy (refreshed every ``target_update_period`` env steps)."""
    opt_state: Any
    """Adam state."""
    calls: jax.Array
    """int32 number of per-env-step update calls."""


class DEEPState(struct.PyTreeNode):
    """Everything DEEP learns (a pytree; ``spec`` is static)."""

    task: Any
    """The wrapped task agent's state."""
    explore: ExploreQState
    """The exploration Q."""
    counts: Any
    """The counter's state."""
    spec: EnvSpec = struct.field(pytree_node=False)
    """Environment spaces."""


class DEEPBatch(NamedTuple):
    """Batches of one env step's updates: ``task (U_t, B_t)``, ``explore (U_e, B_e)``."""

    task: Transition
    explore: Transition


@dataclass(frozen=True, eq=False)
class DEEP:
    """A task agent wrapped with DEEP; exposes ``init / update / act`` like an agent.

    Build it with :func:`deep`. Per env step the loop calls :meth:`observe` (count the
    new transition, Alg. 2 line 8) and :meth:`learn` (task and exploration updates).
    """

    task_agent: Any
    """The wrapped :class:`frugalrl.agents.Agent` (SAC, TD3 or DDQN)."""
    task_config: Any
    """The task agent's config."""
    counter: Any
    """A :class:`KernelCounter` or :class:`TabularCounter`."""
    config: DEEPConfig
    """Exploration hyperparameters."""
    bonus: Bonus = count_bonus
    """Counts to novelty rewards (eq. 3.1, clipped: ``min(1, N^-1/2)``)."""

    name = "deep"

    @property
    def discrete(self) -> bool:
        """Whether the task agent acts in a discrete space."""
        return bool(self.task_agent.discrete)

    @property
    def random_steps(self) -> int:
        """Env steps acted uniformly at random at the start (see :attr:`DEEPConfig.warmup`)."""
        if self.config.warmup == "authors":
            return int(self.config.warmup_steps)
        return int(self.task_config.warmup_steps)

    @property
    def buffer_size(self) -> int:
        """The task agent's ``buffer_size`` (one replay serves both learners)."""
        return int(self.task_config.buffer_size)

    # ----- networks -----
    def _features(self, spec: EnvSpec, action: Array) -> Array:
        if spec.discrete:
            assert spec.num_actions is not None
            return jax.nn.one_hot(action, spec.num_actions, dtype=jnp.float32)
        return jnp.asarray(action, jnp.float32)

    def _obs_features(self, obs: Array) -> Array:
        obs = jnp.asarray(obs, jnp.float32)
        low, high = getattr(self.counter, "obs_low", None), getattr(self.counter, "obs_high", None)
        if not self.config.normalize_inputs or low is None or high is None:
            return obs
        lo, hi = jnp.asarray(low, jnp.float32), jnp.asarray(high, jnp.float32)
        return 2.0 * (obs - lo) / (hi - lo) - 1.0

    def explore_values(self, params: MLPParams, spec: EnvSpec, obs: Array, action: Array) -> Array:
        """``Q_explore(s, a)``; ``obs (..., d)`` and ``action (...)``/``(..., d_a)``."""
        x = jnp.concatenate([self._obs_features(obs), self._features(spec, action)], -1)
        return mlp_apply(params, x, self.config.activation)[..., 0]

    def _grid_values(self, params: MLPParams, spec: EnvSpec, obs: Array, cand: Array) -> Array:
        """``Q(s_m, a_k)``: ``obs (M, d)``, shared ``cand (K, ...)`` -> ``(M, K)``.

        Equal to :meth:`explore_values` on every ``(s_m, a_k)`` pair; the first layer is
        split over the concatenation (``[s, a] W = s W_s + a W_a``) so its state part runs
        once per state rather than once per pair (``hidden`` is never empty). Many pairs
        run in blocks of :func:`grid_block_rows` states (a ``lax.map``) so that one block's
        hidden activations stay in cache (1.5x faster for the ``paper`` preset); every row
        goes through the same operations as in one pass and gets the same values, bit for
        bit (tested).
        """
        first, rest = params[0], params[1:]
        s = self._obs_features(obs)
        a = self._features(spec, cand)
        d = s.shape[-1]
        act = ACTIVATIONS[self.config.activation]
        s_part = s @ first["w"][:d]
        a_part = a @ first["w"][d:] + first["b"]

        def block(sp: Array) -> Array:
            h = act(sp[:, None, :] + a_part[None])
            return mlp_apply(rest, h, self.config.activation)[..., 0]

        m, k = s_part.shape[0], a_part.shape[0]
        rows = grid_block_rows(m, k, max(self.config.hidden))
        if rows >= m:
            return block(s_part)
        blocks = jax.lax.map(block, s_part.reshape(m // rows, rows, -1))
        return blocks.reshape(m, k)

    def uniform_actions(self, key: Array, spec: EnvSpec, n: int | None) -> Array:
        """``n`` uniform actions (all actions in order if ``n is None`` and discrete)."""
        if spec.discrete:
            assert spec.num_actions is not None
            if n is None:
                return jnp.arange(spec.num_actions, dtype=jnp.int32)
            return jax.random.randint(key, (n,), 0, spec.num_actions, dtype=jnp.int32)
        assert spec.action_dim is not None
        return jax.random.uniform(key, (n or 64, spec.action_dim), jnp.float32, -1.0, 1.0)

    # ----- agent interface -----
    def init(self, key: Array, spec: EnvSpec) -> DEEPState:
        """Initial state: task agent, exploration Q (target = copy) and empty counts.

        Raises:
          InputError: the task agent's action kind does not match ``spec``.
        """
        if not isinstance(spec, EnvSpec):
            raise InputError(f"spec: expected an EnvSpec, got {type(spec).__name__}")
        if spec.discrete != self.discrete:
            kind = "discrete" if spec.discrete else "continuous"
            raise InputError(
                f"task_agent: {self.task_agent.name} is "
                f"{'discrete' if self.discrete else 'continuous'} but the env is {kind}"
            )
        k_task, k_q = jax.random.split(key)
        task = self.task_agent.init(k_task, spec, self.task_config)
        feat = spec.num_actions if spec.discrete else spec.action_dim
        assert feat is not None
        q = mlp_init(k_q, (spec.obs_dim + feat, *self.config.hidden, 1))
        explore = ExploreQState(
            q=q,
            target_q=jax.tree.map(jnp.copy, q),
            opt_state=optax.adam(self.config.learning_rate).init(q),
            calls=jnp.zeros((), jnp.int32),
        )
        return DEEPState(task=task, explore=explore, counts=self.counter.init(), spec=spec)

    def observe(self, state: DEEPState, obs: Array, action: Array, key: Array) -> DEEPState:
        """Count one visited ``(s, a)`` (Alg. 2 line 8).

        The jitted insert sees the count table alone (the rest of the state is neither an
        input nor a copied output), and a kernel table that is not full compares the new
        key with its filled prefix only (:meth:`query_rows`; the same merges and slots).
        """
        rows = self.query_rows(state)
        if rows is not None and rows < min(self.counter.merge_candidates, self.counter.capacity):
            rows = None  # the prefix must hold the merge candidates
        counts = self._insert_jit(state.counts, obs, action, key, rows)
        return state.replace(counts=counts)

    @partial(jax.jit, static_argnums=(0, 5))
    def _insert_jit(self, counts: Any, obs: Array, action: Array, key: Array, rows: Any) -> Any:
        if rows is None:
            return self.counter.insert(counts, obs, action, key)
        return self.counter.insert(counts, obs, action, key, search_rows=rows)

    def explore_loss(
        self,
        params: MLPParams,
        es: ExploreQState,
        counts: Any,
        spec: EnvSpec,
        batch: Transition,
        key: Array,
    ) -> tuple[Array, dict[str, Array]]:
        """Squared error of ``Q_explore(s, a)`` to the target of eq. 3.12 (current bonus)."""
        cfg = self.config
        cand = self.uniform_actions(key, spec, cfg.update_candidates)
        bonus = self.bonus(self.counter.pairs(counts, batch.obs, batch.action))
        next_counts = self.counter.grid(counts, batch.next_obs, cand)
        q_on = self._grid_values(jax.lax.stop_gradient(params), spec, batch.next_obs, cand)
        q_tg = self._grid_values(es.target_q, spec, batch.next_obs, cand)
        y = exploration_target(
            bonus,
            batch.terminated,
            q_on,
            q_tg,
            next_counts if cfg.optimistic_targets else None,
            gamma=cfg.gamma,
            temperature=cfg.target_temperature,
            prior_count=cfg.prior_count,
            optimism=cfg.optimism,
        )
        y = jax.lax.stop_gradient(y)
        q = self.explore_values(params, spec, batch.obs, batch.action)
        loss = jnp.mean((q - y) ** 2)
        return loss, {"explore_loss": loss, "explore_q": jnp.mean(q), "bonus": jnp.mean(bonus)}

    def _explore_step(
        self, es: ExploreQState, counts: Any, spec: EnvSpec, batch: Transition, key: Array
    ) -> tuple[ExploreQState, dict[str, Array]]:
        grads, info = jax.grad(self.explore_loss, has_aux=True)(es.q, es, counts, spec, batch, key)
        updates, opt_state = optax.adam(self.config.learning_rate).update(grads, es.opt_state, es.q)
        return es.replace(q=optax.apply_updates(es.q, updates), opt_state=opt_state), info

    def update_explore(self, state: DEEPState, batch: Transition, key: Array) -> tuple[Any, Any]:
        """``U_e`` exploration updates on ``(U_e, B_e)`` batches, then maybe a target copy."""
        spec = state.spec
        batch = Transition(*(jnp.asarray(x) for x in batch))

        def body(es: ExploreQState, xs: tuple[Transition, Array]) -> tuple[Any, Any]:
            return self._explore_step(es, state.counts, spec, xs[0], xs[1])

        keys = jax.random.split(key, batch.reward.shape[0])
        es, infos = jax.lax.scan(body, state.explore, (batch, keys))
        calls = es.calls + 1
        copy = calls % self.config.target_update_period == 0
        target = jax.tree.map(lambda t, o: jnp.where(copy, o, t), es.target_q, es.q)
        es = es.replace(target_q=target, calls=calls)
        return state.replace(explore=es), jax.tree.map(jnp.mean, infos)

    def update_task(self, state: DEEPState, batch: Transition, key: Array) -> tuple[Any, Any]:
        """``U_t`` task-agent steps on ``(U_t, B_t)`` batches of *task* rewards: the task
        agent's own ``update_many``, traced into DEEP's update program (called outside a
        trace it donates ``state.task``, as ``update_many`` does)."""
        task, info = self.task_agent.update_many(state.task, batch, key)
        return state.replace(task=task), info

    def query_rows(self, state: DEEPState) -> int | None:
        """Count-table rows the queries of this step need (``None``: the whole table).

        A kernel table fills slot by slot, so while it is not full every count query runs
        on its filled prefix, rounded up to a power of two (:meth:`KernelCounter.query_rows`):
        the same counts at a fraction of the cost early in training. Inside a trace the
        size is unknown and the whole table is used.
        """
        size = getattr(state.counts, "size", None)
        if size is None or not hasattr(self.counter, "query_rows"):
            return None
        try:
            return int(self.counter.query_rows(int(size)))
        except jax.errors.ConcretizationTypeError:
            return None

    def _with_view(self, state: DEEPState, rows: int | None) -> DEEPState:
        if rows is None:
            return state
        return state.replace(counts=self.counter.view(state.counts, rows))

    def update(self, state: DEEPState, batch: DEEPBatch, key: Array) -> tuple[Any, Any]:
        """One env step's updates: task agent on ``batch.task``, exploration Q on
        ``batch.explore``."""
        task, explore, info = self._update_jit(state, batch, key, self.query_rows(state))
        return state.replace(task=task, explore=explore), info

    # The jitted updates return the parts they change, not the state: the count table
    # (and, for one learner's updates, the other learner) would be copied as an output.
    @partial(jax.jit, static_argnums=(0, 4))
    def _update_jit(self, state: DEEPState, batch: DEEPBatch, key: Array, rows: Any) -> Any:
        k1, k2 = jax.random.split(key)
        view = self._with_view(state, rows)
        view, info_t = self.update_task(view, batch.task, k1)
        view, info_e = self.update_explore(view, batch.explore, k2)
        return view.task, view.explore, {**info_t, **info_e}

    def _update_explore_only(self, state: DEEPState, batch: Transition, key: Array) -> Any:
        explore, info = self._update_explore_jit(state, batch, key, self.query_rows(state))
        return state.replace(explore=explore), info

    @partial(jax.jit, static_argnums=(0, 4))
    def _update_explore_jit(
        self, state: DEEPState, batch: Transition, key: Array, rows: Any
    ) -> tuple[Any, Any]:
        view, info = self.update_explore(self._with_view(state, rows), batch, key)
        return view.explore, info

    def _update_task_only(self, state: DEEPState, batch: Transition, key: Array) -> Any:
        task, info = self._update_task_jit(state.task, batch, key)
        return state.replace(task=task), info

    @partial(jax.jit, static_argnums=0)
    def _update_task_jit(self, task: Any, batch: Transition, key: Array) -> Any:
        return self.task_agent.update_many(task, batch, key)

    def behaviour_logits(self, state: DEEPState, obs: Array, cand: Array) -> Array:
        """SNIS log-weights of candidates ``cand (K, ...)`` at one ``obs (d,)``.

        ``log pi_task(a_k|s) [discrete, uniform proposal] + Q+_explore(s, a_k) / tau``.
        """
        spec = state.spec
        cfg = self.config
        q = self._grid_values(state.explore.q, spec, obs[None], cand)[0]
        if cfg.optimistic_actions:
            n = self.counter.grid(state.counts, obs[None], cand)[0]
            q = optimistic_value(q, n, cfg.gamma, cfg.prior_count, cfg.optimism)
        logits = q / cfg.temperature
        if spec.discrete:
            logits = logits + self.task_log_probs(state, obs)[cand]
        return logits

    def task_log_probs(self, state: DEEPState, obs: Array) -> Array:
        """``log pi_task(.|s)`` of a discrete (DDQN Boltzmann) task policy: ``(A,)``."""
        assert self.task_agent.log_probs is not None  # checked by deep()
        return self.task_agent.log_probs(state.task, obs)

    def act(self, state: DEEPState, obs: Array, key: Array, deterministic: bool = False) -> Array:
        """Behaviour action (eq. 3.4 by SNIS) or, if ``deterministic``, the task policy's.

        Args:
          state: DEEP state.
          obs: one observation ``(obs_dim,)``.
          key: PRNG key.
          deterministic: evaluation mode: the task policy alone acts.

        Returns:
          One action.
        """
        rows = None if deterministic else self.query_rows(state)
        return self._act_jit(state, obs, key, deterministic, rows)

    @partial(jax.jit, static_argnums=(0, 4, 5))
    def _act_jit(self, state: DEEPState, obs: Array, key: Array, deterministic: bool,
                 rows: Any) -> Array:  # fmt: skip
        if deterministic:
            return self.task_agent.act(state.task, obs, key, True)
        state = self._with_view(state, rows)
        k1, k2 = jax.random.split(key)
        k = self.config.behaviour_candidates
        if state.spec.discrete:
            cand = self.uniform_actions(k1, state.spec, k)
        else:
            cand = self.task_agent.act(
                state.task, jnp.broadcast_to(obs, (k, obs.shape[-1])), k1, False
            )
        idx = jax.random.categorical(k2, self.behaviour_logits(state, obs, cand))
        return cand[idx]

    # ----- loop glue -----
    def learn(
        self,
        state: DEEPState,
        replay: ReplayBuffer,
        sample_key: Array,
        update_key: Array,
        *,
        step: int,
        episodes_done: int = 0,
    ) -> Learned:
        """All updates of one env step, gated by each learner's warm-up (sampled here).

        ``episodes_done`` (finished episodes, from the loop) gates the task agent under
        the authors' schedule: its updates start at the end of the first episode.
        """
        k_t, k_e = jax.random.split(sample_key)
        n = len(replay)
        tc = self.task_config
        if self.config.warmup == "authors":
            task_on = episodes_done >= 1 and n >= tc.batch_size
        else:
            task_on = step >= tc.warmup_steps and n >= tc.batch_size
        explore_on = n >= max(self.config.warmup_steps, self.config.batch_size)
        task_updates = int(tc.updates_per_step) if task_on else 0
        if task_on and explore_on:
            batch = DEEPBatch(
                replay.sample_many(k_t, tc.updates_per_step, tc.batch_size),
                replay.sample_many(k_e, self.config.updates_per_step, self.config.batch_size),
            )
            new_state, info = self.update(state, batch, update_key)
            return Learned(new_state, info, task_updates)
        if explore_on:
            b = replay.sample_many(k_e, self.config.updates_per_step, self.config.batch_size)
            new_state, info = self._update_explore_only(state, b, update_key)
            return Learned(new_state, info, 0)
        if task_on:
            b = replay.sample_many(k_t, tc.updates_per_step, tc.batch_size)
            new_state, info = self._update_task_only(state, b, update_key)
            return Learned(new_state, info, task_updates)
        return Learned(state, {}, 0)

    def observe_transition(
        self, state: DEEPState, obs: Any, action: Any, reward: float, key: Array
    ) -> tuple[DEEPState, float]:
        """Loop hook: count ``(s, a)``; the logged reward is the task reward (Alg. 2)."""
        return self.observe(state, jnp.asarray(obs, jnp.float32), jnp.asarray(action), key), reward


def deep(
    task_agent: Any,
    counter: Any,
    *,
    task_config: Any = None,
    config: DEEPConfig | str = "paper",
    bonus: Bonus = count_bonus,
) -> DEEP:
    """Wrap an off-policy agent with DEEP (thesis Alg. 2).

    Args:
      task_agent: a :class:`frugalrl.agents.Agent` (or its name, e.g. ``"sac"``, ``"ddqn"``).
      counter: a :class:`KernelCounter` (continuous) or :class:`TabularCounter`.
      task_config: the task agent's config (its ``default`` preset if ``None``; SAC's
        ``deep-paper`` preset is the thesis's task SAC).
      config: a :class:`DEEPConfig` or a preset name (``"paper"``, ``"fast"``, ``"gridworld"``).
      bonus: counts to novelty rewards (:class:`~frugalrl.explore.bonuses.Bonus`; the
        thesis's ``min(1, N^-1/2)`` by default).

    Returns:
      A :class:`DEEP` with ``init / observe / update / act / learn``.
    """
    from frugalrl.agents import get_agent

    agent = get_agent(task_agent) if isinstance(task_agent, str) else task_agent
    if isinstance(config, str):
        if config not in DEEP_PRESETS:
            raise InputError(
                f"config: unknown DEEP preset {config!r}; choose from {sorted(DEEP_PRESETS)}"
            )
        config = DEEP_PRESETS[config]
    if not isinstance(config, DEEPConfig):
        raise InputError(
            f"config: expected a DEEPConfig or preset name, got {type(config).__name__}"
        )
    if not all(hasattr(counter, m) for m in ("init", "insert", "pairs", "grid")):
        raise InputError(f"counter: expected a KernelCounter or TabularCounter, got {counter!r}")
    task_config = agent.preset("default") if task_config is None else task_config
    if not callable(bonus):
        raise InputError(f"bonus: expected a function of the counts, got {bonus!r}")
    return DEEP(agent, task_config, counter, config, bonus)
