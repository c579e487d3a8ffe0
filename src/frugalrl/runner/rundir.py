"""The run directory: what a run writes, and how a rerun finds what is already done.

Layout (every file written atomically, so an interrupted run never tears one)::

    DIR/config.json              resolved config, version, scale, seeds, backend, cells
    DIR/cells/<id>/metrics.json  a finished cell (its presence = done; reruns skip it;
                                 a damaged one is renamed metrics.json.damaged and the
                                 cell runs again: set_aside_damaged)
    DIR/cells/<id>/error.txt     the traceback of a failed cell
    DIR/cells/<id>/...           the cell's own artifacts (its ``workdir``)
    DIR/cells/_shared/...        what the cells of one run compute once and share
                                 (:func:`shared_dir`; e.g. a representation trained once)
    DIR/metrics.csv              one row per finished cell: cell, seed, params, scalar metrics
    DIR/arrays.csv               list-valued metrics in long format: cell, key, index, value
    DIR/result.json, report.md, plots/*.png   written by :mod:`frugalrl.runner.report`
    DIR/sessions.json            one entry per invocation that computed cells
    DIR/.lock                    held (``flock``) by the process running cells here

A run killed at any moment is finished by rerunning it: ``config.json`` is written first
(a folder holding only what a kill before it leaves is reused: :func:`is_leftover`), and
the temporary files of interrupted writes are removed under the lock
(:func:`clean_leftovers`).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import fcntl
import io
import json
import math
import os
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from frugalrl._version import __version__
from frugalrl.core.errors import DamagedFileError, InputError
from frugalrl.core.io import atomic_write_json, atomic_write_text, read_json, to_jsonable
from frugalrl.core.paths import WRITE_CHECK_PREFIX, check_output_dir
from frugalrl.runner.experiment import Cell, Metrics

CONFIG_FILE = "config.json"
METRICS_FILE = "metrics.json"
SHARED_DIR = "_shared"
ERROR_FILE = "error.txt"
LOCK_FILE = ".lock"
"""The advisory lock of a run directory (:func:`locked`)."""
DAMAGED_SUFFIX = ".damaged"
"""A cell's unreadable ``metrics.json`` is renamed with this suffix (:func:`set_aside_damaged`)."""
_SAFE_ID = re.compile(r"^[A-Za-z0-9_=+,@-][A-Za-z0-9._=+,@-]*$")
_COMPARED = ("experiment", "scale", "config")


def check_cells(cells: Sequence[Cell]) -> None:
    """Cell ids must be unique and filesystem-safe (an experiment-definition bug otherwise)."""
    seen: set[str] = set()
    for cell in cells:
        if not _SAFE_ID.match(cell.id):
            raise ValueError(f"cell id {cell.id!r} is not filesystem-safe ([A-Za-z0-9._=+,@-])")
        if cell.id in seen:
            raise ValueError(f"duplicate cell id {cell.id!r}")
        if cell.id == SHARED_DIR:
            raise ValueError(f"cell id {SHARED_DIR!r} is reserved for the run's shared folder")
        seen.add(cell.id)


def cell_dir(root: Path, cell_id: str) -> Path:
    """The folder of one cell (its ``workdir``)."""
    return root / "cells" / cell_id


def shared_dir(workdir: str | Path) -> Path:
    """The folder the cells of one run share, next to their ``workdir`` folders (created).

    For intermediate artifacts that several cells need and that are deterministic given
    their inputs (a representation trained once per run, say): key file names by those
    inputs and guard their creation with :func:`frugalrl.core.io.exclusive_lock`, so
    parallel workers take turns instead of computing the same thing twice.
    """
    path = Path(workdir).parent / SHARED_DIR
    path.mkdir(parents=True, exist_ok=True)
    return path


def config_dict(config: Any) -> dict[str, Any]:
    """The JSON form of a frozen-dataclass config."""
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise TypeError(f"make_config must return a dataclass instance, got {type(config)}")
    return to_jsonable(dataclasses.asdict(config))


def make_header(
    *,
    experiment: str,
    module: str,
    scale: str,
    config: Any,
    overrides: Mapping[str, Any],
    backend: str,
    cells: Sequence[Cell],
) -> dict[str, Any]:
    """The content of ``config.json`` for a run."""
    return {
        "experiment": experiment,
        "module": module,
        "version": __version__,
        "scale": scale,
        "seeds": getattr(config, "seeds", None),
        "backend": backend,
        "overrides": to_jsonable(dict(overrides)),
        "config": config_dict(config),
        "cells": [
            {"id": c.id, "seed": c.seed, "params": to_jsonable(dict(c.params))} for c in cells
        ],
    }


