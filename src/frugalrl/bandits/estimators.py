"""Off-policy value estimators (Open Bandit Pipeline definitions) and true values.

The value functions (:func:`ips_value`, :func:`snips_value`, :func:`dm_value`,
:func:`dr_value`) take the target policy's action probabilities at each logged context
and return a 0-d JAX array. Inputs are validated when they are concrete arrays (bad
input raises :class:`InputError` naming the argument); under ``jax.jit`` the checks are
skipped and the same formulas are traced.

Each input can be passed under frugalrl's name or under the Open Bandit Pipeline's
(OBP, Saito et al. 2021): ``rewards``/``reward``, ``actions``/``action``,
``propensities``/``pscore``, ``target_probs``/``action_dist`` and
``estimated_rewards``/``estimated_rewards_by_reg_model``. Probability and reward-model
matrices may be (N, K) or OBP's (N, K, 1) (one recommendation slot, ``len_list=1``).

:func:`estimate_policy_value` (a Python float) and :func:`estimate_interval` (a
bootstrap confidence interval, as OBP's ``estimate_interval``) select the estimator by
its OBP name: ``"ipw"``, ``"snipw"``, ``"dm"`` or ``"dr"``.

Notation: w_i = π(a_i|x_i) / p_i, the importance weight of round i. Every estimator is
a ratio Σ_i u_i / Σ_i v_i of per-round terms, so a bootstrap replicate is the same
ratio over resampled rounds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import jax
import jax.numpy as jnp
import numpy as np
import numpy.typing as npt

from frugalrl.bandits.data import check_actions, check_probabilities, check_propensities
from frugalrl.core.errors import InputError

ArrayLike = npt.ArrayLike | jax.Array
"""Arrays the estimators accept: NumPy or JAX arrays (or nested lists when eager)."""

Estimator = Literal["ipw", "snipw", "dm", "dr", "ips", "snips"]
"""OBP's estimator names; ``"ips"`` / ``"snips"`` are accepted for ``"ipw"`` / ``"snipw"``."""

ESTIMATORS: tuple[str, ...] = ("ipw", "snipw", "dm", "dr")
_ALIASES = {"ips": "ipw", "snips": "snipw"}
_NEEDS_LOGGED = ("ipw", "snipw", "dr")
_NEEDS_MODEL = ("dm", "dr")


def _traced(*arrays: Any) -> bool:
    return any(isinstance(a, jax.core.Tracer) for a in arrays)


def _pick(
    ours_name: str, ours: Any, obp_name: str, obp: Any, obp_first: bool = False
) -> tuple[str, Any]:
    """The one of two names an input was given under (and that name, for messages);
    a missing input is named as the caller's signature names it (``obp_first``)."""
    if ours is None and obp is None and obp_first:
        raise InputError(f"{obp_name}: missing")
    if ours is not None and obp is not None:
        raise InputError(
            f"{obp_name}: given together with {ours_name} (OBP's name for it); pass one"
        )
    if ours is None and obp is None:
        raise InputError(f"{ours_name}: missing (OBP's name for it: {obp_name})")
    return (ours_name, ours) if ours is not None else (obp_name, obp)


def _matrix(name: str, x: Any) -> Any:
    """``x`` as (N, K): OBP's (N, K, 1) loses its slot axis; arrays are not copied."""
    x = x if _traced(x) else np.asarray(x)
    if x.ndim == 3:
        if x.shape[2] != 1:
            raise InputError(
                f"{name}: shape {tuple(x.shape)} has {x.shape[2]} slots (OBP's len_list); "
                "only one slot is supported: (N, K) or (N, K, 1)"
            )
        return x[:, :, 0]
    return x


def _renamed(name: str, default: str, check: Any, *args: Any) -> Any:
    """Run a ``frugalrl.bandits.data`` check whose messages say ``default``, saying ``name``."""
    try:
        return check(*args)
    except InputError as err:
        msg = str(err)
        if name != default and msg.startswith(f"{default}:"):
            raise InputError(name + msg[len(default) :]) from None
        raise


def _check_probs(name: str, tp: Any) -> tuple[int, int]:
    if tp.ndim != 2:
        raise InputError(f"{name}: expected shape (N, K) or (N, K, 1), got {tuple(tp.shape)}")
    n, k = tp.shape
    if n == 0:
        raise InputError(f"{name}: empty (N=0)")
    check_probabilities(name, tp, n)
    return n, k


