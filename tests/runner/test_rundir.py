"""Run-directory helpers: metric validation, non-finite round trip, cell ids."""

import math

import numpy as np
import pytest

from frugalrl.runner import Cell, rundir


def test_metrics_round_trip_keeps_non_finite_values(tmp_path):
    metrics = rundir.validate_metrics(
        {"a": np.float32(np.nan), "b": np.array([1.0, np.inf, -np.inf]), "n": np.int64(3)}
    )
    rundir.write_cell_metrics(tmp_path, "c0", metrics)
    back = rundir.load_metrics(tmp_path, ["c0", "missing"])
    assert list(back) == ["c0"]
    assert math.isnan(back["c0"]["a"]) and back["c0"]["n"] == 3
    assert back["c0"]["b"] == [1.0, math.inf, -math.inf]


@pytest.mark.parametrize(
    ("metrics", "message"),
    [
        ({"m": np.zeros((2, 2))}, "not 1-D"),
        ({"m": {"x": 1}}, "flat"),
        ([1, 2], "dict of metrics"),
    ],
)
def test_validate_metrics_rejects_non_flat_results(metrics, message):
    with pytest.raises(TypeError, match=message):
        rundir.validate_metrics(metrics)


def test_cell_ids_must_be_unique_and_filesystem_safe():
    rundir.check_cells([Cell("a-seed0", {}, 0), Cell("b_1.x=2", {}, 0)])
    for bad in ("../up", "a/b", ".hidden", ""):
        with pytest.raises(ValueError, match="filesystem-safe"):
            rundir.check_cells([Cell(bad, {}, 0)])
    with pytest.raises(ValueError, match="duplicate"):
        rundir.check_cells([Cell("a", {}, 0), Cell("a", {}, 1)])
    with pytest.raises(ValueError, match="reserved"):
        rundir.check_cells([Cell(rundir.SHARED_DIR, {}, 0)])


def test_shared_dir_is_one_folder_beside_the_cells(tmp_path):
    a, b = rundir.cell_dir(tmp_path, "a"), rundir.cell_dir(tmp_path, "b")
    shared = rundir.shared_dir(a)
    assert shared == rundir.shared_dir(b) == tmp_path / "cells" / rundir.SHARED_DIR
    assert shared.is_dir()
