"""The ``frugalrl`` command: parsing only; the work happens in the library.

Each command group lives in its own module with a ``register(subparsers)`` function
that adds its subcommand(s) and sets ``func`` (``args -> exit code``) as a default.
Bad input exits with status 2 and one line naming the argument, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from frugalrl._version import __version__
from frugalrl.core.errors import InputError


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """Build the full argument parser with every subcommand registered."""
    from frugalrl.cli import offline_cmd, represent_cmd, run_cmds, train_cmd

    parser = _Parser(
        prog="frugalrl",
        description="Sample-efficient reinforcement learning: methods, environments, experiments.",
    )
    parser.add_argument("--version", action="version", version=f"frugalrl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    run_cmds.register(sub)
    represent_cmd.register(sub)
    train_cmd.register(sub)
    offline_cmd.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``frugalrl`` console script.

    Args:
      argv: arguments without the program name; ``sys.argv[1:]`` when ``None``.

    Returns:
      The process exit status (0 success, 1 a run finished with failures, 2 bad input).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as err:
        sys.stderr.write(f"frugalrl {args.command}: error: {err}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("frugalrl: interrupted; finished cells are kept, rerun to resume\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
