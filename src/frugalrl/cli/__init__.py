"""The ``frugalrl`` command line (see :func:`frugalrl.cli.main.main`)."""

from frugalrl.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
