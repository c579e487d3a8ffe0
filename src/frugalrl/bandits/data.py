"""Logged contextual-bandit data (thesis §6.2.1).

A dataset holds, for N rounds, the context ``x_i``, the logged action ``a_i``, its
reward ``r_i(a_i)`` and propensity ``p_i = β(a_i|x_i)``; when they are known (synthetic
or classification-derived data) also the full reward vector ``r_i`` (the full-feedback
view S_F), the expected rewards ``E[r|x_i]`` (for true / in-sample values) and the
behaviour probabilities ``β(·|x_i)`` (to resample actions, Fig 6.1).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import jax
import numpy as np

from frugalrl.core.errors import InputError


def _finite(name: str, arr: np.ndarray) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise InputError(f"{name}: contains NaN or inf at index {tuple(int(i) for i in idx)}")


def check_actions(actions: object, num_actions: int, n: int | None = None) -> np.ndarray:
    """Validate logged actions: integers in ``[0, num_actions)``; returns an int32 copy."""
    a = np.asarray(actions)
    if a.ndim != 1:
        raise InputError(f"actions: expected shape (N,), got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise InputError(f"actions: length {a.shape[0]} does not match N={n}")
    if a.size and not np.issubdtype(a.dtype, np.integer):
        if not np.all(np.isfinite(a)) or not np.all(a == np.round(a)):
            raise InputError("actions: must be integers")
    out = a.astype(np.int64)
    bad = (out < 0) | (out >= num_actions)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"actions: value {out[i]} at index {i} is outside [0, {num_actions})")
    return out.astype(np.int32)


def check_propensities(propensities: object, n: int | None = None) -> np.ndarray:
    """Validate propensities: finite, in (0, 1] (strict positivity, Assumption 1)."""
    p = np.asarray(propensities, dtype=np.float64)
    if p.ndim != 1:
        raise InputError(f"propensities: expected shape (N,), got {p.shape}")
    if n is not None and p.shape[0] != n:
        raise InputError(f"propensities: length {p.shape[0]} does not match N={n}")
    _finite("propensities", p)
    bad = (p <= 0) | (p > 1)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"propensities: value {p[i]} at index {i} is outside (0, 1]")
    return p


def check_probabilities(name: str, probs: object, n: int | None = None, atol: float = 1e-4) -> None:
    """Validate an (N, K) matrix of action distributions (rows >= 0, summing to 1, K >= 2)."""
    q = np.asarray(probs, dtype=np.float64)
    if q.ndim != 2:
        raise InputError(f"{name}: expected shape (N, K), got {q.shape}")
    if q.shape[1] < 2:
        raise InputError(f"{name}: needs K >= 2 actions, got K={q.shape[1]}")
    if n is not None and q.shape[0] != n:
        raise InputError(f"{name}: {q.shape[0]} rows do not match N={n}")
    _finite(name, q)
    if (q < -atol).any():
        i = int(np.argwhere(q < -atol)[0, 0])
        raise InputError(f"{name}: negative probability in row {i}")
    s = q.sum(axis=1)
    bad = np.abs(s - 1.0) > atol
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"{name}: row {i} sums to {s[i]:.6g}, not 1")


@dataclass(frozen=True, repr=False)
class BanditDataset:
    """An offline contextual-bandit dataset S = {x_i, r_i, a_i, p_i} (§6.2.1).

    Attributes:
      contexts: (N, d) float32 contexts x_i.
      actions: (N,) int32 logged actions a_i ~ β(·|x_i).
      rewards: (N,) float32 logged rewards r_i(a_i) (bandit feedback).
      propensities: (N,) float32 p_i = β(a_i|x_i), in (0, 1].
      num_actions: K.
      full_rewards: (N, K) sampled reward vectors r_i (full feedback), or None.
      expected_rewards: (N, K) E[r|x_i] when known (true values), or None.
      behaviour: (N, K) behaviour probabilities β(·|x_i), or None.
    """

    contexts: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    propensities: np.ndarray
    num_actions: int
    full_rewards: np.ndarray | None = None
    expected_rewards: np.ndarray | None = None
    behaviour: np.ndarray | None = None

    def __repr__(self) -> str:
        """One line of sizes and shapes (the generated one printed every array).

        E.g. ``BanditDataset(N=100 rounds, contexts (10,) float32, K=2 actions,
        with full_rewards, expected_rewards)``.
        """
        parts = [
            f"N={len(self)} rounds",
            f"contexts {tuple(self.contexts.shape[1:])} {self.contexts.dtype}",
            f"K={self.num_actions} actions",
        ]
        optional = [
            name
            for name in ("full_rewards", "expected_rewards", "behaviour")
            if getattr(self, name) is not None
        ]
        if optional:
            parts.append("with " + ", ".join(optional))
        return f"{type(self).__name__}({', '.join(parts)})"

    def __len__(self) -> int:
        return int(self.contexts.shape[0])

    def bandit_feedback(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The bandit-feedback view S_B = {(x_i, r_i(a_i), a_i, p_i)}: (x, r, a, p)."""
        return self.contexts, self.rewards, self.actions, self.propensities

    def full_feedback(self) -> tuple[np.ndarray, np.ndarray]:
        """The full-feedback view S_F = {(x_i, r_i)}; needs ``full_rewards``."""
        if self.full_rewards is None:
            raise InputError("full_rewards: this dataset has no full reward vectors")
        return self.contexts, self.full_rewards

    def value_rewards(self) -> np.ndarray:
        """E[r|x_i] if known, else the sampled full reward vectors (for evaluation)."""
        if self.expected_rewards is not None:
            return self.expected_rewards
        if self.full_rewards is not None:
            return self.full_rewards
        raise InputError("full_rewards: this dataset has no full reward vectors")


