"""The run directory after damage or a kill: torn cell results set aside by the library
(as by ``frugalrl run``), what a run killed before ``config.json`` leaves, ``check_target``."""

from __future__ import annotations

import json

import pytest

from frugalrl.core.errors import DamagedFileError, InputError
from frugalrl.runner import render, run_experiment, rundir


def _run(out, **kwargs):
    return run_experiment("_selftest", seeds=1, out=out, workers=1, progress=False, **kwargs)


@pytest.mark.parametrize(
    "damage",
    [lambda raw: raw[: len(raw) // 2], lambda raw: b"", lambda raw: b"[1, 2]"],
    ids=["torn", "empty", "not-an-object"],
)
def test_the_library_sets_a_damaged_cell_aside_and_runs_it_again(damage, tmp_path):
    out = tmp_path / "run"
    first = _run(out)
    assert first.ok and first.set_aside == []
    path = sorted((out / "cells").glob("*/metrics.json"))[0]
    good = json.loads(path.read_bytes())
    others = {p: p.read_bytes() for p in (out / "cells").glob("*/metrics.json") if p != path}
    for n, name in enumerate(["metrics.json.damaged", "metrics.json.damaged-2"]):
        broken = damage(path.read_bytes())
        path.write_bytes(broken)
        with pytest.raises(DamagedFileError, match="metrics.json"):
            render(out)  # a re-render refuses and names the file; it changes nothing
        again = _run(out)
        assert again.ok and again.set_aside == [path.with_name(name)], n
        assert path.with_name(name).read_bytes() == broken  # kept for inspection
        assert _no_pid(json.loads(path.read_bytes())) == _no_pid(good)  # computed again
        assert {p: p.read_bytes() for p in others} == others  # the other cells untouched
    result = json.loads((out / "result.json").read_text())
    assert result["cells_finished"] == result["cells_total"]


def _no_pid(metrics):
    return {k: v for k, v in metrics.items() if k != "pid"}


def test_a_folder_left_by_a_run_killed_before_config_json_is_reused(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / rundir.LOCK_FILE).write_text("12345")
    (out / ".config.json.k1ll3d.tmp").write_text('{"experiment": "_sel')
    (out / "cells").mkdir()  # what older versions created before config.json
    rundir.check_target(out)
    assert _run(out).ok
    assert not list(out.glob(".*.tmp"))  # the temp file was cleaned under the lock


def test_temp_files_of_a_killed_run_are_cleaned_and_the_cells_artifacts_kept(tmp_path):
    out = tmp_path / "run"
    assert _run(out).ok
    cell = sorted((out / "cells").iterdir())[0]
    ours = [
        out / ".result.json.a1.tmp",
        out / ".sessions.json.b2.tmp",
        cell / ".metrics.json.c3.tmp",
    ]
    for p in ours:
        p.write_text("partial")
    (out / ".plots-1234abcd.tmp").mkdir()
    theirs = cell / ".checkpoint.npz.d4.tmp"  # a cell's own file: the experiment's business
    theirs.write_text("partial")
    assert _run(out).ok
    assert not any(p.exists() for p in ours) and not (out / ".plots-1234abcd.tmp").exists()
    assert theirs.read_text() == "partial"


def _file(tmp):
    (tmp / "f").write_text("x")
    return tmp / "f"


def _under_a_file(tmp):
    return _file(tmp) / "sub"


def _foreign(name):
    def make(tmp):
        (tmp / "o").mkdir()
        (tmp / "o" / name).write_text("x")
        return tmp / "o"

    return make


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (_file, "exists and is not a directory"),
        (_under_a_file, "is not a directory, so"),
        (lambda tmp: tmp / ("x" * 300), "bytes long"),
        (_foreign("a.txt"), "not empty and is not a frugalrl run directory"),
        (_foreign(".other.json.x.tmp"), "not empty and is not a frugalrl run directory"),
    ],
    ids=["file", "under-a-file", "long-name", "foreign", "foreign-temp"],
)
def test_check_target_refuses_what_cannot_become_a_run_directory(make, message, tmp_path):
    target = make(tmp_path)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    with pytest.raises(InputError, match=message) as err:
        rundir.check_target(target, "--out")
    assert str(err.value).startswith("--out: ")
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing created
    with pytest.raises(InputError, match=message):  # the library refuses it the same way
        _run(target)
