"""frugalrl: sample-efficient reinforcement learning.

Subpackages:
    core        building blocks: networks, distributions, replay, targets, atomic I/O
    agents      online off-policy learners: SAC, TD3, DDQN
    envs        Gymnasium / DeepMind Control adapters and frugalrl's own environments
    loop        the one online loop (every learner) with exact checkpoint/resume
    explore     pseudo-counts, BBE, DEEP and SAC 2Q (thesis ch. 3)
    represent   representation evaluation with loss-data curves (thesis ch. 4)
    dyne        dynamics-aware embeddings: DynE, DynE-TD3, pixel models (thesis ch. 5)
    bandits     offline contextual bandits and their diagnostics (thesis ch. 6)
    offline     one-step, multi-step and iterative offline RL (thesis ch. 7)
    runner      experiment registry, cells, backends, run directories, reports
    experiments one module per thesis experiment
    cli         the ``frugalrl`` command

The agents themselves are at the top: ``frugalrl.SAC``, ``TD3``, ``DDQN``, ``DEEP`` and
``BBE`` (online, :mod:`frugalrl.facade`) and ``frugalrl.OfflineAgent``
(:mod:`frugalrl.offline`), each loaded on first use so that ``import frugalrl`` stays fast.
"""

from typing import TYPE_CHECKING, Any

from frugalrl._version import __version__
from frugalrl.envs.registration import register_envs as _register_envs

# Importing frugalrl makes every frugalrl/ environment id available to gymnasium.make.
_register_envs()

_LAZY = {
    "SAC": "frugalrl.facade",
    "TD3": "frugalrl.facade",
    "DDQN": "frugalrl.facade",
    "DEEP": "frugalrl.facade",
    "BBE": "frugalrl.facade",
    "SAC2Q": "frugalrl.facade",
    "OnlineAgent": "frugalrl.facade",
    "OfflineAgent": "frugalrl.offline",
}
"""Top-level names imported from their module on first access (not at ``import frugalrl``)."""

if TYPE_CHECKING:  # type checkers see the real classes
    from frugalrl.facade import BBE, DDQN, DEEP, SAC, SAC2Q, TD3, OnlineAgent
    from frugalrl.offline import OfflineAgent


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # later lookups skip this function
        return value
    raise AttributeError(f"module 'frugalrl' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "BBE",
    "DDQN",
    "DEEP",
    "SAC",
    "SAC2Q",
    "TD3",
    "OfflineAgent",
    "OnlineAgent",
    "__version__",
]
