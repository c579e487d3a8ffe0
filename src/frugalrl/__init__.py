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
"""

from frugalrl._version import __version__
from frugalrl.envs.registration import register_envs as _register_envs

# Importing frugalrl makes every frugalrl/ environment id available to gymnasium.make.
_register_envs()

__all__ = ["__version__"]
