"""D4RL-style datasets generated locally with frugalrl's SAC (thesis §7.5, §7.7).

Benchmark downloads are not reachable, so the D4RL dataset kinds are rebuilt on the
installed simulators (HalfCheetah-v5, Hopper-v5, Walker2d-v5, or any continuous
:func:`frugalrl.envs.make_env` id):

- ``random``: a uniform policy on ``[-1, 1]^d`` (:func:`generate_random`);
- one SAC run of ``sac_steps`` environment steps (:func:`frugalrl.loop.train`'s loop,
  evaluated every ``eval_every`` steps, a checkpoint at the end) gives the **expert** (the
  final policy) and the **medium** policy: the first evaluation whose return reaches
  ``random + medium_fraction * (expert - random)`` (about a third of the way, D4RL's
  "medium"; measured from the random return so that it also means something on tasks
  with negative returns);
- ``medium`` / ``expert``: ``dataset_steps`` transitions of that policy with *stochastic*
  actions; ``medium-replay``: the SAC replay buffer up to the medium evaluation (warm-up
  included, as in D4RL); ``medium-expert``: ``medium`` followed by ``expert``;
- ``mixture-P`` (``P`` in :data:`MIX_PROPORTIONS` = 0, .1, .2, .4, .6, .8, 1 for §7.7):
  whole trajectories from ``medium`` with probability ``P``, else from ``random``, as
  many steps as ``random`` (:func:`frugalrl.offline.mix_episodes`).

Each kind is one D4RL-layout file ``<out_dir>/<kind>.hdf5`` whose attributes hold
``kind``, ``policy``, ``policy_step`` (SAC steps of the policy), ``sac_steps``,
``dataset_steps``, ``seed``, the measured returns and ``generator_hash``; the folder's
``manifest.json`` records the measured reference returns (``random_return``,
``expert_return``) to pass to :func:`frugalrl.offline.normalized_score` as
``ref_min``/``ref_max`` for locally generated data, and ``generated_with``: per kind, the
frugalrl and library versions, machine, usable cores and ``XLA_FLAGS`` of the process that
wrote it (a cached kind is reused by later runs whatever their install, and MuJoCo or
XLA versions change the data). The default folder is under
:func:`default_data_dir`, never in the repository. A kind whose file already holds the
same generator hash is reused, not regenerated; SAC trains only when a SAC-based kind is
missing (it is deterministic given the seed, so a rerun gives the same policies); its
run folder ``<out_dir>/sac`` (config, metrics, final checkpoint) is then replaced.
"""

from __future__ import annotations

import dataclasses
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.core.io import atomic_write_json, exclusive_lock, read_json, to_jsonable
from frugalrl.offline.dataset import OfflineDataset, concatenate, make_dataset, mix_episodes
from frugalrl.offline.generate import collect, default_data_dir, generate_random
from frugalrl.offline.writer import write_d4rl

MIX_PROPORTIONS: tuple[float, ...] = (0.0, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0)
"""The p_m of the §7.7 random/medium mixture experiment (Fig 7.6)."""

BASE_KINDS: tuple[str, ...] = ("random", "medium", "medium-replay", "expert", "medium-expert")
"""The five D4RL dataset kinds."""

MANIFEST = "manifest.json"


