"""argparse value types shared by the commands: bounded integers, seeds, plain text.

A type raises ``argparse.ArgumentTypeError``, which argparse turns into one line naming
the option (``argument --seed: must be ...``) and exit status 2.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

MAX_SEED = 2**31 - 1
"""The largest seed accepted: every seed fits a 32-bit PRNG key (larger ones would alias)."""
MAX_SEEDS = 10_000
"""The most seeds (repetitions) one command accepts."""


def int_range(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """argparse type: an integer in ``[minimum, maximum]``."""
    bound = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer {bound}, got {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            shown = str(value) if len(str(value)) <= 24 else f"{str(value)[:12]}... (huge)"
            raise argparse.ArgumentTypeError(f"must be an integer {bound}, got {shown}")
        return value

    return parse


seed = int_range(0, MAX_SEED)
"""argparse type of every ``--seed``."""


def text(value: str) -> str:
    """argparse type: printable UTF-8 text (an id or name, not arbitrary bytes)."""
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        shown = value.encode("utf-8", "backslashreplace").decode("ascii", "backslashreplace")
        raise argparse.ArgumentTypeError(f"is not valid UTF-8 text: {shown}") from None
    if not value.isprintable() or not value.strip():
        raise argparse.ArgumentTypeError(f"must be non-empty printable text, got {value!r}")
    return value
