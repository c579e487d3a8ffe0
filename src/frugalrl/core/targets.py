"""Target-network updates: Polyak (soft) averaging and hard copies, optionally periodic.

Soft update (Lillicrap et al. 2016, DDPG, Alg. 1): ``theta' <- tau theta + (1 - tau) theta'``.
Hard update (Mnih et al. 2015, DQN): ``theta' <- theta`` every ``C`` updates.
All functions are pure and work on any pytree of arrays with matching structure.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp


def soft_update(target: Any, online: Any, tau: float | jax.Array) -> Any:
    """Polyak averaging ``theta' <- tau * theta + (1 - tau) * theta'`` (DDPG Alg. 1).

    Args:
      target: target parameters ``theta'`` (pytree).
      online: online parameters ``theta`` (same structure).
      tau: step size in ``[0, 1]``; 1 is a hard copy.

    Returns:
      The new target parameters (same structure and dtypes as ``target``).
    """
    return jax.tree.map(lambda t, o: (t + tau * (o - t)).astype(t.dtype), target, online)


def hard_update(target: Any, online: Any) -> Any:
    """Hard copy ``theta' <- theta`` (DQN, Mnih et al. 2015).

    Args:
      target: target parameters (used only for structure and dtype).
      online: online parameters.

    Returns:
      A copy of ``online`` cast to the dtypes of ``target``.
    """
    return jax.tree.map(lambda t, o: jnp.asarray(o, t.dtype), target, online)


def periodic_update(
    target: Any, online: Any, step: jax.Array, period: int, tau: float = 1.0
) -> Any:
    """Update the target only when ``step % period == 0``; otherwise keep it.

    ``theta' <- tau theta + (1 - tau) theta'`` if ``step`` is a multiple of ``period``
    (``tau = 1`` gives the DQN hard copy every ``period`` updates; ``tau < 1`` gives the
    pytorch_sac "soft update every ``period`` updates" used by the thesis's SAC).
    Implemented with ``lax.cond`` so the skipped branch costs nothing (under ``vmap`` it
    becomes a select).

    Args:
      target: target parameters.
      online: online parameters.
      step: int scalar, typically the number of updates done *including* this one.
      period: positive Python int.
      tau: Polyak step applied on update steps.

    Returns:
      The (possibly) updated target parameters.
    """
    if period < 1:
        raise ValueError(f"period: must be >= 1, got {period}")
    if period == 1:
        return hard_update(target, online) if tau == 1.0 else soft_update(target, online, tau)

    def _do(args: tuple[Any, Any]) -> Any:
        t, o = args
        return hard_update(t, o) if tau == 1.0 else soft_update(t, o, tau)

    return jax.lax.cond(step % period == 0, _do, lambda args: args[0], (target, online))
