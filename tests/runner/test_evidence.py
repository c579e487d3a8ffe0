"""Scales, decisiveness, provenance and the results summary, on the runner's self-test."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.core.io import read_json
from frugalrl.runner import evidence, provenance, run_experiment
from frugalrl.runner.experiment import Claim
from frugalrl.runner.report import claim_dict, render_combined
from frugalrl.runner.summary import thesis_reference, write_summary


def test_mean_interval_brackets_the_mean_and_is_degenerate_for_constants():
    x = np.array([0.1, 0.4, 0.35, 0.8, 0.2, 0.55])
    lo, hi = evidence.mean_interval(x)
    assert x.min() <= lo < x.mean() < hi <= x.max()
    # The percentile interval of the bootstrap mean is near mean +- 1.96 standard errors.
    se = x.std(ddof=0) / np.sqrt(x.size)
    assert abs((hi - lo) - 2 * 1.96 * se) < 0.5 * 2 * 1.96 * se
    assert evidence.mean_interval([3.0, 3.0, 3.0]) == (3.0, 3.0)
    assert evidence.mean_interval([2.0]) == (2.0, 2.0)
    assert evidence.mean_interval(x) == (lo, hi)  # fixed resampling seed


def test_decide_for_against_open_and_too_few_seeds():
    high = [0.9, 1.0, 1.1, 0.95, 1.05]
    straddle = [-1.0, 1.0, -0.5, 0.6, 0.1]
    ok, why, ev = evidence.decide([evidence.part("x", high, 0.5, above=True)])
    assert ok and "claimed side" in why and ev["x_ci_low"] > 0.5 and ev["interval_seeds"] == 5
    ok, why, _ = evidence.decide([evidence.part("x", high, 2.0, above=True)])
    assert ok and "wrong side" in why  # decided against
    ok, why, _ = evidence.decide(
        [evidence.part("x", high, 0.5, True), evidence.part("y", straddle, 0.0, True)]
    )
    assert not ok and "straddles" in why and "y" in why
    ok, why, _ = evidence.decide([evidence.part("x", high[:3], 0.5, True)])
    assert not ok and "fewer than 5" in why
    p = evidence.compare("a_minus_b", [2.0, 3.0], [1.0, 1.0])
    assert p.values == (1.0, 2.0) and p.threshold == 0.0 and p.above
    with pytest.raises(ValueError, match="equal lengths"):
        evidence.compare("d", [1.0], [1.0, 2.0])


def test_quick_claims_are_never_decisive():
    c = Claim("c", "Fig 1: x.", True, {"v": 1.0}, decisive=True, why="5 seeds")
    quick, standard = claim_dict(c, "quick"), claim_dict(c, "standard")
    assert quick["decisive"] is False and "smoke test" in quick["why"]
    assert standard["decisive"] is True and standard["why"] == "5 seeds"
    unset = claim_dict(Claim("c", "s", True), "standard")
    assert unset["decisive"] is False and "did not assess" in unset["why"]


def test_standard_run_records_decisiveness_and_provenance(tmp_path):
    root = tmp_path / "std"
    result = run_experiment("_selftest", scale="standard", out=root, workers=1, progress=False)
    assert result.exit_code == 0
    res = read_json(root / "result.json")
    positive = next(c for c in res["claims"] if c["id"] == "positive")
    assert positive["decisive"] is True and positive["evidence"]["interval_seeds"] == 10
    prov = res["provenance"]
    assert prov["sessions"] == 1 and prov["cells_run"] == 10
    assert prov["libraries"]["numpy"] == np.__version__ and prov["usable_cores"] >= 1
    assert prov["wall_s"] >= 0 and prov["cpu_s"] >= 0 and prov["command"]
    assert "Decisive: yes" in (root / "report.md").read_text()
    # A rerun with nothing left to compute adds no session; re-rendering keeps them.
    run_experiment("_selftest", scale="standard", out=root, workers=1, progress=False)
    assert len(provenance.read_sessions(root)) == 1


def test_a_scale_the_experiment_does_not_define_is_refused_before_any_work(tmp_path, monkeypatch):
    from dataclasses import replace

    from frugalrl.experiments import hallway

    # every built-in experiment defines all three scales now: take one back to two
    monkeypatch.setattr(
        hallway, "EXPERIMENT", replace(hallway.EXPERIMENT, scales=("quick", "paper"))
    )
    with pytest.raises(InputError, match="scale: experiment 'hallway' defines no 'standard'"):
        run_experiment("hallway", scale="standard", out=tmp_path / "h", progress=False)
    assert not (tmp_path / "h").exists()


def test_provenance_summary_of_several_sessions():
    base = {"cells_run": 2, "wall_s": 10.0, "cpu_s": 15.0, "libraries": {"jax": "1"}}
    sessions = [
        {**base, "commit": "aaa", "started": "t0"},
        {**base, "commit": "bbb", "started": "t1", "libraries": {"jax": "2"}},
    ]
    s = provenance.summarise(sessions)
    assert s["sessions"] == 2 and s["wall_s"] == 20.0 and s["cpu_s"] == 30.0
    assert s["commits"] == ["aaa", "bbb"] and s["commit"] == "bbb"
    assert s["mixed_library_versions"] is True and s["first_started"] == "t0"
    assert provenance.summarise([]) == {"sessions": 0}
    assert provenance.command_line(["/x/bin/frugalrl", "run", "a b"]) == "frugalrl run 'a b'"


def test_combined_report_puts_evidence_before_smoke_checks():
    decided = {"id": "d", "statement": "D.", "reproduced": True, "decisive": True}
    smoke = {"id": "s", "statement": "S.", "reproduced": False, "decisive": False}
    results = [{"experiment": "e", "claims": [smoke, decided], "failed_cells": []}]
    text = render_combined("standard", results, ["e"], {}, ["other"])
    assert text.index("## Evidence") < text.index("D.") < text.index("## Smoke") < text.index("S.")
    assert "| `other` | no standard config |" in text


def test_summary_lists_every_claim_at_every_scale(tmp_path):
    for scale in ("quick", "standard"):
        run_experiment("_selftest", scale=scale, out=tmp_path / scale, workers=1, progress=False)
    (tmp_path / "constraints.txt").write_text("numpy==1\n")
    out = write_summary(tmp_path)
    text = out.read_text()
    header = next(ln for ln in text.splitlines() if ln.startswith("| experiment |"))
    assert "| quick | standard |" in header
    rows = [ln for ln in text.splitlines() if ln.startswith("| `_selftest` |")]
    assert len(rows) == 2 and all(r.count("reproduced") >= 2 for r in rows)
    assert 'pip install ".[all]" -c results/constraints.txt' in text
    assert "[standard](standard/report.md)" in text
    with pytest.raises(InputError, match="DIR"):
        write_summary(tmp_path / "standard" / "cells")
    assert thesis_reference("Fig 6.1 / §6.6.1: policies differ.") == "Fig 6.1 / §6.6.1"
    assert thesis_reference("No reference here.") == "-"
    # A reference cited in parentheses, later in the statement: the last one counts.
    assert (
        thesis_reference("One-step wins on every task (Table 7.2) (standard: 5 seeds).")
        == "Table 7.2"
    )
    assert thesis_reference("Reaches far (§5.5.1, Fig 5.3, 5.12).") == "§5.5.1, Fig 5.3, 5.12"
    assert thesis_reference("Scores (App. 5.D, Fig 5.10) then (Tables 7.1/7.2).") == (
        "Tables 7.1/7.2"
    )
    assert thesis_reference("Returns (mean over 5 seed(s); §5.6.2, Fig 5.6). Tested.") == (
        "§5.6.2, Fig 5.6"
    )
    assert thesis_reference("Baseline reaches -200 (mean over 5 seed(s)).") == "-"


def test_a_locked_run_folder_refuses_a_second_process(tmp_path):
    import subprocess
    import sys
    import time

    from frugalrl.runner import rundir

    root = tmp_path / "run"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time\n"
            "from pathlib import Path\n"
            "from frugalrl.runner.rundir import locked\n"
            f"with locked(Path({str(root)!r})):\n"
            "    print('held', flush=True)\n"
            "    time.sleep(60)\n",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        with pytest.raises(InputError, match=f"in use by process {holder.pid}"):
            run_experiment("_selftest", out=root, workers=1, progress=False)
        assert not (root / "config.json").exists()  # refused before writing anything
    finally:
        holder.kill()
        holder.wait()
    time.sleep(0.1)
    # The holder died without releasing: the kernel dropped its lock, nothing blocks.
    assert run_experiment("_selftest", out=root, workers=1, progress=False).exit_code == 0
    with rundir.locked(root):  # released after the run
        pass


def test_out_that_cannot_be_a_run_folder_is_refused_before_any_work(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="--out: .* is not a directory"):
        run_experiment("_selftest", out=tmp_path / "file", workers=1, progress=False)
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="not empty and is not a frugalrl run directory"):
        run_experiment("_selftest", out=tmp_path / "foreign", workers=1, progress=False)
    assert sorted(p.name for p in (tmp_path / "foreign").iterdir()) == ["notes.txt"]


def test_report_never_imports_a_module_named_by_a_run_folder(tmp_path, monkeypatch):
    import json
    import sys

    from frugalrl.runner import render

    root = tmp_path / "run"
    run_experiment("_selftest", out=root, workers=1, progress=False)
    header = read_json(root / "config.json")
    (tmp_path / "evil_module.py").write_text("raise SystemExit('imported!')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    header["experiment"], header["module"] = "not-registered", "evil_module"
    (root / "config.json").write_text(json.dumps(header))
    with pytest.raises(InputError, match="DIR: .*'not-registered', which is not a registered"):
        render(root)
    assert "evil_module" not in sys.modules


_INTERRUPTED = """
from pathlib import Path

