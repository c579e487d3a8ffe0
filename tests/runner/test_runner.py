"""The runner on its pure-numpy self-test experiment (``frugalrl.runner._selftest``)."""

import json
import os
import sys
import textwrap

import pytest

from frugalrl.core.errors import InputError
from frugalrl.core.io import read_json
from frugalrl.runner import registry as reg
from frugalrl.runner import render, reproduce, run_experiment

CELLS = ["s0-seed0", "s0-seed1", "s1-seed0", "s1-seed1"]


def _metrics(root):
    return {c: read_json(root / "cells" / c / "metrics.json") for c in CELLS}


def _without_pid(metrics):
    return {c: {k: v for k, v in m.items() if k != "pid"} for c, m in metrics.items()}


def _temp_files(root):
    return [os.path.join(d, f) for d, _, fs in os.walk(root) for f in fs if f.endswith(".tmp")]


def test_run_dir_contents_and_result_schema(tmp_path):
    root = tmp_path / "run"
    result = run_experiment("_selftest", out=root, workers=1, progress=False)
    assert result.exit_code == 0 and result.path == root.resolve()
    assert [c.id for c in result.claims] == ["positive", "complete-and-increasing"]

    config = read_json(root / "config.json")
    assert config["experiment"] == "_selftest" and config["scale"] == "quick"
    assert config["seeds"] == 2 and config["backend"] == "local" and config["version"]
    assert config["config"]["scales"] == [1.0, 2.0]
    assert [c["id"] for c in config["cells"]] == CELLS
    assert config["cells"][2] == {"id": "s1-seed0", "seed": 0, "params": {"scale": 2.0}}

    res = read_json(root / "result.json")
    assert res["experiment"] == "_selftest" and res["scale"] == "quick"
    for claim in res["claims"]:
        assert set(claim) == {
            "id",
            "statement",
            "reproduced",
            "decisive",
            "why",
            "thesis",
            "evidence",
        }
        assert isinstance(claim["reproduced"], bool)
        assert all(isinstance(v, int | float) for v in claim["evidence"].values())
    assert [c["reproduced"] for c in res["claims"]] == [True, True]
    # the evidence is the mean over seeds of the cells' own numbers
    m = _metrics(root)
    expected = (m["s1-seed0"]["mean"] + m["s1-seed1"]["mean"]) / 2
    assert res["claims"][0]["evidence"]["mean_scale_2"] == pytest.approx(expected)

    rows = (root / "metrics.csv").read_text().splitlines()
    assert rows[0] == "cell,seed,scale,mean,pid"
    assert [r.split(",")[0] for r in rows[1:]] == CELLS
    assert float(rows[3].split(",")[3]) == pytest.approx(m["s1-seed0"]["mean"])
    arrays = (root / "arrays.csv").read_text().splitlines()
    assert arrays[0] == "cell,key,index,value" and len(arrays) == 1 + 4 * 4
    assert arrays[2].startswith("s0-seed0,values,1,")
    assert float(arrays[2].split(",")[3]) == pytest.approx(m["s0-seed0"]["values"][1])

    assert (root / "plots" / "means.png").read_bytes()[:4] == b"\x89PNG"
    assert (root / "cells" / "s0-seed0" / "artifact.txt").read_text() == "ok"
    report = (root / "report.md").read_text()
    assert "### positive: REPRODUCED" in report and "![means](plots/means.png)" in report
    assert "Failed cells" not in report
    hidden = [p for p in os.listdir(root) if p.startswith(".")]
    assert _temp_files(root) == [] and hidden == [".lock"]  # the run folder's advisory lock


