"""Policy improvement operators of §7.4.3, as values.

An :class:`Operator` holds everything the drivers need from one improvement rule: its
name, its one tuned hyperparameter (name, default, Table 7.3 sweep), its policy loss (a
pure function of arrays; ``None`` when no policy network is trained), how it acts, and
which drivers it goes with. The drivers (:mod:`frugalrl.offline.drivers`) and the
experiments look operators up in :data:`OPERATORS` and never branch on their names, so a
new operator is one :class:`Operator` definition plus one :func:`register_operator` call
(docs/offline.md has a worked example).

The four of thesis ch. 7:

- Behaviour cloning (``bc``): act with ``beta_hat`` (the baseline every operator should
  beat).
- Easy BCQ (``easybcq``, eq. 7.3): draw ``M`` actions from ``beta_hat``, act with the one
  of highest ``Q``; no network is trained.
- Reverse-KL regularisation (``revkl``, eq. 7.4): maximise
  ``E_{a ~ pi}[Q(s, a)] - alpha KL(pi(.|s) || beta_hat(.|s))``, both terms estimated with
  the same ``n = 10`` reparameterised samples from ``pi`` (the authors' code estimates the
  Q term from one separate sample: ``OfflineConfig(revkl_q="single")``).
- Exponentially weighted imitation (``expweight``, eq. 7.5): maximise
  ``sum_i w_i log pi(a_i | s_i)`` with ``w_i = min(exp(tau (Q(s_i, a_i) - V_hat(s_i))), 100)``
  and ``V_hat(s) = mean Q(s, a_j)`` over 10 samples ``a_j ~ beta_hat(.|s)``.
"""

from __future__ import annotations

import difflib
import math
import numbers
import re
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import jax
import jax.numpy as jnp

from frugalrl.core.errors import InputError
from frugalrl.offline.bc import PolicyConfig, policy_log_prob, policy_mode, policy_sample
from frugalrl.offline.fqe import q_apply

DRIVERS = ("bc", "onestep", "multistep", "iterative")
"""The drivers of :mod:`frugalrl.offline.drivers` (named here so operators can list theirs):
``bc`` stops after ``beta_hat``; the other three are Alg. 3 with K = 1, K = 5 and
actor-critic interleaving."""


def easy_bcq_select(candidates: jax.Array, q_values: jax.Array) -> jax.Array:
    """Eq. 7.3: the candidate of highest Q at every state.

    Args:
      candidates: ``(M, B, d)`` actions sampled from the current policy.
      q_values: ``(M, B)`` their Q values.

    Returns:
      ``(B, d)`` chosen actions.
    """
    best = jnp.argmax(q_values, axis=0)
    return jnp.take_along_axis(candidates, best[None, :, None], axis=0)[0]


def reverse_kl_loss(
    q_values: jax.Array, logp_pi: jax.Array, logp_beta: jax.Array, alpha: float | jax.Array
):
    """Eq. 7.4 as a loss to minimise, from ``n`` samples ``a_j ~ pi(.|s)`` per state.

    ``loss = mean_{s, j} [ -Q(s, a_j) + alpha (log pi(a_j|s) - log beta_hat(a_j|s)) ]``.

    Args:
      q_values: ``(n, B)`` ``Q(s, a_j)``.
      logp_pi: ``(n, B)`` ``log pi(a_j | s)``.
      logp_beta: ``(n, B)`` ``log beta_hat(a_j | s)``.
      alpha: regularisation strength.

    Returns:
      ``(loss, info)`` with the KL estimate ``kl`` and ``q_pi`` (mean Q of the samples).
    """
    kl = jnp.mean(logp_pi - logp_beta)
    q = jnp.mean(q_values)
    return -q + alpha * kl, {"kl": kl, "q_pi": q}


def exp_weights(
    q_data: jax.Array, q_beta_samples: jax.Array, tau: float | jax.Array, clip: float = 100.0
) -> jax.Array:
    """Eq. 7.5 weights ``min(exp(tau (Q(s, a) - V_hat(s))), clip)``, gradient stopped.

    Args:
      q_data: ``(B,)`` Q at the logged actions.
      q_beta_samples: ``(n, B)`` Q at ``n`` samples from ``beta_hat`` (``V_hat`` = their mean).
      tau: temperature.
      clip: upper clip of the weights (100 in App. 7.C).

    Returns:
      ``(B,)`` weights.
    """
    v_hat = jnp.mean(q_beta_samples, axis=0)
    w = jnp.minimum(jnp.exp(tau * (q_data - v_hat)), clip)
    return jax.lax.stop_gradient(w)


