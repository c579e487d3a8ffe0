"""Atomic file writes: a reader never sees a half-written result.

Every result file is written to a temporary sibling and renamed into place, so an
interrupted run leaves the previous version (or nothing), never a torn file.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import stat
import tempfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np


def _to_jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return _to_jsonable(dataclasses.asdict(obj))
    if isinstance(obj, dict):
        return {str(k): _to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if hasattr(obj, "__array__") and hasattr(obj, "shape"):
        return _to_jsonable(np.asarray(obj).tolist())
    if isinstance(obj, float) and not np.isfinite(obj):
        return None if np.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj


def to_jsonable(obj: Any) -> Any:
    """Convert numpy/JAX arrays and scalars inside ``obj`` to plain Python values.

    Args:
      obj: nested dicts, lists and tuples of numbers, strings, arrays and scalars.

    Returns:
      The same structure made of plain Python values. Non-finite floats become ``None``
      (NaN) or the strings ``"inf"``/``"-inf"`` so the output is strict JSON.
    """
    return _to_jsonable(obj)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename).

    Args:
      path: destination; missing parent folders are created.
      data: the bytes to write.

    Returns:
      None. On any error the previous file at ``path`` (if any) is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        # mkstemp creates 0600 files; results should get the usual umask-governed mode.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(
            tmp,
            (
                stat.S_IRUSR
                | stat.S_IWUSR
                | stat.S_IRGRP
                | stat.S_IWGRP
                | stat.S_IROTH
                | stat.S_IWOTH
            )
            & ~umask,
        )
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Args:
      path: destination.
      text: the text to write.

    Returns:
      None.
    """
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write ``obj`` as indented strict JSON to ``path`` atomically.

    Args:
      path: destination.
      obj: anything :func:`to_jsonable` converts.

    Returns:
      None.
    """
    atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n")


def read_json(path: str | os.PathLike[str]) -> Any:
    """Read a JSON file.

    Args:
      path: the file.

    Returns:
      The decoded JSON value.

    Raises:
      DamagedFileError: the file is not valid UTF-8 JSON (torn, truncated, another
        format); an ``InputError`` (hence a ``ValueError``) that keeps the path.
      OSError: the file cannot be opened.
    """
    from frugalrl.core.errors import DamagedFileError

    with open(path, encoding="utf-8") as f:
        try:
            return json.load(f)
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise DamagedFileError(path, f"not valid JSON: {err}") from None


@contextmanager
def exclusive_lock(path: str | os.PathLike[str]) -> Iterator[None]:
    """Hold an exclusive advisory lock on ``path`` (created if missing) for the block.

    Processes that share a cache folder take turns through it; the lock is released when
    the block ends or the process dies. Where ``fcntl`` does not exist (Windows) the
    block runs unlocked.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(path, "a+b") as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


def arrays_computed_once(
    path: str | os.PathLike[str], compute: Callable[[], Mapping[str, Any]]
) -> dict[str, np.ndarray]:
    """The arrays stored at ``path`` (an ``.npz``), computing and storing them first if absent.

    Processes that share ``path`` take turns through :func:`exclusive_lock` on a sibling
    ``.lock`` file, so the first one computes and the others read its result; the file is
    written atomically, so an interrupted computation leaves nothing behind. Key ``path``
    by everything the result depends on.

    Args:
      path: the ``.npz`` file.
      compute: returns name -> array (scalars allowed) when the file does not exist yet.

    Returns:
      name -> array, as read back (the same whether computed now or earlier).
    """
    path = Path(path)
    with exclusive_lock(path.with_suffix(".lock")):
        if not path.is_file():
            buffer = io.BytesIO()
            np.savez(buffer, **{k: np.asarray(v) for k, v in compute().items()})  # type: ignore[arg-type]
            atomic_write_bytes(path, buffer.getvalue())
        with np.load(path) as saved:
            return {k: saved[k] for k in saved.files}
