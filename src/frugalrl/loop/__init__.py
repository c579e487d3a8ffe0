"""The online training loop: warm-up, fused updates, evaluation, exact checkpoint/resume.

See :func:`frugalrl.loop.train` for the loop and how resuming reproduces an
uninterrupted run exactly, :mod:`frugalrl.loop.outputs` for the run directory.
"""

from frugalrl.loop.checkpoint import (
    CHECKPOINT_FILE,
    Checkpoint,
    load_checkpoint,
    restore_agent_state,
    save_checkpoint,
)
from frugalrl.loop.evaluate import EvalResult, episode_seed, evaluate
from frugalrl.loop.train import TIMING_KEYS, load_trained_agent, train

__all__ = [
    "CHECKPOINT_FILE",
    "TIMING_KEYS",
    "Checkpoint",
    "EvalResult",
    "episode_seed",
    "evaluate",
    "load_checkpoint",
    "load_trained_agent",
    "restore_agent_state",
    "save_checkpoint",
    "train",
]