def exp_weighted_loss(logp_data: jax.Array, weights: jax.Array):
    """Weighted imitation loss ``-mean_i w_i log pi(a_i | s_i)``; returns ``(loss, info)``."""
    loss = -jnp.mean(weights * logp_data)
    return loss, {"weight_mean": jnp.mean(weights), "weight_max": jnp.max(weights)}


class LossContext(NamedTuple):
    """What a policy loss sees besides the policy's parameters, the batch and a key."""

    q: Any
    """Parameters of the Q the policy is improved against (``Q^beta`` for one-step, the
    latest evaluation for multi-step, the co-trained Q for iterative)."""
    beta: Any
    """Parameters of ``beta_hat``."""
    policy: PolicyConfig
    """The policy network (for :func:`~frugalrl.offline.bc.policy_sample` and
    :func:`~frugalrl.offline.bc.policy_log_prob`; ``beta_hat`` has the same one)."""
    n_samples: int
    """Samples per state for expectations under ``pi`` or ``beta_hat``
    (:attr:`~frugalrl.offline.drivers.OfflineConfig.n_samples`)."""
    weight_clip: float
    """Upper clip of imitation weights
    (:attr:`~frugalrl.offline.drivers.OfflineConfig.weight_clip`)."""
    revkl_q: str
    """Reverse KL's ``E_pi Q`` estimate
    (:attr:`~frugalrl.offline.drivers.OfflineConfig.revkl_q`)."""


class PolicyLoss(Protocol):
    """``(params, batch, key, ctx, strength) -> (loss, info)``, a pure function to minimise.

    ``params`` are the policy's parameters (the gradient is taken with respect to them),
    ``batch`` a minibatch dict (``obs``, ``act``, ``rew``, ``next_obs``, ``next_act``,
    ``terminal``), ``key`` a PRNG key of this step, ``ctx`` the :class:`LossContext` and
    ``strength`` the operator's hyperparameter as a traced ``float32`` scalar (so a sweep
    compiles once). ``info`` maps names to scalars, averaged into the fit's history.
    """

    def __call__(
        self,
        params: Any,
        batch: dict[str, jax.Array],
        key: jax.Array,
        ctx: LossContext,
        strength: jax.Array,
        /,
    ) -> tuple[jax.Array, dict[str, jax.Array]]: ...


class ActRule(Protocol):
    """``(nets, obs, key, value, policy, deterministic) -> actions`` in ``[-1, 1]``.

    ``nets`` has the fitted ``beta``, ``policy`` and ``q`` parameters
    (a :class:`~frugalrl.offline.drivers.FitResult`), ``obs`` is ``(B, obs_dim)``,
    ``value`` the operator's hyperparameter as a Python number (a compile-time constant,
    e.g. Easy BCQ's sample count), ``policy`` the
    :class:`~frugalrl.offline.bc.PolicyConfig` and ``deterministic`` a Python bool
    (evaluation asks for the deterministic action).
    """

    def __call__(
        self,
        nets: Any,
        obs: jax.Array,
        key: jax.Array,
        value: Any,
        policy: PolicyConfig,
        deterministic: bool,
        /,
    ) -> jax.Array: ...


def policy_act(
    nets: Any,
    obs: jax.Array,
    key: jax.Array,
    value: Any,
    policy: PolicyConfig,
    deterministic: bool,
) -> jax.Array:
    """Act with the trained policy: its mean, or a sample clipped to ``[-1, 1]``."""
    if deterministic:
        return policy_mode(nets.policy, obs, policy)
    return jnp.clip(policy_sample(key, nets.policy, obs, policy), -1.0, 1.0)


def easy_bcq_act(
    nets: Any,
    obs: jax.Array,
    key: jax.Array,
    value: Any,
    policy: PolicyConfig,
    deterministic: bool,
) -> jax.Array:
    """Eq. 7.3 at every call: the best under ``Q`` of ``value`` (``M``) samples of
    ``beta_hat`` -- random even when ``deterministic``."""
    cand = policy_sample(key, nets.beta, obs, policy, n=value)
    return easy_bcq_select(cand, q_apply(nets.q, obs, cand))


