"""Save and load a trained DynE action space, so one pretraining serves a task family.

A saved embedding is a folder with ``embedding.npz`` (the encoder and decoder weights
and the z whitening) and ``embedding.json`` (format version, k, the action space's
bounds, sizes, ``max_embedding``, activation). Both are written atomically. Loading with
``action_space=`` (or :func:`check_compatible` on an env) refuses an embedding trained
for a different action space.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

import jax.numpy as jnp
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError
from frugalrl.core.io import atomic_write_bytes, atomic_write_json, read_json
from frugalrl.core.networks import MLPParams
from frugalrl.dyne.decoder import ActionEmbedding

FORMAT = "frugalrl-dyne-action-embedding"
VERSION = 1


def _flatten(prefix: str, params: MLPParams) -> dict[str, np.ndarray]:
    return {
        f"{prefix}/{i}/{name}": np.asarray(layer[name])
        for i, layer in enumerate(params)
        for name in ("w", "b")
    }


def _unflatten(prefix: str, arrays: Any, layers: int) -> MLPParams:
    return [
        {name: jnp.asarray(arrays[f"{prefix}/{i}/{name}"]) for name in ("w", "b")}
        for i in range(layers)
    ]


def save_embedding(path: str | os.PathLike[str], embedding: ActionEmbedding) -> Path:
    """Write ``embedding`` to the folder ``path`` (created if missing).

    Args:
      path: destination folder.
      embedding: from :func:`~frugalrl.dyne.decoder.train_decoder`.

    Returns:
      The folder.
    """
    if not isinstance(embedding, ActionEmbedding):
        raise InputError(f"embedding: expected an ActionEmbedding, got {type(embedding)}")
    folder = Path(path)
    arrays = {
        **_flatten("encoder", embedding.encoder),
        **_flatten("decoder", embedding.decoder),
        "z_mean": embedding.z_mean,
        "z_std": embedding.z_std,
    }
    buf = io.BytesIO()
    np.savez(buf, **arrays)  # type: ignore[arg-type]
    atomic_write_bytes(folder / "embedding.npz", buf.getvalue())
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "k": embedding.k,
        "action_low": embedding.action_low.tolist(),
        "action_high": embedding.action_high.tolist(),
        "embed_dim": embedding.embed_dim,
        "encoder_layers": len(embedding.encoder),
        "decoder_layers": len(embedding.decoder),
        "max_embedding": embedding.max_embedding,
        "activation": embedding.activation,
    }
    atomic_write_json(folder / "embedding.json", meta)
    return folder


def check_compatible(embedding: ActionEmbedding, action_space: Any) -> None:
    """Raise :class:`InputError` unless ``action_space`` is the Box it was trained for."""
    if not isinstance(action_space, spaces.Box) or action_space.shape != (embedding.action_dim,):
        raise InputError(
            f"action_space: the embedding was trained for a Box of shape "
            f"({embedding.action_dim},), got {action_space}"
        )
    if not (
        np.allclose(action_space.low, embedding.action_low)
        and np.allclose(action_space.high, embedding.action_high)
    ):
        raise InputError(
            "action_space: bounds differ from the embedding's "
            f"[{embedding.action_low.tolist()}, {embedding.action_high.tolist()}]"
        )


def load_embedding(path: str | os.PathLike[str], *, action_space: Any = None) -> ActionEmbedding:
    """Read an embedding written by :func:`save_embedding`.

    Args:
      path: the folder.
      action_space: if given, the env's action space; a mismatch raises InputError.

    Returns:
      The embedding.
    """
    folder = Path(path)
    meta_path, npz_path = folder / "embedding.json", folder / "embedding.npz"
    if not meta_path.is_file() or not npz_path.is_file():
        raise InputError(f"path: {folder} holds no saved DynE embedding")
    meta = read_json(meta_path)
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise InputError(f"path: {meta_path} is not a DynE embedding")
    if meta.get("version") != VERSION:
        raise InputError(f"path: unsupported embedding version {meta.get('version')!r}")
    with np.load(npz_path) as arrays:
        emb = ActionEmbedding(
            k=int(meta["k"]),
            action_low=np.asarray(meta["action_low"], np.float32),
            action_high=np.asarray(meta["action_high"], np.float32),
            encoder=_unflatten("encoder", arrays, int(meta["encoder_layers"])),
            decoder=_unflatten("decoder", arrays, int(meta["decoder_layers"])),
            z_mean=np.asarray(arrays["z_mean"]),
            z_std=np.asarray(arrays["z_std"]),
            max_embedding=float(meta["max_embedding"]),
            activation=str(meta["activation"]),
        )
    if action_space is not None:
        check_compatible(emb, action_space)
    return emb