def _check_logged(names: dict[str, str], r: Any, a: Any, p: Any, tp: Any) -> None:
    tp_name = names["target_probs"]
    n, k = _check_probs(tp_name, tp)
    rn = names["rewards"]
    rr = np.asarray(r, dtype=np.float64)
    if rr.ndim != 1:
        raise InputError(f"{rn}: expected shape (N,), got {rr.shape}")
    if rr.shape[0] != n:
        raise InputError(f"{rn}: length {rr.shape[0]} does not match {tp_name} N={n}")
    if not np.all(np.isfinite(rr)):
        raise InputError(f"{rn}: contains NaN or inf at index {int(np.argmax(~np.isfinite(rr)))}")
    _renamed(names["actions"], "actions", check_actions, a, k, n)
    _renamed(names["propensities"], "propensities", check_propensities, p, n)


def _check_q(name: str, q: Any, tp_name: str, tp: Any) -> None:
    qq = np.asarray(q, dtype=np.float64)
    if qq.shape != tp.shape:
        raise InputError(f"{name}: shape {qq.shape} does not match {tp_name} {tuple(tp.shape)}")
    if not np.all(np.isfinite(qq)):
        raise InputError(f"{name}: contains NaN or inf")


def _weights(actions: jax.Array, propensities: jax.Array, target_probs: jax.Array) -> jax.Array:
    pi_a = jnp.take_along_axis(target_probs, actions[:, None].astype(jnp.int32), axis=1)[:, 0]
    return pi_a / propensities


def _terms(
    kind: str, r: Any, a: Any, p: Any, tp: Any, q: Any
) -> tuple[jax.Array, jax.Array | None]:
    """Per-round numerator terms u_i and denominator terms v_i (``None``: all ones)."""
    tp = jnp.asarray(tp)
    if kind == "dm":
        return jnp.sum(tp * jnp.asarray(q), axis=1), None
    a = jnp.asarray(a).astype(jnp.int32)
    w = _weights(a, jnp.asarray(p), tp)
    r = jnp.asarray(r)
    if kind == "ipw":
        return r * w, None
    if kind == "snipw":
        return r * w, w
    qm = jnp.asarray(q)
    q_a = jnp.take_along_axis(qm, a[:, None], axis=1)[:, 0]
    return jnp.sum(tp * qm, axis=1) + w * (r - q_a), None


def _ratio(num: jax.Array, den: jax.Array | None) -> jax.Array:
    if den is None:
        return jnp.mean(num)
    total = jnp.sum(den)
    # SNIPW with every weight zero: 0 rather than 0/0
    return jnp.where(total > 0, jnp.sum(num) / jnp.where(total > 0, total, 1.0), 0.0)


def _prepare(
    kind: str,
    rewards: Any,
    actions: Any,
    propensities: Any,
    target_probs: Any,
    estimated_rewards: Any,
    *,
    reward: Any,
    action: Any,
    pscore: Any,
    action_dist: Any,
    estimated_rewards_by_reg_model: Any,
    obp_first: bool = False,
) -> tuple[Any, Any, Any, Any, Any]:
    """Resolve the names, validate concrete inputs, and return (r, a, p, π, q̂)."""
    o = obp_first
    tpn, tp = _pick("target_probs", target_probs, "action_dist", action_dist, o)
    tp = _matrix(tpn, tp)
    r = a = p = q = None
    names = {"target_probs": tpn}
    if kind in _NEEDS_LOGGED:
        names["rewards"], r = _pick("rewards", rewards, "reward", reward, o)
        names["actions"], a = _pick("actions", actions, "action", action, o)
        names["propensities"], p = _pick("propensities", propensities, "pscore", pscore, o)
    if kind in _NEEDS_MODEL:
        qn, q = _pick(
            "estimated_rewards",
            estimated_rewards,
            "estimated_rewards_by_reg_model",
            estimated_rewards_by_reg_model,
            o,
        )
        q = _matrix(qn, q)
    if not _traced(r, a, p, tp, q):
        if kind in _NEEDS_LOGGED:
            _check_logged(names, r, a, p, tp)
        else:
            _check_probs(tpn, tp)
        if kind in _NEEDS_MODEL:
            _check_q(qn, q, tpn, tp)
    return r, a, p, tp, q


