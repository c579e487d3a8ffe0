"""Claims, plots, ``result.json`` and ``report.md`` of a run, computed from finished cells.

Nothing here reruns a cell: every output is a function of the cells' ``metrics.json``,
so ``frugalrl report DIR`` can re-render a run (or a ``reproduce`` folder) at any time.
A claims or plots function that raises is recorded as an error of the run instead of
losing the run's other outputs.
"""

from __future__ import annotations

import json
import os
import shutil
import traceback
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from frugalrl.core.io import atomic_write_bytes, atomic_write_text, to_jsonable
from frugalrl.runner.diagnoses import diagnosis_path
from frugalrl.runner.experiment import SCALE_DECISIVE_DEFAULT, Claim, Experiment, Metrics


def claim_dict(claim: Claim, scale: str = "quick") -> dict[str, Any]:
    """The ``result.json`` form of a claim.

    ``{"id", "statement", "reproduced", "decisive", "why", "thesis", "evidence"}``; a
    claim that leaves ``decisive`` unset gets the scale's default (quick: not decisive).
    """
    default_decisive, default_why = SCALE_DECISIVE_DEFAULT.get(
        scale, (False, "the experiment did not assess whether this run can decide it")
    )
    decisive = default_decisive if claim.decisive is None else bool(claim.decisive)
    why = str(claim.why) if claim.why else default_why
    if scale == "quick":  # a smoke test decides nothing, whatever its intervals say
        decisive, why = default_decisive, default_why
    return {
        "id": str(claim.id),
        "statement": str(claim.statement),
        "reproduced": bool(claim.reproduced),
        "decisive": decisive,
        "why": why,
        "thesis": str(claim.thesis),
        "evidence": {str(k): to_jsonable(v) for k, v in dict(claim.evidence).items()},
    }


def compute_claims(
    experiment: Experiment, config: Any, metrics: dict[str, Metrics]
) -> tuple[list[Claim], str | None]:
    """Run the experiment's claims on the finished cells; ``(claims, traceback or None)``."""
    try:
        claims = list(experiment.claims(config, metrics))
        for c in claims:
            if not isinstance(c, Claim):
                raise TypeError(f"claims must return Claim objects, got {type(c).__name__}")
        return claims, None
    except Exception:  # recorded as an error of the run
        return [], traceback.format_exc()


def make_plots(
    experiment: Experiment, config: Any, metrics: dict[str, Metrics], root: Path
) -> tuple[list[str], str | None]:
    """Draw the experiment's plots into ``root/plots`` atomically.

    The experiment draws into a hidden scratch folder; each PNG is then renamed into
    ``plots/`` so a crash mid-plot never leaves a torn image.

    Returns:
      (paths relative to ``root``, traceback or ``None``).
    """
    plots_dir = root / "plots"
    scratch = root / f".plots-{uuid.uuid4().hex[:8]}.tmp"
    scratch.mkdir(parents=True)
    written: list[str] = []
    try:
        paths = experiment.plots(config, metrics, scratch)
        plots_dir.mkdir(exist_ok=True)
        for p in paths:
            p = Path(p)
            try:
                rel = p.resolve().relative_to(scratch.resolve())
            except ValueError:  # drawn somewhere else: copy it in
                rel = Path(p.name)
                atomic_write_bytes(plots_dir / rel, p.read_bytes())
            else:
                (plots_dir / rel).parent.mkdir(parents=True, exist_ok=True)
                os.replace(p, plots_dir / rel)
            written.append((Path("plots") / rel).as_posix())
        return written, None
    except Exception:  # recorded as an error of the run
        return written, traceback.format_exc()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def result_dict(
    header: Mapping[str, Any],
    claims: Sequence[Claim],
    failed: Sequence[str],
    missing: Sequence[str],
    errors: Mapping[str, str],
    finished: int,
) -> dict[str, Any]:
    """The content of ``result.json``."""
    return {
        "experiment": header["experiment"],
        "scale": header["scale"],
        "claims": [claim_dict(c, str(header["scale"])) for c in claims],
        "version": header.get("version"),
        "cells_total": len(header["cells"]),
        "cells_finished": finished,
        "failed_cells": list(failed),
        "missing_cells": list(missing),
        "errors": dict(errors),
    }


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, int | str) or value is None:
        return str(value)
    return json.dumps(to_jsonable(value))


