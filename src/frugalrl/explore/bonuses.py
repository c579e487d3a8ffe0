"""Exploration bonus and optimism (thesis eq. 3.1, 3.3).

* ``count_bonus(N) = min(1, (N + 1e-8)^-1/2)``: the pseudo-count bonus
  ``R+ = 1/sqrt(N)`` clipped to ``[0, 1]`` (the authors' form; ``N = 0`` gives 1). It is
  the default :class:`Bonus` of DEEP, BBE and SAC 2Q; another bonus is one function of the
  counts passed as ``bonus=`` to :func:`~frugalrl.explore.deep`,
  :func:`~frugalrl.explore.bbe` or :func:`~frugalrl.explore.sac2q`.
* ``optimism_weight(N, c)``: how much the learned exploration value is trusted,
  ``w = sqrt(N) / (sqrt(N) + c)`` (thesis eq. 3.3, the default) or the authors' code form
  ``w = sqrt(N) / sqrt(N + c)``.
* ``optimistic_value(Q, N, gamma, c)``: ``Q+ = w Q + (1 - w) / (1 - gamma)`` (eq. 3.3):
  an unvisited pair is worth a whole episode of novelty.
"""

from __future__ import annotations

from typing import Protocol

import jax
import jax.numpy as jnp

from frugalrl.core.errors import InputError


class Bonus(Protocol):
    """Pseudo-counts to novelty rewards: a pure, jittable, elementwise function.

    It should give values in ``[0, 1]`` (DEEP's exploration targets are clipped to
    ``[0, 1/(1-gamma)]``, eq. 3.12, which assumes bonuses of at most 1).
    """

    def __call__(self, counts: jax.Array) -> jax.Array:
        """Bonuses for ``counts >= 0``, same shape."""
        ...


OptimismForm = str  # "thesis" | "code"
OPTIMISM_FORMS = ("thesis", "code")


def count_bonus(counts: jax.Array) -> jax.Array:
    """Novelty reward ``min(1, (N + 1e-8)^(-1/2))`` (eq. 3.1 clipped to ``[0, 1]``).

    Args:
      counts: pseudo-counts ``N >= 0`` (any shape).

    Returns:
      Bonuses in ``(0, 1]``, same shape.
    """
    n = jnp.maximum(jnp.asarray(counts, jnp.float32), 0.0)
    return jnp.minimum(1.0, (n + 1e-8) ** -0.5)


def optimism_weight(
    counts: jax.Array, prior_count: float, form: OptimismForm = "thesis"
) -> jax.Array:
    """Weight ``w(s, a)`` of the learned value in eq. 3.3.

    Args:
      counts: pseudo-counts ``N >= 0``.
      prior_count: ``c > 0``, counts' worth of confidence in the optimistic prior.
      form: ``"thesis"`` (``sqrt(N) / (sqrt(N) + c)``, eq. 3.3) or ``"code"``
        (``sqrt(N) / sqrt(N + c)``, the authors' implementation).

    Returns:
      Weights in ``[0, 1)``.
    """
    if form not in OPTIMISM_FORMS:
        raise InputError(f"form: must be one of {OPTIMISM_FORMS}, got {form!r}")
    if not prior_count > 0:
        raise InputError(f"prior_count: must be positive, got {prior_count!r}")
    n = jnp.maximum(jnp.asarray(counts, jnp.float32), 0.0)
    root = jnp.sqrt(n)
    if form == "thesis":
        return root / (root + prior_count)
    return root / jnp.sqrt(n + prior_count)


def optimistic_value(
    q: jax.Array,
    counts: jax.Array,
    gamma: float,
    prior_count: float,
    form: OptimismForm = "thesis",
) -> jax.Array:
    """Optimistic exploration value ``Q+ = w Q + (1 - w) / (1 - gamma)`` (eq. 3.3).

    Args:
      q: learned exploration values.
      counts: pseudo-counts at the same pairs (broadcastable).
      gamma: discount in ``[0, 1)``.
      prior_count: ``c`` of :func:`optimism_weight`.
      form: ``"thesis"`` or ``"code"``.

    Returns:
      ``Q+``, broadcast shape of ``q`` and ``counts``.
    """
    if not 0.0 <= gamma < 1.0:
        raise InputError(f"gamma: must be in [0, 1), got {gamma!r}")
    w = optimism_weight(counts, prior_count, form)
    return w * q + (1.0 - w) / (1.0 - gamma)
