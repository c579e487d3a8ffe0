import json
import math
import os

import numpy as np
import pytest

from frugalrl.core import atomic_write_json, atomic_write_text, read_json, to_jsonable


def test_atomic_json_roundtrip_and_no_temp_files(tmp_path):
    path = tmp_path / "sub" / "a.json"
    atomic_write_json(path, {"x": np.arange(3), "y": np.float32(1.5), "z": float("nan")})
    assert read_json(path) == {"x": [0, 1, 2], "y": 1.5, "z": None}
    assert os.listdir(path.parent) == ["a.json"]


def test_failed_write_keeps_previous_version(tmp_path):
    path = tmp_path / "a.json"
    atomic_write_text(path, "old")

    class Boom:
        pass

    with pytest.raises(TypeError):
        atomic_write_json(path, {"bad": Boom()})
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["a.json"]


def test_to_jsonable_infinities_are_strict_json():
    out = to_jsonable([math.inf, -math.inf, 2])
    assert out == ["inf", "-inf", 2]
    json.dumps(out, allow_nan=False)


def test_written_files_follow_umask(tmp_path):
    old = os.umask(0o022)
    try:
        path = tmp_path / "r.txt"
        atomic_write_text(path, "x")
    finally:
        os.umask(old)
    assert (path.stat().st_mode & 0o777) == 0o644


def test_dataclasses_become_dicts():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Inner:
        lr: float = 0.1
        sizes: tuple[int, ...] = (1, 2)

    assert to_jsonable({"cfg": Inner()}) == {"cfg": {"lr": 0.1, "sizes": [1, 2]}}


def test_exclusive_lock_excludes_other_holders_until_released(tmp_path):
    import fcntl

    from frugalrl.core.io import exclusive_lock

    path = tmp_path / "cache.lock"

    def try_lock() -> bool:
        with open(path, "a+b") as other:  # a second open file description, like another process
            try:
                fcntl.flock(other.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return False
            fcntl.flock(other.fileno(), fcntl.LOCK_UN)
            return True

    with exclusive_lock(path):
        assert not try_lock()
    assert try_lock()


def test_arrays_computed_once_computes_then_reads_back(tmp_path):
    import numpy as np

    from frugalrl.core.io import arrays_computed_once

    calls = []

    def compute():
        calls.append(1)
        return {"x": np.arange(3.0), "loss": 0.5}

    path = tmp_path / "a.npz"
    first = arrays_computed_once(path, compute)
    second = arrays_computed_once(path, compute)
    assert len(calls) == 1 and path.is_file()
    for got in (first, second):
        np.testing.assert_array_equal(got["x"], [0.0, 1.0, 2.0])
        assert float(got["loss"]) == 0.5
