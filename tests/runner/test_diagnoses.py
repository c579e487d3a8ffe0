"""Diagnoses written after a run: shown in its report and the summary, never in its result."""

from __future__ import annotations

from frugalrl.core.io import read_json
from frugalrl.runner import run_experiment
from frugalrl.runner.diagnoses import diagnosis_path, read_diagnoses
from frugalrl.runner.run import render_run
from frugalrl.runner.summary import write_summary


def test_read_diagnoses_keeps_claim_files_and_skips_the_rest(tmp_path):
    assert read_diagnoses(tmp_path) == {}
    folder = tmp_path / "diagnoses"
    folder.mkdir()
    (folder / "fast-keeps-coverage.md").write_text("Half the seeds stay at the start.\n")
    (folder / "empty.md").write_text("  \n")
    (folder / ".hidden.md").write_text("editor state")
    (folder / "notes.txt").write_text("not a diagnosis")
    (folder / "sub.md").mkdir()
    (folder / "latin1.md").write_bytes(b"caf\xe9")
    assert read_diagnoses(tmp_path) == {
        "fast-keeps-coverage": "Half the seeds stay at the start.",
        "latin1": "caf\ufffd",  # not UTF-8: shown, never a crash
    }
    assert diagnosis_path(tmp_path, "x") == folder / "x.md"


def test_a_diagnosis_shows_under_its_claim_and_links_from_the_summary(tmp_path):
    root = tmp_path / "standard"
    run_experiment("_selftest", scale="standard", out=root, workers=1, progress=False)
    before = read_json(root / "result.json")["claims"]
    diagnosis_path(root, "positive").parent.mkdir()
    diagnosis_path(root, "positive").write_text("Read from the cells: every mean is 1.5.\n")
    diagnosis_path(root, "no-such-claim").write_text("A misnamed file.\n")

    render_run(root)

    report = (root / "report.md").read_text()
    claim_at = report.index("### positive")
    shown_at = report.index("**Diagnosis** (written after the run, `diagnoses/positive.md`)")
    assert claim_at < shown_at < report.index("### complete-and-increasing")
    assert "Read from the cells: every mean is 1.5." in report
    assert "## Diagnoses of no claim of this run (1)" in report
    assert "`diagnoses/no-such-claim.md`" in report
    # The verdicts and evidence are what the cells computed, diagnosis or not.
    assert read_json(root / "result.json")["claims"] == before

    rows = write_summary(tmp_path).read_text().splitlines()
    positive = next(r for r in rows if r.startswith("| `_selftest` | `positive` |"))
    assert "([diagnosis](standard/diagnoses/positive.md))" in positive
    other = next(r for r in rows if r.startswith("| `_selftest` | `complete-and-increasing` |"))
    assert "diagnosis" not in other