def read_header(root: Path, arg: str = "DIR") -> dict[str, Any]:
    """Read ``config.json`` of a run directory.

    Raises:
      InputError: ``root`` is not a run directory (the message names ``arg``).
    """
    path = root / CONFIG_FILE
    if not path.is_file():
        raise InputError(f"{arg}: {root} is not a frugalrl run directory (no {CONFIG_FILE})")
    try:
        header = read_json(path)
    except (OSError, ValueError) as err:
        raise InputError(f"{arg}: {path} is unreadable: {err}") from None
    if not isinstance(header, dict) or not all(k in header for k in (*_COMPARED, "cells")):
        raise InputError(f"{arg}: {path} is not a frugalrl run config")
    return header


def is_leftover(path: Path, marker: str = CONFIG_FILE) -> bool:
    """Whether ``path`` (an entry of a folder without ``marker``) is what a run killed
    before writing ``marker`` leaves: the lock, ``marker``'s temporary file, the output
    write-check folder, or an empty ``cells/``."""
    name = path.name
    if name == LOCK_FILE or name.startswith(WRITE_CHECK_PREFIX):
        return True
    if name.startswith(f".{marker}.") and name.endswith(".tmp"):
        return True
    return name == "cells" and path.is_dir() and not any(path.iterdir())


def is_foreign(root: Path, marker: str = CONFIG_FILE) -> bool:
    """Whether ``root`` is an existing folder without ``marker`` that holds anything
    other than :func:`is_leftover` entries (so it is not ours to write into)."""
    if not root.is_dir() or (root / marker).exists():
        return False
    return any(not is_leftover(p, marker) for p in root.iterdir())


def check_target(root: Path, arg: str = "--out") -> None:
    """Refuse, before anything is written, a ``root`` that cannot become a run directory.

    :func:`frugalrl.core.paths.check_output_dir` (creatable, a directory, writable), then
    the runner's own rule: an existing folder must be a run directory, empty, or hold
    only what a run killed before writing ``config.json`` leaves (:func:`is_leftover`).

    Raises:
      InputError: naming ``arg``.
    """
    check_output_dir(root, arg)
    if is_foreign(root):
        raise InputError(f"{arg}: {root} is not empty and is not a frugalrl run directory")


