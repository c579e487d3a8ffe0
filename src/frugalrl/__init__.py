"""frugalrl: sample-efficient reinforcement learning.

Subpackages:
    core        building blocks (networks, atomic file writes)
    represent   representation evaluation with loss-data curves (thesis ch. 4)
    runner      experiment registry, cells, backends, run directories, reports
    experiments one module per thesis experiment
    cli         the ``frugalrl`` command
"""

from frugalrl._version import __version__

__all__ = ["__version__"]
