"""`frugalrl evaluate-representation`, called in-process through frugalrl.cli.main.main."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from frugalrl._version import __version__
from frugalrl.cli.main import main

TINY = [
    "--steps",
    "50",
    "--hidden",
    "16",
    "--sizes",
    "10,20,40",
    "--seeds",
    "2",
    "--quiet",
    "--n-boot",
    "100",
]


@pytest.fixture()
def files(tmp_path):
    rng = np.random.default_rng(0)
    y = rng.integers(0, 3, 80)
    paths = {
        "good": tmp_path / "good.npy",
        "noise": tmp_path / "noise.npy",
        "y": tmp_path / "y.npy",
    }
    np.save(paths["good"], np.eye(3)[y] * 3.0 + rng.normal(0, 0.3, (80, 3)))
    np.save(paths["noise"], rng.normal(size=(80, 3)))
    np.save(paths["y"], y)
    return {k: str(v) for k, v in paths.items()}


def test_writes_outputs_and_prints_table(files, tmp_path, capsys):
    out, extra = tmp_path / "out", tmp_path / "elsewhere" / "c.json"
    argv = [
        "evaluate-representation",
        "--features",
        files["good"],
        "--features",
        files["noise"],
        "--labels",
        files["y"],
        "--eps",
        "0.3",
        "0.9",
        "--out",
        str(out),
        "--json",
        str(extra),
        *TINY,
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("| n | measure | good | noise |")
    assert (out / "table.md").read_text() in printed
    assert (out / "loss_data.png").read_bytes()[:4] == b"\x89PNG"
    data = json.loads((out / "comparison.json").read_text())
    assert json.loads(extra.read_text()) == data
    assert set(data) == {"convention", "whiten", "representations"}
    assert (data["convention"], data["whiten"]) == ("left", "per_feature")  # the defaults
    assert [r["name"] for r in data["representations"]] == ["good", "noise"]
    for rep in data["representations"]:
        assert set(rep) == {"name", "curve", "measures"}
        assert [p["n"] for p in rep["curve"]] == [10, 20, 40]
        for p in rep["curve"]:
            assert set(p) == {"n", "loss_mean", "loss_ci", "losses"}
            assert isinstance(p["n"], int) and isinstance(p["loss_mean"], float)
            assert len(p["loss_ci"]) == 2 and all(isinstance(v, float) for v in p["loss_ci"])
            assert len(p["losses"]) == 2 and all(isinstance(v, float) for v in p["losses"])
        kinds = [(m["measure"], m["n"], m["eps"]) for m in rep["measures"]]
        assert ("MDL", 40, None) in kinds and ("SDL", 10, 0.3) in kinds
        assert ("eSC", 40, 0.9) in kinds and ("MI", None, None) in kinds
        for m in rep["measures"]:
            assert set(m) == {"measure", "n", "eps", "value", "lower_bound", "ci"}
            assert m["measure"] in {"VA", "MI", "MDL", "SDL", "eSC"}
            assert m["n"] is None or isinstance(m["n"], int)
            assert m["eps"] is None or isinstance(m["eps"], float)
            assert isinstance(m["value"], float) and isinstance(m["lower_bound"], bool)
            assert len(m["ci"]) == 2 and all(isinstance(v, float) for v in m["ci"])
    good, noise = data["representations"]
    va40 = {
        r["name"]: next(m["value"] for m in r["measures"] if (m["measure"], m["n"]) == ("VA", 40))
        for r in (good, noise)
    }
    assert va40["good"] < va40["noise"]


def test_names_flag_and_json_only(files, tmp_path, capsys):
    path = tmp_path / "c.json"
    argv = [
        "evaluate-representation",
        "--features",
        files["good"],
        "--names",
        "pixels",
        "--labels",
        files["y"],
        "--eps",
        "0.5",
        "--json",
        str(path),
        "--at",
        "20",
        *TINY,
    ]
    assert main(argv) == 0
    assert "| 20 | VA |" in capsys.readouterr().out
    data = json.loads(path.read_text())
    assert [r["name"] for r in data["representations"]] == ["pixels"]
    assert {m["n"] for m in data["representations"][0]["measures"]} == {20, None}


def _bad_files(tmp_path):
    rng = np.random.default_rng(1)
    nan = rng.normal(size=(80, 3))
    nan[7, 0] = np.nan
    paths = {
        "short": rng.integers(0, 3, 79),
        "nan": nan,
        "frac": np.full(80, 0.5),
    }
    out = {}
    for k, v in paths.items():
        out[k] = str(tmp_path / f"{k}.npy")
        np.save(out[k], v)
    garbage = tmp_path / "garbage.npy"
    garbage.write_bytes(b"not a numpy file")
    out["garbage"] = str(garbage)
    out["missing"] = str(tmp_path / "missing.npy")
    return out


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"--labels": "short"}, "labels"),
        ({"--features": "nan"}, "features: contains NaN at row 7"),
        ({"--labels": "frac"}, "labels: non-integer class label"),
        ({"--sizes": "10,20,500"}, "sizes"),
        ({"--sizes": "10,x"}, "--sizes"),
        ({"--seeds": "0"}, "--seeds"),
        ({"--eps": "-0.1"}, "--eps"),
        ({"--eps": "0"}, "--eps"),
        ({"--features": "garbage"}, "--features"),
        ({"--features": "missing"}, "--features"),
        ({"--labels": "missing"}, "--labels"),
        ({"--names": "a,b"}, "--names"),
        ({"--task": "ranking"}, "--task"),
        ({"--steps": "0"}, "--steps"),
        ({"--convention": "middle"}, "--convention"),
        ({"--whiten": "pca"}, "--whiten"),
    ],
)
def test_bad_input_exits_2_with_one_line_naming_the_argument(
    files, tmp_path, capsys, change, needle
):
    bad = _bad_files(tmp_path)
    args = {
        "--features": files["good"],
        "--labels": files["y"],
        "--eps": "0.5",
        "--sizes": "10,20,40",
        "--seeds": "2",
        "--steps": "50",
        "--hidden": "16",
    }
    for flag, value in change.items():
        args[flag] = bad.get(value, value)
    argv = ["evaluate-representation", "--quiet"]
    for flag, value in args.items():
        argv += [flag, value]
    code = _exit_code(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert needle in err, err
    for value in change.values():
        if value in ("garbage", "missing"):
            assert bad[value] in err  # names the path too


def _exit_code(argv):
    """main()'s return value, or the status of argparse's SystemExit."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def test_version_subprocess():
    res = subprocess.run(
        [sys.executable, "-m", "frugalrl.cli", "--version"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert res.returncode == 0
    assert res.stdout.strip() == f"frugalrl {__version__}"


def test_explicit_validation_set(files, tmp_path, capsys):
    """--val-features/--val-labels replace the random split: all 80 rows train."""
    rng = np.random.default_rng(1)
    y_val = rng.integers(0, 3, 30)
    val_x = tmp_path / "val_good.npy"
    val_y = tmp_path / "val_y.npy"
    np.save(val_x, np.eye(3)[y_val] * 3.0 + rng.normal(0, 0.3, (30, 3)))
    np.save(val_y, y_val)
    path = tmp_path / "c.json"
    base = ["evaluate-representation", "--features", files["good"], "--labels", files["y"]]
    tiny = [*TINY[:4], "--sizes", "10,40,80", *TINY[6:]]
    argv = [*base, "--val-features", str(val_x), "--val-labels", str(val_y), "--eps", "0.5"]
    assert main([*argv, "--json", str(path), *tiny]) == 0
    curve = json.loads(path.read_text())["representations"][0]["curve"]
    assert [c["n"] for c in curve] == [10, 40, 80]  # n=80 needs every row in training
    capsys.readouterr()
    assert _exit_code([*base, "--val-features", str(val_x), *tiny]) == 2
    assert "--val-features/--val-labels" in capsys.readouterr().err


def test_convention_and_whiten_flags(files, tmp_path, capsys):
    """--convention right gives reprieve's right-edge MDL/SDL; --whiten reaches the probes."""
    base = [
        "evaluate-representation",
        "--features",
        files["good"],
        "--labels",
        files["y"],
        "--eps",
        "0.5",
        *TINY,
    ]
    paths = {k: tmp_path / f"{k}.json" for k in ("left", "right", "none")}
    assert main([*base, "--json", str(paths["left"])]) == 0
    assert main([*base, "--json", str(paths["right"]), "--convention", "right"]) == 0
    assert main([*base, "--json", str(paths["none"]), "--whiten", "none"]) == 0
    printed = capsys.readouterr().out
    assert "right-edge" in printed and "whiten='none'" in printed
    left, right, none = (json.loads(p.read_text()) for p in paths.values())
    assert (right["convention"], right["whiten"]) == ("right", "per_feature")
    assert (none["convention"], none["whiten"]) == ("left", "none")
    rep_l, rep_r = left["representations"][0], right["representations"][0]
    assert rep_l["curve"] == rep_r["curve"]  # same probes: only the sums differ
    mean = [p["loss_mean"] for p in rep_r["curve"]]  # sizes 10, 20, 40

    def value(rep, measure, n):
        return next(m["value"] for m in rep["measures"] if (m["measure"], m["n"]) == (measure, n))

    assert value(rep_r, "MDL", 40) == pytest.approx(10 * mean[0] + 10 * mean[1] + 20 * mean[2])
    assert value(rep_l, "MDL", 40) == pytest.approx(10 * math.log(3) + 10 * mean[0] + 20 * mean[1])
    surplus = [max(v - 0.5, 0.0) for v in mean]
    assert value(rep_r, "SDL", 40) == pytest.approx(
        10 * surplus[0] + 10 * surplus[1] + 20 * surplus[2]
    )
    # unwhitened features give other probes, hence another curve
    assert none["representations"][0]["curve"] != rep_l["curve"]
