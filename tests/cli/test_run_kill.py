"""``frugalrl run`` killed with SIGKILL at chosen moments, then rerun with the same command.

The child is ``frugalrl run _selftest`` with slow cells (``sleep_s``) and a marker per
``run_cell`` call (``marker_dir``). It is killed either from outside (after the first
cell's ``metrics.json`` appears) or by itself at an exact moment: just before the rename
that completes the n-th write of a named file (the temporary file is complete, the
target is not yet replaced -- what a kill during a write leaves). After the rerun the
outputs equal an uninterrupted run's (timing and provenance left out), cells finished
before the kill were neither recomputed nor touched, and no file is torn.
"""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from frugalrl.cli.main import main
from frugalrl.runner import run as run_module

SLEEP_S = 0.3
CHILD = textwrap.dedent(
    """
    import os, signal, sys

    name, _, nth = os.environ.get("FRUGALRL_TEST_KILL_AT", "").partition("#")
    if name:
        real_replace, seen = os.replace, [0]

        def replace(src, dst, *args, **kwargs):
            # SIGKILL just before the rename that completes the nth write of `name`
            if os.path.basename(os.fspath(dst)) == name:
                seen[0] += 1
                if seen[0] == int(nth or 1):
                    os.kill(os.getpid(), signal.SIGKILL)
            return real_replace(src, dst, *args, **kwargs)

        os.replace = replace

    import frugalrl.runner.run as run_module

    resolve = run_module.resolve_config

    def resolve_config(experiment, scale, seeds=None, overrides=None):
        return resolve(experiment, scale, seeds, {{**OVERRIDES, **(overrides or {{}})}})

    OVERRIDES = {overrides}
    run_module.resolve_config = resolve_config
    from frugalrl.cli.main import main
    if __name__ == "__main__":  # not in the pool's spawned workers
        raise SystemExit(main(sys.argv[1:]))
    """
)


def _overrides(tmp_path: Path) -> dict[str, object]:
    return {"sleep_s": SLEEP_S, "marker_dir": str(tmp_path / "markers")}


def _argv(out: Path, workers: int = 1) -> list[str]:
    return ["run", "_selftest", "--out", str(out), "--workers", str(workers), "--no-progress"]