def test_rerun_skips_finished_cells(tmp_path):
    root, markers = tmp_path / "run", tmp_path / "markers"
    over = {"marker_dir": str(markers)}
    run_experiment("_selftest", out=root, workers=1, progress=False, overrides=over)
    assert len(os.listdir(markers)) == 4
    mtime = (root / "cells" / "s0-seed0" / "metrics.json").stat().st_mtime_ns
    again = run_experiment("_selftest", out=root, workers=1, progress=False, overrides=over)
    assert len(os.listdir(markers)) == 4  # nothing ran again
    assert (root / "cells" / "s0-seed0" / "metrics.json").stat().st_mtime_ns == mtime
    assert again.exit_code == 0 and len(again.claims) == 2


def test_failed_cell_is_reported_others_complete_and_retry_runs_only_it(tmp_path):
    root, markers, flag = tmp_path / "run", tmp_path / "markers", tmp_path / "flag"
    flag.write_text("fail")
    over = {"fail": ("s1-seed0",), "fail_flag": str(flag), "marker_dir": str(markers)}
    result = run_experiment("_selftest", out=root, workers=1, progress=False, overrides=over)
    assert result.exit_code == 1 and result.failed == ["s1-seed0"]
    assert (
        "RuntimeError: self-test failure in s1-seed0"
        in (root / "cells" / "s1-seed0" / "error.txt").read_text()
    )
    done = sorted(c for c in CELLS if (root / "cells" / c / "metrics.json").exists())
    assert done == ["s0-seed0", "s0-seed1", "s1-seed1"]
    res = read_json(root / "result.json")
    assert res["failed_cells"] == ["s1-seed0"] and res["cells_finished"] == 3
    # claims see only the finished cells; the one needing all of them is not reproduced
    assert [c["reproduced"] for c in res["claims"]] == [True, False]
    assert res["claims"][1]["evidence"] == {"cells_finished": 3.0}
    assert "## Failed cells (1)" in (root / "report.md").read_text()

    flag.unlink()  # "fix the bug", rerun into the same directory
    retry = run_experiment("_selftest", out=root, workers=1, progress=False, overrides=over)
    assert retry.exit_code == 0 and retry.failed == []
    assert len(os.listdir(markers)) == 5  # 4 first time + only the failed cell again
    assert not (root / "cells" / "s1-seed0" / "error.txt").exists()
    assert [c.reproduced for c in retry.claims] == [True, True]


def test_different_run_into_same_out_is_refused(tmp_path):
    root = tmp_path / "run"
    run_experiment("_selftest", out=root, workers=1, progress=False)
    before = (root / "config.json").read_text()
    with pytest.raises(InputError, match="--out.*seeds"):
        run_experiment("_selftest", seeds=3, out=root, workers=1, progress=False)
    with pytest.raises(InputError, match="--out.*scale"):
        run_experiment("_selftest", scale="paper", out=root, workers=1, progress=False)
    assert (root / "config.json").read_text() == before
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="--out.*not a frugalrl run"):
        run_experiment("_selftest", out=other, workers=1, progress=False)


def test_a_run_made_before_a_config_field_existed_is_continued(tmp_path):
    # A field added later (here: an older config.json without "sleep_s") is filled in
    # from the scale's config, so rerunning the same command continues the run ...
    root, markers = tmp_path / "run", tmp_path / "markers"
    over = {"marker_dir": str(markers)}
    run_experiment("_selftest", out=root, workers=1, progress=False, overrides=over)
    header = read_json(root / "config.json")
    del header["config"]["sleep_s"]
    (root / "config.json").write_text(json.dumps(header))
    (root / "cells" / "s1-seed1" / "metrics.json").unlink()
    again = run_experiment("_selftest", out=root, workers=1, progress=False, overrides=over)
    assert again.exit_code == 0 and len(os.listdir(markers)) == 5  # only the missing cell
    assert read_json(root / "config.json")["config"]["sleep_s"] == 0.0
    # ... but a new field set to something else is a different run
    (root / "config.json").write_text(json.dumps(header))
    with pytest.raises(InputError, match="--out.*sleep_s"):
        run_experiment(
            "_selftest", out=root, workers=1, progress=False, overrides={**over, "sleep_s": 0.01}
        )
    # and a field this version no longer has still refuses the folder
    header["config"]["retired_field"] = 1
    (root / "config.json").write_text(json.dumps(header))
    with pytest.raises(InputError, match="--out.*retired_field"):
        run_experiment("_selftest", out=root, workers=1, progress=False, overrides=over)