@contextlib.contextmanager
def locked(root: Path, arg: str = "--out") -> Iterator[None]:
    """Hold ``root``'s advisory lock for the block; refuse if another process holds it.

    The lock is an ``flock`` on ``root/.lock``, so the kernel drops it when its holder
    dies: a lock left by a killed run never blocks. The file holds the holder's PID for
    the message. ``root`` is created if missing.

    Raises:
      InputError: another live process holds the lock (names ``arg`` and its PID), or
        ``root`` cannot be created.
    """
    try:
        root.mkdir(parents=True, exist_ok=True)
        fd = os.open(root / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as err:
        raise InputError(f"{arg}: cannot use {root} as a run directory: {err}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
            raise InputError(f"{arg}: {root} is in use by process {holder}") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode("ascii"), 0)
        yield
    finally:
        os.close(fd)  # releases the flock


RUNNER_FILES = (
    CONFIG_FILE,
    "sessions.json",
    "metrics.csv",
    "arrays.csv",
    "result.json",
    "report.md",
)
"""The files at the top of a run directory that only the lock holder writes."""


def prepare(
    root: Path,
    header: dict[str, Any],
    upgrade: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
) -> None:
    """Create (or reopen) a run directory and write ``config.json``; call with the lock held.

    A directory holding a run with the same experiment, scale and resolved config is
    reopened (finished cells are kept); anything else is refused. What an earlier run
    killed mid-write left (:func:`clean_leftovers`) is removed.

    Args:
      root: the run directory.
      header: this run's :func:`make_header`.
      upgrade: maps the stored run's config to this version's form before comparing
        (fills in fields added since it was written); ``None`` compares as stored.

    Raises:
      InputError: ``root`` holds a different run, or unrelated files (names ``--out``).
    """
    if (root / CONFIG_FILE).exists():
        old = read_header(root, arg="--out")
        if upgrade is not None:
            old = {**old, "config": upgrade(old["config"])}
        diff = [k for k in _COMPARED if old.get(k) != header[k]]
        if diff:
            detail = diff
            if diff == ["config"]:
                detail = sorted(
                    k
                    for k in set(old["config"]) | set(header["config"])
                    if old["config"].get(k) != header["config"].get(k)
                )
            raise InputError(
                f"--out: {root} holds a different run ({', '.join(detail)} differ); "
                "choose another --out or delete that directory"
            )
    elif is_foreign(root):
        raise InputError(f"--out: {root} is not empty and is not a frugalrl run directory")
    clean_leftovers(root)
    # config.json first: a kill before it is written leaves only leftovers (is_leftover)
    atomic_write_json(root / CONFIG_FILE, header)
    (root / "cells").mkdir(parents=True, exist_ok=True)


def _is_temp_of(name: str, names: Sequence[str]) -> bool:
    return name.endswith(".tmp") and any(name.startswith(f".{n}.") for n in names)


def clean_leftovers(root: Path) -> list[Path]:
    """Remove what a run killed mid-write left; call with the lock held (:func:`locked`).

    Only the temporary files of what the lock holder itself writes (:data:`RUNNER_FILES`,
    the cells' ``metrics.json`` and ``error.txt``) and the plots' scratch folders: a
    cell's own files (its ``workdir``) are the experiment's, and may belong to a worker
    of a killed run that has not yet exited. (``frugalrl report`` takes no lock, so one
    rendering this folder at the very moment a run starts can lose its temporary file.)

    Returns:
      What was removed.
    """
    import shutil

    removed: list[Path] = []
    if not root.is_dir():
        return removed
    for path in root.iterdir():
        if path.is_dir():
            if path.name.startswith(".plots-") and path.name.endswith(".tmp"):
                shutil.rmtree(path, ignore_errors=True)
                removed.append(path)
        elif _is_temp_of(path.name, RUNNER_FILES):
            path.unlink(missing_ok=True)
            removed.append(path)
    cells = root / "cells"
    if cells.is_dir():
        for path in cells.glob("*/.*.tmp"):
            if _is_temp_of(path.name, (METRICS_FILE, ERROR_FILE)) and not path.is_dir():
                path.unlink(missing_ok=True)
                removed.append(path)
    return removed


def is_done(root: Path, cell_id: str) -> bool:
    """Whether the cell has finished (its ``metrics.json`` exists)."""
    return (cell_dir(root, cell_id) / METRICS_FILE).is_file()


def _readable_metrics(path: Path) -> bool:
    try:
        return isinstance(read_json(path), dict)
    except (OSError, ValueError):
        return False


def damaged_cells(root: Path, cell_ids: Sequence[str]) -> list[str]:
    """The cells among ``cell_ids`` whose ``metrics.json`` exists but is not a readable
    JSON object."""
    return [
        c
        for c in cell_ids
        if is_done(root, c) and not _readable_metrics(cell_dir(root, c) / METRICS_FILE)
    ]


def set_aside_damaged(root: Path, cell_ids: Sequence[str]) -> list[Path]:
    """Rename every damaged ``metrics.json`` (:func:`damaged_cells`) so its cell runs again.

    ``metrics.json`` is written atomically, so a torn one was damaged after the fact (a
    full disk, a copy cut short, an editor). It is kept for inspection as
    ``metrics.json.damaged`` (``.damaged-2``, ``-3``, ... when that name is taken). Call
    with the lock held (:func:`locked`).

    Returns:
      The new paths, in the order of ``cell_ids``.
    """
    moved = []
    for c in damaged_cells(root, cell_ids):
        path = cell_dir(root, c) / METRICS_FILE
        target, n = path.with_name(METRICS_FILE + DAMAGED_SUFFIX), 1
        while target.exists():
            n += 1
            target = path.with_name(f"{METRICS_FILE}{DAMAGED_SUFFIX}-{n}")
        path.replace(target)
        moved.append(target)
    return moved


def validate_metrics(metrics: Any) -> dict[str, Any]:
    """Check a cell's result is a flat dict of scalars and 1-D lists; return its JSON form.

    Raises:
      TypeError: anything else (the cell is then recorded as failed).
    """
    if not isinstance(metrics, Mapping):
        raise TypeError(f"run_cell must return a dict of metrics, got {type(metrics).__name__}")
    out = to_jsonable(dict(metrics))
    for key, value in out.items():
        if isinstance(value, list):
            bad = [v for v in value if isinstance(v, list | dict)]
            if bad:
                raise TypeError(f"metric {key!r} is not 1-D; return flat lists of numbers")
        elif isinstance(value, dict):
            raise TypeError(f"metric {key!r} is a dict; metrics must be flat")
        elif not isinstance(value, int | float | str | bool) and value is not None:
            raise TypeError(f"metric {key!r} has unsupported type {type(value).__name__}")
    return out


def write_cell_metrics(root: Path, cell_id: str, metrics: dict[str, Any]) -> None:
    """Record a finished cell (atomic) and drop the error of an earlier failed attempt."""
    folder = cell_dir(root, cell_id)
    atomic_write_json(folder / METRICS_FILE, metrics)
    (folder / ERROR_FILE).unlink(missing_ok=True)


def write_cell_error(root: Path, cell_id: str, text: str) -> None:
    """Record a failed cell's traceback (atomic)."""
    atomic_write_text(cell_dir(root, cell_id) / ERROR_FILE, text)


def _number(value: Any) -> Any:
    # undo to_jsonable's strict-JSON spelling of non-finite floats
    if value is None:
        return math.nan
    if isinstance(value, str) and value in ("inf", "-inf"):
        return float(value)
    return value


def load_metrics(root: Path, cell_ids: Sequence[str]) -> dict[str, Metrics]:
    """The metrics of every finished cell among ``cell_ids``, in that order.

    Values are as JSON gives them back (numbers, lists of numbers, strings), except that
    the ``null`` / ``"inf"`` / ``"-inf"`` written for non-finite floats become floats again.
    Claims and plots always see metrics loaded this way, in a fresh run and a re-render.

    Raises:
      DamagedFileError: a ``metrics.json`` is not a readable JSON object.
    """
    out: dict[str, Metrics] = {}
    for c in cell_ids:
        if is_done(root, c):
            path = cell_dir(root, c) / METRICS_FILE
            raw = read_json(path)
            if not isinstance(raw, dict):
                raise DamagedFileError(path, f"a JSON {type(raw).__name__}, not an object")
            out[c] = {
                k: [_number(x) for x in v] if isinstance(v, list) else _number(v)
                for k, v in raw.items()
            }
    return out


def cell_errors(root: Path, cell_ids: Sequence[str]) -> dict[str, str]:
    """Unfinished cells that have an ``error.txt``: ``id -> traceback``."""
    out = {}
    for c in cell_ids:
        path = cell_dir(root, c) / ERROR_FILE
        if not is_done(root, c) and path.is_file():
            out[c] = path.read_text(encoding="utf-8")
    return out


def _csv_value(value: Any) -> Any:
    if value is None:
        return "nan"
    if isinstance(value, float) and math.isfinite(value):
        return repr(value)
    if isinstance(value, list | dict):
        return json.dumps(to_jsonable(value))
    return value


def write_tables(root: Path, cells: Sequence[dict[str, Any]], metrics: dict[str, Metrics]) -> None:
    """Write ``metrics.csv`` (scalars, one row per finished cell) and ``arrays.csv`` (lists).

    Args:
      root: the run directory.
      cells: the cell records of ``config.json`` (``id``, ``seed``, ``params``).
      metrics: finished cells' metrics.
    """
    done = [c for c in cells if c["id"] in metrics]
    param_keys = list(dict.fromkeys(k for c in done for k in c["params"]))
    scalar_keys = list(
        dict.fromkeys(
            k for c in done for k, v in metrics[c["id"]].items() if not isinstance(v, list)
        )
    )
    taken = {"cell", "seed", *param_keys}
    metric_cols = {k: (f"metric:{k}" if k in taken else k) for k in scalar_keys}
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["cell", "seed", *param_keys, *metric_cols.values()])
    for c in done:
        m = metrics[c["id"]]
        writer.writerow(
            [c["id"], c["seed"]]
            + [_csv_value(c["params"].get(k, "")) for k in param_keys]
            + [_csv_value(m[k]) if k in m else "" for k in scalar_keys]
        )
    atomic_write_text(root / "metrics.csv", buf.getvalue())

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["cell", "key", "index", "value"])
    for c in done:
        for key, value in metrics[c["id"]].items():
            if isinstance(value, list):
                for i, v in enumerate(value):
                    writer.writerow([c["id"], key, i, _csv_value(v)])
    atomic_write_text(root / "arrays.csv", buf.getvalue())