def _last_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1].strip() if lines else "(no message)"


def _verdict(reproduced: bool) -> str:
    return "REPRODUCED" if reproduced else "NOT REPRODUCED"


def _decisive(claim: Mapping[str, Any]) -> str:
    """``"Decisive: yes -- why"`` (results written before the flag existed read "unknown")."""
    flag = claim.get("decisive")
    word = "unknown" if flag is None else ("yes" if flag else "no")
    why = claim.get("why") or ""
    return f"Decisive: {word}" + (f" — {why}" if why else "")


def _provenance_rows(prov: Mapping[str, Any]) -> list[str]:
    if not prov.get("sessions"):
        return []
    libs = prov.get("libraries") or {}
    features = prov.get("cpu_features") or []
    settings = prov.get("numeric_env") or {}
    mixed = prov.get("mixed") or []
    machine = f"{prov.get('cpu_model')}, {prov.get('usable_cores')} usable cores"
    return [
        f"| commit | `{prov.get('commit')}` |",
        f"| command | `{prov.get('command')}` |",
        f"| sessions | {prov.get('sessions')} (first {prov.get('first_started')}) |",
        f"| wall / CPU | {_duration(prov.get('wall_s'))} / {_duration(prov.get('cpu_s'))} |",
        f"| machine | {machine}" + (f" ({' '.join(features)})" if features else "") + " |",
        "| libraries | " + ", ".join(f"{k} {v}" for k, v in libs.items() if v) + " |",
        *(
            ["| XLA/JAX settings | " + ", ".join(f"`{k}={v}`" for k, v in settings.items()) + " |"]
            if settings
            else []
        ),
        *([f"| sessions differ in | {', '.join(mixed)} |"] if mixed else []),
    ]


def _duration(seconds: Any) -> str:
    if not isinstance(seconds, int | float):
        return "-"
    s = float(seconds)
    return f"{s / 3600:.2f} h" if s >= 3600 else f"{s / 60:.1f} min"


def render_report(
    header: Mapping[str, Any],
    summary: str,
    result: Mapping[str, Any],
    plots: Sequence[str],
    cell_errors: Mapping[str, str],
    diagnoses: Mapping[str, str] | None = None,
) -> str:
    """The Markdown report of one run.

    Args:
      header: the run's ``config.json``.
      summary: the experiment's one-line summary.
      result: the run's ``result.json`` content.
      plots: PNG paths relative to the run directory.
      cell_errors: failed cell id -> traceback.
      diagnoses: claim id -> Markdown written after the run
        (:func:`frugalrl.runner.diagnoses.read_diagnoses`), shown under its claim; one
        whose id no claim has is listed at the end, so a misnamed file is seen.
    """
    diagnoses = dict(diagnoses or {})
    claims = result["claims"]
    n_ok = sum(c["reproduced"] for c in claims)
    lines = [
        f"# {header['experiment']} ({header['scale']} scale)",
        "",
        summary,
        "",
        "| run | |",
        "|---|---|",
        f"| experiment | `{header['experiment']}` |",
        f"| scale | {header['scale']} |",
        f"| seeds | {header.get('seeds')} |",
        f"| cells finished | {result['cells_finished']} of {result['cells_total']} |",
        f"| backend | {header.get('backend')} |",
        f"| frugalrl | {header.get('version')} |",
        *_provenance_rows(result.get("provenance") or {}),
        "",
        "<details><summary>Resolved config</summary>",
        "",
        "| field | value |",
        "|---|---|",
        *(f"| {k} | `{json.dumps(v)}` |" for k, v in header["config"].items()),
        "",
        "</details>",
        "",
        f"## Claims: {n_ok} of {len(claims)} reproduced",
        "",
    ]
    if not claims:
        lines += ["No claims were computed.", ""]
    for c in claims:
        lines += [f"### {c['id']}: {_verdict(c['reproduced'])}", "", c["statement"], ""]
        lines += [f"*{_decisive(c)}*", ""]
        if c.get("thesis"):
            lines += [f"Thesis: {c['thesis']}", ""]
        if c["evidence"]:
            lines += ["| evidence | value |", "|---|---|"]
            lines += [f"| {k} | {_fmt(v)} |" for k, v in c["evidence"].items()]
            lines.append("")
        if c["id"] in diagnoses:
            where = diagnosis_path(".", c["id"]).as_posix()
            lines += [f"**Diagnosis** (written after the run, `{where}`):", ""]
            lines += [diagnoses.pop(c["id"]), ""]
    if diagnoses:
        lines += [f"## Diagnoses of no claim of this run ({len(diagnoses)})", ""]
        lines += [f"- `{diagnosis_path('.', cid).as_posix()}`" for cid in diagnoses]
        lines.append("")
    if plots:
        lines += ["## Plots", ""]
        lines += [f"![{Path(p).stem}]({p})" for p in plots]
        lines.append("")
    if cell_errors:
        lines += [f"## Failed cells ({len(cell_errors)})", ""]
        lines += [
            f"- `{cid}`: {_last_line(tb)} ([traceback](cells/{cid}/error.txt))"
            for cid, tb in cell_errors.items()
        ]
        lines.append("")
    not_run = [c for c in result["missing_cells"] if c not in cell_errors]
    if not_run:
        lines += [f"## Cells not run ({len(not_run)})", "", ", ".join(f"`{c}`" for c in not_run)]
        lines.append("")
    if result["errors"]:
        lines += ["## Errors", ""]
        for stage, tb in result["errors"].items():
            lines += [f"{stage} failed:", "", "```", tb.rstrip(), "```", ""]
    return "\n".join(lines)


