"""Read offline datasets a user already has: D4RL flat HDF5 and Minari episode groups.

- **D4RL** (Fu et al. 2020): flat arrays ``observations``, ``actions``, ``rewards``,
  ``terminals``, ``timeouts`` (and optionally ``next_observations``) at the file root.
- **Minari**: groups ``episode_{i}`` with ``observations`` (``T + 1`` rows, a dataset or
  a group of datasets for dict spaces, flattened in sorted key order), ``actions``,
  ``rewards``, ``terminations``, ``truncations`` (``T`` rows); file attributes
  ``total_episodes``, ``total_steps``, ``env_spec``, ``ref_min_score``,
  ``ref_max_score``. Besides the HDF5 file, a Minari dataset is found by its folder
  (``<root>/<dataset_id>``), that folder's ``data/`` folder, or its dataset id, looked
  up under the Minari root (:func:`minari_root`, as ``minari.load_dataset`` does); the
  ``data/metadata.json`` beside ``main_data.hdf5`` is read into the metadata. Minari
  itself is not needed to read.

Files are opened read-only: nothing is ever written to the user's file. Both give the
same :class:`~frugalrl.offline.dataset.OfflineDataset`.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any, Literal

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.offline._validate import REQUIRED, rescale, validate_flat
from frugalrl.offline.dataset import OfflineDataset

Format = Literal["auto", "d4rl", "minari"]
EXTRAS = ("infos/qpos", "infos/qvel")
"""Per-step D4RL arrays kept as ``OfflineDataset.extras`` (simulator states)."""
RescaleArg = bool | tuple[Any, Any]


MAIN_FILE = "main_data.hdf5"
METADATA_FILE = "metadata.json"
DATASET_ID_RE = re.compile(r"(?:[-_\w][-_\w/]*[-_\w]+/)?[-_\w]+?-v\d+")
"""Minari's dataset ids, ``(namespace/)name-v(version)`` (no dots, so no ``..``)."""


def minari_root() -> Path:
    """Minari's datasets root: ``$MINARI_DATASETS_PATH``, else ``~/.minari/datasets``.

    The folder Minari resolves dataset ids under (nothing is created).
    """
    env = os.environ.get("MINARI_DATASETS_PATH")
    return Path(env) if env else Path.home() / ".minari" / "datasets"


def _resolve(path: str | os.PathLike[str]) -> Path:
    """The HDF5 file that ``path`` names: a file, a Minari dataset folder, its ``data/``
    folder, or a Minari dataset id under :func:`minari_root` (an existing path wins)."""
    p = Path(path)
    if p.is_dir():
        for cand in (p / "data" / MAIN_FILE, p / MAIN_FILE):
            if cand.is_file():
                return cand
        raise InputError(
            f"data: {path} is a folder without data/{MAIN_FILE} or {MAIN_FILE} (not a "
            "Minari dataset folder); give an .hdf5 file, a Minari dataset folder, its "
            "data/ folder or a Minari dataset id"
        )
    if p.exists():
        return p
    name = os.fspath(path)
    if isinstance(name, str) and DATASET_ID_RE.fullmatch(name):
        root = minari_root()
        cand = root / name / "data" / MAIN_FILE
        if cand.is_file():
            return cand
        raise InputError(
            f"data: no such file, folder or Minari dataset id: {name} (no {cand}; the "
            "Minari root is $MINARI_DATASETS_PATH, else ~/.minari/datasets; nothing is "
            "downloaded)"
        )
    raise InputError(f"data: no such file: {path}")


def _open(path: str | os.PathLike[str]):
    import h5py

    p = _resolve(path)
    try:
        return h5py.File(p, "r"), p
    except OSError as err:
        raise InputError(f"data: {path} is not a readable HDF5 file ({err})") from None


def _minari_json(p: Path) -> dict[str, Any]:
    """The ``metadata.json`` beside a Minari ``main_data.hdf5`` (empty when there is none)."""
    meta_path = p.parent / METADATA_FILE
    if p.name != MAIN_FILE or not meta_path.is_file():
        return {}
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise InputError(f"data: {meta_path} is not readable JSON ({err})") from None
    if not isinstance(meta, dict):
        raise InputError(f"data: {meta_path} holds {type(meta).__name__}, expected an object")
    return {str(k): v for k, v in meta.items()}


