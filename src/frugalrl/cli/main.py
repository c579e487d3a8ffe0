"""The ``frugalrl`` command: parsing only; the work happens in the library.

Each command group lives in its own module with a ``register(subparsers)`` function
that adds its subcommand(s) and sets ``func`` (``args -> exit code``) as a default.
Bad input exits with status 2 and one line naming the argument, never a traceback.

:func:`main` is the boundary: an :class:`~frugalrl.core.errors.InputError` is printed as
is (a message that starts with a library argument name, ``seed: ...``, gets the command's
option instead, ``--seed: ...``, and so do the argument names in the rest of the line:
``val_labels`` becomes ``--val-labels``, ``eps='auto'`` becomes ``--eps auto``); whatever
still escapes as an ``OSError``, a decode error (JSON, UTF-8, ``.npz``/zip, ``EOFError``)
or an error raised inside ``h5py`` becomes one line naming the option whose path the
error names, and exit status 2 (a ``MemoryError``/``OverflowError`` from a value no check
bounded, too). Each known kind of bad input has its own check and message before this
net.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import zipfile
from collections.abc import Sequence
from typing import Any

from frugalrl._version import __version__
from frugalrl.core.errors import DamagedFileError, InputError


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


def _write_error(text: str) -> None:
    """One line on stderr; text that cannot be encoded (a non-UTF-8 argument) is escaped."""
    line = " ".join(text.split()) + "\n"
    encoding = getattr(sys.stderr, "encoding", None) or "utf-8"
    sys.stderr.write(line.encode(encoding, "backslashreplace").decode(encoding, "replace"))


def _subparser(parser: argparse.ArgumentParser, args: argparse.Namespace) -> Any:
    """The (sub)parser that parsed the invoked command, for its option names."""
    current: Any = parser
    for dest in ("command", "offline_command"):
        name = getattr(args, dest, None)
        actions = [a for a in current._actions if isinstance(a, argparse._SubParsersAction)]
        if name is None or not actions or name not in actions[0].choices:
            break
        current = actions[0].choices[name]
    return current


def _options(parser: argparse.ArgumentParser, args: argparse.Namespace) -> dict[str, str]:
    """Argument name -> how the user wrote it: ``seed`` -> ``--seed``, ``dir`` -> ``DIR``."""
    out: dict[str, str] = {}
    for action in _subparser(parser, args)._actions:
        if action.option_strings:
            long = max(action.option_strings, key=len)
            for name in (action.dest, action.dest.replace("_", "-"), long.lstrip("-")):
                out.setdefault(name, long)
        elif isinstance(action.metavar, str):
            out.setdefault(action.dest, action.metavar)
    return out


def _name_option(message: str, options: dict[str, str]) -> str:
    """``"seed: ..."`` becomes ``"--seed: ..."`` when ``seed`` is one of the options."""
    head, sep, rest = message.partition(":")
    if sep and head in options and not head.startswith("-"):
        return f"{options[head]}:{rest}"
    return message


def _option_of_path(args: argparse.Namespace, options: dict[str, str], path: Any) -> str | None:
    """The option whose value is ``path`` or a folder above it."""
    if path is None:
        return None
    try:
        target = os.path.abspath(os.fsdecode(path))
    except (TypeError, ValueError):
        return None
    best: tuple[int, str] | None = None
    for dest, value in vars(args).items():
        for item in value if isinstance(value, list) else [value]:
            if not isinstance(item, str) or not item:
                continue
            where = os.path.abspath(item)
            if target == where or target.startswith(where.rstrip(os.sep) + os.sep):
                option = options.get(dest, f"--{dest.replace('_', '-')}")
                if best is None or len(where) > best[0]:
                    best = (len(where), option)
    return best[1] if best else None


_IDENT = r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)*"
_NOT_IN_WORD = r"""[\w./'"=-]"""
_ASSIGNED = re.compile(rf"(?<!{_NOT_IN_WORD})({_IDENT})=(?:'([^']*)'|\"([^\"]*)\"|([^\s,;)'\"]+))")
_SNAKE = re.compile(
    rf"(?<!{_NOT_IN_WORD})([A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)+)(?!{_NOT_IN_WORD})"
)


def _name_options_in(message: str, options: dict[str, str]) -> str:
    """:func:`_name_option`, and in the rest of the line the library's argument names the
    user did not type become the options they did.

    ``eps='auto'`` becomes ``--eps auto`` and a snake_case argument name (``val_labels``)
    becomes its option (``--val-labels``) where it is one of the command's; words inside
    a path, a quoted value or a longer identifier are left alone.
    """
    head, sep, rest = _name_option(message, options).partition(":")
    if not sep:
        return message

    def assigned(m: re.Match[str]) -> str:
        option = options.get(m.group(1))
        if option is None or not option.startswith("-"):
            return m.group(0)
        value = next(v for v in m.groups()[1:] if v is not None)
        return f"{option} {value}"

    def snake(m: re.Match[str]) -> str:
        option = options.get(m.group(1))
        return option if option is not None and option.startswith("-") else m.group(0)

    return f"{head}:{_SNAKE.sub(snake, _ASSIGNED.sub(assigned, rest))}"


def _raised_in(err: BaseException, package: str) -> bool:
    """Whether a frame of ``err``'s traceback runs code of ``package`` (e.g. h5py)."""
    tb = err.__traceback__
    while tb is not None:
        if tb.tb_frame.f_globals.get("__name__", "").split(".")[0] == package:
            return True
        tb = tb.tb_next
    return False


def _boundary_message(err: BaseException, args: argparse.Namespace, options: dict[str, str]) -> str:
    """One line for an error that escaped the commands' own checks."""
    detail = " ".join(str(err).split()) or type(err).__name__
    if isinstance(err, MemoryError | OverflowError):
        return f"a size, count or number is too large for this machine ({type(err).__name__})"
    if isinstance(err, ConnectionError) and getattr(args, "address", None):
        return f"--address: cannot connect to {args.address} ({detail})"
    if isinstance(err, OSError):
        path = err.filename
        reason = err.strerror or detail
        if path is None:
            return f"{type(err).__name__}: {reason}"
        option = _option_of_path(args, options, path) or "file"
        shown = os.fsdecode(path)
        shown = shown if len(shown) <= 120 else f"{shown[:60]}...{shown[-40:]}"
        other = f" -> {os.fsdecode(err.filename2)}" if err.filename2 else ""
        return f"{option}: {shown}{other}: {reason}"
    if isinstance(err, json.JSONDecodeError):
        return f"file: a JSON file is damaged ({detail})"
    if isinstance(err, UnicodeDecodeError):
        return f"file: a text file is not valid UTF-8 ({detail})"
    if isinstance(err, zipfile.BadZipFile | EOFError):
        return f"file: an .npz/.npy file is damaged or truncated ({type(err).__name__}: {detail})"
    return f"data: the HDF5 library could not read the data ({type(err).__name__}: {detail})"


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
    command = " ".join(str(n) for n in (args.command, getattr(args, "offline_command", None)) if n)
    prefix = f"frugalrl {command}: error: "
    try:
        return int(args.func(args) or 0)
    except DamagedFileError as err:
        options = _options(parser, args)
        message = _name_option(str(err), options)
        if message == str(err):  # no option named yet: the one the file came from
            message = f"{_option_of_path(args, options, err.path) or 'file'}: {err}"
        _write_error(prefix + message)
        return 2
    except InputError as err:
        _write_error(prefix + _name_options_in(str(err), _options(parser, args)))
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("frugalrl: interrupted; finished cells are kept, rerun to resume\n")
        return 130
    except (
        OSError,
        json.JSONDecodeError,
        UnicodeDecodeError,
        zipfile.BadZipFile,
        EOFError,
        MemoryError,
        OverflowError,
    ) as err:
        _write_error(prefix + _boundary_message(err, args, _options(parser, args)))
        return 2
    except Exception as err:
        if not _raised_in(err, "h5py"):
            raise
        _write_error(prefix + _boundary_message(err, args, _options(parser, args)))
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
