"""One table of every claim under a folder of runs: ``frugalrl report --summary DIR``.

Reads every run directory's ``result.json`` below ``DIR`` (run folders of any scale, and
the per-experiment folders inside ``reproduce`` folders) and writes ``DIR/README.md``:
one row per (experiment, claim) with the thesis reference, the verdict at each scale,
whether the largest run decides it and why, its headline numbers beside the thesis's,
and what each run cost. Nothing is rerun; the file is regenerated from the results.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from frugalrl.core.errors import InputError
from frugalrl.core.io import atomic_write_text, read_json
from frugalrl.runner.diagnoses import diagnosis_path, read_diagnoses
from frugalrl.runner.experiment import SCALES

SUMMARY_FILE = "README.md"
"""Where :func:`write_summary` writes the table."""

HEADLINE_NUMBERS = 4
"""Evidence entries shown per claim."""

_REF_WORDS = r"(?:Fig(?:ure)?s?|Tables?|App\.|§)"
_REF = re.compile(rf"^({_REF_WORDS}[^:]*?):")
_REF_IN_PARENS = re.compile(rf"(?:\(|;\s)({_REF_WORDS}[^();]*)\)")


@dataclass(frozen=True)
class RunRecord:
    """One run directory's ``result.json``, with where it lies.

    Attributes:
      path: the run directory, relative to the summarised folder.
      result: the parsed ``result.json``.
      diagnosed: the ids of the claims with a diagnosis in the run's
        :data:`~frugalrl.runner.diagnoses.DIAGNOSES_DIR`.
    """

    path: str
    result: Mapping[str, Any]
    diagnosed: frozenset[str] = frozenset()

    @property
    def experiment(self) -> str:
        """Registry name."""
        return str(self.result.get("experiment"))

    @property
    def scale(self) -> str:
        """The run's scale."""
        return str(self.result.get("scale"))


def find_runs(root: Path) -> list[RunRecord]:
    """Every run directory's result under ``root`` (combined reproduce results skipped).

    Unreadable or foreign ``result.json`` files are skipped: a summary never fails on a
    half-written folder.
    """
    runs: list[RunRecord] = []
    for path in sorted(root.rglob("result.json")):
        try:
            data = read_json(path)
        except (OSError, ValueError):
            continue
        if not isinstance(data, dict) or "claims" not in data or "experiment" not in data:
            continue
        rel = path.parent.relative_to(root).as_posix()
        runs.append(RunRecord(rel, data, frozenset(read_diagnoses(path.parent))))
    return runs


def thesis_reference(statement: str) -> str:
    """The figure/table/section a claim cites: the reference that opens its statement
    ("Fig 6.1: ..."), else the last one that closes a parenthesis ("... (§5.6.1, Fig 5.5).",
    "(... 5 seed(s); §5.6.2, Fig 5.6)"), else ``"-"``."""
    m = _REF.match(statement.strip())
    if m:
        return m.group(1).strip()
    cited = _REF_IN_PARENS.findall(statement)
    return cited[-1].strip() if cited else "-"


def _number(value: Any) -> str:
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int | float):
        return f"{value:.3g}"
    return str(value)


_BOOKKEEPING = re.compile(
    r"^([^/]+/)?(n|n_[a-z_]+|seeds|seeds_.+|cells|datasets|num_datasets|interval_seeds|data_.+|"
    r"never_found_counts_as|length)$"
)
"""Evidence entries that say how the run was set up, not what it measured (a ``name/``
prefix, as in ``deep_fast/seeds``, names the method or task they belong to)."""


def _intervals(scalars: Mapping[str, float]) -> list[str]:
    """The names of the ``<name>_ci_low`` / ``<name>_ci_high`` pairs, in evidence order."""
    return [
        k[: -len("_ci_low")]
        for k in scalars
        if k.endswith("_ci_low") and k[: -len("_low")] + "_high" in scalars
    ]


