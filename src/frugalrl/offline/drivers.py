"""One-step, multi-step and iterative drivers of the OAMPI template (Alg. 3, App. 7.C).

All three share the same pieces: behaviour cloning ``beta_hat``, fitted Q evaluation
(eq. 7.2) and one improvement operator (an :class:`~frugalrl.offline.operators.Operator`,
looked up by name: the drivers never branch on which one), and are warm-started from the
same ``beta_hat`` and ``Q^beta`` (SARSA with the logged next action):

- **one-step** (K = 1): improve once against ``Q^beta``;
- **multi-step**: ``K`` times (5): ``pi_steps / K`` policy steps against the current Q,
  then ``multi_q_steps`` off-policy FQE steps for the new policy (next action sampled
  from it), warm-starting both networks;
- **iterative** (actor-critic): for each policy step, ``iterative_q_per_pi`` (2)
  off-policy Q steps.

Every phase is one jitted ``lax.scan`` over ``log_every`` gradient steps; minibatches
are drawn inside it with explicit keys, so the same key gives the same numbers.
"""

from __future__ import annotations

import difflib
import functools
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any, NamedTuple, cast

import jax
import jax.numpy as jnp
import numpy as np
import optax

from frugalrl.core.errors import InputError
from frugalrl.core.targets import periodic_update
from frugalrl.offline.bc import (
    PolicyConfig,
    TrainState,
    adam,
    bc_loss,
    new_state,
    policy_init,
    policy_sample,
)
from frugalrl.offline.dataset import OfflineDataset
from frugalrl.offline.fqe import QConfig, fqe_loss, q_apply, q_init, td_target
from frugalrl.offline.operators import (
    BC,
    DRIVERS,
    EASY_BCQ,
    EXPWEIGHT,
    OPERATORS,
    REVKL,
    LossContext,
    Operator,
    get_operator,
)


def algo_name(driver: str, operator: str) -> str:
    """The algorithm name of ``operator`` run by ``driver``: ``"DRIVER-OPERATOR"``, or
    just the name where both are the same (``"bc"``)."""
    return driver if driver == operator else f"{driver}-{operator}"


class _Live(Mapping[str, Any]):
    """A read-only mapping rebuilt from the operator registry at every use, so that an
    operator registered later has its algorithms and sweep too."""

    def __init__(self, build: Callable[[], dict[str, Any]], doc: str) -> None:
        self._build = build
        self.__doc__ = doc

    def __getitem__(self, key: str) -> Any:
        return self._build()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._build())

    def __len__(self) -> int:
        return len(self._build())

    def __repr__(self) -> str:
        return repr(self._build())


def _algos() -> dict[str, tuple[str, str]]:
    return {algo_name(d, op.name): (d, op.name)
            for d in DRIVERS for op in OPERATORS.values() if d in op.drivers}  # fmt: skip


def _sweeps() -> dict[str, tuple[str, tuple[float, ...]]]:
    return {op.name: (op.hyper, op.sweep) for op in OPERATORS.values() if op.hyper is not None}


ALGOS: Mapping[str, tuple[str, str]] = _Live(_algos, "Algorithm names -> (driver, operator).")
"""Algorithm names (CLI ``--algo``) -> (driver, operator name): every registered operator
with each of its drivers (``bc``, ``onestep-easybcq``, ``onestep-revkl``, ...)."""

SWEEPS: Mapping[str, tuple[str, tuple[float, ...]]] = _Live(
    _sweeps, "Operator -> (hyperparameter, sweep)."
)
"""Operator name -> (the hyperparameter it is tuned over, its set): Table 7.3 for the
built-in operators, :attr:`Operator.sweep` for every registered one."""

REVKL_Q = ("shared", "single")
"""Estimates of reverse KL's ``E_pi Q`` (:attr:`OfflineConfig.revkl_q`)."""


