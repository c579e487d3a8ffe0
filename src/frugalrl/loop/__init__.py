"""The one online loop: warm-up, updates, evaluation, exact checkpoint/resume.

:class:`OnlineLoop` runs any :class:`Learner` (an agent through :class:`AgentLearner`,
DEEP, BBE, SAC 2Q; pixel TD3, a :class:`ReplayOwner`; DynE-TD3, a :class:`PlanLearner`);
:func:`train` runs one for a number of steps with a run directory,
:func:`run_online` for a number of episodes with per-episode records.
:mod:`frugalrl.loop.online` says how resuming reproduces an uninterrupted run exactly,
:mod:`frugalrl.loop.outputs` what the run directory holds.
"""

from frugalrl.loop.checkpoint import (
    CHECKPOINT_FILE,
    Checkpoint,
    load_checkpoint,
    restore_agent_state,
    save_checkpoint,
)
from frugalrl.loop.episodic import (
    OnlineResult,
    OnlineRun,
    VisitCounter,
    evaluate_episode,
    run_online,
    run_online_seeds,
)
from frugalrl.loop.evaluate import EvalResult, episode_seed, evaluate
from frugalrl.loop.keys import StepKeys
from frugalrl.loop.learner import AgentLearner, Learned, Learner, PlanLearner, ReplayOwner
from frugalrl.loop.online import OnlineLoop
from frugalrl.loop.train import TIMING_KEYS, load_trained_agent, train

__all__ = [
    "CHECKPOINT_FILE",
    "AgentLearner",
    "Learned",
    "Learner",
    "PlanLearner",
    "ReplayOwner",
    "OnlineLoop",
    "OnlineResult",
    "OnlineRun",
    "run_online_seeds",
    "StepKeys",
    "VisitCounter",
    "evaluate_episode",
    "run_online",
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