def _decided_intervals(scalars: Mapping[str, float]) -> list[str]:
    """The intervals :func:`frugalrl.runner.evidence.decide` wrote: the run of pairs right
    before its ``interval_seeds`` entry (empty when the evidence has none)."""
    keys = list(scalars)
    if "interval_seeds" not in keys:
        return []
    names: list[str] = []
    j = keys.index("interval_seeds") - 1
    while (
        j >= 1 and keys[j].endswith("_ci_high") and keys[j - 1] == keys[j][: -len("high")] + "low"
    ):
        names.insert(0, keys[j - 1][: -len("_ci_low")])
        j -= 2
    return names


def headline(evidence: Mapping[str, Any], n: int = HEADLINE_NUMBERS) -> str:
    """What a claim's run measured, in at most ``n`` entries: the 95% interval that decides
    it (``name in [low, high]``: the first that ``decide`` wrote, else the first in the
    evidence) and then its first measured scalars, leaving out set-up entries (seeds,
    sizes, cell counts)."""
    scalars = {
        k: v for k, v in evidence.items() if isinstance(v, int | float) and not isinstance(v, bool)
    }
    items: list[str] = []
    interval = (_decided_intervals(scalars) or _intervals(scalars))[:1]
    for name in interval:
        low, high = scalars[name + "_ci_low"], scalars[name + "_ci_high"]
        items.append(f"{name} ∈ [{_number(low)}, {_number(high)}]")
    items += [
        f"{k} = {_number(v)}"
        for k, v in scalars.items()
        if "_ci_" not in k and not _BOOKKEEPING.match(k)
    ]
    return "; ".join(items[:n]) or "-"


def _verdict(claim: Mapping[str, Any] | None, run: RunRecord | None = None) -> str:
    """The verdict, with a link to the claim's diagnosis when its run has one."""
    if claim is None:
        return "-"
    word = "reproduced" if claim.get("reproduced") else "**not reproduced**"
    if run is not None and claim.get("id") in run.diagnosed:
        word += f" ([diagnosis]({diagnosis_path(run.path, claim['id']).as_posix()}))"
    return word


def _duration(seconds: Any) -> str:
    if not isinstance(seconds, int | float):
        return "-"
    return f"{seconds / 3600:.2f} h" if seconds >= 3600 else f"{seconds / 60:.1f} min"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _by_scale(runs: Iterable[RunRecord]) -> dict[str, dict[str, RunRecord]]:
    """experiment -> scale -> the run (the most finished one when a scale appears twice)."""
    table: dict[str, dict[str, RunRecord]] = {}
    for r in runs:
        slot = table.setdefault(r.experiment, {})
        old = slot.get(r.scale)
        if old is None or r.result.get("cells_finished", 0) > old.result.get("cells_finished", 0):
            slot[r.scale] = r
    return table


