"""The runner's seed groups: cells that differ only by seed run as one unit, same numbers."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from frugalrl.core.errors import InputError
from frugalrl.runner import run_experiment
from frugalrl.runner.backends import seed_groups
from frugalrl.runner.experiment import Cell


def _metrics(root):
    out = {}
    for path in sorted((root / "cells").glob("*/metrics.json")):
        out[path.parent.name] = json.loads(path.read_text())
    return out


def test_seed_groups_gather_equal_params_in_order_and_cap_their_size():
    cells = [Cell(f"{p}-seed{s}", {"p": p}, s) for p in ("a", "b") for s in range(3)]
    cells.insert(1, Cell("c-seed0", {"p": "c"}, 0))
    assert seed_groups(cells, 2) == [[0, 2], [3], [1], [4, 5], [6]]
    assert seed_groups(cells, 1) == [[i] for i in (0, 2, 3, 1, 4, 5, 6)]


@pytest.mark.parametrize("workers", [1, 2])
def test_a_grouped_run_writes_the_numbers_of_separate_cells(tmp_path, workers):
    alone = run_experiment("_selftest", out=tmp_path / "alone", workers=1, progress=False)
    grouped = run_experiment(
        "_selftest", out=tmp_path / "grouped", workers=workers, progress=False, seed_group=2
    )
    assert alone.ok and grouped.ok
    a, g = _metrics(tmp_path / "alone"), _metrics(tmp_path / "grouped")
    assert a.keys() == g.keys() and len(a) == 4
    for cid in a:
        assert {k: v for k, v in a[cid].items() if k != "pid"} == {
            k: v for k, v in g[cid].items() if k != "pid"
        }
    # the two seeds of each grid point ran in one process
    assert g["s0-seed0"]["pid"] == g["s0-seed1"]["pid"]
    assert g["s1-seed0"]["pid"] == g["s1-seed1"]["pid"]


def test_a_failure_inside_a_group_fails_its_cells_only(tmp_path):
    result = run_experiment(
        "_selftest",
        out=tmp_path / "run",
        workers=1,
        progress=False,
        seed_group=2,
        overrides={"fail": ("s1-seed1",)},
    )
    assert not result.ok
    done = _metrics(tmp_path / "run")
    assert sorted(done) == ["s0-seed0", "s0-seed1"]
    assert (tmp_path / "run" / "cells" / "s1-seed0" / "error.txt").is_file()


def test_seed_group_is_refused_on_ray_and_must_be_positive(tmp_path):
    with pytest.raises(InputError, match="^--seed-group"):
        run_experiment("_selftest", out=tmp_path / "r", backend="ray", seed_group=2,
                       progress=False)  # fmt: skip
    with pytest.raises(InputError, match="^seed_group"):
        run_experiment("_selftest", out=tmp_path / "z", seed_group=0, progress=False)


def test_agents_sanity_seed_group_equals_its_cells(tmp_path):
    from frugalrl.experiments import agents_sanity as exp

    cfg = replace(
        exp.make_config("quick"),
        seeds=2,
        sac_steps=300,
        td3_steps=150,
        ddqn_steps=150,
        pendulum_eval_every=150,
        cartpole_eval_every=150,
        eval_episodes=1,
        pendulum_warmup=50,
        hidden=(8, 8),
    )
    cells = [c for c in exp.cells(cfg) if c.params["agent"] == "sac"]
    single = [exp.run_cell(cfg, c, tmp_path / "single" / c.id) for c in cells]
    folders = [tmp_path / "group" / c.id for c in cells]
    grouped = exp.run_seed_group(cfg, cells, folders)
    timing = {"wall_s", "env_steps_per_s"}
    for one, two in zip(single, grouped, strict=True):
        assert one["updates"] == 300 - 256 + 1  # from the first full batch of 256
        assert {k: v for k, v in one.items() if k not in timing} == {
            k: v for k, v in two.items() if k not in timing
        }
