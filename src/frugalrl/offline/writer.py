"""Write datasets in D4RL layout and in Minari's layout, atomically, with metadata.

Files and dataset folders are written to a temporary sibling and renamed into place, so
a reader never sees a half-written dataset, and an existing one is replaced only when
asked.

:func:`write_minari` writes either one HDF5 file (``episode_{i}`` groups, no extra
package needed) or a whole Minari dataset folder, ``<root>/<dataset_id>/data/`` holding
``main_data.hdf5`` and ``metadata.json``, the on-disk layout of Minari 0.5's HDF5
storage, so ``minari.load_dataset(dataset_id)`` opens it when ``MINARI_DATASETS_PATH``
is ``root``. Minari itself is not needed to write either.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import shutil
import tempfile
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl._version import __version__
from frugalrl.core.errors import InputError
from frugalrl.offline.dataset import OfflineDataset
from frugalrl.offline.loaders import DATASET_ID_RE, MAIN_FILE, METADATA_FILE

MINARI_FORMAT_VERSION = "0.5.4"
"""The Minari release whose on-disk format :func:`write_minari` writes (recorded as
``minari_version`` when Minari is not installed; the installed version otherwise, since
Minari refuses datasets of versions it does not know)."""

# metadata.json keys Minari computes or interprets itself; user metadata never sets them
_MINARI_OWN = (
    "dataset_id",
    "total_episodes",
    "total_steps",
    "data_format",
    "jpeg_encoding",
    "observation_space",
    "action_space",
    "minari_version",
    "env_spec",
    "eval_env_spec",
    "combined_datasets",
)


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


def _atomic_dir(final: Path, fill: Callable[[Path], None], overwrite: bool) -> Path:
    """Fill a hidden temporary sibling folder, then rename it to ``final``."""
    if final.exists() and not overwrite:
        raise InputError(f"dataset_id: {final} exists; pass overwrite=True to replace it")
    final.parent.mkdir(parents=True, exist_ok=True)
    # hidden names: Minari's dataset listing skips folders starting with "."
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent))
    try:
        fill(tmp)
        if final.exists():
            old = final.parent / f".{final.name}.{uuid.uuid4().hex}.old"
            os.rename(final, old)
            os.rename(tmp, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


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


def _fill_episodes(f: Any, dataset: OfflineDataset, meta: dict[str, Any]) -> None:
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


def _box(low: float, high: float, shape: tuple[int, ...], dtype: np.dtype[Any]) -> str:
    """A ``gymnasium.spaces.Box`` as Minari serialises it (``serialize_space``)."""
    bound = dtype if np.issubdtype(dtype, np.floating) else np.dtype(np.float64)
    return json.dumps(
        {
            "type": "Box",
            "dtype": str(bound),
            "shape": list(shape),
            "low": np.full(shape, low, bound).tolist(),
            "high": np.full(shape, high, bound).tolist(),
        }
    )


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple | set | frozenset):
        return [_jsonable(x) for x in v]
    if v is None or isinstance(v, str | int | float | bool):
        return v
    return str(v)


def _env_spec_json(meta: dict[str, Any]) -> str | None:
    """Gymnasium EnvSpec JSON (what Minari's ``env_spec`` holds) from ``env_spec``
    (EnvSpec JSON or an environment id) or ``env_id``; ``None`` when unknown."""
    given = meta.get("env_spec", meta.get("env_id"))
    if not isinstance(given, str):
        return None
    try:
        parsed = json.loads(given)
        if isinstance(parsed, dict) and "id" in parsed:
            return given
    except ValueError:
        pass
    try:
        import gymnasium

        return str(gymnasium.spec(given).to_json())
    except Exception:  # an unregistered or unserialisable env: Minari allows no env_spec
        return None


def _minari_version() -> str:
    try:
        return importlib.metadata.version("minari")
    except importlib.metadata.PackageNotFoundError:
        return MINARI_FORMAT_VERSION


def _minari_metadata(
    dataset: OfflineDataset, dataset_id: str, metadata: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The ``metadata.json`` of a Minari dataset folder holding ``dataset``.

    Minari's own keys (``dataset_id``, ``total_episodes``, ``total_steps``,
    ``data_format``, ``jpeg_encoding``, ``observation_space``, ``action_space``,
    ``minari_version``, ``env_spec`` when the environment id is registered) followed by
    ``dataset.metadata`` updated by ``metadata`` (``author`` and ``author_email`` as
    lists, as Minari stores them). Observations get an unbounded ``Box``, actions the
    ``Box`` ``[-1, 1]`` every :class:`OfflineDataset` lies in.

    Args:
      dataset: the data.
      dataset_id: ``(namespace/)name-v(version)``.
      metadata: extra keys.

    Returns:
      A JSON-serialisable dict.
    """
    user = {**dataset.metadata, **(metadata or {})}
    out: dict[str, Any] = {
        "dataset_id": dataset_id,
        "total_episodes": int(dataset.num_episodes),
        "total_steps": int(dataset.size),
        "data_format": "hdf5",
        "jpeg_encoding": False,
        "observation_space": _box(-np.inf, np.inf, (dataset.obs_dim,), dataset.observations.dtype),
        "action_space": _box(-1.0, 1.0, (dataset.act_dim,), dataset.actions.dtype),
        "minari_version": _minari_version(),
    }
    spec = _env_spec_json(user)
    if spec is not None:
        out["env_spec"] = spec
    for k, v in user.items():
        if k in _MINARI_OWN:
            continue
        if k in ("author", "author_email") and isinstance(v, str):
            v = [v]  # Minari reads these as sets; a bare string would become its letters
        out[str(k)] = _jsonable(v)
    out["frugalrl_version"] = __version__
    return out


def write_minari(
    path: str | os.PathLike[str],
    dataset: OfflineDataset,
    *,
    dataset_id: str | None = None,
    metadata: dict[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Write ``dataset`` in Minari's layout: one HDF5 file, or a Minari dataset folder.

    Each episode is a group ``episode_{i}`` whose ``observations`` has ``T + 1`` rows
    (the last is the final next state, zeros when unknown), with ``actions``,
    ``rewards``, ``terminations``, ``truncations``; the file's root attributes hold
    ``total_episodes``, ``total_steps`` and the metadata.

    - ``path`` ending in ``.hdf5`` / ``.h5``: only that file is written.
    - otherwise ``path`` is a Minari datasets root and ``dataset_id`` is required: the
      folder ``path/dataset_id`` gets ``data/main_data.hdf5`` and ``data/metadata.json``
      (Minari's own keys, then the metadata), which ``minari.load_dataset(dataset_id)`` opens
      when ``MINARI_DATASETS_PATH`` is ``path``, and :func:`~frugalrl.offline.load_dataset`
      opens by the id, the folder, its ``data/`` folder or the file.

    Args:
      path: destination ``.hdf5`` file, or the datasets root folder (e.g.
        :func:`~frugalrl.offline.minari_root`).
      dataset: the data.
      dataset_id: ``(namespace/)name-v(version)``, e.g. ``"frugalrl/hopper-random-v0"``
        (folder form; with a file it is stored as an attribute).
      metadata: extra attributes / metadata keys (e.g. ``env_spec`` or ``env_id``,
        ``ref_min_score``, ``ref_max_score``, ``author``, ``algorithm_name``).
      overwrite: replace an existing file or dataset folder.

    Returns:
      The file written, or the dataset folder ``path/dataset_id``.

    Raises:
      InputError: a malformed or missing ``dataset_id``, or an existing destination
        without ``overwrite``.
    """
    dst = Path(path)
    if dataset_id is not None and (
        not isinstance(dataset_id, str) or not DATASET_ID_RE.fullmatch(dataset_id)
    ):
        raise InputError(
            f"dataset_id: {dataset_id!r} is not a Minari id; expected "
            "(namespace/)name-v(version), e.g. 'frugalrl/hopper-random-v0'"
        )
    extra = dict(metadata or {})
    if dataset_id is not None:
        extra["dataset_id"] = dataset_id
    meta = {**dataset.metadata, **extra, "frugalrl_version": __version__}
    if dst.suffix.lower() in (".hdf5", ".h5"):
        return _atomic_h5(dst, lambda f: _fill_episodes(f, dataset, meta), overwrite)
    if dataset_id is None:
        raise InputError(
            f"dataset_id: required to write a Minari dataset folder under {dst} "
            "(or give a path ending in .hdf5 for the file alone)"
        )
    if dst.exists() and not dst.is_dir():
        raise InputError(f"path: {dst} is a file; expected the Minari datasets root folder")
    info = _minari_metadata(dataset, dataset_id, metadata)

    def fill(folder: Path) -> None:
        import h5py

        data = folder / "data"
        data.mkdir()
        with h5py.File(data / MAIN_FILE, "w") as f:
            _fill_episodes(f, dataset, meta)
        (data / METADATA_FILE).write_text(json.dumps(info, indent=1))

    return _atomic_dir(dst / dataset_id, fill, overwrite)
