"""Error messages name what the user typed: the CLI's options, never the library's
argument or config-field names (``val_labels``, ``temperature``, ``backend 'ray'``)."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.cli.main import _name_options_in, main

ER = ["evaluate-representation", "--quiet", "--steps", "5", "--hidden", "4", "--seeds", "1",
      "--n-boot", "10"]  # fmt: skip


@pytest.fixture(scope="module")
def npy(tmp_path_factory):
    root = tmp_path_factory.mktemp("npy")
    rng = np.random.default_rng(0)
    arrays = {
        "f": rng.normal(size=(20, 4)),
        "f10": rng.normal(size=(10, 4)),
        "l": np.arange(20) % 2,
        "l3": np.arange(20) % 3,
        "l10": np.arange(10) % 2,
    }
    for name, arr in arrays.items():
        np.save(root / f"{name}.npy", arr)
    return lambda name: str(root / f"{name}.npy")


def _er(npy, *rest):
    out = []
    for item in rest:
        out.append(npy(item[1:]) if item.startswith("@") else item)
    return [*ER, *out]


CASES = [
    # (id, argv, the option the line must name, what it must not say)
    ("val-rows", lambda npy, tmp: _er(npy, "--features", "@f", "--labels", "@l", "--eps", "1",
     "--val-features", "@f", "--val-labels", "@l10"), "--val-features", "val_features"),
    ("val-class", lambda npy, tmp: _er(npy, "--features", "@f", "--labels", "@l", "--eps", "1",
     "--val-features", "@f", "--val-labels", "@l3"), "--val-labels", "val_labels"),
    ("raw-rows", lambda npy, tmp: _er(npy, "--features", "@f", "--labels", "@l",
     "--raw", "@f10"), "--raw:", "rows of features"),
    ("val-raw-rows", lambda npy, tmp: _er(npy, "--features", "@f", "--labels", "@l",
     "--raw", "@f", "--val-features", "@f", "--val-labels", "@l", "--val-raw", "@f10"),
     "--val-raw:", "val_features"),
    ("val-raw-missing", lambda npy, tmp: _er(npy, "--features", "@f", "--labels", "@l",
     "--raw", "@f", "--val-features", "@f", "--val-labels", "@l"), "--val-raw:", "array raw"),
    ("address-without-ray", lambda npy, tmp: ["run", "_selftest", "--address", "h:1",
     "--out", str(tmp / "r")], "--backend ray", "backend 'ray'"),
    ("offline-tau", lambda npy, tmp: ["offline", "train", "--data", str(tmp / "none.hdf5"),
     "--algo", "onestep-expweight", "--tau", "0", "--out", str(tmp / "o")], "--tau:",
     "temperature"),
    ("offline-M", lambda npy, tmp: ["offline", "train", "--data", str(tmp / "none.hdf5"),
     "--algo", "onestep-easybcq", "--M", "0", "--out", str(tmp / "o")], "--M:", "error: M:"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("build", "option", "internal"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_the_message_names_the_option_not_the_library_name(
    build, option, internal, npy, tmp_path, capsys
):
    code = main(build(npy, tmp_path))
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert option in lines[0], lines[0]
    assert internal not in lines[0], lines[0]


OPTIONS = {"val_labels": "--val-labels", "eps": "--eps", "dir": "DIR", "seed": "--seed"}


@pytest.mark.parametrize(
    ("message", "expected"),
    [
        ("seed: x (val_labels has 3)", "--seed: x (--val-labels has 3)"),
        ("x: needs eps='auto' here", "x: needs --eps auto here"),
        ("x: got eps=0.5, need more", "x: got --eps 0.5, need more"),
        # paths, quoted values, longer identifiers and non-options are left alone
        ("x: cannot read '/d/val_labels.npy' or /d/val_labels", None),
        ("x: the name 'val_labels' is taken; my_val_labels_x", None),
        ("x: warmstart_policy is needed; seed_list and dir_x", None),
        ("x: DIR=val_labels", None),
        ("no head here val_labels", None),
    ],
)
def test_argument_names_in_the_line_become_options(message, expected):
    assert _name_options_in(message, OPTIONS) == (expected or message)
