"""A d3rlpy-like front door: ``OfflineAgent(algo).fit(dataset)``, ``predict``, save/load.

The class only holds state at the edge (a :class:`~frugalrl.offline.drivers.FitResult`,
the config, observation statistics); the work is the pure functions of
:mod:`frugalrl.offline.drivers`.
"""

from __future__ import annotations

import dataclasses
import io
import os
import zipfile
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.errors import DamagedFileError, InputError
from frugalrl.core.io import atomic_write_bytes, atomic_write_json, read_json
from frugalrl.core.progress import resolve_progress
from frugalrl.offline.bc import PolicyConfig
from frugalrl.offline.dataset import OfflineDataset
from frugalrl.offline.drivers import FitResult, OfflineConfig, act, fit, make_config
from frugalrl.offline.fqe import QConfig

_NETS = ("beta", "q_beta", "policy", "q")
_META_KEYS = ("algo", "seed", "config", "obs_dim", "act_dim", "obs_mean", "obs_std")


def _config_from_json(d: dict[str, Any]) -> OfflineConfig:
    d = dict(d)
    d["policy"] = PolicyConfig(**{**d["policy"], "hidden": tuple(d["policy"]["hidden"])})
    d["q"] = QConfig(**{**d["q"], "hidden": tuple(d["q"]["hidden"])})
    return OfflineConfig(**d)