@dataclass(frozen=True)
class OfflineConfig:
    """Everything one offline run needs (App. 7.C; defaults = the paper preset)."""

    driver: str = "onestep"
    """``bc``, ``onestep``, ``multistep`` or ``iterative``."""
    operator: str = REVKL.name
    """Name of a registered :class:`~frugalrl.offline.operators.Operator`: ``bc``,
    ``easybcq`` (one-step only), ``revkl``, ``expweight`` or one's own."""
    alpha: float = cast(float, REVKL.default)
    """Reverse-KL strength (eq. 7.4; Table 7.3 sweeps 0.03..10)."""
    M: int = cast(int, EASY_BCQ.default)
    """Easy BCQ candidates (eq. 7.3; Table 7.3 sweeps 2..100)."""
    temperature: float = cast(float, EXPWEIGHT.default)
    """Exp-weighted imitation tau (eq. 7.5; Table 7.3 sweeps 0.1..30)."""
    hypers: tuple[tuple[str, float], ...] = ()
    """``(name, value)`` of the operator's hyperparameter where it has no field of its own
    (a registered operator's new :attr:`~frugalrl.offline.operators.Operator.hyper`);
    :func:`make_config` puts it here when given by name."""
    n_samples: int = 10
    """Samples per state for the KL estimate and for V_hat."""
    revkl_q: str = "shared"
    """Reverse KL's ``E_pi Q`` term: ``"shared"`` averages Q over the same ``n_samples``
    samples as the KL estimate; ``"single"`` uses one separate sample (the authors' code)."""
    weight_clip: float = 100.0
    """Upper clip of the exp-weights."""
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    """Policy network (2x1024, truncated normal)."""
    q: QConfig = field(default_factory=QConfig)
    """Q network and FQE settings (gamma 0.99, tau 0.005 every 2 steps)."""
    lr: float = 1e-4
    """Adam learning rate of every network."""
    batch_size: int = 512
    """Minibatch size."""
    bc_steps: int = 500_000
    """Behaviour-cloning steps for beta_hat."""
    q_steps: int = 2_000_000
    """SARSA FQE steps for Q^beta."""
    pi_steps: int = 100_000
    """Policy steps (in total, for every driver)."""
    multi_iterations: int = 5
    """Multi-step: improvement steps K (each pi_steps / K policy steps)."""
    multi_q_steps: int = 200_000
    """Multi-step: off-policy FQE steps after each improvement."""
    iterative_q_per_pi: int = 2
    """Iterative: Q steps per policy step."""
    normalize_obs: bool = False
    """Standardise observations with the dataset's statistics."""
    drop_timeouts: bool = False
    """Leave time-out steps out of every phase (BC, policy improvement, Q^pi evaluation), as
    the authors' replay buffer does; ``False`` keeps them wherever they are usable (SARSA
    never uses them: they have no logged next action)."""
    log_every: int = 1000
    """Gradient steps per jitted chunk (and per history row)."""

    def __post_init__(self) -> None:
        if self.driver not in DRIVERS:
            raise InputError(f"driver: expected one of {DRIVERS}, got {self.driver!r}")
        op = get_operator(self.operator)
        if self.driver not in op.drivers:
            raise InputError(
                f"operator: {op.name} goes with the {' or '.join(op.drivers)} driver only, "
                f"not {self.driver}"
            )
        for name in ("M", "n_samples", "batch_size", "log_every", "multi_iterations"):
            if getattr(self, name) < 1:
                raise InputError(f"{name}: must be >= 1, got {getattr(self, name)}")
        for name in ("bc_steps", "q_steps", "pi_steps", "multi_q_steps", "iterative_q_per_pi"):
            if getattr(self, name) < 0:
                raise InputError(f"{name}: must be >= 0, got {getattr(self, name)}")
        for name in ("alpha", "temperature", "lr", "weight_clip"):
            if not getattr(self, name) > 0:
                raise InputError(f"{name}: must be positive, got {getattr(self, name)}")
        if self.revkl_q not in REVKL_Q:
            raise InputError(f"revkl_q: expected one of {REVKL_Q}, got {self.revkl_q!r}")
        if not isinstance(self.drop_timeouts, bool | np.bool_):
            raise InputError(f"drop_timeouts: must be True or False, got {self.drop_timeouts!r}")
        object.__setattr__(self, "hypers", _check_hypers(self.hypers, op))
        if op.hyper is not None:
            op.check(self.hyper_value)

    @property
    def op(self) -> Operator:
        """The :class:`~frugalrl.offline.operators.Operator` named by :attr:`operator`."""
        return get_operator(self.operator)

    @property
    def hyper_value(self) -> float | int | None:
        """The operator's hyperparameter here: its field (``alpha``, ``M``,
        ``temperature``), else its entry in :attr:`hypers`, else its default; ``None`` for
        an operator without one."""
        op = self.op
        if op.hyper is None:
            return None
        if op.hyper in _FIELDS:
            return getattr(self, op.hyper)
        return dict(self.hypers).get(op.hyper, op.default)


