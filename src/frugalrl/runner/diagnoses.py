"""Diagnoses of a run's claims: what a person found after reading its result.

A claim's verdict is computed from the cells; why a claim did not reproduce (a bug, a
budget too small, a setting that departs from the thesis) is found afterwards, by
reading the cells. That reading lives beside the run, in ``DIR/diagnoses/<claim-id>.md``,
and the run's ``report.md`` (and a ``report --summary`` table) shows it under the claim.
It never changes a verdict: ``result.json`` holds only what was computed.
"""

from __future__ import annotations

import re
from pathlib import Path

DIAGNOSES_DIR = "diagnoses"
"""The folder of a run directory that holds one ``<claim-id>.md`` per diagnosed claim."""

_CLAIM_FILE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*\.md$")


def diagnosis_path(root: str | Path, claim_id: str) -> Path:
    """Where the diagnosis of ``claim_id`` of the run at ``root`` lives (``root="."``: the
    path relative to the run, as its report links it)."""
    return Path(root) / DIAGNOSES_DIR / f"{claim_id}.md"


def read_diagnoses(root: str | Path) -> dict[str, str]:
    """``claim id -> Markdown text`` of every diagnosis of the run at ``root``.

    Files that are not ``<claim-id>.md`` (editor backups, hidden files), empty files and
    unreadable ones are skipped (a report or summary never fails on a diagnosis); bytes
    that are not UTF-8 show as replacement characters. A folder without diagnoses gives
    ``{}``.
    """
    folder = Path(root) / DIAGNOSES_DIR
    if not folder.is_dir():
        return {}
    found: dict[str, str] = {}
    for path in sorted(folder.iterdir()):
        if not path.is_file() or not _CLAIM_FILE.match(path.name):
            continue
        try:
            text = path.read_text(encoding="utf-8", errors="replace").strip()
        except OSError:
            continue
        if text:
            found[path.name[: -len(".md")]] = text
    return found
