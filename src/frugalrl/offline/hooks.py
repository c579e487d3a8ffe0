"""Fit hooks: what :func:`~frugalrl.offline.fit` records during policy improvement.

``fit`` calls ``critic_checkpoint(done, policy params, Q params)`` after each chunk of
policy improvement. :class:`EveryHook` records a function of those every ``every``
policy steps; :func:`score_hook` (learning curves, Fig 7.2) and :func:`diagnosis_hook`
(Fig 7.3's curves, :func:`~frugalrl.offline.diagnostics.diagnose_policy`) are two of
them, and :func:`chain_hooks` runs several at the same points.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import jax

from frugalrl.core.errors import InputError
from frugalrl.offline.diagnostics import diagnose_policy

HookFn = Callable[[int, Any, Any], Any]
"""``(policy steps done, policy params, Q params) -> value`` recorded by a hook."""


@dataclass
class EveryHook:
    """A ``critic_checkpoint`` of :func:`~frugalrl.offline.fit` that records ``fn``.

    ``fit`` calls it after each chunk (``log_every`` steps) of policy improvement; it
    records ``(done, fn(done, params, q_params))`` whenever ``done`` has passed a
    multiple of ``every`` since its last row (so a chunk longer than ``every`` gives one
    row), and never at or after ``until`` (the final policy, evaluated after ``fit``).
    """

    every: int
    """Policy steps between rows."""
    fn: HookFn
    """What to record."""
    until: int | None = None
    """No row at this many policy steps or more (``None``: no limit)."""
    rows: list[tuple[int, Any]] = field(default_factory=list)
    """``(policy steps, value)`` recorded so far."""

    def __post_init__(self) -> None:
        if self.every < 1:
            raise InputError(f"every: must be >= 1, got {self.every}")

    def __call__(self, done: int, params: Any, q_params: Any) -> None:
        if self.until is not None and done >= self.until:
            return
        last = self.rows[-1][0] if self.rows else 0
        if done // self.every > last // self.every:
            self.rows.append((done, self.fn(done, params, q_params)))


def chain_hooks(*hooks: Callable[[int, Any, Any], None]) -> Callable[[int, Any, Any], None]:
    """One ``critic_checkpoint`` that calls ``hooks`` in order."""

    def run(done: int, params: Any, q_params: Any) -> None:
        for hook in hooks:
            hook(done, params, q_params)

    return run


def _score_at(
    done: int, params: Any, q_params: Any, *, beta: Any, cfg: Any, env_id: str,
    episodes: int, key: jax.Array, seed: int, ref_min: float, ref_max: float,
) -> float:  # fmt: skip
    from frugalrl.offline.drivers import FitResult
    from frugalrl.offline.evaluation import evaluate_fit
    from frugalrl.offline.scores import mean_score

    partial = FitResult(beta, None, params, None, [])
    roll = evaluate_fit(partial, cfg, env_id, episodes, key=key, seed=seed)
    return mean_score(roll.returns, ref_min=ref_min, ref_max=ref_max)


def score_hook(
    every: int,
    until: int | None,
    *,
    beta: Any,
    cfg: Any,
    env_id: str,
    episodes: int,
    key: jax.Array,
    seed: int = 0,
    ref_min: float,
    ref_max: float,
) -> EveryHook:
    """A learning curve (Fig 7.2 left): the mean normalised score of the policy mean.

    Args:
      every: policy steps between evaluations.
      until: no evaluation from this many policy steps on (``cfg.pi_steps``: the final
        policy is evaluated after ``fit``).
      beta: ``beta_hat`` (kept in the evaluated :class:`~frugalrl.offline.FitResult`).
      cfg: the fit's config.
      env_id: evaluation task.
      episodes: evaluation episodes (side by side, :func:`evaluate_fit`).
      key: key of the policy's actions.
      seed: reset seed of the first episode.
      ref_min: random return of the score.
      ref_max: expert return of the score.

    Returns:
      The hook; its ``rows`` are ``(policy steps, score)``.
    """
    fn = functools.partial(_score_at, beta=beta, cfg=cfg, env_id=env_id, episodes=episodes,
                           key=key, seed=seed, ref_min=ref_min, ref_max=ref_max)  # fmt: skip
    return EveryHook(every, fn, until)


def _diagnose_at(done: int, params: Any, q_params: Any, *, key: jax.Array, **kw: Any) -> Any:
    return diagnose_policy(jax.random.fold_in(key, done), pi_params=params, q_params=q_params,
                           **kw)  # fmt: skip


def diagnosis_hook(key: jax.Array, every: int, until: int | None, **kwargs: Any) -> EveryHook:
    """Fig 7.3's curves: :func:`diagnose_policy` every ``every`` policy steps.

    Args:
      key: the row at ``done`` policy steps uses ``fold_in(key, done)``.
      every: policy steps between rows.
      until: no row from this many policy steps on.
      **kwargs: the other arguments of :func:`diagnose_policy` (``env_id``,
        ``beta_params``, ``cfg``, ``kl_obs``, ``pairs``, ...), not ``pi_params``/``q_params``.

    Returns:
      The hook; its ``rows`` are ``(policy steps, diagnose_policy's dict)``.
    """
    return EveryHook(every, functools.partial(_diagnose_at, key=key, **kwargs), until)