_FIELDS = frozenset(f.name for f in fields(OfflineConfig))


def _check_hypers(pairs: Any, op: Operator) -> tuple[tuple[str, float], ...]:
    """``pairs`` as a tuple of ``(name, value)`` (a saved config holds lists)."""
    try:
        items = [(k, v) for k, v in pairs]
    except (TypeError, ValueError):
        raise InputError(f"hypers: expected (name, value) pairs, got {pairs!r}") from None
    out = []
    for k, v in items:
        if k != op.hyper or k in _FIELDS:
            own = "none" if op.hyper is None else repr(op.hyper)
            raise InputError(f"hypers: {k!r} is not a hyperparameter of {op.name} (its: {own})")
        out.append((k, op.check(v)))
    if len(out) > 1:
        raise InputError(f"hypers: {op.hyper!r} is given {len(out)} times")
    return tuple(out)


@dataclass(frozen=True)
class StepConfig:
    """The part of :class:`OfflineConfig` one gradient step depends on.

    The jitted phases take this (hashable, static) instead of the whole config, so runs
    that differ only in step counts or driver reuse the compiled programs. The operator's
    strength (``alpha`` or ``temperature``) is a traced argument of the improvement
    phases instead (:func:`improve_strength`), so a Table 7.3 sweep compiles once.
    """

    operator: Operator
    """Improvement operator."""
    n_samples: int
    """Samples per state."""
    weight_clip: float
    """Exp-weight clip."""
    policy: PolicyConfig
    """Policy network."""
    q: QConfig
    """Q network."""
    lr: float
    """Adam learning rate."""
    batch_size: int
    """Minibatch size."""
    iterative_q_per_pi: int
    """Q steps per policy step (iterative driver)."""
    revkl_q: str = "shared"
    """Samples of reverse KL's Q term (:attr:`OfflineConfig.revkl_q`)."""


def step_config(cfg: OfflineConfig, improves: bool = True) -> StepConfig:
    """The :class:`StepConfig` of ``cfg``.

    Args:
      cfg: the full config.
      improves: ``False`` for phases without a policy-improvement step (BC, FQE): the
        operator's fields are then set to fixed values so those phases compile once for
        every operator and hyperparameter.
    """
    if not improves:
        return StepConfig(BC, 1, 1.0, cfg.policy, cfg.q, cfg.lr, cfg.batch_size, 1)
    return StepConfig(
        operator=cfg.op,
        n_samples=cfg.n_samples,
        weight_clip=cfg.weight_clip,
        policy=cfg.policy,
        q=cfg.q,
        lr=cfg.lr,
        batch_size=cfg.batch_size,
        iterative_q_per_pi=cfg.iterative_q_per_pi,
        revkl_q=cfg.revkl_q,
    )


