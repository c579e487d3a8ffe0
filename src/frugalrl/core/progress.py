"""Progress for long work started from Python: one bar per phase, shown where a person looks.

:func:`phase_progress` gives a ``(phase, done, total)`` callback that draws one rich bar
per phase; :func:`resolve_progress` turns a ``progress=`` argument (``True``, ``False``,
``None`` = automatic, or a callback of one's own) into such a callback or ``None``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

from frugalrl.core.errors import InputError

PhaseCallback = Callable[[str, int, int], None]
"""``(phase, done, total)``: called as a phase advances."""


def interactive() -> bool:
    """Whether a person is likely watching: a terminal on stderr, or a notebook."""
    from rich.console import Console

    console = Console(stderr=True)
    return bool(console.is_terminal or console.is_jupyter)


@contextlib.contextmanager
def phase_progress(enabled: bool = True) -> Iterator[PhaseCallback | None]:
    """A callback drawing one bar per phase (``None`` when not ``enabled``)."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import Progress

    with Progress(transient=True, console=Console(stderr=True)) as bar:
        tasks: dict[str, Any] = {}

        def advance(phase: str, done: int, total: int) -> None:
            if phase not in tasks:
                tasks[phase] = bar.add_task(phase, total=total)
            bar.update(tasks[phase], completed=done)

        yield advance


@contextlib.contextmanager
def resolve_progress(progress: Any) -> Iterator[PhaseCallback | None]:
    """The callback a ``progress=`` argument asks for.

    ``True``: bars; ``False``: none; ``None``: bars when :func:`interactive`; a callable:
    itself.

    Raises:
      InputError: anything else.
    """
    if callable(progress):
        yield progress
        return
    if progress is not None and not isinstance(progress, bool):
        raise InputError(
            f"progress: expected True, False, None or a (phase, done, total) callback, "
            f"got {progress!r}"
        )
    with phase_progress(interactive() if progress is None else progress) as callback:
        yield callback