def _refuse_foreign(f: Any, path: Any) -> None:
    """Refuse data that lives outside the file: external links, virtual datasets and
    datasets with external raw storage would read other files (of anyone's choosing)."""
    import h5py

    # h5py stops a visit at the first non-None return (an exception raised inside the
    # callback would be mangled by its C layer), so the callbacks return the message
    def links(name: str, link: Any) -> str | None:
        if isinstance(link, h5py.ExternalLink):
            return f"{name}: is an HDF5 external link to {link.filename}:{link.path}"
        return None

    def datasets(name: str, obj: Any) -> str | None:
        if isinstance(obj, h5py.Dataset) and (obj.is_virtual or obj.external):
            return f"{name}: is " + (
                "a virtual dataset" if obj.is_virtual else "stored in external raw files"
            )
        return None

    problem = f.visititems_links(links) or f.visititems(datasets)
    if problem:
        raise InputError(f"{problem}; frugalrl reads only data stored in {path} itself")


def _array(node: Any, key: str) -> np.ndarray:
    """The array of a dataset node; refuses a group or a non-numeric dtype (names ``key``)."""
    import h5py

    if not isinstance(node, h5py.Dataset):
        raise InputError(f"{key}: expected an array (an HDF5 dataset), got a group")
    if node.dtype.kind == "c":
        raise InputError(f"{key}: holds complex numbers ({node.dtype}); expected reals")
    if node.dtype.kind not in "biuf":
        raise InputError(f"{key}: expected numbers, got dtype {node.dtype}")
    return np.asarray(node[()])


def _read(parent: Any, key: str, where: str = "") -> np.ndarray:
    """The array at ``parent[key]`` (see :func:`_array`); ``where`` prefixes the key."""
    return _array(parent[key], f"{where}{key}")