from frugalrl.runner import _selftest as base
from frugalrl.runner.experiment import Experiment

def run_cell(config, cell, workdir):
    if cell.id in config.fail and Path(config.fail_flag).exists():
        raise KeyboardInterrupt  # the sitting is cut off here
    return base.run_cell(config, cell, workdir)

EXPERIMENT = Experiment("interrupted", "Cut off mid-way.", base.make_config, base.cells,
                        run_cell, base.claims, base.plots,
                        scales=("quick", "standard", "paper"))
"""


def test_a_sitting_cut_off_mid_way_still_records_its_cost_and_cells(tmp_path, monkeypatch):
    import textwrap

    from frugalrl.runner import registry as reg

    (tmp_path / "interrupted_toy.py").write_text(textwrap.dedent(_INTERRUPTED))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(reg, "_registry", dict(reg._registry))
    reg.register_experiment("interrupted", "interrupted_toy")
    root, flag = tmp_path / "run", tmp_path / "cut-off"
    flag.write_text("")
    overrides = {"fail": ["s0-seed2"], "fail_flag": str(flag)}
    kwargs = dict(scale="standard", out=root, workers=1, progress=False, overrides=overrides)
    with pytest.raises(KeyboardInterrupt):
        run_experiment("interrupted", **kwargs)
    (cut,) = provenance.read_sessions(root)
    assert cut["cells_run"] == 2 and cut["wall_s"] > 0 and cut["command"]
    # The next sitting (the same command) computes the other 8 and adds its own session.
    flag.unlink()
    run_experiment("interrupted", **kwargs)
    first, second = provenance.read_sessions(root)
    assert first == cut and second["cells_run"] == 8
    assert read_json(root / "result.json")["provenance"]["cells_run"] == 10


def test_headline_leads_with_the_deciding_interval_and_skips_set_up_entries():
    from frugalrl.runner.summary import headline

    evidence = {
        "n": 400,
        "seeds_cnn": 5,
        "va_cnn": 0.8123,
        "va_pixels": 0.91,
        "decided": True,
        "va_pixels_minus_cnn_ci_low": 0.05,
        "va_pixels_minus_cnn_ci_high": 0.13,
        "interval_seeds": 5,
        "mdl_cnn": 12.0,
    }
    assert headline(evidence, 3) == (
        "va_pixels_minus_cnn ∈ [0.05, 0.13]; va_cnn = 0.812; va_pixels = 0.91"
    )
    assert headline({"n": 3, "cells": 8}) == "-"
    assert headline({"spearman": 0.9}) == "spearman = 0.9"


def test_headline_prefers_the_interval_decide_wrote_over_an_earlier_one():
    from frugalrl.runner.summary import headline

    evidence = {
        "paper/coverage_mean": 0.67,
        "paper/coverage_ci_low": 0.54,  # describes a method, decides nothing
        "paper/coverage_ci_high": 0.80,
        "paper/seeds": 8,
        "fast/coverage_mean": 0.37,
        "fast_vs_paper_ci_low_ci_low": 0.2,  # the pair decide() wrote
        "fast_vs_paper_ci_low_ci_high": 0.56,
        "interval_seeds": 8,
    }
    assert headline(evidence, 3) == (
        "fast_vs_paper_ci_low ∈ [0.2, 0.56]; paper/coverage_mean = 0.67; fast/coverage_mean = 0.37"
    )


def test_decide_most_counts_the_parts_decided_each_way():
    high = [1.0, 1.1, 0.9, 1.05, 0.95]  # mean 1, interval well above 0
    low = [-1.0, -1.1, -0.9, -1.05, -0.95]
    wide = [-3.0, 3.0, -2.0, 2.5, 0.1]  # interval straddles 0

    def parts(*rows):
        return [evidence.part(f"p{i}", r, 0.0, above=True) for i, r in enumerate(rows)]

    decisive, why, _ = evidence.decide_most(parts(high, high, low), "tasks")
    assert decisive and why.startswith(
        "the 95% intervals of 2 of 3 tasks lie wholly on the claimed"
    )
    decisive, why, _ = evidence.decide_most(parts(high, low, low, wide), "tasks")
    assert decisive and "2 of 4 tasks lie wholly on the wrong side" in why
    assert "no majority is possible" in why
    decisive, why, _ = evidence.decide_most(parts(high, wide, low), "alphas")
    assert not decisive and why.startswith("1 of 3 alphas decided for, 1 against, 1 straddle")
    decisive, why, _ = evidence.decide_most(parts(high[:3], high[:3]), "tasks")
    assert not decisive and "fewer than 5" in why
    assert evidence.decide_most([], "tasks") == (False, "no tasks tested", {})
    assert evidence.decide_all([], "tasks") == (False, "no tasks tested", {})