class OfflineAgent:
    """An offline RL agent trained on a fixed dataset (thesis ch. 7).

    Args:
      algo: ``bc``, ``onestep-easybcq``, ``onestep-revkl``, ``onestep-expweight``,
        ``multistep-revkl``, ``iterative-revkl`` (and the ``-expweight`` variants).
      preset: ``"quick"`` (seconds to minutes on a CPU) or ``"paper"`` (App. 7.C).
      seed: seed of every network initialisation and minibatch.
      config: a full :class:`OfflineConfig` instead of ``algo``/``preset``/overrides.
      **overrides: :class:`OfflineConfig` fields, e.g. ``alpha=0.3``, ``pi_steps=1000``.
    """

    def __init__(
        self,
        algo: str = "onestep-revkl",
        *,
        preset: str = "quick",
        seed: int = 0,
        config: OfflineConfig | None = None,
        **overrides: Any,
    ) -> None:
        self.config = config if config is not None else make_config(algo, preset, **overrides)
        self.algo = algo
        self.seed = int(seed)
        self.result: FitResult | None = None
        self.obs_mean: np.ndarray | None = None
        self.obs_std: np.ndarray | None = None
        self.obs_dim: int | None = None
        self.act_dim: int | None = None
        self._key = jax.random.PRNGKey(self.seed + 1)

    def fit(self, dataset: OfflineDataset, *, progress: Any = True) -> OfflineAgent:
        """Train on ``dataset`` (normalising observations first if the config says).

        Args:
          dataset: the logged data.
          progress: ``True`` (default): one progress bar per phase (BC, Q, policy) while a
            terminal or notebook is watching (a pipe, a log file or a test gets none);
            ``False``: none; ``None``: as ``True``; or a ``(phase, done, total)``
            callback of one's own.

        Returns:
          ``self``.
        """
        if not isinstance(dataset, OfflineDataset):
            raise InputError(
                "dataset: expected an OfflineDataset (see frugalrl.offline.load_dataset)"
            )
        if self.config.normalize_obs:
            dataset = dataset.normalized()
            self.obs_mean = np.asarray(dataset.metadata["obs_mean"], np.float32)
            self.obs_std = np.asarray(dataset.metadata["obs_std"], np.float32)
        self.obs_dim, self.act_dim = dataset.obs_dim, dataset.act_dim
        # True means "where someone watches", resolve_progress's automatic mode (None):
        # on by default, a script's log must not fill with bars
        with resolve_progress(None if progress is True else progress) as callback:
            self.result = fit(jax.random.PRNGKey(self.seed), dataset, self.config, callback)
        return self

    @property
    def history(self) -> list[dict[str, Any]]:
        """Mean losses per chunk of training (empty before :meth:`fit`)."""
        return [] if self.result is None else self.result.history

    def _obs(self, obs: Any) -> tuple[jax.Array, bool]:
        if self.result is None:
            raise InputError("agent: not trained; call fit() or load() first")
        x = np.asarray(obs, np.float32)
        single = x.ndim == 1
        x = x[None] if single else x
        if x.ndim != 2 or x.shape[1] != self.obs_dim:
            raise InputError(
                f"obs: expected shape (B, {self.obs_dim}) or ({self.obs_dim},), got {np.shape(obs)}"
            )
        if not np.all(np.isfinite(x)):
            raise InputError("obs: contains NaN/inf")
        if self.obs_mean is not None and self.obs_std is not None:
            x = (x - self.obs_mean) / self.obs_std
        return jnp.asarray(x), single

    def predict(self, obs: Any) -> np.ndarray:
        """Deterministic actions (the policy mean; Easy BCQ's argmax over M samples).

        Args:
          obs: ``(obs_dim,)`` or ``(B, obs_dim)`` raw observations.

        Returns:
          Actions in ``[-1, 1]``, ``(act_dim,)`` or ``(B, act_dim)``.
        """
        x, single = self._obs(obs)
        assert self.result is not None
        self._key, k = jax.random.split(self._key)
        a = np.asarray(act(self.result, x, self.config, k, deterministic=True))
        return a[0] if single else a

    def sample_action(self, obs: Any, key: jax.Array | None = None) -> np.ndarray:
        """Stochastic actions from the policy (a key is drawn internally when not given)."""
        x, single = self._obs(obs)
        assert self.result is not None
        if key is None:
            self._key, key = jax.random.split(self._key)
        a = np.asarray(act(self.result, x, self.config, key, deterministic=False))
        return a[0] if single else a

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write ``agent.json`` and ``params.npz`` into the folder ``path`` (atomically)."""
        if self.result is None:
            raise InputError("agent: nothing to save; call fit() first")
        out = Path(path)
        arrays: dict[str, np.ndarray] = {}
        for net in _NETS:
            params = getattr(self.result, net)
            for i, layer in enumerate(params or []):
                for name, value in layer.items():
                    arrays[f"{net}/{i}/{name}"] = np.asarray(value)
        buf = io.BytesIO()
        np.savez(buf, **arrays)  # type: ignore[arg-type]
        atomic_write_bytes(out / "params.npz", buf.getvalue())
        meta = {
            "algo": self.algo,
            "seed": self.seed,
            "config": dataclasses.asdict(self.config),
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "obs_mean": None if self.obs_mean is None else self.obs_mean.tolist(),
            "obs_std": None if self.obs_std is None else self.obs_std.tolist(),
        }
        atomic_write_json(out / "agent.json", meta)
        return out

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> OfflineAgent:
        """Restore an agent written by :meth:`save`.

        Raises:
          InputError: naming ``run`` and the file and key at fault: a missing, truncated
            or corrupted ``agent.json``/``params.npz``, a missing or ill-typed key, a
            non-finite parameter, or parameters that do not fit the recorded sizes.
        """
        p = Path(path)
        if not (p / "agent.json").is_file() or not (p / "params.npz").is_file():
            raise InputError(f"run: {path} holds no agent.json/params.npz (not a saved agent)")
        meta = _load_meta(p / "agent.json")
        try:
            config = _config_from_json(meta["config"])
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise InputError(
                f"run: {p / 'agent.json'} has an unusable 'config' ({_describe(err)})"
            ) from None
        agent = cls(meta["algo"], seed=meta["seed"], config=config)
        nets = _load_params(p / "params.npz")
        agent.result = FitResult(
            nets.get("beta"), nets.get("q_beta"), nets.get("policy"), nets.get("q"), []
        )
        agent.obs_dim, agent.act_dim = meta["obs_dim"], meta["act_dim"]
        if meta["obs_mean"] is not None:
            agent.obs_mean = np.asarray(meta["obs_mean"], np.float32)
            agent.obs_std = np.asarray(meta["obs_std"], np.float32)
        try:  # one action on a zero observation: every network the policy needs is there
            x = jnp.zeros((1, agent.obs_dim), jnp.float32)
            a = np.asarray(act(agent.result, x, config, jax.random.PRNGKey(0), True))
            if a.shape != (1, agent.act_dim):
                raise ValueError(f"actions of shape {a.shape[1:]}, act_dim is {agent.act_dim}")
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as err:
            raise InputError(
                f"run: {p / 'params.npz'} does not fit {p / 'agent.json'} ({_describe(err)})"
            ) from None
        return agent


def _describe(err: BaseException) -> str:
    text = " ".join(str(err).split())
    if isinstance(err, KeyError):
        return f"missing {text}"
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _load_meta(path: Path) -> dict[str, Any]:
    """``agent.json``, checked key by key."""
    try:
        meta = read_json(path)
    except (OSError, ValueError) as err:
        why = err.detail if isinstance(err, DamagedFileError) else err
        raise InputError(f"run: {path} cannot be read ({why})") from None
    if not isinstance(meta, dict):
        raise InputError(f"run: {path} is not a JSON object")
    missing = [k for k in _META_KEYS if k not in meta]
    if missing:
        raise InputError(f"run: {path} lacks {', '.join(missing)} (not a complete saved agent)")
    from frugalrl.offline.drivers import ALGOS

    if meta["algo"] not in ALGOS:
        raise InputError(f"run: {path}: algo {meta['algo']!r} is not one of {sorted(ALGOS)}")
    for key in ("seed", "obs_dim", "act_dim"):
        value = meta[key]
        low = 0 if key == "seed" else 1
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise InputError(f"run: {path}: {key} must be an integer >= {low}, got {value!r}")
    if not isinstance(meta["config"], dict):
        raise InputError(f"run: {path}: config must be a JSON object")
    if (meta["obs_mean"] is None) != (meta["obs_std"] is None):
        raise InputError(f"run: {path}: obs_mean and obs_std must both be null or both lists")
    for key in ("obs_mean", "obs_std"):
        if meta[key] is None:
            continue
        try:
            arr = np.asarray(meta[key], np.float64)
        except (TypeError, ValueError):
            raise InputError(f"run: {path}: {key} must be a list of numbers") from None
        if arr.shape != (meta["obs_dim"],) or not np.all(np.isfinite(arr)):
            raise InputError(
                f"run: {path}: {key} must be {meta['obs_dim']} finite numbers (obs_dim)"
            )
        if key == "obs_std" and np.any(arr <= 0):
            raise InputError(f"run: {path}: obs_std must be positive")
    return meta


def _load_params(path: Path) -> dict[str, list[dict[str, jax.Array]]]:
    """``params.npz``: ``net/layer/name`` float arrays, finite, layers consecutive."""
    try:
        with open(path, "rb") as head:
            if head.read(4) not in (b"PK\x03\x04", b"PK\x05\x06"):  # an entry; no entries
                raise ValueError("empty, truncated or not an .npz archive")
        with np.load(path, allow_pickle=False) as z:
            raw = {key: z[key] for key in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise InputError(f"run: {path} is damaged ({_describe(err)})") from None
    nets: dict[str, dict[int, dict[str, jax.Array]]] = {}
    for key, value in raw.items():
        net, i, name = [*key.split("/"), "", "", ""][:3]
        if net not in _NETS or not i.isdigit() or name not in ("w", "b") or key.count("/") != 2:
            raise InputError(f"run: {path}: unexpected array {key!r} (expected NET/LAYER/w|b)")
        if value.dtype.kind != "f" or not np.all(np.isfinite(value)):
            raise InputError(f"run: {path}: {key} must hold finite floats")
        nets.setdefault(net, {}).setdefault(int(i), {})[name] = jnp.asarray(value)
    out: dict[str, list[dict[str, jax.Array]]] = {}
    for net, layers in nets.items():
        if sorted(layers) != list(range(len(layers))):
            raise InputError(f"run: {path}: {net} has layers {sorted(layers)}, not 0..n-1")
        for i in range(len(layers)):
            layer = layers[i]
            if set(layer) != {"w", "b"}:
                raise InputError(f"run: {path}: {net}/{i} needs both w and b")
            w, b = layer["w"], layer["b"]
            if w.ndim != 2 or b.shape != (w.shape[1],):
                raise InputError(f"run: {path}: {net}/{i}: w {w.shape} and b {b.shape} differ")
            if i and layers[i - 1]["w"].shape[1] != w.shape[0]:
                raise InputError(f"run: {path}: {net}/{i}/w does not follow {net}/{i - 1}/w")
        out[net] = [layers[i] for i in range(len(layers))]
    return out


def evaluate_policy(
    agent: OfflineAgent, env_id: str, episodes: int = 10, seed: int = 0
) -> np.ndarray:
    """Undiscounted returns of ``agent.predict`` in ``env_id`` (100 in the paper).

    Args:
      agent: a trained agent.
      env_id: Gymnasium/frugalrl id whose spaces match the training data.
      episodes: number of episodes.
      seed: seed of the first reset (episode ``i`` uses ``seed + i``).

    Returns:
      ``(episodes,)`` returns.

    Raises:
      InputError: the env's observation or action size differs from the data's.
    """
    if episodes < 1:
        raise InputError(f"episodes: must be >= 1, got {episodes}")
    from frugalrl.offline.generate import _make

    env = _make(env_id, seed)
    obs_dim = int(np.prod(env.observation_space.shape))
    act_dim = int(np.prod(env.action_space.shape or (0,)))
    env.close()
    if obs_dim != agent.obs_dim or act_dim != agent.act_dim:
        raise InputError(
            f"env: {env_id} has obs_dim {obs_dim}, act_dim {act_dim}; the agent was trained on "
            f"obs_dim {agent.obs_dim}, act_dim {agent.act_dim}"
        )
    from frugalrl.offline.evaluation import rollout_returns

    # all episodes side by side, one batched predict per time step
    return rollout_returns(agent.predict, env_id, episodes, seed=seed).returns