def ips_value(
    rewards: ArrayLike | None = None,
    actions: ArrayLike | None = None,
    propensities: ArrayLike | None = None,
    target_probs: ArrayLike | None = None,
    *,
    reward: ArrayLike | None = None,
    action: ArrayLike | None = None,
    pscore: ArrayLike | None = None,
    action_dist: ArrayLike | None = None,
) -> jax.Array:
    """Inverse propensity weighting (IPW): V̂ = (1/N) Σ_i r_i · π(a_i|x_i) / p_i (eq. 6.3).

    Args:
      rewards: (N,) logged rewards r_i(a_i) (OBP: ``reward``).
      actions: (N,) logged actions in [0, K) (OBP: ``action``).
      propensities: (N,) p_i = β(a_i|x_i) in (0, 1] (OBP: ``pscore``).
      target_probs: (N, K) or (N, K, 1) π(·|x_i), rows summing to 1 (OBP: ``action_dist``).
      reward, action, pscore, action_dist: the same inputs under OBP's names.

    Returns:
      Scalar estimate of V(π).
    """
    r, a, p, tp, _ = _prepare(
        "ipw", rewards, actions, propensities, target_probs, None,
        reward=reward, action=action, pscore=pscore, action_dist=action_dist,
        estimated_rewards_by_reg_model=None,
    )  # fmt: skip
    return _ratio(*_terms("ipw", r, a, p, tp, None))


def snips_value(
    rewards: ArrayLike | None = None,
    actions: ArrayLike | None = None,
    propensities: ArrayLike | None = None,
    target_probs: ArrayLike | None = None,
    *,
    reward: ArrayLike | None = None,
    action: ArrayLike | None = None,
    pscore: ArrayLike | None = None,
    action_dist: ArrayLike | None = None,
) -> jax.Array:
    """Self-normalised IPW (SNIPW): V̂ = Σ_i w_i r_i / Σ_i w_i (Swaminathan & Joachims 2015).

    Args: as :func:`ips_value`. If every weight is zero the estimate is 0.

    Returns:
      Scalar estimate of V(π).
    """
    r, a, p, tp, _ = _prepare(
        "snipw", rewards, actions, propensities, target_probs, None,
        reward=reward, action=action, pscore=pscore, action_dist=action_dist,
        estimated_rewards_by_reg_model=None,
    )  # fmt: skip
    return _ratio(*_terms("snipw", r, a, p, tp, None))


def dm_value(
    target_probs: ArrayLike | None = None,
    estimated_rewards: ArrayLike | None = None,
    *,
    action_dist: ArrayLike | None = None,
    estimated_rewards_by_reg_model: ArrayLike | None = None,
) -> jax.Array:
    """Direct method (DM): V̂ = (1/N) Σ_i Σ_a π(a|x_i) q̂(x_i, a) (Dudík et al. 2011).

    Args:
      target_probs: (N, K) or (N, K, 1) π(·|x_i) (OBP: ``action_dist``).
      estimated_rewards: q̂(x_i, ·) from a reward model, the same shape (OBP:
        ``estimated_rewards_by_reg_model``).
      action_dist, estimated_rewards_by_reg_model: the same inputs under OBP's names.

    Returns:
      Scalar estimate of V(π).
    """
    _, _, _, tp, q = _prepare(
        "dm", None, None, None, target_probs, estimated_rewards,
        reward=None, action=None, pscore=None, action_dist=action_dist,
        estimated_rewards_by_reg_model=estimated_rewards_by_reg_model,
    )  # fmt: skip
    return _ratio(*_terms("dm", None, None, None, tp, q))


def dr_value(
    rewards: ArrayLike | None = None,
    actions: ArrayLike | None = None,
    propensities: ArrayLike | None = None,
    target_probs: ArrayLike | None = None,
    estimated_rewards: ArrayLike | None = None,
    *,
    reward: ArrayLike | None = None,
    action: ArrayLike | None = None,
    pscore: ArrayLike | None = None,
    action_dist: ArrayLike | None = None,
    estimated_rewards_by_reg_model: ArrayLike | None = None,
) -> jax.Array:
    """Doubly robust (DR, Dudík et al. 2011; eq. 6.36 as an estimator):

    V̂ = (1/N) Σ_i [ Σ_a π(a|x_i) q̂(x_i, a) + w_i (r_i - q̂(x_i, a_i)) ].

    Args: as :func:`ips_value`, plus ``estimated_rewards`` q̂(x_i, ·), shaped like
    ``target_probs`` (OBP: ``estimated_rewards_by_reg_model``).

    Returns:
      Scalar estimate of V(π).
    """
    r, a, p, tp, q = _prepare(
        "dr", rewards, actions, propensities, target_probs, estimated_rewards,
        reward=reward, action=action, pscore=pscore, action_dist=action_dist,
        estimated_rewards_by_reg_model=estimated_rewards_by_reg_model,
    )  # fmt: skip
    return _ratio(*_terms("dr", r, a, p, tp, q))


