"""The run directory of :func:`~frugalrl.loop.train.train`: create, reopen, refuse, lock.

A run directory holds one training run (``config.json`` first, then the files
:mod:`frugalrl.loop.outputs` lists); a seed group's holds one ``seed<s>/`` run directory
per seed. Everything here runs before the loop is built: it decides whether ``out`` may
take the run, and whether the run starts or continues from its checkpoint.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any

from frugalrl._version import __version__
from frugalrl.core.errors import DamagedFileError, InputError
from frugalrl.core.io import atomic_write_json, read_json, to_jsonable
from frugalrl.loop import checkpoint as ckpt
from frugalrl.loop.online import SUMMARY_FILE

CONFIG_FILE = "config.json"


def read_run_config(cfg: Path, flag: str) -> dict[str, Any]:
    """The ``run`` section of a training run's ``config.json``; refuses a damaged one.

    Raises:
      InputError: naming ``flag``: ``cfg`` cannot be read or is not a training config.
    """
    try:
        header = read_json(cfg)
    except (OSError, ValueError) as err:
        why = err.detail if isinstance(err, DamagedFileError) else err
        raise InputError(
            f"{flag}: {cfg} cannot be read ({why}); the run in {cfg.parent} cannot be "
            "continued: choose another --out"
        ) from None
    run = header.get("run") if isinstance(header, dict) else None
    if not isinstance(run, dict) or header.get("kind") != "train":
        raise InputError(
            f"{flag}: {cfg} is not a frugalrl training config (no 'run' section); "
            "choose another --out"
        )
    return run


def _config_diff(old: dict[str, Any], run: dict[str, Any]) -> list[str]:
    diff = sorted(k for k in set(old) | set(run) if old.get(k) != to_jsonable(run.get(k)))
    if "agent_config" in diff and isinstance(old.get("agent_config"), dict):
        new_cfg = to_jsonable(run["agent_config"])
        fields = sorted(
            f"agent_config.{k}"
            for k in set(old["agent_config"]) | set(new_cfg)
            if old["agent_config"].get(k) != new_cfg.get(k)
        )
        diff = [d for d in diff if d != "agent_config"] + fields
    return diff


def _ours(path: Path) -> bool:
    """Files a run directory holds before its config exists: its lock, a torn temp file."""
    return path.name == ".lock" or (path.name.startswith(".") and path.name.endswith(".tmp"))


def _clean_temp_files(out: Path) -> None:
    # writes cut short by a kill; only called with the run directory's lock held
    for stale in out.glob(".*.tmp"):
        if stale.is_file():
            stale.unlink(missing_ok=True)


def prepare_run_dir(out: Path, run: dict[str, Any], resume: bool) -> bool:
    """Create or reopen the run directory; returns whether a checkpoint should be loaded.

    Called with the directory's lock held (:func:`locked_run_dir`). A run killed before
    its first checkpoint (``config.json`` and nothing to resume from) starts again from
    step 0 with the same arguments, with or without ``resume``; its earlier tables are
    rewritten.

    Raises:
      InputError: ``out`` holds another run, a damaged ``config.json``, unrelated files,
        or (``resume``) no run at all.
    """
    cfg = out / CONFIG_FILE
    if cfg.is_file():
        flag = "--resume" if resume else "--out"
        old = read_run_config(cfg, flag)
        same = old == to_jsonable(run)
        started = (out / ckpt.CHECKPOINT_FILE).exists() or (out / SUMMARY_FILE).exists()
        if not started and same:
            _clean_temp_files(out)
            return False
        if not resume:
            raise InputError(
                f"--out: {out} already holds a training run; pass --resume to continue it "
                "or choose another --out"
            )
        if not same:
            raise InputError(
                f"--resume: {out} holds a run with a different config "
                f"({', '.join(_config_diff(old, run))} differ); resume with the same "
                "arguments or choose another --out"
            )
        _clean_temp_files(out)
        return True
    if resume:
        raise InputError(f"--resume: {out} holds no training run to resume")
    if out.exists() and any(not _ours(p) for p in out.iterdir()):
        raise InputError(f"--out: {out} is not empty and is not a frugalrl training run")
    out.mkdir(parents=True, exist_ok=True)
    _clean_temp_files(out)
    atomic_write_json(cfg, {"kind": "train", "version": __version__, "run": run})
    return False


def precheck_run_dir(root: Path, resume: bool) -> None:
    """:func:`prepare_run_dir`'s refusals that need no lock (it checks again under it).

    Called before :func:`locked_run_dir`, so that a foreign folder is refused before the
    lock file is written into it.

    Raises:
      InputError: ``root`` holds no run to ``resume``, or unrelated files.
    """
    if (root / CONFIG_FILE).is_file():
        return
    if resume:
        raise InputError(f"--resume: {root} holds no training run to resume")
    if any(not _ours(p) for p in _entries(root)):
        raise InputError(f"--out: {root} is not empty and is not a frugalrl training run")


def seed_dir(out: str | Path, seed: int) -> Path:
    """The run directory of ``seed`` in a seed group's ``out``: ``out/seed<seed>``."""
    return Path(out) / f"seed{seed}"


def precheck_group_dir(root: Path, seeds: list[int], resume: bool) -> None:
    """Refuse a seed group's ``root`` that holds a single-seed run or unrelated files.

    Raises:
      InputError: ``root`` holds a single-seed run, unrelated files, or (``resume``) no
        run directory of any of ``seeds``.
    """
    if (root / CONFIG_FILE).is_file():
        raise InputError(
            f"--out: {root} holds a single-seed training run; a seed group writes one "
            "sub-folder per seed: choose another --out"
        )
    if resume and not any(seed_dir(root, s).is_dir() for s in seeds):
        raise InputError(f"--resume: {root} holds no seed group to resume")
    foreign = [
        p for p in _entries(root)
        if not (p.is_dir() and p.name.startswith("seed") and p.name[4:].isdigit()) and not _ours(p)
    ]  # fmt: skip
    if foreign:
        raise InputError(
            f"--out: {root} is not empty and is not a frugalrl seed group ({foreign[0].name})"
        )


def _entries(root: Path) -> list[Path]:
    return list(root.iterdir()) if root.is_dir() else []


def locked_run_dir(root: Path | None) -> contextlib.AbstractContextManager[None]:
    """The run directory's advisory lock for the run's life (nothing without a directory).

    A second process on the same directory is refused with the holder's PID; the kernel
    drops the lock when its holder dies, so a killed run never blocks the next one.
    """
    if root is None:
        return contextlib.nullcontext()
    from frugalrl.runner.rundir import locked

    return locked(root, arg="--out")


def finished_metrics(path: Path) -> dict[str, Any] | None:
    """A finished run's metrics from its ``summary.json`` at ``path``; ``None`` when it is
    damaged (the final checkpoint is then restored and the summary written again)."""
    try:
        metrics = read_json(path).get("metrics")
    except (OSError, ValueError, AttributeError):
        return None
    return dict(metrics) if isinstance(metrics, dict) else None
