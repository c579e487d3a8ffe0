"""``frugalrl list | run | reproduce | report``: the experiment runner's commands."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from frugalrl.cli import _args
from frugalrl.core.errors import InputError
from frugalrl.runner import SCALES, ReproduceResult, RunResult
from frugalrl.runner.backends import BACKENDS


def _add_backend_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scale", choices=SCALES, default="quick", help="preset size (default quick)")
    p.add_argument("--backend", choices=BACKENDS, default="local", help="where cells run")
    p.add_argument(
        "--workers",
        type=_args.int_range(1, 1024),
        help="parallel workers (1 = sequential, in-process)",
    )
    p.add_argument("--address", type=_args.text, help="Ray cluster address (with --backend ray)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _summarise(result: RunResult) -> None:
    for path in result.set_aside:
        print(
            f"{path.parent.name}: metrics.json was damaged; set aside as {path.name} and the "
            "cell ran again",
            file=sys.stderr,
        )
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


def _damaged_cells(root: Path) -> list[Path]:
    """The cells' ``metrics.json`` files under ``root`` (a run or reproduce folder) that
    are not a readable JSON object (``frugalrl run`` sets such a file aside and runs its
    cell again: :func:`frugalrl.runner.rundir.set_aside_damaged`)."""
    from frugalrl.runner import rundir

    bad = []
    for pattern in ("cells/*/", "*/cells/*/"):
        for path in sorted(root.glob(pattern + rundir.METRICS_FILE)):
            run = path.parent.parent.parent
            if rundir.damaged_cells(run, [path.parent.name]):
                bad.append(path)
    return bad


def _config_overrides(name: str, scale: str, items: list[str]) -> dict[str, Any] | None:
    """``--set KEY=VALUE`` items checked against the experiment config's field types
    (the run records them, so a rerun into the same folder needs the same ``--set``)."""
    if not items:
        return None
    from frugalrl.loop.overrides import apply_overrides, parse_overrides
    from frugalrl.runner import get_experiment
    from frugalrl.runner.run import check_scale

    experiment = get_experiment(name)
    check_scale(experiment, scale)
    parsed = parse_overrides(items)
    typed = apply_overrides(experiment.make_config(scale), parsed, name)
    return {key: getattr(typed, key) for key in parsed}


def _run(args: argparse.Namespace) -> int:
    from frugalrl.core.paths import check_output_dir
    from frugalrl.runner import run_experiment

    out = Path(args.out) if args.out is not None else Path("runs") / f"{args.name}-{args.scale}"
    check_output_dir(out, "--out")
    overrides = _config_overrides(args.name, args.scale, args.set or [])
    result = run_experiment(
        args.name,
        scale=args.scale,
        seeds=args.seeds,
        out=args.out,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=not args.no_progress,
        seed_group=args.seed_group,
        overrides=overrides,
    )
    return _summarise_any(result)


def _reproduce(args: argparse.Namespace) -> int:
    from frugalrl.core.paths import check_output_dir
    from frugalrl.runner import reproduce

    check_output_dir(args.out or Path("runs") / f"reproduce-{args.scale}", "--out")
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
    from frugalrl.core.paths import check_output_dir

    if not Path(args.dir).is_dir():
        raise InputError(f"DIR: {args.dir} is not a directory")
    check_output_dir(args.dir, "DIR")  # the report is written into it
    config = Path(args.dir) / "config.json"
    if config.is_file():
        from frugalrl.core.errors import DamagedFileError
        from frugalrl.core.io import read_json

        try:
            read_json(config)
        except DamagedFileError as err:
            raise InputError(f"DIR: {config} is damaged ({err.detail})") from None
    damaged = _damaged_cells(Path(args.dir))
    if damaged:
        more = f" (and {len(damaged) - 1} more)" if len(damaged) > 1 else ""
        raise InputError(
            f"DIR: {damaged[0]} is damaged (not a readable JSON object){more}; rerun "
            "`frugalrl run` with this --out to compute that cell again"
        )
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
    p.add_argument(
        "name", metavar="NAME", type=_args.text, help="experiment name (see `frugalrl list`)"
    )
    p.add_argument(
        "--seeds",
        type=_args.int_range(1, _args.MAX_SEEDS),
        help=f"number of seeds, at most {_args.MAX_SEEDS} (default: the preset's)",
    )
    p.add_argument("--out", help="run directory (default runs/NAME-SCALE); reruns resume")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="replace one field of the experiment's config at this scale, e.g. "
        "--set steps=5000 --set eval_episodes=3 (repeatable; VALUE is JSON where it "
        "parses, else text; recorded in the run, so a rerun into --out needs the same)",
    )
    p.add_argument(
        "--seed-group",
        type=_args.int_range(1, 64),
        default=1,
        metavar="N",
        help="train up to N cells that differ only by seed in one process, in lock-step, "
        "where the experiment supports it (same numbers; default 1: one cell at a time)",
    )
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
