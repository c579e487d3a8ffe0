"""A continued run refuses a cell whose shared input differs from the finished cells'."""

import json

import pytest

from frugalrl.runner.shared_inputs import SharedInputMismatchError, check_matches_finished


def _finished(run, cell_id, **metrics):
    folder = run / "cells" / cell_id
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text(json.dumps(metrics))
    return folder


def _cell(run, cell_id):
    folder = run / "cells" / cell_id
    folder.mkdir(parents=True)
    return folder


def test_the_same_fingerprint_passes_and_nan_equals_nan(tmp_path):
    _finished(
        tmp_path, "Hopper-v5-medium-seed0", dataset_return=611.375, expert_return=float("nan")
    )
    here = _cell(tmp_path, "Hopper-v5-medium-seed1")
    check_matches_finished(here, "Hopper-v5-medium-seed",
                           {"dataset_return": 611.375, "expert_return": float("nan")},
                           what="the Hopper-v5 medium data")  # fmt: skip


def test_a_different_value_names_the_cell_the_metric_and_both_values(tmp_path):
    _finished(tmp_path, "Hopper-v5-medium-seed0", dataset_return=611.3756, expert_return=2526.53)
    here = _cell(tmp_path, "Hopper-v5-medium-seed1")
    with pytest.raises(SharedInputMismatchError) as err:
        check_matches_finished(here, "Hopper-v5-medium-seed",
                               {"dataset_return": 1150.83, "expert_return": 2526.53},
                               what="the Hopper-v5 medium data")  # fmt: skip
    message = str(err.value)
    assert "the Hopper-v5 medium data" in message and "Hopper-v5-medium-seed0" in message
    assert "dataset_return 1150.83 here, 611.376 there" in message
    assert "expert_return" not in message  # equal values are not listed


def test_cells_of_other_inputs_the_cell_itself_and_unknown_names_are_not_compared(tmp_path):
    _finished(tmp_path, "Hopper-v5-random-seed0", dataset_return=-10.0)
    _finished(tmp_path, "Hopper-v5-medium-replay-seed0", dataset_return=-20.0)
    here = _finished(tmp_path, "Hopper-v5-medium-seed1", dataset_return=-30.0)
    _finished(tmp_path, "Hopper-v5-medium-seed2", other=1.0)
    check_matches_finished(here, "Hopper-v5-medium-seed", {"dataset_return": 611.0},
                           what="the Hopper-v5 medium data")  # fmt: skip


def test_a_damaged_metrics_file_is_left_to_the_runner(tmp_path):
    folder = _cell(tmp_path, "Hopper-v5-medium-seed0")
    (folder / "metrics.json").write_text('{"dataset_return": 61')
    here = _cell(tmp_path, "Hopper-v5-medium-seed1")
    check_matches_finished(here, "Hopper-v5-medium-seed", {"dataset_return": 1.0},
                           what="the Hopper-v5 medium data")  # fmt: skip


def test_the_tolerance_is_relative(tmp_path):
    _finished(tmp_path, "A-seed0", x=1000.0)
    here = _cell(tmp_path, "A-seed1")
    check_matches_finished(here, "A-seed", {"x": 1000.0 * (1 + 1e-12)}, what="A")
    with pytest.raises(SharedInputMismatchError):
        check_matches_finished(here, "A-seed", {"x": 1000.0 * (1 + 1e-6)}, what="A")