def render_summary(runs: Sequence[RunRecord], order: Sequence[str] = ()) -> str:
    """The Markdown summary of ``runs``; experiments in ``order`` first, then the rest."""
    table = _by_scale(runs)
    rank = {n: i for i, n in enumerate(order)}
    names = sorted(table, key=lambda n: (rank.get(n, len(rank)), n))
    scales = [s for s in SCALES if any(s in table[n] for n in names)]
    lines = [
        "# Results",
        "",
        "Generated by `frugalrl report --summary` from the `result.json` of every run below "
        "this folder; do not edit by hand. A claim is *decisive* when its run is large "
        "enough to decide it (the 95% bootstrap interval over its seeds lies wholly on one "
        "side of the claim's threshold); quick runs are smoke tests and decide nothing. "
        "A verdict links to its *diagnosis* where one was written after reading the run "
        "(the run's `diagnoses/` folder); a diagnosis never changes a verdict.",
        "",
        "## Claims",
        "",
        "| experiment | claim | thesis | "
        + " | ".join(scales)
        + " | decisive | this run | the thesis |",
        "|---|---|---|" + "---|" * len(scales) + "---|---|---|",
    ]
    for name in names:
        per_scale = table[name]
        claim_ids: list[str] = []
        for s in scales:
            for c in per_scale[s].result["claims"] if s in per_scale else []:
                if c["id"] not in claim_ids:
                    claim_ids.append(c["id"])
        largest = next(s for s in reversed(SCALES) if s in per_scale)
        for cid in claim_ids:
            found = {
                s: next((c for c in per_scale[s].result["claims"] if c["id"] == cid), None)
                for s in scales
                if s in per_scale
            }
            main = found.get(largest) or next(c for c in found.values() if c is not None)
            decisive = "yes" if main.get("decisive") else "no"
            if main.get("why"):
                decisive += f" ({largest}: {main['why']})"
            lines.append(
                "| "
                + " | ".join(
                    _cell(x)
                    for x in (
                        f"`{name}`",
                        f"`{cid}`",
                        thesis_reference(str(main.get("statement", ""))),
                        *(_verdict(found.get(s), per_scale.get(s)) for s in scales),
                        decisive,
                        headline(main.get("evidence") or {}),
                        str(main.get("thesis") or "-"),
                    )
                )
                + " |"
            )
    lines += [
        "",
        "## Runs",
        "",
        "| run | scale | cells | claims reproduced | decisive | wall | CPU | commit | command |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name in names:
        for s in scales:
            r = table[name].get(s)
            if r is None:
                continue
            res, prov = r.result, r.result.get("provenance") or {}
            claims = res["claims"]
            commit = str(prov.get("commit") or "-")
            lines.append(
                "| "
                + " | ".join(
                    _cell(x)
                    for x in (
                        f"[{r.path}]({r.path}/report.md)",
                        s,
                        f"{res.get('cells_finished')} of {res.get('cells_total')}",
                        f"{sum(bool(c['reproduced']) for c in claims)} of {len(claims)}",
                        str(sum(bool(c.get("decisive")) for c in claims)),
                        _duration(prov.get("wall_s")),
                        _duration(prov.get("cpu_s")),
                        f"`{commit[:12]}`" if commit != "-" else "-",
                        f"`{prov.get('command')}`" if prov.get("command") else "-",
                    )
                )
                + " |"
            )
    lines.append("")
    return "\n".join(lines)


RERUN = """## Rerunning a row

The runs used the exact library versions in `constraints.txt` (beside this file):

```bash
pip install ".[all]" -c results/constraints.txt
frugalrl run NAME --scale standard --out results/NAME-standard
```

The second command is each run's own (the *command* column below). Rerun into the same
folder to continue an unfinished run: finished cells are skipped. Rerun into a new
folder to recompute a row from scratch: the same seeds, library versions, CPU and
number of usable cores (each run's report lists them) give the same numbers, bit for bit
(see docs/determinism.md for what a different core count or CPU changes).

A run folder here holds everything but `arrays.csv`, which repeats the cells' own
`metrics.json` in long form: `frugalrl report results/NAME-standard` writes it again.
"""
"""The preamble of a summary whose folder holds a ``constraints.txt``."""


def write_summary(path: str | Path, order: Sequence[str] = (), preamble: str | None = None) -> Path:
    """Write ``DIR/README.md`` from every run under ``DIR``; returns its path.

    Args:
      path: the folder of runs.
      order: experiment names to list first, in this order (e.g. the registry's).
      preamble: Markdown put between the title block and the tables; default
        :data:`RERUN` when ``DIR`` holds a ``constraints.txt``, else nothing.

    Raises:
      InputError: ``path`` is not a directory or holds no run (names ``DIR``).
    """
    root = Path(path)
    if not root.is_dir():
        raise InputError(f"DIR: {path} is not a directory")
    runs = find_runs(root)
    if not runs:
        raise InputError(f"DIR: {path} holds no run directory with a result.json")
    text = render_summary(runs, order)
    if preamble is None:
        preamble = RERUN if (root / "constraints.txt").is_file() else ""
    if preamble:
        head, sep, rest = text.partition("## Claims")
        text = head + preamble.rstrip() + "\n\n" + sep + rest
    out = root / SUMMARY_FILE
    atomic_write_text(out, text)
    return out
