"""Placeholder: filled in by the module's owner."""

import argparse


def register(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Add this module's subcommands to ``sub``."""