def make_dataset(
    contexts: object,
    actions: object,
    propensities: object,
    *,
    rewards: object | None = None,
    full_rewards: object | None = None,
    expected_rewards: object | None = None,
    behaviour: object | None = None,
    num_actions: int | None = None,
) -> BanditDataset:
    """Validate arrays and build a :class:`BanditDataset` (inputs are copied).

    Args:
      contexts: (N, d) contexts.
      actions: (N,) logged actions in [0, K).
      propensities: (N,) behaviour probabilities of the logged actions, in (0, 1].
      rewards: (N,) logged rewards; derived from ``full_rewards`` when omitted.
      full_rewards: optional (N, K) reward vectors.
      expected_rewards: optional (N, K) expected rewards E[r|x].
      behaviour: optional (N, K) behaviour probabilities (rows sum to 1).
      num_actions: K; inferred from a (N, K) array when omitted.

    Returns:
      The dataset.
    """
    x = np.array(contexts, dtype=np.float32)
    if x.ndim != 2:
        raise InputError(f"contexts: expected shape (N, d), got {x.shape}")
    n = x.shape[0]
    if n == 0:
        raise InputError("contexts: dataset is empty (N=0)")
    _finite("contexts", x)
    k = num_actions
    for arr in (full_rewards, expected_rewards, behaviour):
        if arr is not None and k is None:
            k = int(np.asarray(arr).shape[-1])
    if k is None:
        raise InputError("num_actions: required when no (N, K) array is given")
    if k < 2:
        raise InputError(f"num_actions: needs K >= 2, got {k}")
    a = check_actions(actions, k, n)
    p = check_propensities(propensities, n).astype(np.float32)

    def mat(name: str, arr: object | None) -> np.ndarray | None:
        if arr is None:
            return None
        m = np.array(arr, dtype=np.float32)
        if m.shape != (n, k):
            raise InputError(f"{name}: expected shape ({n}, {k}), got {m.shape}")
        _finite(name, m)
        return m

    fr = mat("full_rewards", full_rewards)
    er = mat("expected_rewards", expected_rewards)
    b = mat("behaviour", behaviour)
    if b is not None:
        check_probabilities("behaviour", b, n)
        if not np.allclose(b[np.arange(n), a], p, atol=1e-5):
            raise InputError("propensities: do not equal behaviour[i, actions[i]]")
    if rewards is None:
        if fr is None:
            raise InputError("rewards: give the logged rewards or full_rewards")
        r = fr[np.arange(n), a].copy()
    else:
        r = np.array(rewards, dtype=np.float32)
        if r.shape != (n,):
            raise InputError(f"rewards: expected shape ({n},), got {r.shape}")
        _finite("rewards", r)
    return BanditDataset(x, a, r, p, int(k), fr, er, b)


def sample_actions(key: jax.Array, behaviour: np.ndarray) -> np.ndarray:
    """Draw one action per row from (N, K) behaviour probabilities."""
    logits = np.log(np.maximum(np.asarray(behaviour, dtype=np.float64), 1e-30))
    return np.asarray(jax.random.categorical(key, logits, axis=-1), dtype=np.int32)


def resample_actions(dataset: BanditDataset, key: jax.Array) -> BanditDataset:
    """Same contexts and reward vectors, new actions a_i ~ β(·|x_i) (the Fig 6.1 test)."""
    if dataset.behaviour is None or dataset.full_rewards is None:
        raise InputError("dataset: resampling actions needs behaviour and full_rewards")
    a = sample_actions(key, dataset.behaviour)
    idx = np.arange(len(dataset))
    return replace(
        dataset,
        actions=a,
        rewards=dataset.full_rewards[idx, a].copy(),
        propensities=dataset.behaviour[idx, a].copy(),
    )


def stack_datasets(datasets: list[BanditDataset]) -> dict[str, np.ndarray]:
    """Stack datasets of equal shape into the (S, N, ...) arrays :func:`learners.train` takes.

    Keys: ``x``, ``a``, ``r``, ``p`` and, when every dataset has them, ``r_full`` and
    ``q_true`` (expected rewards, else the full reward vectors).
    """
    if not datasets:
        raise InputError("datasets: empty list")
    shapes = {(d.contexts.shape, d.num_actions) for d in datasets}
    if len(shapes) != 1:
        raise InputError(f"datasets: shapes differ: {sorted(shapes)}")
    out = {
        "x": np.stack([d.contexts for d in datasets]),
        "a": np.stack([d.actions for d in datasets]),
        "r": np.stack([d.rewards for d in datasets]),
        "p": np.stack([d.propensities for d in datasets]),
    }
    if all(d.full_rewards is not None for d in datasets):
        out["r_full"] = np.stack([d.full_rewards for d in datasets])  # type: ignore[misc]
    if all(d.expected_rewards is not None or d.full_rewards is not None for d in datasets):
        out["q_true"] = np.stack([d.value_rewards() for d in datasets])
    return out
