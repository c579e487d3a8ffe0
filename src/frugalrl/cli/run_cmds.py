"""``frugalrl list | run | reproduce | report``: the experiment runner's commands."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from frugalrl.runner import SCALES, ReproduceResult, RunResult
from frugalrl.runner.backends import BACKENDS


def _count(text: str) -> int:
    """argparse type: an integer >= 1 (the error names the option)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {value}")
    return value


def _add_backend_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scale", choices=SCALES, default="quick", help="preset size (default quick)")
    p.add_argument("--backend", choices=BACKENDS, default="local", help="where cells run")
    p.add_argument("--workers", type=_count, help="parallel workers (1 = sequential, in-process)")
    p.add_argument("--address", help="Ray cluster address (with --backend ray)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _summarise(result: RunResult) -> None:
    n_ok = sum(c.reproduced for c in result.claims)
    print(f"{result.experiment}: {n_ok} of {len(result.claims)} claims reproduced -> {result.path}")
    for c in result.claims:
        print(f"  {'REPRODUCED    ' if c.reproduced else 'NOT REPRODUCED'}  {c.id}")
    if result.failed:
        print(f"  {len(result.failed)} cell(s) failed: {', '.join(result.failed)}", file=sys.stderr)
    elif result.missing:
        print(f"  {len(result.missing)} cell(s) not run", file=sys.stderr)
    for stage in result.errors:
        print(f"  {stage} failed; see {result.path / 'report.md'}", file=sys.stderr)


def _summarise_any(result: RunResult | ReproduceResult) -> int:
    if isinstance(result, RunResult):
        _summarise(result)
        return result.exit_code
    for run in result.runs:
        _summarise(run)
    for name in result.errors:
        print(f"{name}: crashed; see {result.path / 'report.md'}", file=sys.stderr)
    print(f"combined report: {result.path / 'report.md'}")
    return result.exit_code


def _list(args: argparse.Namespace) -> int:
    from frugalrl.runner import list_experiments

    rows = list_experiments()
    width = max((len(r.name) for r in rows), default=0)
    for r in rows:
        text = r.summary if r.error is None else f"(cannot import {r.module}: {r.error})"
        print(f"{r.name:<{width}}  {text}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from frugalrl.runner import run_experiment

    result = run_experiment(
        args.name,
        scale=args.scale,
        seeds=args.seeds,
        out=args.out,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=not args.no_progress,
    )
    return _summarise_any(result)


def _reproduce(args: argparse.Namespace) -> int:
    from frugalrl.runner import reproduce

    result = reproduce(
        scale=args.scale,
        out=args.out,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=not args.no_progress,
    )
    return _summarise_any(result)


def _report(args: argparse.Namespace) -> int:
    if args.summary:
        from frugalrl.runner.registry import experiment_names
        from frugalrl.runner.summary import write_summary

        out = write_summary(args.dir, order=experiment_names(include_hidden=True))
        print(f"summary: {out}")
        return 0
    from frugalrl.runner import render

    return _summarise_any(render(args.dir))


def register(sub: argparse._SubParsersAction[Any]) -> None:
    """Add ``list``, ``run``, ``reproduce`` and ``report`` to ``sub``."""
    p = sub.add_parser("list", help="list the thesis experiments")
    p.set_defaults(func=_list)

    p = sub.add_parser("run", help="run one experiment and report its claims")
    p.add_argument("name", metavar="NAME", help="experiment name (see `frugalrl list`)")
    p.add_argument("--seeds", type=_count, help="number of seeds (default: the preset's)")
    p.add_argument("--out", help="run directory (default runs/NAME-SCALE); reruns resume")
    _add_backend_args(p)
    p.set_defaults(func=_run)

    p = sub.add_parser("reproduce", help="run every experiment; one combined report")
    p.add_argument("--out", help="folder (default runs/reproduce-SCALE)")
    _add_backend_args(p)
    p.set_defaults(func=_reproduce)

    p = sub.add_parser("report", help="re-render a run's report without rerunning")
    p.add_argument("dir", metavar="DIR", help="a run directory or a reproduce folder")
    p.add_argument(
        "--summary",
        action="store_true",
        help="write DIR/README.md: one table of every claim of every run below DIR",
    )
    p.set_defaults(func=_report)
