"""Every episode-budget experiment's seed group gives each cell the metrics of its own run.

``run_seed_group`` trains a group's seeds in lock-step in one process; the cells' numbers
must be those ``run_cell`` gives them one at a time (bit for bit, timings aside), so a run
may be continued with or without ``--seed-group``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from frugalrl.agents import SACConfig
from frugalrl.experiments import control_explore as ce
from frugalrl.experiments import deep_presets as dp
from frugalrl.experiments import gridworld_exploration as ge
from frugalrl.experiments import gridworld_warmstart as gw
from frugalrl.experiments import hallway as hw
from frugalrl.experiments._gridworld_explore import GridMethods
from frugalrl.explore import DEEPConfig

TINY_SAC = SACConfig(actor_hidden=(8,), critic_hidden=(8,), batch_size=8, warmup_steps=8)
GRID = GridMethods(size=6, hidden=(16,), explore_updates=2)
TIMINGS = ("steps_per_s", "wall_s")


def _configs():
    yield "gridworld-warmstart", gw, "deep", replace(
        gw.make_config("quick"), seeds=2, episodes=2, warmstart_episodes=1, eval_every=1,
        methods=GRID,
    )  # fmt: skip
    yield (
        "gridworld-exploration",
        ge,
        "fast",
        replace(ge.make_config("quick"), seeds=2, episodes=2, methods=GRID),
    )
    yield "hallway", hw, "deep", replace(
        hw.make_config("quick"), seeds=2, episodes=2, episode_steps=12, eval_every=1,
        sac=TINY_SAC, counter_capacity=64, buffer_size=1000, tasks=("small-near-goal",),
        small_goal=hw.TaskSettings(),
        deep=DEEPConfig(
            hidden=(8,), batch_size=8, warmup_steps=8, update_candidates=4,
            behaviour_candidates=4,
        ),
    )  # fmt: skip
    yield "deep-presets", dp, "deep_fast", replace(
        dp.make_config("quick"), seeds=2, episodes=2, episode_steps=12, sac=TINY_SAC,
        deep_overrides={"batch_size": 8, "warmup_steps": 8, "updates_per_step": 1},
        counter_capacity=64, buffer_size=1000, methods=("sac", "deep_fast"),
    )  # fmt: skip
    tiny_sac = dict(ce.QUICK_SAC, actor_hidden=(8,), critic_hidden=(8,), batch_size=8)
    yield "control-explore", ce, "sac_deep", replace(
        ce.make_config("quick"), seeds=2, tasks=("walker-walk",), methods=("sac", "sac_deep"),
        episodes=2, episode_steps=12, eval_every=1, final_eval_episodes=1,
        sac_overrides={**tiny_sac, "warmup_steps": 8},
        deep_overrides=dict(ce.QUICK_DEEP, hidden=(8,), batch_size=8, warmup_steps=8),
        count_capacity=64, buffer_size=1000,
    )  # fmt: skip


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if k in TIMINGS:
            continue
        if isinstance(a[k], str):
            assert a[k] == b[k], k
        else:
            np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]), err_msg=k)


@pytest.mark.parametrize(("name", "module", "method", "config"), list(_configs()))
def test_seed_group_gives_each_cell_its_run_cell_metrics(name, module, method, config, tmp_path):
    assert module.EXPERIMENT.run_seed_group is module.run_seed_group
    cells = [c for c in module.cells(config) if c.params["method"] == method]
    assert [c.seed for c in cells] == [0, 1], name
    folders = []
    for c in cells:
        (tmp_path / "alone" / c.id).mkdir(parents=True)
        (tmp_path / "group" / c.id).mkdir(parents=True)
        folders.append(tmp_path / "group" / c.id)
    alone = [module.run_cell(config, c, tmp_path / "alone" / c.id) for c in cells]
    group = module.run_seed_group(config, cells, folders)
    assert len(group) == 2
    for a, g in zip(alone, group, strict=True):
        _same(g, a)