def test_local_worker_processes_give_the_same_numbers_as_sequential(tmp_path):
    seq = run_experiment("_selftest", out=tmp_path / "seq", workers=1, progress=False)
    par = run_experiment("_selftest", out=tmp_path / "par", workers=2, progress=False)
    assert seq.exit_code == par.exit_code == 0
    m_seq, m_par = _metrics(seq.path), _metrics(par.path)
    assert _without_pid(m_seq) == _without_pid(m_par)
    assert {m["pid"] for m in m_seq.values()} == {os.getpid()}
    assert os.getpid() not in {m["pid"] for m in m_par.values()}  # really ran in workers
    # Everything but the provenance (wall and CPU seconds, the command) is the same.
    same = [{k: v for k, v in read_json(r.path / "result.json").items() if k != "provenance"}
            for r in (seq, par)]  # fmt: skip
    assert same[0] == same[1]


def test_a_single_cell_runs_in_a_fresh_worker_unless_workers_1_is_asked(tmp_path):
    over = {"scales": (1.0,)}
    one = run_experiment("_selftest", seeds=1, out=tmp_path / "one", progress=False, overrides=over)
    assert one.exit_code == 0
    cell = read_json(one.path / "cells" / "s0-seed0" / "metrics.json")
    assert cell["pid"] != os.getpid()  # not in this process, although there is one cell


def test_ray_backend_gives_the_same_numbers_as_local(tmp_path):
    pytest.importorskip("ray")
    local = run_experiment("_selftest", out=tmp_path / "local", workers=1, progress=False)
    ray_run = run_experiment(
        "_selftest", out=tmp_path / "ray", backend="ray", workers=2, progress=False
    )
    assert ray_run.exit_code == 0
    assert _without_pid(_metrics(local.path)) == _without_pid(_metrics(ray_run.path))
    assert read_json(ray_run.path / "config.json")["backend"] == "ray"


def test_missing_ray_is_a_clear_input_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(InputError, match=r"pip install 'frugalrl\[ray\]'"):
        run_experiment("_selftest", out=tmp_path / "r", backend="ray", progress=False)


def test_render_rebuilds_outputs_without_running(tmp_path):
    root, markers = tmp_path / "run", tmp_path / "markers"
    run_experiment(
        "_selftest", out=root, workers=1, progress=False, overrides={"marker_dir": str(markers)}
    )
    result_before = read_json(root / "result.json")
    csv_before = (root / "metrics.csv").read_text()
    for name in ("result.json", "report.md", "metrics.csv", "arrays.csv", "plots/means.png"):
        (root / name).unlink()
    again = render(root)
    assert again.exit_code == 0 and len(os.listdir(markers)) == 4
    assert read_json(root / "result.json") == result_before
    assert (root / "metrics.csv").read_text() == csv_before
    assert (root / "plots" / "means.png").exists() and (root / "report.md").exists()
    with pytest.raises(InputError, match="DIR"):
        render(tmp_path / "markers")


def test_bad_arguments_raise_input_errors_naming_them(tmp_path):
    out = tmp_path / "x"
    cases = [
        ({"seeds": 0}, "seeds"),
        ({"workers": 0}, "workers"),
        ({"scale": "big"}, "scale"),
        ({"backend": "slurm"}, "backend"),
        ({"address": "ray://h:1"}, "address"),
        ({"overrides": {"nope": 1}}, "overrides.*nope"),
    ]
    for kwargs, pattern in cases:
        with pytest.raises(InputError, match=pattern):
            run_experiment("_selftest", out=out, progress=False, **kwargs)
    with pytest.raises(InputError, match="unknown experiment 'nope'.*parity"):
        run_experiment("nope", out=out)
    assert not out.exists()