def _estimator(estimator: str) -> str:
    kind = _ALIASES.get(estimator, estimator) if isinstance(estimator, str) else None
    if kind not in ESTIMATORS:
        raise InputError(f"estimator: expected one of {ESTIMATORS}, got {estimator!r}")
    return kind


def _obp_terms(
    estimator: str,
    reward: Any,
    action: Any,
    pscore: Any,
    action_dist: Any,
    estimated_rewards_by_reg_model: Any,
) -> tuple[jax.Array, jax.Array | None]:
    kind = _estimator(estimator)
    r, a, p, tp, q = _prepare(
        kind, None, None, None, None, None,
        reward=reward, action=action, pscore=pscore, action_dist=action_dist,
        estimated_rewards_by_reg_model=estimated_rewards_by_reg_model, obp_first=True,
    )  # fmt: skip
    return _terms(kind, r, a, p, tp, q)


def estimate_policy_value(
    estimator: Estimator,
    *,
    action_dist: ArrayLike,
    reward: ArrayLike | None = None,
    action: ArrayLike | None = None,
    pscore: ArrayLike | None = None,
    estimated_rewards_by_reg_model: ArrayLike | None = None,
) -> float:
    """V̂(π) by one estimator, as a Python float (OBP's ``estimate_policy_value``).

    Args:
      estimator: ``"ipw"``, ``"snipw"``, ``"dm"`` or ``"dr"``.
      action_dist: (N, K) or (N, K, 1) π(·|x_i).
      reward: (N,) logged rewards (IPW, SNIPW, DR).
      action: (N,) logged actions in [0, K) (IPW, SNIPW, DR).
      pscore: (N,) propensities β(a_i|x_i) in (0, 1] (IPW, SNIPW, DR).
      estimated_rewards_by_reg_model: q̂(x_i, ·) shaped like ``action_dist`` (DM, DR).

    Returns:
      The estimate, equal to :func:`ips_value` etc. on the same data.

    Raises:
      InputError: an unknown ``estimator``, or a missing or ill-shaped input (named).
    """
    return float(
        _ratio(
            *_obp_terms(
                estimator, reward, action, pscore, action_dist, estimated_rewards_by_reg_model
            )
        )
    )


@dataclass(frozen=True)
class ConfidenceInterval:
    """A bootstrap confidence interval of a policy value.

    Attributes:
      mean: the estimate on the logged data (what :func:`estimate_policy_value`
        returns; OBP reports the replicates' mean here, which differs from it by the
        bootstrap's estimate of the bias).
      low: the ``alpha / 2`` quantile of the bootstrap replicates.
      high: the ``1 - alpha / 2`` quantile.
      alpha: 1 - the confidence level.
      n_bootstrap: the number of replicates.
    """

    mean: float
    low: float
    high: float
    alpha: float
    n_bootstrap: int