def _attrs(obj: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in obj.attrs.items():
        if isinstance(v, bytes):
            v = v.decode("utf-8", "replace")
        elif isinstance(v, np.ndarray):
            v = v.tolist()
        elif isinstance(v, np.generic):
            v = v.item()
        out[str(k)] = v
    return out


def _read_obs(node: Any, key: str) -> np.ndarray:
    import h5py

    if isinstance(node, h5py.Group):
        leaves: list[np.ndarray] = []

        def visit(name: str, obj: Any) -> None:
            if isinstance(obj, h5py.Dataset):
                leaves.append((name, obj[()]))  # type: ignore[arg-type]

        node.visititems(visit)
        for name, arr in leaves:
            kind = np.asarray(arr).dtype.kind
            if kind not in "biuf":
                raise InputError(
                    f"{key}/{name}: expected numbers, got dtype {np.asarray(arr).dtype}"
                )
            if np.ndim(arr) == 0:
                raise InputError(f"{key}/{name}: expected one row per step, got a scalar")
        if not leaves:
            raise InputError(f"{key}: empty group")
        leaves.sort(key=lambda t: t[0])  # type: ignore[arg-type, return-value]
        arrs = [np.asarray(a).reshape(np.asarray(a).shape[0], -1) for _, a in leaves]  # type: ignore[misc]
        if len({a.shape[0] for a in arrs}) != 1:
            raise InputError(f"{key}: sub-arrays of different lengths")
        return np.concatenate(arrs, axis=1)
    arr = _array(node, key)
    if arr.ndim == 0:
        raise InputError(f"{key}: expected one row per step, got a scalar")
    return arr


def _apply_rescale(actions: np.ndarray, rescale_actions: RescaleArg, meta: dict[str, Any]):
    if rescale_actions is False:
        return actions
    acts = np.asarray(actions, np.float64)
    if acts.ndim == 1:
        acts = acts[:, None]
    if rescale_actions is True:
        low, high = acts.min(0), acts.max(0)
        same = high <= low
        low, high = np.where(same, low - 1.0, low), np.where(same, high + 1.0, high)
    else:
        try:
            low, high = rescale_actions  # type: ignore[misc]
        except (TypeError, ValueError):
            raise InputError("rescale_actions: expected True, False or (low, high)") from None
    if not (np.all(np.isfinite(acts))):
        return actions  # let validation name the NaN
    meta["action_rescaled_from"] = {
        "low": np.broadcast_to(np.asarray(low, float), acts.shape[1:]).tolist(),
        "high": np.broadcast_to(np.asarray(high, float), acts.shape[1:]).tolist(),
    }
    return rescale(acts, low, high)


def load_d4rl(
    path: str | os.PathLike[str], *, rescale_actions: RescaleArg = False, normalize: bool = False
) -> OfflineDataset:
    """Load a D4RL-layout HDF5 file.

    Args:
      path: the ``.hdf5`` file.
      rescale_actions: ``False`` (actions must already lie in ``[-1, 1]``), ``True`` (map
        the data's per-dimension ``[min, max]`` onto ``[-1, 1]``) or ``(low, high)`` bounds.
      normalize: standardise observations with the data's statistics.

    Returns:
      The dataset; ``metadata`` holds the file's root attributes and ``source``.

    Raises:
      InputError: missing/ill-shaped/non-finite arrays, actions out of range, a missing,
        truncated or non-HDF5 file (the message names the key or ``data``).
    """
    from frugalrl.offline.dataset import make_dataset

    f, p = _open(path)
    try:
        with f:
            _refuse_foreign(f, path)
            missing = [k for k in REQUIRED if k not in f]
            if missing:
                raise InputError(
                    f"{missing[0]}: missing from {path} (a D4RL file needs {REQUIRED})"
                )
            arrays = {k: _read(f, k) for k in REQUIRED}
            nxt = _read(f, "next_observations") if "next_observations" in f else None
            extras = {k: _read(f, k) for k in EXTRAS if k in f}
            meta = _attrs(f)
    except OSError as err:
        raise InputError(f"data: cannot read {path} ({err})") from None
    meta.update(source=str(p), format="d4rl")
    arrays["actions"] = _apply_rescale(arrays["actions"], rescale_actions, meta)
    ds = make_dataset(**arrays, next_observations=nxt, metadata=meta, extras=extras)
    return ds.normalized() if normalize else ds


def load_minari(
    path: str | os.PathLike[str], *, rescale_actions: RescaleArg = False, normalize: bool = False
) -> OfflineDataset:
    """Load a Minari dataset: its id, its folder, its ``data/`` folder or its HDF5 file.

    Args:
      path: the ``main_data.hdf5`` file (or any file in that layout), the dataset
        folder ``<root>/<dataset_id>``, its ``data/`` folder, or the dataset id (e.g.
        ``"D4RL/door/human-v2"``), looked up under :func:`minari_root` when no such
        path exists. Nothing is downloaded.
      rescale_actions: as in :func:`load_d4rl`.
      normalize: standardise observations with the data's statistics.

    Returns:
      The dataset, episodes in numeric order of their ``episode_{i}`` names; its
      ``metadata`` holds ``metadata.json`` (when present) and the file's attributes.

    Raises:
      InputError: naming ``episode_{i}/key`` for missing or inconsistent arrays, or
        ``data`` for a path or dataset id that does not exist.
    """
    from frugalrl.offline.dataset import OfflineDataset

    f, p = _open(path)
    raw: list[dict[str, np.ndarray]] = []
    try:
        with f:
            names = [k for k in f if k.startswith("episode_")]
            if not names:
                raise InputError(f"episode_0: no episode_{{i}} groups in {path}")
            try:
                names.sort(key=lambda k: int(k.split("_", 1)[1]))
            except ValueError:
                raise InputError(
                    f"episode_*: unexpected group name in {sorted(names)[:3]}"
                ) from None
            meta = {**_minari_json(p), **_attrs(f)}
            _refuse_foreign(f, path)
            import h5py

            for name in names:
                g = f[name]
                if not isinstance(g, h5py.Group):
                    raise InputError(f"{name}: expected an episode group, got a dataset")
                for key in ("observations", "actions", "rewards", "terminations", "truncations"):
                    if key not in g:
                        raise InputError(f"{name}/{key}: missing")
                obs = _read_obs(g["observations"], f"{name}/observations")
                actions = _read(g, "actions", f"{name}/")
                rewards = _read(g, "rewards", f"{name}/")
                t = rewards.reshape(-1).shape[0]
                if actions.ndim == 0 or actions.shape[0] != t:
                    raise InputError(
                        f"{name}/rewards: {t} rows, but {name}/actions has "
                        f"{actions.shape[0] if actions.ndim else 0} (both hold T rows)"
                    )
                if obs.shape[0] != t + 1:
                    raise InputError(
                        f"{name}/observations: expected {t + 1} rows (T + 1, T = {t} from "
                        f"{name}/rewards and actions), got {obs.shape[0]}"
                    )
                raw.append(
                    {
                        "observations": obs[:-1],
                        "next_observations": obs[1:],
                        "actions": actions,
                        "rewards": rewards,
                        "terminals": _read(g, "terminations", f"{name}/"),
                        "timeouts": _read(g, "truncations", f"{name}/"),
                    }
                )
    except OSError as err:
        raise InputError(f"data: cannot read {path} ({err})") from None
    meta.update(source=str(p), format="minari")
    if rescale_actions is not False:
        acts = [a["actions"].reshape(a["actions"].shape[0], -1) for a in raw]
        if len({a.shape[1] for a in acts}) == 1:
            cut = np.cumsum([a.shape[0] for a in acts])[:-1]
            scaled = _apply_rescale(np.concatenate(acts), rescale_actions, meta)
            for ep, a in zip(raw, np.split(scaled, cut), strict=True):
                ep["actions"] = a
    parts: dict[str, list[np.ndarray]] = {}
    for name, ep in zip(names, raw, strict=True):
        clean = validate_flat(ep, where=f"{name}/", min_steps=1)
        if not (clean["terminals"][-1] or clean["timeouts"][-1]):
            clean["timeouts"][-1] = True  # an episode always ends at its last step
        for k, v in clean.items():
            parts.setdefault(k, []).append(v)
    dims = {
        (o.shape[1], a.shape[1])
        for o, a in zip(parts["observations"], parts["actions"], strict=True)
    }
    if len(dims) != 1:
        raise InputError(f"episode_*: episodes with different (obs_dim, act_dim): {sorted(dims)}")
    cat = {k: np.concatenate(v) for k, v in parts.items()}
    ds = OfflineDataset(
        observations=cat["observations"],
        actions=cat["actions"],
        rewards=cat["rewards"],
        next_observations=cat["next_observations"],
        terminals=cat["terminals"],
        timeouts=cat["timeouts"],
        has_next_obs=np.ones(cat["rewards"].shape[0], bool),
        metadata=meta,
    )
    return ds.normalized() if normalize else ds


def detect_format(path: str | os.PathLike[str]) -> Literal["d4rl", "minari"]:
    """Tell a D4RL file from a Minari one by its top-level keys.

    Args:
      path: HDF5 file, or a Minari dataset folder, ``data/`` folder or id.

    Returns:
      ``"d4rl"`` or ``"minari"``.

    Raises:
      InputError: neither layout (the message lists what the file holds).
    """
    f, _ = _open(path)
    try:
        with f:
            keys = list(f.keys())
    except OSError as err:
        raise InputError(f"data: cannot read {path} ({err})") from None
    if any(k.startswith("episode_") for k in keys):
        return "minari"
    if "observations" in keys:
        return "d4rl"
    raise InputError(
        f"data: {path} is neither D4RL (flat 'observations', ...) nor Minari "
        f"('episode_{{i}}' groups); top-level keys: {keys[:10]}"
    )


def load_dataset(
    path: str | os.PathLike[str],
    *,
    format: Format = "auto",
    rescale_actions: RescaleArg = False,
    normalize: bool = False,
) -> OfflineDataset:
    """Load a D4RL or Minari HDF5 dataset (layout detected unless ``format`` says).

    Args:
      path: the file, or for Minari data also the dataset folder, its ``data/``
        folder or the dataset id (see :func:`load_minari`).
      format: ``"auto"``, ``"d4rl"`` or ``"minari"``.
      rescale_actions: see :func:`load_d4rl`.
      normalize: standardise observations.

    Returns:
      The :class:`OfflineDataset`.
    """
    if format not in ("auto", "d4rl", "minari"):
        raise InputError(f"format: expected auto, d4rl or minari, got {format!r}")
    fmt = detect_format(path) if format == "auto" else format
    loader = load_d4rl if fmt == "d4rl" else load_minari
    return loader(path, rescale_actions=rescale_actions, normalize=normalize)