_BROKEN = """
from frugalrl.runner import _selftest as base
from frugalrl.runner.experiment import Experiment

def run_cell(config, cell, workdir):
    if cell.id == "s0-seed0":
        return {"matrix": [[1.0, 2.0], [3.0, 4.0]]}
    return base.run_cell(config, cell, workdir)

def plots(config, metrics, outdir):
    raise ValueError("plot boom")

EXPERIMENT = Experiment("broken", "Broken plots.", base.make_config, base.cells, run_cell,
                        base.claims, plots)
"""


def test_bad_metrics_and_failing_plots_are_recorded_not_lost(tmp_path, monkeypatch):
    (tmp_path / "broken_toy.py").write_text(textwrap.dedent(_BROKEN))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(reg, "_registry", dict(reg._registry))
    reg.register_experiment("broken", "broken_toy")
    root = tmp_path / "run"
    result = run_experiment("broken", out=root, workers=1, progress=False)
    assert result.failed == ["s0-seed0"] and set(result.errors) == {"plots"}
    assert "not 1-D" in (root / "cells" / "s0-seed0" / "error.txt").read_text()
    res = read_json(root / "result.json")
    assert "plot boom" in res["errors"]["plots"] and len(res["claims"]) == 2
    assert "## Errors" in (root / "report.md").read_text()


def test_reproduce_runs_every_experiment_and_survives_a_broken_one(tmp_path, monkeypatch):
    monkeypatch.setattr(reg, "_registry", {"toy": "frugalrl.runner._selftest", "gone": "no.such"})
    out = tmp_path / "all"
    result = reproduce(out=out, workers=1, progress=False)
    assert result.exit_code == 1 and set(result.errors) == {"gone"}
    assert [r.experiment for r in result.runs] == ["toy"] and result.runs[0].ok
    combined = read_json(out / "result.json")
    assert combined["scale"] == "quick"
    assert combined["experiments"] == [read_json(out / "toy" / "result.json")]
    text = (out / "report.md").read_text()
    assert "[toy/report.md](toy/report.md)" in text and "`gone` | crashed" in text
    (out / "report.md").unlink()
    again = render(out)
    assert [r.experiment for r in again.runs] == ["toy"] and (out / "report.md").exists()
    assert set(again.errors) == {"gone"}


def test_registry_lists_real_experiments_and_reports_import_errors(monkeypatch):
    visible = reg.experiment_names()
    assert visible[:2] == ["parity", "mnist"] and not any(n.startswith("_") for n in visible)
    assert visible == [n for n in reg._BUILTIN if not n.startswith("_")]
    assert "_selftest" in reg.experiment_names(include_hidden=True)
    monkeypatch.setattr(reg, "_registry", {"ok": "frugalrl.runner._selftest", "bad": "no.such"})
    rows = {r.name: r for r in reg.list_experiments()}
    assert rows["ok"].summary and rows["ok"].error is None
    assert rows["bad"].summary is None and "ModuleNotFoundError" in rows["bad"].error


def test_workers_exit_when_the_run_is_killed(tmp_path):
    """SIGKILL of the parent cannot stop its pool; the workers must notice and end."""
    import os
    import signal
    import subprocess
    import sys
    import time

    markers = tmp_path / "markers"
    script = (
        "from frugalrl.runner import run_experiment\n"
        f"run_experiment('_selftest', out={str(tmp_path / 'run')!r}, workers=2, progress=False,"
        f" overrides={{'marker_dir': {str(markers)!r}, 'sleep_s': 120.0}})\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 120
        while len(list(markers.glob("*"))) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        pids = [int(p.read_text()) for p in markers.glob("*")]
        assert len(pids) == 2 and parent.pid not in pids
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait()

    def alive(pid):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True

    deadline = time.monotonic() + 30
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(alive(p) for p in pids)  # well before the cells' 120 s sleep would end
    assert not (tmp_path / "run" / "cells" / "s0-seed0" / "metrics.json").exists()
