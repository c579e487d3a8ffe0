"""Atomic checkpoints of a training run: agent pytree, replay buffer, loop state.

A checkpoint is one ``.npz`` file written to a temporary sibling and renamed into place
(:func:`frugalrl.core.io.atomic_write_bytes`), so a run killed at any instant (SIGKILL
included) leaves either the previous checkpoint or the new one, never a torn file.

Contents:

- ``agent/<i>``: the leaves of the agent state pytree (parameters, target parameters,
  optimiser states, step counters) in ``jax.tree_util`` order. They are put back into
  the structure of a freshly initialised state of the same agent and config, and every
  leaf's shape and dtype is checked against it; PRNG-key leaves are stored as key data.
- ``buffer/<name>``: the replay buffer's :meth:`~frugalrl.core.replay.ReplayBuffer.state_dict`.
- ``array/<name>``: loop arrays (the current observation, the actions of the current
  episode) and ``meta``: a JSON document with the loop counters, the metric rows so far,
  the run-config hash and anything else JSON-able.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.core.io import atomic_write_bytes, to_jsonable

CHECKPOINT_FILE = "checkpoint.npz"
_FORMAT = 1


@dataclass(frozen=True)
class Checkpoint:
    """What :func:`load_checkpoint` returns.

    Attributes:
      agent_leaves: the agent state's leaves (numpy), in ``jax.tree_util`` order.
      buffer: the replay buffer's ``state_dict``.
      arrays: loop arrays by name.
      meta: the JSON metadata (counters, metric rows, config hash).
    """

    agent_leaves: list[np.ndarray]
    buffer: dict[str, Any]
    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]


def _is_key(leaf: Any) -> bool:
    return hasattr(leaf, "dtype") and jax.dtypes.issubdtype(leaf.dtype, jax.dtypes.prng_key)


def _leaf_to_numpy(leaf: Any) -> np.ndarray:
    if _is_key(leaf):
        return np.asarray(jax.random.key_data(leaf))
    return np.asarray(leaf)


def save_checkpoint(
    path: str | Path,
    agent_state: Any,
    buffer_state: dict[str, Any],
    arrays: dict[str, np.ndarray],
    meta: dict[str, Any],
) -> None:
    """Write a checkpoint atomically (temporary file, then ``os.replace``).

    Args:
      path: the ``.npz`` file to (over)write.
      agent_state: the agent's state pytree.
      buffer_state: ``ReplayBuffer.state_dict()``.
      arrays: loop arrays to keep exactly (float32 observations, actions, ...).
      meta: JSON-able metadata (non-finite floats are kept via :func:`to_jsonable`).
    """
    leaves = jax.tree_util.tree_leaves(agent_state)
    payload: dict[str, np.ndarray] = {}
    for i, leaf in enumerate(leaves):
        payload[f"agent/{i}"] = _leaf_to_numpy(leaf)
    buffer_meta = {}
    for name, value in buffer_state.items():
        if isinstance(value, np.ndarray):
            payload[f"buffer/{name}"] = value
        else:
            buffer_meta[name] = value
    for name, value in arrays.items():
        payload[f"array/{name}"] = np.asarray(value)
    doc = {
        "format": _FORMAT,
        "agent_leaves": len(leaves),
        "buffer": to_jsonable(buffer_meta),
        "meta": to_jsonable(meta),
    }
    payload["meta"] = np.frombuffer(json.dumps(doc).encode("utf-8"), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **payload)  # type: ignore[arg-type]
    atomic_write_bytes(path, buf.getvalue())


def _number(value: Any) -> Any:
    if value is None:
        return float("nan")
    if isinstance(value, str) and value in ("inf", "-inf"):
        return float(value)
    return value


def _restore_floats(obj: Any) -> Any:
    # to_jsonable spells non-finite floats as null / "inf"; metric rows get them back
    if isinstance(obj, dict):
        return {k: _restore_floats(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_restore_floats(v) for v in obj]
    return _number(obj)


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`.

    Args:
      path: the ``.npz`` file.

    Returns:
      The :class:`Checkpoint`; ``null``/``"inf"`` values in ``meta`` become floats again.

    Raises:
      InputError: the file is missing, unreadable or not a frugalrl checkpoint.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"--resume: no checkpoint at {path}")
    damaged = (
        f"--resume: {path} is damaged or not a readable frugalrl checkpoint ({{}}); cannot resume "
        "from it: delete it to restart the run from step 0, or choose another --out"
    )
    try:
        with open(path, "rb") as head:
            if head.read(4) != b"PK\x03\x04":
                raise ValueError("empty, truncated or not an .npz archive")
        with np.load(path, allow_pickle=False) as data:
            files = {k: data[k] for k in data.files}
        doc = json.loads(bytes(files.pop("meta")).decode("utf-8"))
        if not isinstance(doc, dict):
            raise TypeError("its meta is not a JSON object")
        if doc.get("format") != _FORMAT:
            raise InputError(f"--resume: {path} has checkpoint format {doc.get('format')!r}")
        leaves = [files[f"agent/{i}"] for i in range(int(doc["agent_leaves"]))]
        buffer = dict(doc["buffer"])
        if not isinstance(doc["meta"], dict):
            raise TypeError("its loop state is not a JSON object")
    except InputError:
        raise
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile) as err:
        raise InputError(damaged.format(describe(err))) from None
    arrays = {}
    for key, value in files.items():
        kind, _, name = key.partition("/")
        if kind == "buffer":
            buffer[name] = value
        elif kind == "array":
            arrays[name] = value
    return Checkpoint(leaves, buffer, arrays, _restore_floats(doc["meta"]))


def describe(err: BaseException) -> str:
    """One line naming an error that a damaged file caused (``KeyError: 'agent/3'``)."""
    text = " ".join(str(err).split())
    if isinstance(err, KeyError):
        return f"missing {text}"
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _like(ref: Any, leaf: np.ndarray) -> Any:
    # Give the leaf back the exact kind of the template's: a Python scalar stays one, a
    # numpy array stays numpy, and a weakly typed JAX scalar stays weakly typed (weak types
    # change dtype promotion, hence numbers, in the jitted update).
    if isinstance(ref, bool | int | float):
        return type(ref)(leaf.item())
    if isinstance(ref, np.ndarray | np.generic):
        return np.asarray(leaf, ref.dtype).copy()
    if getattr(ref, "weak_type", False):
        if leaf.ndim == 0:
            return jax.numpy.asarray(leaf.item())
        from jax._src.lax import lax as lax_internal  # no public API for weak arrays

        return lax_internal._convert_element_type(leaf, ref.dtype, weak_type=True)
    return jax.numpy.asarray(leaf, ref.dtype)


def restore_agent_state(template: Any, leaves: list[np.ndarray]) -> Any:
    """Put checkpointed leaves back into the structure of ``template``.

    Args:
      template: a state of the same agent and config (e.g. ``agent.init(...)``).
      leaves: :attr:`Checkpoint.agent_leaves`.

    Returns:
      The restored state (JAX arrays; PRNG-key leaves re-wrapped with their implementation).

    Raises:
      InputError: the number, shapes or dtypes of the leaves differ from ``template``'s
        (a checkpoint of another agent or config).
    """
    ref, treedef = jax.tree_util.tree_flatten(template)
    if len(ref) != len(leaves):
        raise InputError(
            f"--resume: checkpoint holds {len(leaves)} agent arrays, this agent has {len(ref)}"
        )
    out = []
    for i, (r, leaf) in enumerate(zip(ref, leaves, strict=True)):
        if _is_key(r):
            data = np.asarray(jax.random.key_data(r))
            if data.shape != leaf.shape or data.dtype != leaf.dtype:
                raise InputError(f"--resume: agent key {i} does not match this agent's state")
            out.append(
                jax.random.wrap_key_data(jax.numpy.asarray(leaf), impl=jax.random.key_impl(r))
            )
            continue
        r_np = np.asarray(r)
        if r_np.shape != leaf.shape or r_np.dtype != leaf.dtype:
            raise InputError(
                f"--resume: agent array {i} has shape {leaf.shape} {leaf.dtype}, "
                f"this agent expects {r_np.shape} {r_np.dtype}"
            )
        out.append(_like(r, leaf))
    return jax.tree_util.tree_unflatten(treedef, out)