def reverse_kl_policy_loss(
    params: Any,
    batch: dict[str, jax.Array],
    key: jax.Array,
    ctx: LossContext,
    strength: jax.Array,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Eq. 7.4 with ``alpha = strength`` from ``ctx.n_samples`` samples of ``pi`` per state
    (:func:`reverse_kl_loss`); ``ctx.revkl_q`` picks the samples of the Q term."""
    obs = batch["obs"]
    single = ctx.revkl_q == "single"  # the authors' code: Q of one separate sample
    k_kl, k_q = jax.random.split(key) if single else (key, key)
    a = policy_sample(k_kl, params, obs, ctx.policy, n=ctx.n_samples)
    a_q = policy_sample(k_q, params, obs, ctx.policy, n=1) if single else a
    q = q_apply(ctx.q, obs, a_q)
    lp = policy_log_prob(params, obs, a, ctx.policy)
    lb = policy_log_prob(ctx.beta, obs, a, ctx.policy)
    return reverse_kl_loss(q, lp, lb, strength)


def exp_weighted_policy_loss(
    params: Any,
    batch: dict[str, jax.Array],
    key: jax.Array,
    ctx: LossContext,
    strength: jax.Array,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Eq. 7.5 with ``tau = strength``: imitate the logged actions weighted by
    :func:`exp_weights`, ``V_hat`` from ``ctx.n_samples`` samples of ``beta_hat``."""
    obs = batch["obs"]
    a_b = policy_sample(key, ctx.beta, obs, ctx.policy, n=ctx.n_samples)
    w = exp_weights(q_apply(ctx.q, obs, batch["act"]), q_apply(ctx.q, obs, a_b),
                    strength, ctx.weight_clip)  # fmt: skip
    return exp_weighted_loss(policy_log_prob(params, obs, batch["act"], ctx.policy), w)


_NAME = re.compile(r"[a-z][a-z0-9_]*")
_IMPROVING = ("onestep", "multistep", "iterative")


@dataclass(frozen=True)
class Operator:
    """One policy-improvement operator (thesis §7.4.3) as a value.

    Register it with :func:`register_operator`; the algorithms ``DRIVER-NAME`` of
    :data:`~frugalrl.offline.drivers.ALGOS` then exist for each of its :attr:`drivers`.
    Frozen and hashable (functions hash by identity): it is part of the static
    configuration of the compiled training steps.
    """

    name: str
    """Registry key and suffix of its algorithm names (lowercase letters, digits, ``_``)."""
    summary: str
    """One line for listings and error messages."""
    policy_loss: PolicyLoss | None = None
    """The improvement loss (:class:`PolicyLoss`); ``None``: no policy network is trained,
    the driver stops after ``beta_hat`` and ``Q^beta`` (BC, Easy BCQ)."""
    act: ActRule = policy_act
    """How the fitted networks act (:class:`ActRule`); default :func:`policy_act`."""
    hyper: str | None = None
    """Name of its one tuned hyperparameter: a field of
    :class:`~frugalrl.offline.drivers.OfflineConfig` (``alpha``, ``M``, ``temperature``) or a
    new name, then kept in ``OfflineConfig.hypers`` and set by name in ``make_config``."""
    default: float | None = None
    """The hyperparameter's value when a config does not set it."""
    sweep: tuple[float, ...] = ()
    """The values a sweep tunes it over (Table 7.3 for the built-in ones)."""
    integer: bool = False
    """The hyperparameter counts something (Easy BCQ's ``M``): an ``int``, a compile-time
    constant of :attr:`act`, rather than a traced strength of :attr:`policy_loss`."""
    lower: float | None = 0.0
    """The hyperparameter must exceed this (``None``: any finite number)."""
    drivers: tuple[str, ...] = _IMPROVING
    """The drivers it goes with (a subset of :data:`DRIVERS`)."""
    random_act: bool = False
    """Its :attr:`act` draws samples even when asked for the deterministic action, so
    acting needs a PRNG key (Easy BCQ)."""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name):
            raise InputError(
                f"name: expected lowercase letters, digits and '_' (a letter first), "
                f"got {self.name!r}"
            )
        where = f"operator {self.name}"
        if not self.drivers or not set(self.drivers) <= set(DRIVERS):
            raise InputError(f"drivers: {where}: expected some of {DRIVERS}, got {self.drivers!r}")
        if self.policy_loss is None and not set(self.drivers) <= {"bc", "onestep"}:
            raise InputError(
                f"drivers: {where} trains no policy (policy_loss=None): nothing to iterate, "
                "so only the bc and onestep drivers fit it"
            )
        if self.policy_loss is not None and "bc" in self.drivers:
            raise InputError(f"drivers: {where} has a policy loss, which the bc driver never runs")
        if self.hyper is None:
            if self.default is not None or self.sweep:
                raise InputError(f"hyper: {where} has a default or a sweep but no hyper name")
            return
        if not isinstance(self.hyper, str) or not self.hyper.isidentifier():
            raise InputError(f"hyper: {where}: expected a Python identifier, got {self.hyper!r}")
        if self.default is None:
            raise InputError(f"default: {where} needs a default for {self.hyper}")
        object.__setattr__(self, "default", self.check(self.default))
        object.__setattr__(self, "sweep", tuple(self.check(v) for v in self.sweep))

    @property
    def improves(self) -> bool:
        """Whether it trains a policy away from ``beta_hat`` (``False`` for BC and Easy BCQ,
        whose fitted policy is ``beta_hat`` itself: no learning curve, no KL to report)."""
        return self.policy_loss is not None

    def check(self, value: Any) -> float | int:
        """``value`` as this operator's hyperparameter (an ``int`` when :attr:`integer`).

        Raises:
          InputError: naming :attr:`hyper`: not a finite number, not an integer where one
            is needed, or not above :attr:`lower`.
        """
        name = self.hyper or "hyper"
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise InputError(f"{name}: expected a number, got {value!r}")
        if self.integer:
            if not float(value).is_integer():
                raise InputError(f"{name}: must be an integer, got {value!r}")
            out: float | int = round(float(value))
        else:
            out = float(value)
        if not math.isfinite(out):
            raise InputError(f"{name}: must be finite, got {value!r}")
        if self.lower is not None and not out > self.lower:
            raise InputError(f"{name}: must be > {self.lower:g}, got {value!r}")
        return out


