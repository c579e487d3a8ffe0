"""``frugalrl evaluate-representation``: compare representations stored as ``.npy`` files.

Parsing and file handling only; the work is
:func:`frugalrl.represent.evaluate.evaluate_representations`. Writes ``comparison.json``,
``loss_data.png`` and ``table.md`` to ``--out`` (when given), the JSON also to ``--json``,
and prints the Table 4.1-style Markdown table.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl.cli import _args
from frugalrl.core.errors import InputError

MAX_WIDTH = 65_536
"""The widest probe layer accepted."""


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _load_npy(flag: str, path: str) -> np.ndarray:
    """Load a ``.npy`` file of real numbers; any failure is an InputError naming the flag.

    An ``.npz`` archive, a structured, string or object array and complex numbers (whose
    imaginary part a float conversion would drop) are refused; NaN/inf and shapes are
    checked by the library, which names the row.
    """
    try:
        arr = np.load(path, allow_pickle=False)
        if not isinstance(arr, np.ndarray):
            arr.close()
            raise ValueError("an .npz archive, not a single .npy array")
    except (OSError, ValueError, EOFError) as err:
        raise InputError(
            f"{flag}: cannot read {path!r} as a .npy array ({_one_line(err)})"
        ) from None
    if arr.dtype.kind == "c":
        raise InputError(f"{flag}: {path!r} holds complex numbers ({arr.dtype}); give real values")
    if arr.dtype.kind not in "biuf":
        raise InputError(f"{flag}: {path!r} holds {arr.dtype} values; give an array of numbers")
    return arr


def _int_list(flag: str, text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        values = [int(t) for t in text.replace(" ", "").split(",") if t]
    except ValueError:
        raise InputError(f"{flag}: expected comma-separated integers, got {text!r}") from None
    if not values:
        raise InputError(f"{flag}: expected at least one integer, got {text!r}")
    return values


def _eps(flag: str, values: list[str]) -> list[float] | str:
    if len(values) == 1 and values[0].lower() == "auto":
        return "auto"
    out = []
    for v in values:
        try:
            out.append(float(v))
        except ValueError:
            raise InputError(f"{flag}: expected numbers > 0 or 'auto', got {v!r}") from None
        if not np.isfinite(out[-1]) or out[-1] <= 0:
            raise InputError(f"{flag}: each tolerance must be a finite number > 0, got {v!r}")
    return out


def _names(flag: str, text: str | None, paths: list[str]) -> list[str]:
    if text is None:
        names = [Path(p).stem or f"rep{i}" for i, p in enumerate(paths)]
        seen: dict[str, int] = {}
        unique = []
        for name in names:  # two files with the same stem get #2, #3 ...
            seen[name] = seen.get(name, 0) + 1
            unique.append(name if seen[name] == 1 else f"{name}#{seen[name]}")
        return unique
    names = [t.strip() for t in text.split(",")]
    if len(names) != len(paths):
        raise InputError(f"{flag}: {len(names)} names for {len(paths)} --features files")
    if any(not n for n in names) or len(set(names)) != len(names):
        raise InputError(f"{flag}: names must be non-empty and distinct, got {text!r}")
    return names


def _check_classes(flag: str, labels: np.ndarray) -> None:
    if labels.ndim != 1 or not labels.size or not np.all(np.isfinite(labels)):
        return  # shapes and values: the library's checks name the row
    if np.any(labels != np.round(labels)):
        return
    if np.all(labels == labels.flat[0]):
        raise InputError(
            f"{flag}: all {labels.size} labels are class {labels.flat[0].item()!r}; "
            "classification needs at least two classes"
        )


def _check_rows(flag: str, arr: np.ndarray | None, of: str, labels: np.ndarray | None) -> None:
    """``arr`` (when given) has one row per label (the library would blame the labels)."""
    if arr is None or labels is None or arr.ndim < 1 or labels.ndim < 1:
        return
    if arr.shape[0] != labels.shape[0]:
        raise InputError(f"{flag}: has {arr.shape[0]} rows; {of} has {labels.shape[0]}")


def _handler(args: argparse.Namespace) -> int:
    from frugalrl.core.io import atomic_write_json, atomic_write_text
    from frugalrl.core.paths import check_output_dir, check_output_file
    from frugalrl.represent.evaluate import evaluate_representations
    from frugalrl.represent.probes import ProbeConfig

    # the outputs are checked before any probe is trained: a result is never lost
    if args.out is not None:
        check_output_dir(args.out, "--out")
    if args.json is not None:
        check_output_file(args.json, "--json")
    names = _names("--names", args.names, args.features)
    eps = _eps("--eps", args.eps)
    sizes = _int_list("--sizes", args.sizes)
    at = _int_list("--at", args.at)
    hidden = _int_list("--hidden", args.hidden)
    if args.seeds < 1:
        raise InputError(f"--seeds: must be at least 1, got {args.seeds}")
    overrides: dict[str, Any] = {}
    if args.steps is not None:
        if args.steps < 1:
            raise InputError(f"--steps: must be at least 1, got {args.steps}")
        overrides["steps"] = args.steps
    if hidden is not None:
        if any(h < 1 or h > MAX_WIDTH for h in hidden):
            raise InputError(f"--hidden: widths must lie in [1, {MAX_WIDTH}], got {args.hidden!r}")
        overrides["hidden"] = tuple(hidden)
    try:
        config = dataclasses.replace(ProbeConfig(), **overrides)
    except (InputError, ValueError, TypeError) as err:
        raise InputError(f"--steps/--hidden: {_one_line(err)}") from None

    features = {
        name: _load_npy("--features", path) for name, path in zip(names, args.features, strict=True)
    }
    labels = _load_npy("--labels", args.labels)
    if args.task == "classification":
        _check_classes("--labels", labels)
    raw = _load_npy("--raw", args.raw) if args.raw is not None else None
    val_features = args.val_features or []
    if bool(val_features) != (args.val_labels is not None):
        raise InputError("--val-features/--val-labels: give both or neither")
    if val_features and len(val_features) != len(args.features):
        raise InputError(
            f"--val-features: {len(val_features)} files for {len(args.features)} --features files"
        )
    val_reps = (
        {
            name: _load_npy("--val-features", path)
            for name, path in zip(names, val_features, strict=True)
        }
        if val_features
        else None
    )
    val_labels = _load_npy("--val-labels", args.val_labels) if val_features else None
    if args.val_raw is not None and args.raw is None:
        raise InputError("--val-raw: needs --raw")
    val_raw = _load_npy("--val-raw", args.val_raw) if args.val_raw is not None else None
    _check_rows("--raw", raw, "--labels", labels)
    _check_rows("--val-raw", val_raw, "--val-labels", val_labels)
    if raw is not None and val_features and val_raw is None and eps == "auto":
        raise InputError(
            "--val-raw: required with --raw and --val-features for --eps auto (the "
            "validation features of --raw)"
        )

    comparison = evaluate_representations(
        features,
        labels,
        task=args.task,
        eps=eps,
        raw=raw,
        at=at,
        sizes=sizes,
        seeds=args.seeds,
        config=config,
        metric=args.metric,
        seed=args.seed,
        val_fraction=args.val_fraction,
        val_labels=val_labels,
        val_representations=val_reps,
        val_raw=val_raw,
        n_boot=args.n_boot,
        progress=not args.quiet,
        convention=args.convention,
        whiten=args.whiten,
    )
    table = comparison.markdown_table()
    if args.out is not None:
        out = Path(args.out)
        atomic_write_json(out / "comparison.json", comparison.to_json())
        comparison.plot(out / "loss_data.png")
        atomic_write_text(out / "table.md", table)
    if args.json is not None:
        atomic_write_json(args.json, comparison.to_json())
    print(table, end="")
    if args.out is not None:
        print(f"\nwrote {os.path.join(args.out, 'comparison.json')}, loss_data.png, table.md")
    return 0


def register(sub: argparse._SubParsersAction[Any]) -> None:
    """Add the ``evaluate-representation`` subcommand to ``sub``."""
    p = sub.add_parser(
        "evaluate-representation",
        help="compare representations with loss-data curves (VA, MDL, SDL, eSC)",
        description=(
            "Train probes at a grid of evaluation-set sizes on each representation and report "
            "VA, MI, MDL, SDL and eSC (thesis ch. 4) with bootstrap intervals over seeds."
        ),
    )
    p.add_argument(
        "--features",
        action="append",
        required=True,
        metavar="FILE.npy",
        help="(N, D) features of one representation; repeat for several",
    )
    p.add_argument(
        "--names",
        default=None,
        metavar="A,B",
        help="comma-separated names, one per --features (default: file names)",
    )
    p.add_argument(
        "--labels",
        required=True,
        metavar="FILE.npy",
        help="(N,) class labels or (N,)/(N, T) regression targets",
    )
    p.add_argument(
        "--val-features",
        action="append",
        default=None,
        metavar="FILE.npy",
        help="explicit validation features, one per --features in the same order",
    )
    p.add_argument(
        "--val-labels",
        default=None,
        metavar="FILE.npy",
        help="labels of the explicit validation set (with --val-features)",
    )
    p.add_argument(
        "--val-raw",
        default=None,
        metavar="FILE.npy",
        help="validation features of --raw when an explicit validation set is given",
    )
    p.add_argument("--task", choices=("classification", "regression"), default="classification")
    p.add_argument(
        "--eps",
        nargs="+",
        default=["auto"],
        metavar="EPS",
        help="loss tolerances for SDL/eSC, or 'auto': loss of a 2x1024 probe on the "
        "raw data (default auto)",
    )
    p.add_argument(
        "--raw",
        default=None,
        metavar="RAW.npy",
        help="raw representation for --eps auto (default: the first --features)",
    )
    p.add_argument(
        "--metric",
        default="nll",
        choices=("nll", "error", "mse"),
        help="loss the measures use (MDL/SDL need nll; default nll)",
    )
    p.add_argument(
        "--sizes",
        default=None,
        metavar="N1,N2,...",
        help="evaluation-set sizes (default: 10 log-spaced sizes up to the train size)",
    )
    p.add_argument(
        "--at",
        default=None,
        metavar="N1,N2",
        help="grid sizes to report measures at (default: smallest and largest)",
    )
    p.add_argument(
        "--seeds",
        type=_args.int_range(1, _args.MAX_SEEDS),
        default=5,
        help="probes per size (default 5)",
    )
    p.add_argument(
        "--steps", type=_args.int_range(1), default=None, help="probe updates (default 4000)"
    )
    p.add_argument(
        "--hidden", default=None, metavar="W1,W2", help="probe hidden widths (default 512,512)"
    )
    p.add_argument(
        "--seed", type=_args.seed, default=0, help="seed of the split, subsets and probes"
    )
    p.add_argument(
        "--val-fraction", type=float, default=0.2, help="held-out fraction (default 0.2)"
    )
    p.add_argument(
        "--n-boot",
        type=_args.int_range(1, 1_000_000),
        default=1000,
        help="bootstrap resamples (default 1000)",
    )
    p.add_argument(
        "--convention",
        choices=("left", "right"),
        default="left",
        help="Riemann sum of MDL/SDL: left (App. 4.A's text, first block at the uniform "
        "code; default) or right (the authors' reprieve code, behind Table 4.1)",
    )
    p.add_argument(
        "--whiten",
        choices=("per_feature", "global", "none"),
        default="per_feature",
        help="feature normalisation with training statistics: per_feature (default), "
        "global (one scalar mean/std, as reprieve) or none",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="write comparison.json, loss_data.png and table.md here",
    )
    p.add_argument("--json", default=None, metavar="PATH", help="also write the JSON here")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_handler)
