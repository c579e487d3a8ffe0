"""The learner bases: sizes read from the config, the task reward stored, fused updates."""

from dataclasses import dataclass

import jax
import numpy as np
import pytest

from frugalrl.core.replay import FieldReplay
from frugalrl.loop.learner import ConfiguredLearner, FusedUpdateLearner, Learned, Learner


@dataclass(frozen=True)
class Config:
    warmup_steps: int = 3
    buffer_size: int = 50
    batch_size: int = 4
    updates_per_step: int = 2


@dataclass(frozen=True, eq=False)
class RowSum(FusedUpdateLearner):
    """Its state is a running sum of the rows of the batches it is given."""

    config: Config = Config()

    @property
    def name(self) -> str:
        return "row-sum"

    def init(self, key, spec):
        return 0.0

    def act(self, state, obs, key, deterministic=False):
        return np.zeros(1, np.float32)

    def update_many(self, state, batch, key):
        return state + float(np.sum(batch["x"])), {"shape": batch["x"].shape}


def _replay(rows: int, capacity: int = 50) -> FieldReplay:
    replay = FieldReplay(capacity, {"x": ((), np.float32)})
    if rows:
        replay.add_rows({"x": np.ones(rows, np.float32)})
    return replay


def test_configured_learner_reads_sizes_from_its_config_and_stores_the_task_reward():
    learner = RowSum(Config(warmup_steps=7, buffer_size=20))
    assert isinstance(learner, ConfiguredLearner) and isinstance(learner, Learner)
    assert (learner.random_steps, learner.buffer_size, learner.discrete) == (7, 20, False)
    assert learner.observe_transition("s", None, None, 1.5, None) == ("s", 1.5)


def test_fused_updates_wait_for_the_warm_up_and_a_batch_then_run_updates_per_step():
    learner, key = RowSum(), jax.random.PRNGKey(0)
    assert learner.learn(1.0, _replay(10), key, key, step=2) == Learned(1.0, {}, 0)
    assert learner.learn(1.0, _replay(3), key, key, step=5) == Learned(1.0, {}, 0)
    learned = learner.learn(1.0, _replay(4), key, key, step=5)
    assert learned.updates == 2 and learned.info == {"shape": (2, 4)}
    assert learned.state == 1.0 + 2 * 4  # every stored row is 1


def test_a_full_replay_smaller_than_a_batch_is_ready():
    learner = RowSum()
    assert learner.ready(_replay(2, capacity=2), step=3)
    assert not learner.ready(_replay(1, capacity=2), step=3)


def test_update_many_must_be_given():
    @dataclass(frozen=True, eq=False)
    class NoUpdate(FusedUpdateLearner):
        config: Config = Config()

    with pytest.raises(NotImplementedError, match="NoUpdate"):
        NoUpdate().update_many(None, None, None)
