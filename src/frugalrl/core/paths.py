"""Output locations checked before any work starts.

A command that trains for an hour and then fails to write its result has lost the hour.
:func:`check_output_dir` and :func:`check_output_file` refuse, up front, a location that
cannot receive the output: a path component longer than the file system allows, a
directory wanted where a file is (or the reverse), a device, a parent that is not a
directory (``/dev/null/x``), or a folder where files cannot be created (``/proc``, a
read-only mount, no permission). Nothing is created; the write check makes and removes
one empty temporary folder in the nearest existing folder.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from frugalrl.core.errors import InputError

WRITE_CHECK_PREFIX = ".frugalrl-write-check-"
"""The name prefix of the folder the write check makes and removes at once."""
_NAME_MAX = 255
_PATH_MAX = 4096


def _short(text: str, limit: int = 60) -> str:
    return text if len(text) <= limit else f"{text[: limit // 2]}...{text[-limit // 4 :]}"


def _limits(existing: Path) -> tuple[int, int]:
    try:
        return (
            int(os.pathconf(existing, "PC_NAME_MAX")),
            int(os.pathconf(existing, "PC_PATH_MAX")),
        )
    except (OSError, ValueError, AttributeError):
        return _NAME_MAX, _PATH_MAX


def _exists(path: Path, flag: str) -> bool:
    try:
        os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return False
    except OSError as err:
        raise InputError(f"{flag}: cannot inspect {_short(str(path))}: {err.strerror}") from None
    return True


def _nearest_existing(path: Path, flag: str) -> Path:
    cur = path
    while not _exists(cur, flag):
        if cur.parent == cur:
            break
        cur = cur.parent
    return cur


def _as_path(path: str | os.PathLike[str], flag: str) -> Path:
    text = os.fsdecode(path)
    if not text:
        raise InputError(f"{flag}: the path is empty")
    return Path(text)


def _check_names(path: Path, flag: str) -> None:
    text = str(path)
    if "\0" in text:
        raise InputError(f"{flag}: the path contains a NUL character")
    try:
        raw = os.fsencode(text)
    except UnicodeEncodeError:
        raise InputError(f"{flag}: the path {text!r} cannot be encoded as a file name") from None
    known = Path(path.absolute().anchor or "/")
    for part in path.absolute().parts[1:]:  # the deepest existing prefix sets the limits
        nxt = known / part
        if len(os.fsencode(part)) > _NAME_MAX or not os.path.isdir(nxt):
            break
        known = nxt
    name_max, path_max = _limits(known)
    for part in path.parts:
        size = len(os.fsencode(part))
        if size > name_max:
            raise InputError(
                f"{flag}: the path component {_short(part)!r} is {size} bytes long; "
                f"the file system allows at most {name_max}"
            )
    if len(raw) >= path_max:
        raise InputError(
            f"{flag}: the path is {len(raw)} bytes long; the file system allows at most "
            f"{path_max - 1}"
        )


def _check_writable(folder: Path, flag: str, target: Path) -> None:
    """Make and remove one temporary folder in ``folder`` (what ``access`` cannot tell)."""
    try:
        probe = tempfile.mkdtemp(prefix=WRITE_CHECK_PREFIX, dir=folder)
    except OSError as err:
        what = "files" if folder == target else _short(str(target))
        raise InputError(
            f"{flag}: cannot create {what} in {_short(str(folder))}: {err.strerror}"
        ) from None
    os.rmdir(probe)


def _ancestor_folder(path: Path, flag: str) -> Path:
    """The nearest existing ancestor of a missing ``path``, which must be a folder."""
    parent = _nearest_existing(path.parent, flag)
    if not parent.is_dir():
        raise InputError(
            f"{flag}: {_short(str(parent))} is not a directory, so {_short(str(path))} "
            "cannot be created"
        )
    return parent


def check_output_dir(path: str | os.PathLike[str], flag: str = "--out") -> Path:
    """Refuse a folder that cannot be created or written; nothing is created.

    Args:
      path: the folder a command will write into (it may exist).
      flag: the option that named it, for the message.

    Returns:
      ``path`` as a :class:`~pathlib.Path`.

    Raises:
      InputError: naming ``flag`` and what is wrong.
    """
    p = _as_path(path, flag)
    _check_names(p, flag)
    target = p.absolute()
    if _exists(target, flag):
        if not target.is_dir():
            raise InputError(f"{flag}: {_short(str(p))} exists and is not a directory")
        _check_writable(target, flag, target)
    else:
        _check_writable(_ancestor_folder(target, flag), flag, target)
    return p


def check_output_file(path: str | os.PathLike[str], flag: str) -> Path:
    """Refuse a file location that cannot be written (atomically); nothing is created.

    The file is written to a temporary sibling and renamed into place, so its folder
    must accept new files, and an existing ``path`` must be a regular file (never a
    device such as ``/dev/null``, which the rename would replace).

    Args:
      path: the file a command will write.
      flag: the option that named it, for the message.

    Returns:
      ``path`` as a :class:`~pathlib.Path`.

    Raises:
      InputError: naming ``flag`` and what is wrong.
    """
    p = _as_path(path, flag)
    _check_names(p, flag)
    target = p.absolute()
    if _exists(target, flag):
        mode = os.stat(target).st_mode if target.exists() else 0
        if stat.S_ISDIR(mode):
            raise InputError(f"{flag}: {_short(str(p))} is a directory; give a file path")
        if not stat.S_ISREG(mode):
            raise InputError(
                f"{flag}: {_short(str(p))} is not a regular file (a device, pipe, socket or "
                "broken link); give a file path"
            )
        _check_writable(target.parent, flag, target.parent)
    else:
        _check_writable(_ancestor_folder(target, flag), flag, target)
    return p