@jax.jit
def _replicates(num: jax.Array, den: jax.Array | None, keys: jax.Array) -> jax.Array:
    n = num.shape[0]

    def one(k: jax.Array) -> jax.Array:
        idx = jax.random.randint(k, (n,), 0, n)
        return _ratio(num[idx], None if den is None else den[idx])

    # batches bound the (batch, N) index arrays in memory for large N
    return jax.lax.map(one, keys, batch_size=max(1, min(keys.shape[0], 2**22 // max(n, 1))))


def estimate_interval(
    estimator: Estimator,
    *,
    action_dist: ArrayLike,
    key: jax.Array | int,
    reward: ArrayLike | None = None,
    action: ArrayLike | None = None,
    pscore: ArrayLike | None = None,
    estimated_rewards_by_reg_model: ArrayLike | None = None,
    alpha: float = 0.05,
    n_bootstrap: int = 1000,
) -> ConfidenceInterval:
    """A nonparametric bootstrap (percentile) confidence interval of V̂(π), as OBP's
    ``estimate_interval``: rounds are resampled with replacement ``n_bootstrap`` times
    and the estimator recomputed on each resample.

    Replicate ``b`` uses the rounds ``jax.random.randint(jax.random.split(key,
    n_bootstrap)[b], (N,), 0, N)``, so a fixed ``key`` gives the same interval.

    Args:
      estimator: ``"ipw"``, ``"snipw"``, ``"dm"`` or ``"dr"``.
      action_dist: (N, K) or (N, K, 1) π(·|x_i).
      key: a JAX PRNG key, or an int seed for ``jax.random.PRNGKey``.
      reward, action, pscore, estimated_rewards_by_reg_model: as in
        :func:`estimate_policy_value`.
      alpha: 1 - the confidence level, in (0, 1).
      n_bootstrap: replicates (OBP's ``n_bootstrap_samples``), at least 2.

    Returns:
      The :class:`ConfidenceInterval` (``mean`` is the estimate on the full data).

    Raises:
      InputError: an unknown ``estimator``, a bad ``alpha``, ``n_bootstrap`` or ``key``,
        or a missing or ill-shaped input (named).
    """
    if isinstance(alpha, bool) or not isinstance(alpha, int | float) or not 0 < alpha < 1:
        raise InputError(f"alpha: expected a number in (0, 1), got {alpha!r}")
    if (
        isinstance(n_bootstrap, bool)
        or not isinstance(n_bootstrap, int | np.integer)
        or n_bootstrap < 2
    ):
        raise InputError(f"n_bootstrap: expected an integer >= 2, got {n_bootstrap!r}")
    if isinstance(key, bool):
        raise InputError("key: expected a JAX PRNG key or an int seed, got a bool")
    if isinstance(key, int | np.integer):
        key = jax.random.PRNGKey(int(key))
    elif not isinstance(key, jax.Array):
        raise InputError(f"key: expected a JAX PRNG key or an int seed, got {type(key).__name__}")
    num, den = _obp_terms(
        estimator, reward, action, pscore, action_dist, estimated_rewards_by_reg_model
    )
    try:
        keys = jax.random.split(key, int(n_bootstrap))
    except (TypeError, ValueError) as err:
        raise InputError(f"key: not a JAX PRNG key ({err})") from None
    reps = _replicates(num, den, keys)
    low, high = jnp.quantile(reps, jnp.array([alpha / 2, 1 - alpha / 2]))
    return ConfidenceInterval(
        mean=float(_ratio(num, den)),
        low=float(low),
        high=float(high),
        alpha=float(alpha),
        n_bootstrap=int(n_bootstrap),
    )


def _expected_value(
    name: str, target_probs: Any, expected_rewards: Any, action_dist: Any, expected_reward: Any
) -> jax.Array:
    tpn, tp = _pick("target_probs", target_probs, "action_dist", action_dist)
    qn, q = _pick(name, expected_rewards, "expected_reward", expected_reward)
    tp, q = _matrix(tpn, tp), _matrix(qn, q)
    if not _traced(tp, q):
        _check_probs(tpn, tp)
        _check_q(qn, q, tpn, tp)
    return jnp.mean(jnp.sum(jnp.asarray(tp) * jnp.asarray(q), axis=1))


def true_value(
    target_probs: ArrayLike | None = None,
    expected_rewards: ArrayLike | None = None,
    *,
    action_dist: ArrayLike | None = None,
    expected_reward: ArrayLike | None = None,
) -> jax.Array:
    """V(π) = E_x Σ_a π(a|x) Q(x, a) (§6.2.1), estimated on held-out contexts.

    Args:
      target_probs: (M, K) or (M, K, 1) π(·|x_j) at test contexts drawn from the
        context distribution (OBP: ``action_dist``).
      expected_rewards: Q(x_j, ·) = E[r|x_j], the same shape (known for synthetic /
        labelled data; OBP: ``expected_reward``).
      action_dist, expected_reward: the same inputs under OBP's names.

    Returns:
      Scalar V(π) (exact in the rewards, a Monte Carlo average over contexts).
    """
    return _expected_value(
        "expected_rewards", target_probs, expected_rewards, action_dist, expected_reward
    )


def in_sample_value(
    target_probs: ArrayLike | None = None,
    expected_rewards: ArrayLike | None = None,
    *,
    action_dist: ArrayLike | None = None,
    expected_reward: ArrayLike | None = None,
) -> jax.Array:
    """In-sample value V(π; S) = (1/N) Σ_i E_{r|x_i} E_{a~π(·|x_i)} r(a) (eq. 6.7).

    Args:
      target_probs: (N, K) or (N, K, 1) π(·|x_i) at the training contexts of S.
      expected_rewards: E[r|x_i] at those contexts, the same shape.
      action_dist, expected_reward: the same inputs under OBP's names.

    Returns:
      Scalar V(π; S).
    """
    return _expected_value(
        "expected_rewards", target_probs, expected_rewards, action_dist, expected_reward
    )
