"""Episode-budget seed groups: run i of ``run_online_seeds`` = ``run_online`` of run i alone."""

import dataclasses

import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit

from frugalrl.agents import DDQNConfig, SACConfig
from frugalrl.core.errors import InputError
from frugalrl.envs.gridworld import GridWorldEnv, state_index
from frugalrl.envs.pointmass import PointMassEnv
from frugalrl.explore import DEEPConfig, KernelCounter, TabularCounter, deep, plain
from frugalrl.loop import OnlineRun, run_online, run_online_seeds

DDQN = DDQNConfig(hidden=(16,), warmup_steps=32, batch_size=16, target_update_period=10)
DEEP = DEEPConfig(
    hidden=(16,), updates_per_step=2, batch_size=16, warmup_steps=32, update_candidates=None,
    behaviour_candidates=8,
)  # fmt: skip


def _grid_runs(method, seeds):
    return [
        OnlineRun(
            method,
            GridWorldEnv(size=8, max_episode_steps=20),
            episodes=4,
            seed=s,
            warmstart_episodes=1,
            warmstart_policy=lambda obs, rng: int(rng.integers(4)),
            eval_every=2,
            eval_env=GridWorldEnv(size=8, max_episode_steps=20),
        )
        for s in seeds
    ]


def _alone(run):
    fields = {f.name: getattr(run, f.name) for f in dataclasses.fields(run)}
    return run_online(fields.pop("method"), fields.pop("env"), **fields)


def _same(a, b):
    np.testing.assert_array_equal(a.train_return, b.train_return)
    np.testing.assert_array_equal(a.distinct_states, b.distinct_states)
    np.testing.assert_array_equal(a.eval_return, b.eval_return)
    assert a.visits == b.visits and a.last_trajectory == b.last_trajectory
    for x, y in zip(
        np.concatenate([np.ravel(v) for v in _leaves(a.state)]),
        np.concatenate([np.ravel(v) for v in _leaves(b.state)]),
        strict=True,
    ):
        assert x == y or (np.isnan(x) and np.isnan(y))


def _leaves(state):
    import jax

    return [np.asarray(x, np.float64) for x in jax.tree.leaves(state)]


@pytest.mark.parametrize("name", ["deep", "ddqn"])
def test_each_grid_run_of_a_group_equals_its_run_alone(name):
    counter = TabularCounter(64, 4, state_index)
    method = (
        deep("ddqn", counter, task_config=DDQN, config=DEEP)
        if name == "deep"
        else plain("ddqn", config=DDQN)
    )
    group = run_online_seeds(_grid_runs(method, [3, 0, 1]), strategy="calls")
    for run, result in zip(_grid_runs(method, [3, 0, 1]), group, strict=True):
        _same(result, _alone(run))  # bit for bit, the state included
    assert len(group[0].train_return) == 4 and np.isfinite(group[0].eval_return[[1, 3]]).all()


def test_a_continuous_deep_group_equals_its_runs_alone():
    counter = KernelCounter((-2.0,) * 4, (2.0,) * 4, (-1.0, -1.0), (1.0, 1.0), capacity=64)
    sac = SACConfig(actor_hidden=(8,), critic_hidden=(8,), batch_size=16, warmup_steps=40)
    method = deep("sac", counter, task_config=sac, config=dataclasses.replace(DEEP, hidden=(8,)))

    def runs():
        return [OnlineRun(method, TimeLimit(PointMassEnv(), 30), 3, s) for s in (0, 1)]

    for result, run in zip(run_online_seeds(runs()), runs(), strict=True):
        _same(result, _alone(run))


def test_refusals():
    method = plain("ddqn", config=DDQN)
    with pytest.raises(InputError, match="runs: give at least one"):
        run_online_seeds([])
    env = GridWorldEnv(size=8, max_episode_steps=20)
    with pytest.raises(InputError, match="own env"):
        run_online_seeds([OnlineRun(method, env, 2, 0), OnlineRun(method, env, 2, 1)])
    with pytest.raises(InputError, match="each seed once"):
        run_online_seeds(_grid_runs(method, [0, 0]))
    with pytest.raises(InputError, match="episodes"):
        run_online_seeds([OnlineRun(method, GridWorldEnv(size=8), 0, 0)])