def _child(tmp_path: Path, argv: list[str], kill_at: str = "") -> subprocess.Popen[bytes]:
    script = tmp_path / "child.py"
    script.write_text(CHILD.format(overrides=repr(_overrides(tmp_path))))
    env = {**os.environ, "FRUGALRL_TEST_KILL_AT": kill_at}
    return subprocess.Popen(
        [sys.executable, str(script), *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
    )


def _rerun(tmp_path: Path, argv: list[str], monkeypatch: pytest.MonkeyPatch) -> int:
    """The same command in this process, with the child's overrides."""
    resolve = run_module.resolve_config
    extra = _overrides(tmp_path)

    def resolve_config(experiment, scale, seeds=None, overrides=None):  # type: ignore[no-untyped-def]
        return resolve(experiment, scale, seeds, {**extra, **(overrides or {})})

    with monkeypatch.context() as patch:
        patch.setattr(run_module, "resolve_config", resolve_config)
        return main(argv)


def _finished(out: Path) -> dict[str, bytes]:
    return {p.parent.name: p.read_bytes() for p in sorted((out / "cells").glob("*/metrics.json"))}


def _markers(tmp_path: Path) -> list[str]:
    folder = tmp_path / "markers"
    return sorted(p.name.split(".")[0] for p in folder.iterdir()) if folder.is_dir() else []


def _outputs(out: Path) -> dict[str, object]:
    """What the run concluded, without timing, provenance or the cells' process ids."""
    result = json.loads((out / "result.json").read_text())
    result.pop("provenance")
    cells = {
        cell: {k: v for k, v in json.loads(raw).items() if k != "pid"}
        for cell, raw in _finished(out).items()
    }
    rows = [
        {k: v for k, v in row.items() if k != "pid"}
        for row in csv.DictReader(io.StringIO((out / "metrics.csv").read_text()))
    ]
    return {
        "result": result,
        "cells": cells,
        "metrics.csv": rows,
        "arrays.csv": (out / "arrays.csv").read_text(),
    }


def _all_json_readable(out: Path) -> None:
    for path in [*out.glob("*.json"), *out.glob("cells/*/*.json")]:
        json.loads(path.read_text())  # raises on a torn file


def _wait_killed(child: subprocess.Popen[bytes], timeout: float = 120.0) -> None:
    code = child.wait(timeout=timeout)
    err = child.stderr.read().decode() if child.stderr else ""
    if child.stderr:
        child.stderr.close()
    assert code == -signal.SIGKILL, f"exit {code}: {err[-2000:]}"


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """An uninterrupted run's outputs (same overrides, another marker folder)."""
    tmp = tmp_path_factory.mktemp("clean")
    patch = pytest.MonkeyPatch()
    try:
        assert _rerun(tmp, _argv(tmp / "run"), patch) == 0
    finally:
        patch.undo()
    return _outputs(tmp / "run")


def _check_rerun(tmp_path, out, monkeypatch, capsys, reference) -> None:
    before = _finished(out)
    ran_before = _markers(tmp_path)
    assert _rerun(tmp_path, _argv(out), monkeypatch) == 0, capsys.readouterr().err
    capsys.readouterr()
    after = _finished(out)
    for cell, raw in before.items():  # earlier results kept byte for byte, not recomputed
        assert after[cell] == raw, cell
    runs = {c: _markers(tmp_path).count(c) for c in after}
    for cell in before:
        assert runs[cell] == ran_before.count(cell), f"{cell} was run again"
    _all_json_readable(out)
    assert not list(out.glob(".*.tmp")) and not list(out.glob("cells/*/.*.tmp"))  # cleaned
    assert _outputs(out) == reference


# the moments of the kills, one process each, on one folder: the n-th completed write of
# a file in that process (self-kill just before its rename)
MOMENTS = [
    # the very first file (the folder holds only .lock and a temp file), then the rerun
    # killed while writing its second cell's result
    ("config.json#1", "metrics.json#2"),
    ("sessions.json#1",),  # the session's first record, before any cell
    # the session updated after the second cell; then, every cell finished, the tables
    ("sessions.json#3", "metrics.csv#1"),
    ("result.json#1",),  # the claims (after the plots)
]


@pytest.mark.parametrize("moments", MOMENTS, ids=["+".join(m) for m in MOMENTS])
def test_killed_during_a_write_the_same_command_finishes_the_run(
    moments, tmp_path, monkeypatch, capsys, reference
):
    out = tmp_path / "run"
    for moment in moments:
        before = _finished(out) if out.is_dir() else {}
        _wait_killed(_child(tmp_path, _argv(out), kill_at=moment))
        after = _finished(out)
        assert all(after[c] == raw for c, raw in before.items())  # never touched again
    _check_rerun(tmp_path, out, monkeypatch, capsys, reference)


def _wait_for_first_cell(child: subprocess.Popen[bytes], out: Path, timeout: float = 120.0):
    end = time.monotonic() + timeout
    while not list((out / "cells").glob("*/metrics.json")):
        if child.poll() is not None:
            raise AssertionError(f"child ended early: {child.stderr.read().decode()[-2000:]}")  # type: ignore[union-attr]
        if time.monotonic() > end:
            child.kill()
            raise AssertionError("timed out waiting for the first cell")
        time.sleep(0.005)
    os.kill(child.pid, signal.SIGKILL)


@pytest.mark.parametrize("workers", [1, 2])
def test_killed_after_the_first_cell_the_same_command_finishes_the_run(
    workers, tmp_path, monkeypatch, capsys, reference
):
    """Killed from outside while a cell sleeps; with 2 workers the pool's spawned
    processes are orphaned (they exit on their own) and hold no lock."""
    out = tmp_path / "run"
    child = _child(tmp_path, _argv(out, workers))
    _wait_for_first_cell(child, out)
    _wait_killed(child)
    assert 1 <= len(_finished(out)) < 4
    if workers > 1:
        time.sleep(1.5)  # the orphans notice their parent is gone (1 s poll) and exit
    _check_rerun(tmp_path, out, monkeypatch, capsys, reference)
