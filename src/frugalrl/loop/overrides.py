"""Hyperparameter overrides (``frugalrl train --set KEY=VALUE``) of a config dataclass.

A value is parsed as JSON where it can be (``64``, ``3e-4``, ``true``, ``null``,
``[64,64]``), else kept as the text typed; it is then checked against the field's type:
a list becomes a tuple for a tuple field, an integer is accepted for a float field, a
text field takes the text as typed. The config's own ``__post_init__`` checks run on the
result (:func:`dataclasses.replace`). Every refusal is one :class:`InputError` line
naming ``--set``.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any

from frugalrl.core.errors import InputError

FLAG = "--set"
EXPLORE_PREFIX = "explore."
"""Keys with this prefix go to an exploration learner's own config (DEEP's ``DEEPConfig``)."""


def parse_value(text: str) -> Any:
    """``text`` parsed as JSON where possible, else the text itself."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def parse_overrides(items: Sequence[str]) -> dict[str, Any]:
    """``["KEY=VALUE", ...]`` as ``{KEY: parsed VALUE}`` (a key given twice: the last)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise InputError(f"{FLAG}: expected KEY=VALUE, got {item!r}")
        out[key] = parse_value(value.strip())
    return out


def _type_name(hint: Any) -> str:
    return getattr(hint, "__name__", None) or str(hint).replace("typing.", "")


def _coerce(value: Any, hint: Any, raw: str | None) -> Any:
    """``value`` as a ``hint``; ``ValueError`` when it is not one."""
    origin = typing.get_origin(hint)
    if origin is typing.Union or origin is types.UnionType:
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, raw)
            except ValueError:
                continue
        raise ValueError
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ValueError
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], None) for v in value)
        if args and len(args) != len(value):
            raise ValueError
        return (
            tuple(_coerce(v, a, None) for v, a in zip(value, args, strict=False))
            if args
            else tuple(value)
        )
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError
        return float(value)
    if hint is str:
        if isinstance(value, str):
            return value
        if raw is not None:
            return raw
        raise ValueError
    return value  # a type this module does not know: the config's own checks decide


def apply_overrides(config: Any, overrides: Mapping[str, Any], what: str, flag: str = FLAG) -> Any:
    """``config`` with ``overrides`` (parsed values, see the module doc) replaced.

    Args:
      config: a dataclass instance (an agent config, a ``DEEPConfig``).
      overrides: field name -> parsed value; keys as the user typed them (the prefix
        ``explore.`` already stripped by the caller).
      what: the config's owner in messages (``sac``, ``DEEP``).
      flag: the argument the overrides came from, which every message names
        (``--set``; an experiment config's ``deep_overrides``).

    Raises:
      InputError: one line naming ``flag``: an unknown key (with close matches), a value
        of the wrong type, or a value the config's own checks refuse.
    """
    if not overrides:
        return config
    fields = {f.name: f for f in dataclasses.fields(config) if f.init}
    hints = typing.get_type_hints(type(config))
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        if key not in fields:
            close = difflib.get_close_matches(key, list(fields), n=3, cutoff=0.6)
            hint = (
                f"close matches: {', '.join(close)}"
                if close
                else f"known: {', '.join(sorted(fields))}"
            )
            raise InputError(f"{flag}: {what} has no hyperparameter {key!r}; {hint}")
        raw = value if isinstance(value, str) else json.dumps(value)
        try:
            changes[key] = _coerce(value, hints.get(key, Any), raw)
        except ValueError:
            shown = json.dumps(value) if not isinstance(value, str) else repr(value)
            raise InputError(
                f"{flag} {key}: must be {_type_name(hints.get(key))}, got {shown}"
            ) from None
    try:
        return dataclasses.replace(config, **changes)
    except InputError as err:
        raise InputError(f"{flag}: {' '.join(str(err).split())}") from None
    except (TypeError, ValueError) as err:
        raise InputError(f"{flag}: {what} refuses these values ({err})") from None


def split_overrides(overrides: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(task agent's, exploration config's)`` overrides (the latter without ``explore.``)."""
    task = {k: v for k, v in overrides.items() if not k.startswith(EXPLORE_PREFIX)}
    explore = {
        k[len(EXPLORE_PREFIX) :]: v for k, v in overrides.items() if k.startswith(EXPLORE_PREFIX)
    }
    return task, explore
