"""Pixel models on disk: a folder with ``model.npz`` (the weights, leaves in tree order)
and ``model.json`` (format, config, shapes and action bounds)."""

from __future__ import annotations

import io
import json
import os
from dataclasses import asdict
from pathlib import Path

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.core.io import atomic_write_bytes, atomic_write_json, read_json
from frugalrl.dyne.pixel_config import PixelDynEConfig
from frugalrl.dyne.pixel_params import PixelModel, init_pixel_params

FORMAT = "frugalrl-pixel-model"
VERSION = 1


def save_pixel_model(path: str | os.PathLike[str], model: PixelModel) -> Path:
    """Write ``model`` to the folder ``path``: ``model.npz`` (weights) + ``model.json``."""
    if not isinstance(model, PixelModel):
        raise InputError(f"model: expected a PixelModel, got {type(model).__name__}")
    folder = Path(path)
    leaves = jax.tree_util.tree_leaves(model.params)
    buf = io.BytesIO()
    np.savez(buf, **{f"p{i}": np.asarray(v) for i, v in enumerate(leaves)})  # type: ignore[arg-type]
    atomic_write_bytes(folder / "model.npz", buf.getvalue())
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "config": asdict(model.config),
        "size": model.size,
        "stack": model.stack,
        "k": model.k,
        "predict_frames": model.predict_frames,
        "action_low": model.action_low.tolist(),
        "action_high": model.action_high.tolist(),
    }
    atomic_write_json(folder / "model.json", meta)
    return folder


def load_pixel_model(path: str | os.PathLike[str]) -> PixelModel:
    """Read a model written by :func:`save_pixel_model`."""
    folder = Path(path)
    try:
        meta = read_json(folder / "model.json")
        arrays = np.load(folder / "model.npz")
    except (OSError, ValueError, json.JSONDecodeError) as err:
        raise InputError(f"path: cannot read a pixel model from {folder}: {err}") from err
    if not isinstance(meta, dict) or meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise InputError(f"path: {folder} does not hold a {FORMAT} v{VERSION}")
    config = PixelDynEConfig(**meta["config"])
    low = np.asarray(meta["action_low"], np.float32)
    template = init_pixel_params(
        jax.random.key(0),
        config,
        size=meta["size"],
        stack=meta["stack"],
        action_dim=int(low.shape[0]),
        k=meta["k"],
        predict_frames=meta["predict_frames"],
    )
    leaves, treedef = jax.tree_util.tree_flatten(template)
    try:
        loaded = [np.asarray(arrays[f"p{i}"]) for i in range(len(leaves))]
    except KeyError as err:
        raise InputError(f"path: {folder}/model.npz is missing weights ({err})") from err
    for got, want in zip(loaded, leaves, strict=True):
        if got.shape != want.shape:
            raise InputError(
                f"path: {folder}/model.npz has a weight of shape {got.shape}, expected {want.shape}"
            )
    return PixelModel(
        config=config,
        params=jax.tree_util.tree_unflatten(treedef, loaded),
        size=int(meta["size"]),
        stack=int(meta["stack"]),
        k=int(meta["k"]),
        predict_frames=int(meta["predict_frames"]),
        action_low=low,
        action_high=np.asarray(meta["action_high"], np.float32),
    )