_QUICK = {
    "policy": PolicyConfig(hidden=(256, 256)),
    "q": QConfig(hidden=(256, 256)),
    "batch_size": 256,
    "bc_steps": 5_000,
    "q_steps": 10_000,
    "pi_steps": 2_000,
    "multi_q_steps": 2_000,
    "log_every": 500,
}


def make_config(algo: str, preset: str = "quick", **overrides: Any) -> OfflineConfig:
    """The config of a named algorithm in a preset, with overrides.

    Args:
      algo: a key of :data:`ALGOS` (e.g. ``"onestep-revkl"``).
      preset: ``"paper"`` (App. 7.C: beta 500k, Q 2M, pi 100k steps, 2x1024, batch 512)
        or ``"quick"`` (2x256, batch 256, 5k/10k/2k steps, multi-step 5 x (400 pi +
        2k Q)).
      **overrides: any :class:`OfflineConfig` field (``alpha=0.3``, ``pi_steps=...``) or
        the operator's own hyperparameter by its name (kept in ``hypers``);
        ``hidden=(64, 64)`` sets both networks' widths.

    Returns:
      The config.
    """
    algos = _algos()
    if algo not in algos:
        close = difflib.get_close_matches(str(algo), list(algos), n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise InputError(f"algo: expected one of {sorted(algos)}, got {algo!r}{hint}")
    if preset not in ("paper", "quick"):
        raise InputError(f"preset: expected 'paper' or 'quick', got {preset!r}")
    driver, name = algos[algo]
    op = get_operator(name)
    base: dict[str, Any] = dict(_QUICK) if preset == "quick" else {}
    hidden = overrides.pop("hidden", None)
    if op.hyper is not None and op.hyper not in _FIELDS and op.hyper in overrides:
        overrides["hypers"] = ((op.hyper, overrides.pop(op.hyper)),)
    unknown = sorted(set(overrides) - _FIELDS)
    if unknown:
        raise InputError(f"{unknown[0]}: not an OfflineConfig field")
    cfg = OfflineConfig(driver=driver, operator=name, **{**base, **overrides})
    if hidden is not None:
        hidden = tuple(int(h) for h in hidden)
        cfg = replace(
            cfg, policy=replace(cfg.policy, hidden=hidden), q=replace(cfg.q, hidden=hidden)
        )
    return cfg


def device_data(ds: OfflineDataset, drop_timeouts: bool = False) -> dict[str, jax.Array]:
    """The dataset as device arrays plus the index sets each phase samples from.

    ``bc_idx`` (BC and policy improvement): every step; ``sarsa_idx``: steps with a logged
    next action or a terminal; ``pi_idx``: steps with a known next state or a terminal
    (see :class:`~frugalrl.offline.dataset.OfflineDataset`). ``drop_timeouts=True`` removes
    the time-out steps from all three (the authors' replay buffer holds none).
    """
    next_act, _ = ds.next_actions()
    keep = ~ds.timeouts if drop_timeouts else np.ones(ds.size, bool)
    bc = np.flatnonzero(keep)
    sarsa = np.flatnonzero(ds.td_mask(sarsa=True) & keep)
    pi = np.flatnonzero(ds.td_mask(sarsa=False) & keep)
    if bc.size == 0:
        raise InputError("data: every step is a time-out, nothing is left with drop_timeouts")
    if sarsa.size == 0 or pi.size == 0:
        raise InputError("data: no transition usable for a TD target (every step a time-out?)")
    return {
        "obs": jnp.asarray(ds.observations),
        "act": jnp.asarray(ds.actions),
        "rew": jnp.asarray(ds.rewards),
        "next_obs": jnp.asarray(ds.next_observations),
        "next_act": jnp.asarray(next_act),
        "terminal": jnp.asarray(ds.terminals, jnp.float32),
        "bc_idx": jnp.asarray(bc),
        "sarsa_idx": jnp.asarray(sarsa),
        "pi_idx": jnp.asarray(pi),
    }


def sample_batch(key: jax.Array, data: dict[str, jax.Array], index: str, size: int):
    """A uniform minibatch (with replacement) of the steps in ``data[index]``."""
    idx = data[index]
    i = idx[jax.random.randint(key, (size,), 0, idx.shape[0])]
    return {k: data[k][i] for k in ("obs", "act", "rew", "next_obs", "next_act", "terminal")}


def _apply(st: TrainState, grads: Any, opt: optax.GradientTransformation) -> TrainState:
    upd, opt_state = opt.update(grads, st.opt_state, st.params)
    return st._replace(
        params=optax.apply_updates(st.params, upd), opt_state=opt_state, step=st.step + 1
    )


def bc_update(st: TrainState, batch: dict, cfg: StepConfig):
    """One behaviour-cloning step; returns ``(state, info)``."""
    g, info = jax.grad(bc_loss, has_aux=True)(st.params, batch["obs"], batch["act"], cfg.policy)
    return _apply(st, g, adam(cfg.lr)), info


def fqe_update(st: TrainState, batch: dict, key: jax.Array, cfg: StepConfig, pi_params: Any):
    """One FQE step (eq. 7.2): SARSA when ``pi_params`` is ``None``, else a' ~ pi."""
    if pi_params is None:
        a_next = batch["next_act"]
    else:
        a_next = policy_sample(key, pi_params, batch["next_obs"], cfg.policy)
    y = td_target(
        batch["rew"], batch["terminal"], q_apply(st.target, batch["next_obs"], a_next), cfg.q.gamma
    )
    g, info = jax.grad(fqe_loss, has_aux=True)(st.params, batch["obs"], batch["act"], y)
    st = _apply(st, g, adam(cfg.lr))
    target = periodic_update(st.target, st.params, st.step, cfg.q.target_every, cfg.q.tau)
    return st._replace(target=target), info


def improve_strength(cfg: OfflineConfig) -> jax.Array:
    """The operator's hyperparameter as a traced ``float32`` scalar (``alpha`` for revkl,
    ``temperature`` for expweight; 0 for an operator without one)."""
    value = cfg.hyper_value
    return jnp.float32(0.0 if value is None else value)


def policy_loss(params, batch, key, cfg: StepConfig, q_params, beta_params, strength):
    """The improvement loss of ``cfg.operator`` (its
    :attr:`~frugalrl.offline.operators.Operator.policy_loss`) at ``strength``."""
    loss = cfg.operator.policy_loss
    if loss is None:
        raise InputError(f"operator: {cfg.operator.name} trains no policy (no policy loss)")
    ctx = LossContext(q_params, beta_params, cfg.policy, cfg.n_samples, cfg.weight_clip,
                      cfg.revkl_q)  # fmt: skip
    return loss(params, batch, key, ctx, strength)


def policy_update(st: TrainState, batch, key, cfg: StepConfig, q_params, beta_params, strength):
    """One policy-improvement step; returns ``(state, info)``."""
    g, info = jax.grad(policy_loss, has_aux=True)(
        st.params, batch, key, cfg, q_params, beta_params, strength
    )
    return _apply(st, g, adam(cfg.lr)), info


def _scan(step: Callable, carry: Any, key: jax.Array, n: int):
    carry, infos = jax.lax.scan(step, carry, jax.random.split(key, n))
    return carry, jax.tree.map(jnp.mean, infos)


@functools.partial(jax.jit, static_argnames=("cfg", "n"))
def bc_phase(st, data, key, cfg: StepConfig, n: int):
    """``n`` behaviour-cloning steps in one ``lax.scan``."""

    def step(s, k):
        return bc_update(s, sample_batch(k, data, "bc_idx", cfg.batch_size), cfg)

    return _scan(step, st, key, n)


@functools.partial(jax.jit, static_argnames=("cfg", "n"))
def sarsa_phase(st, data, key, cfg: StepConfig, n: int):
    """``n`` SARSA FQE steps for ``Q^beta`` (logged next actions)."""

    def step(s, k):
        return fqe_update(s, sample_batch(k, data, "sarsa_idx", cfg.batch_size), k, cfg, None)

    return _scan(step, st, key, n)


@functools.partial(jax.jit, static_argnames=("cfg", "n"))
def fqe_phase(st, data, key, pi_params, cfg: StepConfig, n: int):
    """``n`` off-policy FQE steps for ``Q^pi`` (next actions sampled from ``pi``)."""

    def step(s, k):
        kb, ka = jax.random.split(k)
        return fqe_update(s, sample_batch(kb, data, "pi_idx", cfg.batch_size), ka, cfg, pi_params)

    return _scan(step, st, key, n)


@functools.partial(jax.jit, static_argnames=("cfg", "n"))
def improve_phase(st, data, key, q_params, beta_params, strength, cfg: StepConfig, n: int):
    """``n`` policy-improvement steps against a fixed Q."""

    def step(s, k):
        kb, ka = jax.random.split(k)
        batch = sample_batch(kb, data, "bc_idx", cfg.batch_size)
        return policy_update(s, batch, ka, cfg, q_params, beta_params, strength)

    return _scan(step, st, key, n)


@functools.partial(jax.jit, static_argnames=("cfg", "n"))
def iterative_phase(carry, data, key, beta_params, strength, cfg: StepConfig, n: int):
    """``n`` iterations of 1 policy step then ``iterative_q_per_pi`` off-policy Q steps."""

    def step(c, k):
        pi_st, q_st = c
        kb, ka, kq = jax.random.split(k, 3)
        batch = sample_batch(kb, data, "bc_idx", cfg.batch_size)
        pi_st, info = policy_update(pi_st, batch, ka, cfg, q_st.params, beta_params, strength)
        for kk in jax.random.split(kq, cfg.iterative_q_per_pi):
            k1, k2 = jax.random.split(kk)
            qb = sample_batch(k1, data, "pi_idx", cfg.batch_size)
            q_st, qinfo = fqe_update(q_st, qb, k2, cfg, pi_st.params)
            info = {**info, **qinfo}
        return (pi_st, q_st), info

    return _scan(step, carry, key, n)


class FitResult(NamedTuple):
    """What :func:`fit` returns.

    Attributes:
      beta: behaviour-cloned policy parameters.
      q_beta: ``Q^beta`` parameters (``None`` for BC).
      policy: the final policy parameters (``beta`` for BC and Easy BCQ).
      q: the final Q parameters (``q_beta`` for one-step).
      history: one dict per chunk: ``phase``, ``step`` and the mean losses.
      q_beta_state: the Q training state at the end of the SARSA phase (target network
        and optimiser included; kept so that ``warm_start`` reproduces a fresh fit).
    """

    beta: Any
    q_beta: Any
    policy: Any
    q: Any
    history: list[dict[str, Any]]
    q_beta_state: Any = None


Progress = Callable[[str, int, int], None]
Checkpoint = Callable[[int, Any], None]
CriticCheckpoint = Callable[[int, Any, Any], None]


def _run_phase(name, fn, carry, key, total, cfg, history, progress, *args, on_chunk=None):
    done = 0
    static = step_config(cfg, improves=fn in (improve_phase, iterative_phase))
    while done < total:
        n = min(cfg.log_every, total - done)
        key, k = jax.random.split(key)
        carry, info = fn(carry, *args[:1], k, *args[1:], cfg=static, n=n)
        done += n
        history.append({"phase": name, "step": done, **{k: float(v) for k, v in info.items()}})
        if progress is not None:
            progress(name, done, total)
        if on_chunk is not None:
            on_chunk(carry, done)
    return carry


def fit(
    key: jax.Array,
    dataset: OfflineDataset,
    cfg: OfflineConfig,
    progress: Progress | None = None,
    warm_start: FitResult | None = None,
    policy_checkpoint: Checkpoint | None = None,
    critic_checkpoint: CriticCheckpoint | None = None,
) -> FitResult:
    """Train ``beta_hat``, ``Q^beta`` and the driver's policy on ``dataset`` (Alg. 3).

    Args:
      key: PRNG key (split once per network and phase).
      dataset: the logged data (already normalised if wanted).
      cfg: the config (see :func:`make_config`).
      progress: optional ``(phase, done, total)`` callback after each chunk.
      warm_start: an earlier :class:`FitResult` on the same dataset whose ``beta`` and
        ``q_beta`` are reused instead of retrained (Alg. 3 shares them between
        operators and hyperparameters). With the same ``key`` and the same BC/SARSA
        settings the result equals a fit from scratch; the history then omits the
        ``bc`` and ``q_beta`` phases.
      policy_checkpoint: optional ``(policy steps done, policy params)`` callback after
        each chunk of policy improvement.
      critic_checkpoint: optional ``(policy steps done, policy params, Q params)``
        callback at the same points, with the Q the policy is being improved against
        there (one-step: ``Q^beta``; multi-step: the latest evaluation; iterative: the
        co-trained Q) -- the training Q of the diagnostics of §7.6.

    Returns:
      The :class:`FitResult`.

    Raises:
      InputError: ``warm_start`` lacks ``Q^beta`` (a BC result) where the driver needs
        it, or its networks do not have this config's shapes.
    """
    data = device_data(dataset, drop_timeouts=cfg.drop_timeouts)
    k_bi, k_qi, k_b, k_q, k_pi = jax.random.split(key, 5)
    opt = adam(cfg.lr)
    hist: list[dict[str, Any]] = []
    beta = new_state(policy_init(k_bi, dataset.obs_dim, dataset.act_dim, cfg.policy), opt)
    if warm_start is None:
        beta = _run_phase("bc", bc_phase, beta, k_b, cfg.bc_steps, cfg, hist, progress, data)
    else:
        _check_like("warm_start.beta", warm_start.beta, beta.params)
        beta = beta._replace(params=warm_start.beta)
    if cfg.driver == "bc":
        return FitResult(beta.params, None, beta.params, None, hist)
    q = new_state(q_init(k_qi, dataset.obs_dim, dataset.act_dim, cfg.q), opt, target=True)
    if warm_start is None:
        q = _run_phase("q_beta", sarsa_phase, q, k_q, cfg.q_steps, cfg, hist, progress, data)
    else:
        if warm_start.q_beta is None:
            raise InputError("warm_start: has no Q^beta (a BC fit); fit a Q-based algo first")
        _check_like("warm_start.q_beta", warm_start.q_beta, q.params)
        # The SARSA phase's whole state (target network, Adam moments, step count) is what
        # the later phases continue from; a loaded agent only has Q^beta's parameters.
        saved = warm_start.q_beta_state
        q = saved if saved is not None else new_state(warm_start.q_beta, opt, target=True)
    q_beta = q.params
    if not cfg.op.improves:  # Easy BCQ: acts from beta_hat and Q^beta alone
        return FitResult(beta.params, q_beta, beta.params, q_beta, hist, q)
    q_beta_state = q
    strength = improve_strength(cfg)
    pi = new_state(jax.tree.map(jnp.array, beta.params), opt)

    def chunk(
        offset: int, policy_of: Callable[[Any], Any], q_of: Callable[[Any], Any] | None = None
    ) -> Callable[[Any, int], None] | None:
        if policy_checkpoint is None and critic_checkpoint is None:
            return None

        def hook(carry: Any, done: int) -> None:
            params = policy_of(carry).params
            if policy_checkpoint is not None:
                policy_checkpoint(offset + done, params)
            if critic_checkpoint is not None and q_of is not None:
                critic_checkpoint(offset + done, params, q_of(carry))

        return hook

    if cfg.driver == "onestep":
        pi = _run_phase("pi", improve_phase, pi, k_pi, cfg.pi_steps, cfg, hist, progress,
                        data, q_beta, beta.params, strength,
                        on_chunk=chunk(0, lambda c: c, lambda c: q_beta))  # fmt: skip
    elif cfg.driver == "multistep":
        per = cfg.pi_steps // cfg.multi_iterations
        for i, k in enumerate(jax.random.split(k_pi, cfg.multi_iterations)):
            k1, k2 = jax.random.split(k)
            q_now = q.params
            hook = chunk(i * per, lambda c: c, lambda c, qp=q_now: qp)  # type: ignore[misc]
            pi = _run_phase(f"pi_{i + 1}", improve_phase, pi, k1, per, cfg, hist, progress,
                            data, q.params, beta.params, strength, on_chunk=hook)  # fmt: skip
            q = _run_phase(f"q_{i + 1}", _fqe_for(pi.params), q, k2, cfg.multi_q_steps, cfg,
                           hist, progress, data)  # fmt: skip
    else:
        pi, q = _run_phase("iterative", iterative_phase, (pi, q), k_pi, cfg.pi_steps, cfg, hist,
                           progress, data, beta.params, strength,
                           on_chunk=chunk(0, lambda c: c[0], lambda c: c[1].params))  # fmt: skip
    return FitResult(beta.params, q_beta, pi.params, q.params, hist, q_beta_state)


def _check_like(name: str, given: Any, expected: Any) -> None:
    shapes = lambda t: jax.tree.map(lambda x: tuple(jnp.shape(x)), t)
    try:
        same = shapes(given) == shapes(expected)
    except Exception:  # a different tree structure
        same = False
    if not same:
        raise InputError(f"{name}: its networks do not match this config's shapes")


def _fqe_for(pi_params: Any) -> Callable:
    def fn(st, data, key, cfg, n):
        return fqe_phase(st, data, key, pi_params, cfg=cfg, n=n)

    return fn


@functools.partial(jax.jit, static_argnames=("op", "value", "policy", "deterministic"))
def _act(result, obs, key, op: Operator, value: Any, policy: PolicyConfig, deterministic: bool):
    # The operator itself is static (not its name): a re-registered name recompiles.
    return op.act(result, obs, key, value, policy, deterministic)


def act(
    result: FitResult,
    obs: jax.Array,
    cfg: OfflineConfig,
    key: jax.Array | None = None,
    deterministic: bool = True,
) -> jax.Array:
    """Actions of the trained policy.

    Args:
      result: from :func:`fit`.
      obs: ``(B, obs_dim)`` (normalised like the training data).
      cfg: the config used to fit.
      key: PRNG key; required for sampling and for operators that sample to act
        (:attr:`~frugalrl.offline.operators.Operator.random_act`: Easy BCQ's policy is an
        argmax over ``M`` samples of ``beta_hat``, eq. 7.3, even when ``deterministic``).
      deterministic: the policy mean (evaluation) instead of a sample.

    Returns:
      ``(B, act_dim)`` actions in ``[-1, 1]``.
    """
    if key is None and (cfg.op.random_act or not deterministic):
        why = f"operator {cfg.operator} samples to act" if deterministic else "sampling is random"
        raise InputError(f"key: {why}; pass a PRNG key")
    if key is None:
        key = jax.random.PRNGKey(0)  # unused by the deterministic mean
    nets = result._replace(history=[], q_beta_state=None)  # not part of the program
    return _act(nets, jnp.asarray(obs), key, op=cfg.op, value=cfg.hyper_value, policy=cfg.policy,
                deterministic=deterministic)  # fmt: skip