BC = Operator(
    "bc",
    "behaviour cloning: act with beta_hat (the baseline every operator should beat)",
    drivers=("bc",),
)
"""Behaviour cloning (the ``bc`` driver only)."""
EASY_BCQ = Operator(
    "easybcq",
    "Easy BCQ (eq. 7.3): argmax of Q^beta over M samples of beta_hat; no policy network",
    act=easy_bcq_act,
    hyper="M",
    default=10,
    sweep=(2, 5, 10, 20, 50, 100),
    integer=True,
    drivers=("onestep",),
    random_act=True,
)
"""Easy BCQ (eq. 7.3; one-step only: it trains no policy to re-evaluate)."""
REVKL = Operator(
    "revkl",
    "reverse KL (eq. 7.4): max E_pi Q - alpha KL(pi || beta_hat)",
    policy_loss=reverse_kl_policy_loss,
    hyper="alpha",
    default=1.0,
    sweep=(0.03, 0.1, 0.3, 1.0, 3.0, 10.0),
)
"""Reverse-KL regularisation (eq. 7.4)."""
EXPWEIGHT = Operator(
    "expweight",
    "exp-weighted imitation (eq. 7.5): weights exp(tau (Q - V_hat)) clipped",
    policy_loss=exp_weighted_policy_loss,
    hyper="temperature",
    default=1.0,
    sweep=(0.1, 0.3, 1.0, 3.0, 10.0, 30.0),
)
"""Exponentially weighted imitation (eq. 7.5)."""

OPERATORS: dict[str, Operator] = {}
"""The registry: name -> :class:`Operator`, in registration order (see
:func:`register_operator`)."""

_BUILT_IN = ("bc", "easybcq", "revkl", "expweight")


def register_operator(op: Operator, *, replace: bool = False) -> Operator:
    """Make ``op`` available by name to configs, drivers, ``ALGOS`` and ``SWEEPS``.

    Args:
      op: the operator.
      replace: allow replacing another operator of the same name (never a built-in one).

    Returns:
      ``op`` (so a definition can be registered where it is written).

    Raises:
      InputError: ``op`` is not an :class:`Operator`, or its name is taken.
    """
    if not isinstance(op, Operator):
        raise InputError(f"op: expected an Operator, got {type(op).__name__}")
    old = OPERATORS.get(op.name)
    if old is not None and old is not op:
        if op.name in _BUILT_IN or not replace:
            why = "a built-in operator" if op.name in _BUILT_IN else "pass replace=True"
            raise InputError(f"op: the name {op.name!r} is registered already ({why})")
    OPERATORS[op.name] = op
    return op


def unregister_operator(name: str) -> Operator:
    """Remove a registered operator (registration is process-wide; tests undo theirs).

    Raises:
      InputError: unknown ``name``, or a built-in operator.
    """
    op = get_operator(name)
    if name in _BUILT_IN:
        raise InputError(f"name: {name!r} is a built-in operator and stays registered")
    return OPERATORS.pop(op.name)


def get_operator(name: str) -> Operator:
    """The registered operator called ``name``.

    Raises:
      InputError: naming ``operator``: unknown name (with close matches and every name).
    """
    op = OPERATORS.get(name) if isinstance(name, str) else None
    if op is None:
        close = difflib.get_close_matches(str(name), list(OPERATORS), n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise InputError(
            f"operator: unknown operator {name!r}{hint}; choose from {tuple(OPERATORS)}"
        )
    return op


for _op in (BC, EASY_BCQ, REVKL, EXPWEIGHT):
    register_operator(_op)
