"""The exception types for bad user input.

Library entry points raise :class:`InputError` (a ``ValueError``) with a message that
names the offending argument; the CLI turns it into exit status 2 and one line.
:class:`DamagedFileError` is the kind raised for a file that cannot be decoded (torn,
truncated, bit-flipped or not in the expected format); it keeps the path so the CLI can
name the option the file came from.
"""

from __future__ import annotations

import os


class InputError(ValueError):
    """Invalid argument or data passed by the user; the message names the argument."""


class DamagedFileError(InputError):
    """A file that cannot be decoded (truncated, corrupted or of another format).

    Attributes:
      path: the file.
      detail: what is wrong with it.
    """

    def __init__(self, path: str | os.PathLike[str], detail: str) -> None:
        self.path = os.fspath(path)
        self.detail = " ".join(str(detail).split())
        super().__init__(f"{self.path} is damaged or not in the expected format ({self.detail})")