def write_run_outputs(root: Path, result: Mapping[str, Any], report: str) -> None:
    """Write ``result.json`` and ``report.md`` atomically."""
    atomic_write_text(root / "result.json", json.dumps(to_jsonable(result), indent=2) + "\n")
    atomic_write_text(root / "report.md", report)


def render_combined(
    scale: str,
    results: Sequence[Mapping[str, Any]],
    dirs: Sequence[str],
    errors: Mapping[str, str],
    skipped: Sequence[str] = (),
) -> str:
    """The Markdown report of ``frugalrl reproduce``.

    One table of experiments, then the claims in two parts: the *evidence* (claims the
    run was large enough to decide) first, the *smoke checks* (not decisive) after.

    Args:
      scale: the scale every experiment ran at.
      results: each experiment's ``result.json`` content.
      dirs: each experiment's run directory, relative to the combined report.
      errors: experiments that crashed before producing a result -> traceback.
      skipped: experiments that define no config at this scale.
    """
    lines = [
        f"# frugalrl reproduce ({scale} scale)",
        "",
        "| experiment | claims reproduced | decisive | failed cells | report |",
        "|---|---|---|---|---|",
    ]
    for r, d in zip(results, dirs, strict=True):
        n_ok = sum(c["reproduced"] for c in r["claims"])
        n_dec = sum(bool(c.get("decisive")) for c in r["claims"])
        lines.append(
            f"| `{r['experiment']}` | {n_ok} of {len(r['claims'])} | {n_dec} "
            f"| {len(r.get('failed_cells', []))} | [{d}/report.md]({d}/report.md) |"
        )
    for name in errors:
        lines.append(f"| `{name}` | crashed | - | - | - |")
    for name in skipped:
        lines.append(f"| `{name}` | no {scale} config | - | - | - |")
    lines.append("")
    for title, want in (("Evidence (decisive claims)", True), ("Smoke checks", False)):
        part = [
            (r["experiment"], c)
            for r in results
            for c in r["claims"]
            if bool(c.get("decisive")) == want
        ]
        lines += [f"## {title}: {sum(c['reproduced'] for _, c in part)} of {len(part)}", ""]
        if not part:
            lines += ["None.", ""]
        lines += [
            f"- `{name}` **{_verdict(c['reproduced'])}** {c['statement']}" for name, c in part
        ]
        lines.append("")
    for name, tb in errors.items():
        lines += [f"## {name}: crashed", "", "```", tb.rstrip(), "```", ""]
    return "\n".join(lines)
