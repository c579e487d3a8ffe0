"""Write datasets in D4RL layout (and Minari layout), atomically, with metadata attributes.

The file is written to a temporary sibling and renamed into place, so a reader never
sees a half-written dataset, and an existing file is replaced only when asked.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl._version import __version__
from frugalrl.core.errors import InputError
from frugalrl.offline.dataset import OfflineDataset


def _attr_value(v: Any) -> Any:
    if isinstance(v, str | int | float | bool | np.integer | np.floating):
        return v
    return json.dumps(v)  # lists and dicts as JSON text


def _atomic_h5(path: Path, fill: Any, overwrite: bool) -> Path:
    import h5py

    if path.exists() and not overwrite:
        raise InputError(f"path: {path} exists; pass overwrite=True to replace it")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            fill(f)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_d4rl(
    path: str | os.PathLike[str],
    dataset: OfflineDataset,
    *,
    metadata: dict[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Write ``dataset`` as a D4RL-layout HDF5 file.

    Flat ``observations``, ``actions``, ``rewards``, ``terminals``, ``timeouts`` and,
    when every next state is known, ``next_observations``; root attributes hold
    ``dataset.metadata`` updated by ``metadata`` (e.g. ``policy``, ``steps``, ``seed``,
    ``env_id``), plus
    ``frugalrl_version``. Non-scalar metadata is stored as JSON text.

    Args:
      path: destination ``.hdf5``.
      dataset: the data.
      metadata: extra attributes.
      overwrite: replace an existing file.

    Returns:
      The path written.
    """
    meta = {**dataset.metadata, **(metadata or {}), "frugalrl_version": __version__}

    def fill(f: Any) -> None:
        f.create_dataset("observations", data=dataset.observations, compression="gzip")
        if dataset.has_next_obs.all():  # else unknown next states would read back as zeros
            f.create_dataset(
                "next_observations", data=dataset.next_observations, compression="gzip"
            )
        f.create_dataset("actions", data=dataset.actions, compression="gzip")
        f.create_dataset("rewards", data=dataset.rewards)
        f.create_dataset("terminals", data=dataset.terminals)
        f.create_dataset("timeouts", data=dataset.timeouts)
        for k, v in dataset.extras.items():
            f.create_dataset(k, data=v)
        for k, v in meta.items():
            f.attrs[str(k)] = _attr_value(v)

    return _atomic_h5(Path(path), fill, overwrite)


def write_minari(
    path: str | os.PathLike[str],
    dataset: OfflineDataset,
    *,
    metadata: dict[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Write ``dataset`` in Minari's episode-group layout (``episode_{i}`` groups).

    Each episode's ``observations`` has ``T + 1`` rows (the last is the final next
    state, zeros when unknown). Root attributes ``total_episodes``, ``total_steps`` and
    the metadata.

    Args:
      path: destination ``.hdf5``.
      dataset: the data.
      metadata: extra attributes (e.g. ``env_spec``, ``ref_min_score``).
      overwrite: replace an existing file.

    Returns:
      The path written.
    """
    meta = {**dataset.metadata, **(metadata or {}), "frugalrl_version": __version__}

    def fill(f: Any) -> None:
        for i, (s, e) in enumerate(zip(dataset.episode_starts, dataset.episode_ends, strict=True)):
            g = f.create_group(f"episode_{i}")
            obs = np.concatenate([dataset.observations[s:e], dataset.next_observations[e - 1 : e]])
            g.create_dataset("observations", data=obs)
            g.create_dataset("actions", data=dataset.actions[s:e])
            g.create_dataset("rewards", data=dataset.rewards[s:e])
            g.create_dataset("terminations", data=dataset.terminals[s:e])
            g.create_dataset("truncations", data=dataset.timeouts[s:e])
            g.attrs["id"] = i
            g.attrs["total_steps"] = int(e - s)
        f.attrs["total_episodes"] = dataset.num_episodes
        f.attrs["total_steps"] = dataset.size
        for k, v in meta.items():
            f.attrs[str(k)] = _attr_value(v)

    return _atomic_h5(Path(path), fill, overwrite)
