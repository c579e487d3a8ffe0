"""``frugalrl list | run | reproduce | report`` through the real parser."""

import pytest

from frugalrl.cli.main import main
from frugalrl.core.io import read_json


def _exit(argv):
    """main(argv)'s exit status, also when argparse exits."""
    try:
        return main(argv)
    except SystemExit as err:
        return err.code


def test_list_shows_only_real_experiments(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    names = [line.split()[0] for line in out.splitlines()]
    from frugalrl.runner.registry import experiment_names

    assert names == experiment_names() and "_selftest" not in out
    assert {"parity", "mnist"} <= set(names)
    assert all(" (cannot import" not in line for line in out.splitlines()), out


def test_run_then_report(tmp_path, capsys):
    out = tmp_path / "run"
    argv = [
        "run",
        "_selftest",
        "--out",
        str(out),
        "--workers",
        "1",
        "--no-progress",
        "--seeds",
        "1",
    ]
    assert main(argv) == 0
    stdout = capsys.readouterr().out
    assert "2 of 2 claims reproduced" in stdout and str(out) in stdout
    assert read_json(out / "config.json")["seeds"] == 1
    assert len(read_json(out / "config.json")["cells"]) == 2
    (out / "report.md").unlink()
    assert main(["report", str(out)]) == 0
    assert "### positive: REPRODUCED" in (out / "report.md").read_text()


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["run", "nope"], "known: parity, mnist"),
        (["run", "_selftest", "--scale", "big"], "--scale"),
        (["run", "_selftest", "--seeds", "0"], "--seeds"),
        (["run", "_selftest", "--seeds", "two"], "--seeds"),
        (["run", "_selftest", "--workers", "0"], "--workers"),
        (["run", "_selftest", "--backend", "slurm"], "--backend"),
        (["reproduce", "--workers", "-1"], "--workers"),
        (["report", "DOES_NOT_EXIST"], "DIR"),
    ],
)
def test_bad_input_exits_2_with_one_line_naming_the_argument(argv, named, capsys):
    assert _exit(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and named in err


def test_report_on_a_folder_that_is_not_a_run_and_out_that_differs(tmp_path, capsys):
    (tmp_path / "plain").mkdir()
    assert _exit(["report", str(tmp_path / "plain")]) == 2
    assert "DIR" in capsys.readouterr().err and not (tmp_path / "plain" / "report.md").exists()
    out = str(tmp_path / "run")
    assert main(["run", "_selftest", "--out", out, "--workers", "1", "--no-progress"]) == 0
    capsys.readouterr()
    assert _exit(["run", "_selftest", "--out", out, "--seeds", "5", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--out" in err and "seeds" in err


def test_run_set_replaces_typed_config_fields_and_refuses_bad_ones(tmp_path, capsys):
    import json

    out = tmp_path / "run"
    argv = ["run", "_selftest", "--workers", "1", "--no-progress", "--out", str(out)]
    assert main([*argv, "--set", "draws=6", "--set", "scales=[1.0]"]) == 0
    cells = sorted((out / "cells").glob("*/metrics.json"))
    assert len(cells) == 2  # one grid point x 2 seeds
    assert all(len(json.loads(p.read_text())["values"]) == 6 for p in cells)
    capsys.readouterr()
    bad = tmp_path / "bad"
    for item, words in (("drawz=6", "close matches"), ("draws=abc", "draws")):
        assert main(["run", "_selftest", "--no-progress", "--out", str(bad), "--set", item]) == 2
        err = capsys.readouterr().err
        assert "--set" in err and words in err and "Traceback" not in err