@dataclass(frozen=True)
class GenerateConfig:
    """How much SAC training and data a generation uses (see :data:`PRESETS`)."""

    sac_steps: int
    """Environment steps of the SAC run that yields the medium and expert policies."""
    dataset_steps: int
    """Transitions in each of ``random``, ``medium``, ``expert`` and the mixtures."""
    eval_every: int
    """SAC evaluation period in environment steps (the medium policy is picked among these)."""
    eval_episodes: int
    """Deterministic episodes per evaluation, and for the measured random return."""
    medium_fraction: float = 1.0 / 3.0
    """Medium = first evaluation reaching ``random + fraction * (expert - random)``."""
    sac_preset: str = "default"
    """Preset of :func:`frugalrl.agents.get_agent` ``("sac")`` when ``sac_config`` is None."""
    sac_config: Any = None
    """An explicit ``SACConfig`` (overrides ``sac_preset``; its buffer grows to ``sac_steps``)."""

    def __post_init__(self) -> None:
        for name in ("sac_steps", "dataset_steps", "eval_every", "eval_episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise InputError(f"{name}: must be a positive integer, got {value!r}")
        if self.dataset_steps < 2:
            raise InputError(f"dataset_steps: need at least 2, got {self.dataset_steps}")
        if not 0.0 < float(self.medium_fraction) <= 1.0:
            raise InputError(f"medium_fraction: must lie in (0, 1], got {self.medium_fraction}")


PRESETS: dict[str, GenerateConfig] = {
    "quick": GenerateConfig(
        sac_steps=30_000, dataset_steps=20_000, eval_every=2_500, eval_episodes=5
    ),
    "paper": GenerateConfig(
        sac_steps=1_000_000, dataset_steps=1_000_000, eval_every=5_000, eval_episodes=10
    ),
}
"""``quick``: minutes on a CPU (a weak expert; for trying things out). ``paper``: D4RL's
sizes (1M SAC steps, 1M transitions per kind)."""


@dataclass(frozen=True)
class GenerateResult:
    """What :func:`generate` wrote."""

    out_dir: Path
    """The dataset folder (``manifest.json`` and one ``<kind>.hdf5`` per kind)."""
    paths: dict[str, Path]
    """Kind -> file, for the kinds asked for."""
    references: dict[str, Any]
    """Measured ``random_return``, ``expert_return``, ``medium_return``, ``medium_step``."""
    cached: tuple[str, ...]
    """Kinds whose existing files were reused."""
    wall_s: float
    """Seconds the call took."""
    sac_run: Path | None = None
    """The SAC run folder when SAC was trained in this call."""
    dataset_returns: dict[str, float] = field(default_factory=dict)
    """Kind -> mean return of the dataset's complete episodes (NaN when none is complete)."""

    def normalized_score(self, returns: Any) -> np.ndarray:
        """D4RL-style score of ``returns`` against the *measured* random/expert returns."""
        from frugalrl.offline.scores import normalized_score

        ref = self.references
        return normalized_score(returns, ref_min=ref["random_return"], ref_max=ref["expert_return"])


def parse_kinds(kinds: str | Sequence[str]) -> tuple[str, ...]:
    """Validate and expand kind names (``"mixtures"``: all seven; ``"all"``: everything).

    Args:
      kinds: a comma-separated string or a sequence of names from :data:`BASE_KINDS`,
        ``mixture-P`` with ``P`` in ``[0, 1]``, ``mixtures`` or ``all``.

    Returns:
      The distinct kinds in the order given (mixture names canonical, ``mixture-0.4``).

    Raises:
      InputError: an unknown kind (names it and lists the valid ones), or none given.
    """
    names = [k.strip() for k in kinds.split(",")] if isinstance(kinds, str) else list(kinds)
    out: list[str] = []
    for name in names:
        if name == "all":
            expanded = [*BASE_KINDS, *(mixture_kind(p) for p in MIX_PROPORTIONS)]
        elif name == "mixtures":
            expanded = [mixture_kind(p) for p in MIX_PROPORTIONS]
        elif name in BASE_KINDS:
            expanded = [name]
        elif name.startswith("mixture-"):
            expanded = [mixture_kind(_mix_p(name))]
        else:
            valid = ", ".join([*BASE_KINDS, "mixture-P", "mixtures", "all"])
            raise InputError(f"kinds: unknown dataset kind {name!r}; valid: {valid}")
        out.extend(k for k in expanded if k not in out)
    if not out:
        raise InputError("kinds: give at least one dataset kind")
    return tuple(out)


def mixture_kind(p: float) -> str:
    """The dataset kind of a random/medium mixture with a fraction ``p`` of medium
    trajectories (Fig 7.6), e.g. ``"mixture-0.4"``."""
    return f"mixture-{p:g}"


def _mix_p(name: str) -> float:
    text = name.removeprefix("mixture-")
    try:
        p = float(text)
    except ValueError:
        raise InputError(f"kinds: {name!r}: expected mixture-P with P in [0, 1]") from None
    if not 0.0 <= p <= 1.0:
        raise InputError(f"kinds: {name!r}: P must lie in [0, 1]")
    return p


def default_out_dir(env_id: str, seed: int, config: GenerateConfig) -> Path:
    """``default_data_dir() / "<env>-seed<S>-sac<N>-n<M>"``."""
    slug = env_id.lower().replace(":", "-").replace("/", "-")
    return default_data_dir() / f"{slug}-seed{seed}-sac{config.sac_steps}-n{config.dataset_steps}"


def _generator_hash(env_id: str, seed: int, config: GenerateConfig) -> str:
    import hashlib
    import json

    cfg = dataclasses.asdict(config)
    sac = config.sac_config
    cfg["sac_config"] = None if sac is None else dataclasses.asdict(sac)
    blob = json.dumps(to_jsonable({"env_id": env_id, "seed": seed, "config": cfg}), sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _cached(path: Path, ghash: str) -> bool:
    if not path.is_file():
        return False
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return str(f.attrs.get("generator_hash", "")) == ghash
    except OSError:  # truncated / not HDF5: regenerate it
        return False


def _mean_complete_return(ds: OfflineDataset) -> float:
    """Mean return of the episodes, leaving out a last one cut off by the end of the data."""
    returns = ds.episode_returns()
    if returns.size > 1 and not ds.terminals[-1]:
        returns = returns[:-1]
    return float(returns.mean())


class _SAC:
    """One SAC run with snapshots of the policy at record-setting evaluations."""

    def __init__(self, env_id: str, seed: int, config: GenerateConfig, root: Path) -> None:
        from frugalrl.agents import get_agent
        from frugalrl.loop.environments import check_fit
        from frugalrl.loop.learner import AgentLearner
        from frugalrl.loop.online import OnlineLoop
        from frugalrl.loop.run_config import run_config
        from frugalrl.loop.run_folder import prepare_run_dir

        agent = get_agent("sac")
        if config.sac_config is not None:
            sac_cfg, preset = config.sac_config, "custom"
        else:
            if config.sac_preset not in agent.presets:
                raise InputError(
                    f"sac_preset: unknown SAC preset {config.sac_preset!r}; "
                    f"known: {sorted(agent.presets)}"
                )
            sac_cfg, preset = agent.presets[config.sac_preset], config.sac_preset
        # medium-replay needs every transition up to the medium point
        sac_cfg = replace(sac_cfg, buffer_size=max(int(sac_cfg.buffer_size), config.sac_steps))
        run = run_config(
            agent, sac_cfg, preset, env_id, config.sac_steps, seed,
            config.eval_every, config.eval_episodes,
        )  # fmt: skip
        if (root / "config.json").is_file():  # a previous, possibly interrupted, generation
            shutil.rmtree(root)
        from frugalrl.envs import make_env

        env, eval_env = make_env(env_id), make_env(env_id)
        snapshots: list[tuple[int, float, Any]] = []

        def snapshot(loop: OnlineLoop, row: dict[str, Any]) -> None:
            ret = float(row["eval_return"])
            if not snapshots or ret > snapshots[-1][1]:  # a first crossing is a record
                policy = loop.state.actor if hasattr(loop.state, "actor") else loop.state
                snapshots.append((loop.t, ret, jax.device_get(policy)))

        try:
            spec = check_fit(agent, env, env_id)
            prepare_run_dir(root, run, False)
            learner = AgentLearner(agent, sac_cfg)
            self.loop = OnlineLoop(learner, spec, env, eval_env, run, root, 0, snapshot)
            self.metrics = self.loop.run(progress=False, tensorboard=False)
        finally:
            env.close()
            eval_env.close()
        self.agent, self.root, self.snapshots = agent, root, snapshots
        self.evals = [(int(e["step"]), float(e["eval_return"])) for e in self.loop.evals]

    @property
    def expert_return(self) -> float:
        return self.evals[-1][1]

    def medium(self, random_return: float, fraction: float) -> tuple[int, float, Any]:
        """``(step, eval_return, state)`` of the medium policy."""
        threshold = random_return + fraction * (self.expert_return - random_return)
        final = self.loop.state
        for step, ret, policy in self.snapshots:
            if ret >= threshold:
                state = final.replace(actor=policy) if hasattr(final, "actor") else policy
                return step, ret, state
        return self.evals[-1][0], self.expert_return, final  # never reached: the final policy

    def replay(self, steps: int, env_id: str) -> OfflineDataset:
        """The first ``steps`` transitions of the replay buffer."""
        buf = self.loop.buffer.state_dict()
        n = min(steps, int(buf["size"]))
        return make_dataset(
            buf["obs"][:n],
            np.asarray(buf["action"][:n], np.float32).reshape(n, -1),
            buf["reward"][:n],
            buf["terminated"][:n],
            buf["truncated"][:n],
            next_observations=buf["next_obs"][:n],
            metadata={"env_id": env_id, "steps": n},
        )


def _random_return(env_id: str, seed: int, episodes: int) -> float:
    from frugalrl.envs import env_spec, make_env
    from frugalrl.loop.evaluate import evaluate

    env = make_env(env_id)
    try:
        dim = int(env_spec(env).action_dim or 1)
        rng = np.random.default_rng(seed)

        def act(_: Any, obs: np.ndarray) -> np.ndarray:
            return rng.uniform(-1.0, 1.0, dim).astype(np.float32)

        result = evaluate(act, None, env, episodes=episodes, seed=seed, env_id=env_id)
    finally:
        env.close()
    return float(result.summary()["eval_return"])


def _load(path: Path) -> OfflineDataset:
    from frugalrl.offline.loaders import load_d4rl

    return load_d4rl(path)


def generate(
    env_id: str,
    kinds: str | Sequence[str] = BASE_KINDS,
    *,
    sac_steps: int | None = None,
    dataset_steps: int | None = None,
    seed: int = 0,
    out_dir: str | Path | None = None,
    preset: str = "quick",
    config: GenerateConfig | None = None,
    log: Callable[[str], None] | None = None,
) -> GenerateResult:
    """Generate (or reuse) the D4RL dataset kinds of ``env_id`` with frugalrl's SAC.

    Args:
      env_id: a continuous-action environment, e.g. ``"Hopper-v5"``.
      kinds: names from :data:`BASE_KINDS`, ``mixture-P``, ``mixtures`` or ``all``
        (a list or a comma-separated string).
      sac_steps: override the preset's SAC environment steps.
      dataset_steps: override the preset's transitions per dataset.
      seed: seeds SAC, the rollouts, the mixtures (and thus the whole folder).
      out_dir: destination folder; default :func:`default_out_dir` (under
        :func:`default_data_dir`).
      preset: ``"quick"`` or ``"paper"`` (:data:`PRESETS`), when ``config`` is None.
      config: an explicit :class:`GenerateConfig` (``sac_steps``/``dataset_steps`` still
        override it).
      log: called with one progress line per phase (e.g. ``print``).

    Returns:
      :class:`GenerateResult`.

    Raises:
      InputError: an unknown kind, preset or environment, a discrete-action environment,
        non-positive counts.
    """
    t0 = time.perf_counter()
    say = log or (lambda _msg: None)
    wanted = parse_kinds(kinds)
    if config is None:
        if preset not in PRESETS:
            raise InputError(f"preset: unknown preset {preset!r}; known: {sorted(PRESETS)}")
        config = PRESETS[preset]
    overrides: dict[str, Any] = {
        k: v
        for k, v in (("sac_steps", sac_steps), ("dataset_steps", dataset_steps))
        if v is not None
    }
    config = replace(config, **overrides)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed: must be an integer >= 0, got {seed!r}")
    seed = int(seed)
    from frugalrl.envs import env_spec, make_env

    probe = make_env(env_id)  # InputError for an unknown id
    try:
        if env_spec(probe).discrete:
            raise InputError(f"env: {env_id} has discrete actions; SAC datasets need a Box")
    finally:
        probe.close()
    root = Path(out_dir) if out_dir is not None else default_out_dir(env_id, seed, config)
    root.mkdir(parents=True, exist_ok=True)
    # Two processes asking for the same folder (runner cells of one experiment) take
    # turns: the second finds the first one's files cached.
    with exclusive_lock(root / ".lock"):
        ghash = _generator_hash(env_id, seed, config)
        manifest_path = root / MANIFEST
        manifest: dict[str, Any] = read_json(manifest_path) if manifest_path.is_file() else {}
        if manifest.get("generator_hash") != ghash:
            manifest = {}
        refs: dict[str, Any] = dict(manifest.get("references", {}))
        made_with: dict[str, Any] = dict(manifest.get("generated_with", {}))
        returns: dict[str, float] = dict(manifest.get("dataset_returns", {}))
        files: dict[str, str] = dict(manifest.get("files", {}))

        needed = set(wanted)
        if "medium-expert" in needed:
            needed |= {"medium", "expert"}
        if any(k.startswith("mixture-") for k in needed):
            needed |= {"random", "medium"}
        order = [*BASE_KINDS, *sorted((k for k in needed if k.startswith("mixture-")), key=_mix_p)]
        todo = [k for k in order if k in needed and not _cached(root / f"{k}.hdf5", ghash)]
        cached = tuple(k for k in wanted if k not in todo)
        sac_kinds = {"medium", "medium-replay", "expert"}
        train_sac = bool(sac_kinds & set(todo))
        if "random_return" not in refs or train_sac:
            say(f"{env_id}: measuring the random return over {config.eval_episodes} episodes")
            refs["random_return"] = _random_return(env_id, seed, config.eval_episodes)
        sac: _SAC | None = None
        medium: tuple[int, float, Any] | None = None
        if train_sac:
            say(f"{env_id}: training SAC for {config.sac_steps} steps")
            sac = _SAC(env_id, seed, config, root / "sac")
            medium = sac.medium(refs["random_return"], config.medium_fraction)
            refs.update(
                expert_return=sac.expert_return,
                expert_step=sac.evals[-1][0],
                medium_return=medium[1],
                medium_step=medium[0],
                medium_fraction=config.medium_fraction,
                sac_eval_steps=[s for s, _ in sac.evals],
                sac_eval_returns=[r for _, r in sac.evals],
            )
            say(
                f"{env_id}: SAC expert return {sac.expert_return:.1f}; medium = step {medium[0]} "
                f"(return {medium[1]:.1f}); random return {refs['random_return']:.1f}"
            )
        refs["source"] = "measured"
        base_meta = {
            "env_id": env_id,
            "seed": seed,
            "sac_steps": config.sac_steps,
            "dataset_steps": config.dataset_steps,
            "generator_hash": ghash,
            "ref_random_return": refs["random_return"],
            **({"ref_expert_return": refs["expert_return"]} if "expert_return" in refs else {}),
        }
        built: dict[str, OfflineDataset] = {}

        def get(kind: str) -> OfflineDataset:
            if kind not in built:
                built[kind] = _load(root / f"{kind}.hdf5")
            return built[kind]

        for kind in todo:
            say(f"{env_id}: writing {kind}")
            steps = config.dataset_steps
            if kind == "random":
                ds = generate_random(env_id, steps, seed)
                meta: dict[str, Any] = {"policy": "random", "policy_step": 0}
            elif kind in ("medium", "expert"):
                assert sac is not None and medium is not None
                if kind == "medium":
                    state, step, ret = medium[2], medium[0], medium[1]
                else:
                    state, step, ret = sac.loop.state, sac.evals[-1][0], sac.expert_return
                rollout_seed = seed + (1 if kind == "medium" else 2)
                ds = _rollouts(env_id, sac.agent, state, steps, rollout_seed)
                meta = {"policy": f"sac-{kind}", "policy_step": step, "policy_eval_return": ret}
            elif kind == "medium-replay":
                assert sac is not None and medium is not None
                ds = sac.replay(medium[0], env_id)
                meta = {"policy": "sac-replay", "policy_step": medium[0]}
            elif kind == "medium-expert":
                ds = concatenate([get("medium"), get("expert")])
                meta = {"policy": "sac-medium+sac-expert", "parts": ["medium", "expert"]}
            else:
                p = _mix_p(kind)
                ds, frac = _mixture(get("random"), get("medium"), p, seed)
                meta = {"policy": "random|sac-medium", "p_m": p, "medium_episode_fraction": frac}
            meta["kind"] = kind
            meta["dataset_mean_return"] = _mean_complete_return(ds)
            ds = replace(ds, metadata={**ds.metadata, **base_meta, **meta})
            write_d4rl(root / f"{kind}.hdf5", ds, overwrite=True)
            built[kind] = ds
            returns[kind] = meta["dataset_mean_return"]
            files[kind] = f"{kind}.hdf5"
            made_with[kind] = _generator_environment()
        manifest = {
            "env_id": env_id,
            "seed": seed,
            "generator_hash": ghash,
            "config": {
                **{k: v for k, v in dataclasses.asdict(config).items() if k != "sac_config"},
                "sac_config": None
                if config.sac_config is None
                else dataclasses.asdict(config.sac_config),
            },
            "references": refs,
            "dataset_returns": returns,
            "files": files,
            "generated_with": made_with,
        }
        atomic_write_json(manifest_path, to_jsonable(manifest))
        return GenerateResult(
            out_dir=root,
            paths={k: root / f"{k}.hdf5" for k in wanted},
            references=refs,
            cached=cached,
            wall_s=time.perf_counter() - t0,
            sac_run=sac.root if sac is not None else None,
            dataset_returns={k: returns[k] for k in wanted if k in returns},
        )


GENERATOR_LIBRARIES = ("mujoco", "mujoco-core", "gymnasium", "jax", "jaxlib", "numpy")
"""Libraries whose versions change generated data (MuJoCo's rounding, SAC's numerics)."""


def _generator_environment() -> dict[str, Any]:
    """frugalrl and library versions, CPU and usable cores of the process writing a kind.

    The generator hash keys a cached file by its config alone, so a later run (another
    install, another machine) reuses data that this environment computed;
    ``manifest.json``'s ``generated_with`` says which (docs/determinism.md).
    """
    import os
    import platform

    from frugalrl._version import __version__
    from frugalrl.core.machine import library_versions, usable_cores

    libraries = library_versions(GENERATOR_LIBRARIES)
    cores = usable_cores()
    return {
        "frugalrl": __version__,
        "libraries": libraries,
        "machine": platform.machine(),
        "usable_cores": cores,
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }


def _rollouts(env_id: str, agent: Any, state: Any, steps: int, seed: int) -> OfflineDataset:
    def policy(obs: np.ndarray, key: jax.Array) -> np.ndarray:
        return np.asarray(agent.act(state, obs, key, False))

    return collect(env_id, policy, steps, seed)


def _mixture(
    random: OfflineDataset, medium: OfflineDataset, p: float, seed: int
) -> tuple[OfflineDataset, float]:
    """The mixture and the fraction of its trajectories that came from ``medium``."""
    tag = "_source"
    a = replace(random, extras={**random.extras, tag: np.zeros(random.size, np.int8)})
    b = replace(medium, extras={**medium.extras, tag: np.ones(medium.size, np.int8)})
    mixed = mix_episodes(a, b, p, seed)
    source = mixed.extras.pop(tag)
    frac = float(source[mixed.episode_starts].mean())
    return replace(mixed, extras=dict(mixed.extras)), frac
