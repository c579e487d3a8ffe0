"""``offline-mujoco`` (thesis §7.5-7.7, Tables 7.1/7.2, Fig 7.2, 7.3, 7.5, 7.6): one-step vs
multi-step vs iterative offline RL on locally generated MuJoCo datasets.

Per cell ``(env, dataset kind, seed)``:

1. the D4RL-style datasets of the env are generated once with frugalrl's SAC
   (:func:`frugalrl.offline.behaviour.generate`; cached under the user data folder and
   shared by all cells through a file lock);
2. ``beta_hat`` and ``Q^beta`` are trained once (Alg. 3) and every algorithm and every
   hyperparameter of its Table 7.3 set is warm-started from them
   (:func:`frugalrl.offline.fit` with ``warm_start``), as the thesis does;
3. each policy is evaluated by its mean action on ``eval_episodes`` episodes
   (:mod:`frugalrl.offline.evaluation`); scores are normalised with the *measured*
   random and expert returns of the generator (the D4RL references are for D4RL's
   own data; both are recorded);
4. diagnostics (§7.6): ``KL(pi || beta_hat)`` on dataset states, and the learned Q at
   each evaluation episode's first state-action minus that episode's discounted return
   (a Monte-Carlo ``Q^pi`` with one rollout);
5. on the diagnostic datasets (``diag_envs`` x ``diag_kinds``; the thesis: halfcheetah-
   medium), Fig 7.3 and 7.5 (App. 7.C.2/7.C.4): ``mc_pairs`` state-actions drawn once
   from the training data are tracked over training. At every ``diag_every`` policy
   steps (through :func:`~frugalrl.offline.fit`'s ``critic_checkpoint``, no extra
   training of the policy) and for the final policy of each ``diag_algos`` run, their
   Monte-Carlo ``Q^pi`` (``mc_rollouts`` rollouts of the sampled policy from the
   restored MuJoCo state) is compared with the *training* Q (the Q the policy is being
   improved against) and ``KL(pi || beta_hat)`` is estimated. For ``heldout_algos``
   (final policies) and ``heldout_curve_algos`` (every checkpoint) an *independently
   trained* ``Q^pi`` is fitted from scratch by FQE on held-out data sampled with
   ``beta_hat`` (the training set's size, as App. 7.C.2) and compared at the same
   state-actions: the MSE curves and KL-MSE scatter of Fig 7.3 and the two
   over-estimation histograms of Fig 7.5.

Algorithms are tuned as in Tables 7.1/7.2: per dataset, the hyperparameter with the
best mean score over seeds. Quick scale runs Hopper with a weak SAC "expert" (a few
thousand steps), small networks and the three algorithms the claims need, on a
three-value subset of the alpha set; standard scale runs the three tasks' random and
medium data with a 100k-step SAC expert and 5 seeds (see :func:`make_config`); paper
scale runs the thesis's grid.

Every claim compares per-seed values (seeds share beta_hat and Q^beta within a cell, so
the values of two algorithms are paired by seed) and is decided
(:func:`frugalrl.runner.evidence.decide`) when the 95% bootstrap interval of each
paired difference it needs lies wholly on one side of 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.agents.sac.config import SACConfig
from frugalrl.core.errors import InputError
from frugalrl.offline.behaviour import MIX_PROPORTIONS, PRESETS, GenerateConfig
from frugalrl.runner.evidence import MIN_SEEDS, Part, compare, decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

PAPER_ALGOS = (
    "bc",
    "onestep-easybcq",
    "onestep-revkl",
    "onestep-expweight",
    "multistep-revkl",
    "iterative-revkl",
)
"""Tables 7.1 and 7.2."""

QUICK_GENERATION = GenerateConfig(
    sac_steps=8_000,
    dataset_steps=5_000,
    eval_every=1_000,
    eval_episodes=3,
    sac_config=SACConfig(actor_hidden=(64, 64), critic_hidden=(64, 64), buffer_size=8_000),
)
"""About a minute of SAC on a CPU: a weak expert, so 'medium' is a third of a weak return."""

STANDARD_GENERATION = GenerateConfig(
    sac_steps=100_000, dataset_steps=100_000, eval_every=5_000, eval_episodes=5
)
"""SAC's ``default`` preset (2x256, lr 3e-4, batch 256) for 100k steps per task (D4RL: 1M)
and 100k transitions per kind (D4RL: 1M): about 15 CPU-minutes per task (SAC timed at 7.6 ms
per environment step on one core)."""


@dataclass(frozen=True)
class OfflineMujocoConfig:
    """Config of the offline MuJoCo benchmark."""

    seeds: int = 2
    """Training seeds per dataset (Tables 7.1/7.2: 3)."""
    envs: tuple[str, ...] = ("Hopper-v5",)
    """MuJoCo tasks (paper: HalfCheetah, Hopper, Walker2d)."""
    kinds: tuple[str, ...] = ("random", "medium")
    """Dataset kinds (paper: random, medium, medium-replay, medium-expert)."""
    mixtures: tuple[float, ...] = ()
    """Random/medium mixture proportions p_m of Fig 7.6 (paper: all of §7.7's)."""
    algos: tuple[str, ...] = ("bc", "onestep-revkl", "iterative-revkl")
    """Algorithms (keys of :data:`frugalrl.offline.ALGOS`)."""
    mixture_algos: tuple[str, ...] = ("onestep-revkl", "multistep-revkl", "iterative-revkl")
    """Algorithms run on the mixtures (Fig 7.6: reverse KL, all three drivers)."""
    sweeps: dict[str, tuple[float, ...]] = field(
        default_factory=lambda: {
            "revkl": (0.1, 1.0, 10.0),
            "easybcq": (2, 10, 50),
            "expweight": (0.3, 3.0, 30.0),
        }  # fmt: skip
    )
    """Hyperparameter values per operator (paper: the Table 7.3 sets)."""
    generation: GenerateConfig = QUICK_GENERATION
    """How the datasets are generated (SAC steps, transitions per kind)."""
    data_seed: int = 0
    """Seed of the generated datasets (one dataset per kind, as in D4RL)."""
    data_dir: str | None = None
    """Where datasets are cached (``None``: the user data folder)."""
    preset: str = "quick"
    """Offline preset of :func:`frugalrl.offline.make_config`."""
    hidden: tuple[int, ...] = (64, 64)
    """Network widths (paper: 2x1024)."""
    batch_size: int = 256
    """Minibatch size (paper: 512)."""
    bc_steps: int = 2_000
    """beta_hat steps (paper: 500k)."""
    q_steps: int = 3_000
    """Q^beta steps (paper: 2M)."""
    pi_steps: int = 1_000
    """Policy steps of every driver (paper: 100k)."""
    multi_q_steps: int = 1_000
    """Multi-step FQE steps per improvement (paper: 200k)."""
    eval_episodes: int = 5
    """Evaluation episodes per policy (paper: 100)."""
    kl_states: int = 1_000
    """Dataset states of the KL(pi || beta_hat) estimate."""
    curve_every: int = 500
    """Evaluate the policy every this many policy steps during training (Fig 7.2's
    learning curves); the final policy is always evaluated."""
    diag_envs: tuple[str, ...] | None = None
    """Tasks whose cells run the Fig 7.3/7.5 diagnostics (``None``: all of ``envs``;
    the thesis: halfcheetah)."""
    diag_kinds: tuple[str, ...] = ("medium",)
    """Dataset kinds with the Fig 7.3/7.5 diagnostics (the thesis: medium)."""
    diag_algos: tuple[str, ...] = ("onestep-revkl", "multistep-revkl", "iterative-revkl")
    """Algorithms whose Q error and KL are tracked over training (those the cell runs)."""
    diag_every: int = 500
    """Diagnose the policy every this many policy steps (App. 7.C.2: 5000); the final
    policy is always diagnosed."""
    mc_pairs: int = 10
    """Training state-actions whose Monte-Carlo Q^pi is tracked (App. 7.C.2: 1000)."""
    mc_rollouts: int = 3
    """Rollouts per state-action (App. 7.C.2: 3)."""
    mc_horizon: int = 1000
    """Steps per Monte-Carlo rollout at most (terminations end them earlier)."""
    heldout_steps: int | None = None
    """Held-out transitions sampled with beta_hat (``None``: the training set's size,
    App. 7.C.2)."""
    heldout_q_steps: int | None = None
    """FQE steps of each independently trained Q^pi (App. 7.C.2: 1M). ``None``: the
    iterative training Q's whole budget, ``q_steps + 2 * pi_steps`` -- at quick scale no
    Q is near convergence, and a control trained for fewer steps would under-estimate
    by construction."""
    heldout_algos: tuple[str, ...] = ("iterative-revkl",)
    """Algorithms whose final policies get an independently trained Q^pi (Fig 7.5)."""
    heldout_curve_algos: tuple[str, ...] = ("iterative-revkl",)
    """Algorithms whose checkpointed policies get one too (Fig 7.3: iterative)."""
    revkl_q: str = "shared"
    """Reverse KL's ``E_pi Q`` term (:attr:`frugalrl.offline.drivers.OfflineConfig.revkl_q`):
    ``"shared"`` (Q over the KL's 10 samples) or ``"single"`` (one sample, the authors'
    code; the thesis text does not say)."""
    scale: str = "quick"
    """The :func:`make_config` scale these settings are (named in the claims' notes)."""


def make_config(scale: str) -> OfflineMujocoConfig:
    """Quick: Hopper random/medium, small nets and budgets; paper: App. 7.C and Table 7.3.

    ``standard`` (about 2.3 hours on 2 cores, estimated from timed pieces: docs/offline.md)
    is the smallest grid on which Tables 7.1/7.2's and §7.6's comparisons can be decided:

    - HalfCheetah, Hopper and Walker2d, ``random`` and ``medium`` (6 of Tables 7.1/7.2's 9
      MuJoCo cells): every claim reads random or medium data only; the 15 medium-replay
      cells would add about 45 minutes (1.5 CPU-hours), past the budget. No mixtures
      (Fig 7.6 makes no claim here).
    - 5 seeds (the thesis: 3), the fewest that :mod:`frugalrl.runner.evidence` lets decide.
    - Data: SAC's default preset for 100k steps per task and 100k transitions per kind
      (:data:`STANDARD_GENERATION`; D4RL: 1M and 1M), generated once per task and shared by
      every cell through the cache; scores are against that SAC's measured expert return.
    - BC, one-step and iterative reverse KL (the claims' algorithms) over alpha in
      {0.1, 1, 10}, a two-decade subset of Table 7.3's set (Fig 7.2's axis).
    - 2x256 networks and batch 256 (the thesis: 2x1024, 512; 2x1024 costs about 16 times
      as much per step on a CPU). Adam 1e-4 as the thesis. beta_hat 10k steps, Q^beta 20k,
      5k policy steps for every driver (iterative: 10k more Q steps), i.e. App. 7.C's
      500k/2M/100k divided by 50, 100 and 20: the policy steps are the dominant cost
      (timed at 5.5 ms one-step, 10 ms iterative, per step on one core; about 6 minutes
      per cell with its evaluations).
    - ``revkl_q="single"`` (the authors' code: Q of one policy sample; the thesis text
      gives no number) halves the policy step's cost against the default's 10 samples.
    - 20 evaluation episodes per policy (the thesis: 100), learning curves every 1000 steps.
    - Fig 7.3/7.5 on halfcheetah-medium, as the thesis: 100 state-actions x 3 rollouts
      (the thesis: 1000 x 3) of at most 500 steps (gamma^500 = 0.007 of the tail is left
      out; the same Q_MC is subtracted from both Q's a claim compares), one checkpoint at
      3000 policy steps and the final policy (the thesis: every 5000 of 100k), and an
      independent Q^pi trained for the iterative training Q's whole budget (30k FQE steps;
      the thesis: 1M) on 100k held-out beta_hat transitions: about 7 more minutes per
      seed, most of it those FQE fits.
    """
    if scale == "quick":
        return OfflineMujocoConfig()
    if scale == "standard":
        return OfflineMujocoConfig(
            seeds=5,
            envs=("HalfCheetah-v5", "Hopper-v5", "Walker2d-v5"),
            kinds=("random", "medium"),
            algos=("bc", "onestep-revkl", "iterative-revkl"),
            sweeps={
                "revkl": (0.1, 1.0, 10.0),
                "easybcq": (2, 10, 50),
                "expweight": (0.3, 3.0, 30.0),
            },
            generation=STANDARD_GENERATION,
            preset="paper",
            hidden=(256, 256),
            batch_size=256,
            bc_steps=10_000,
            q_steps=20_000,
            pi_steps=5_000,
            multi_q_steps=10_000,
            eval_episodes=20,
            curve_every=1_000,
            diag_envs=("HalfCheetah-v5",),
            diag_every=2_500,
            mc_pairs=100,
            mc_horizon=500,
            revkl_q="single",
            scale="standard",
        )
    if scale == "paper":
        from frugalrl.offline import SWEEPS

        return OfflineMujocoConfig(
            seeds=3,
            envs=("HalfCheetah-v5", "Hopper-v5", "Walker2d-v5"),
            kinds=("random", "medium", "medium-replay", "medium-expert"),
            mixtures=MIX_PROPORTIONS,
            algos=PAPER_ALGOS,
            sweeps={op: tuple(values) for op, (_, values) in SWEEPS.items()},
            generation=PRESETS["paper"],
            preset="paper",
            hidden=(1024, 1024),
            batch_size=512,
            bc_steps=500_000,
            q_steps=2_000_000,
            pi_steps=100_000,
            multi_q_steps=200_000,
            eval_episodes=100,
            curve_every=10_000,
            diag_envs=("HalfCheetah-v5",),
            diag_every=5_000,
            mc_pairs=1_000,
            heldout_q_steps=1_000_000,
            heldout_algos=("iterative-revkl", "onestep-revkl"),
            scale="paper",
        )
    raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")


def _mixture_kind(p: float) -> str:
    return f"mixture-{p:g}"


def _all_kinds(config: OfflineMujocoConfig) -> list[str]:
    return [*config.kinds, *(_mixture_kind(p) for p in config.mixtures)]


def cells(config: OfflineMujocoConfig) -> list[Cell]:
    """One cell per (env, dataset kind, seed), the tasks innermost: the first cell of each
    task generates its data (SAC) while the other workers take the next task's, instead of
    waiting on the first task's lock."""
    return [
        Cell(id=f"{env}-{kind}-seed{s}", params={"env": env, "kind": kind}, seed=s)
        for kind in _all_kinds(config)
        for s in range(config.seeds)
        for env in config.envs
    ]


def _operator(algo: str) -> Any:
    """The :class:`~frugalrl.offline.operators.Operator` of an algorithm name."""
    from frugalrl.offline import ALGOS, get_operator

    return get_operator(ALGOS[algo][1])


def runs_of(config: OfflineMujocoConfig, kind: str) -> list[tuple[str, str | None, float | None]]:
    """``(algo, hyperparameter name, value)`` of every policy a cell trains: each value of
    the operator's sweep (``config.sweeps``, else the operator's own), or one run for an
    operator without a hyperparameter."""
    algos = config.mixture_algos if kind.startswith("mixture-") else config.algos
    out: list[tuple[str, str | None, float | None]] = []
    for algo in algos:
        op = _operator(algo)
        if op.hyper is None:
            out.append((algo, None, None))
        else:
            values = config.sweeps.get(op.name, op.sweep)
            out.extend((algo, op.hyper, float(v)) for v in values)
    return out


def run_key(algo: str, value: float | None) -> str:
    """Metric-name prefix of one policy, e.g. ``"onestep-revkl@0.1"``."""
    return algo if value is None else f"{algo}@{value:g}"


def _offline_config(config: OfflineMujocoConfig, algo: str, name: str | None, value: Any) -> Any:
    from frugalrl.offline import make_config as offline_config

    overrides: dict[str, Any] = {
        "hidden": config.hidden,
        "batch_size": config.batch_size,
        "bc_steps": config.bc_steps,
        "q_steps": config.q_steps,
        "pi_steps": config.pi_steps,
        "multi_q_steps": config.multi_q_steps,
        "log_every": max(1, min(1000, config.pi_steps, config.curve_every, config.diag_every)),
        "revkl_q": config.revkl_q,
    }
    if name is not None:
        overrides[name] = _operator(algo).check(value)  # an int where it counts (Easy BCQ's M)
    return offline_config(algo, config.preset, **overrides)


def heldout_q_steps(config: OfflineMujocoConfig) -> int:
    """FQE steps of an independently trained Q^pi (see ``heldout_q_steps``)."""
    if config.heldout_q_steps is not None:
        return config.heldout_q_steps
    return config.q_steps + 2 * config.pi_steps


def diagnoses(config: OfflineMujocoConfig, env: str, kind: str) -> bool:
    """Whether the cells of ``(env, kind)`` run the Fig 7.3/7.5 diagnostics."""
    envs = config.envs if config.diag_envs is None else config.diag_envs
    return env in envs and kind in config.diag_kinds


def _needs_heldout(config: OfflineMujocoConfig, kind: str) -> bool:
    """Whether some diagnosed run of ``kind`` gets an independently trained Q^pi."""
    wanted = {*config.heldout_algos, *config.heldout_curve_algos} & set(config.diag_algos)
    return any(algo in wanted and _operator(algo).improves for algo, _, _ in runs_of(config, kind))


@dataclass(frozen=True)
class _CellData:
    """What every policy of a cell shares: the data, beta_hat and Q^beta, the keys and the
    states and state-actions the diagnostics read."""

    env_id: str
    ds: Any
    base: Any
    key: jax.Array
    eval_seed: int
    ref_min: float
    ref_max: float
    kl_obs: jax.Array
    pairs: Any
    heldout: Any


def run_cell(config: OfflineMujocoConfig, cell: Cell, workdir: Path) -> Metrics:
    """Generate (or reuse) the data, train beta_hat and Q^beta once, then every policy."""
    from frugalrl.offline import fit, load_d4rl
    from frugalrl.offline.behaviour import generate
    from frugalrl.offline.diagnostics import behaviour_heldout, tracked_pairs

    env_id, kind = str(cell.params["env"]), str(cell.params["kind"])
    data_dir = None if config.data_dir is None else Path(config.data_dir) / env_id
    gen = generate(env_id, _all_kinds(config), seed=config.data_seed, out_dir=data_dir,
                   config=config.generation)  # fmt: skip
    ds = load_d4rl(gen.paths[kind])
    key = jax.random.PRNGKey(cell.seed)
    base_cfg = _offline_config(config, "onestep-easybcq", "M", 10)
    base = fit(key, ds, base_cfg)
    # one generator draws the KL states, then the tracked pairs (Fig 7.3/7.5)
    rng = np.random.default_rng(cell.seed)
    kl_obs = ds.observations[rng.choice(ds.size, min(config.kl_states, ds.size), replace=False)]
    diag = diagnoses(config, env_id, kind) and "infos/qpos" in ds.extras
    pairs = None
    if diag:
        pairs = tracked_pairs(ds, rng.choice(ds.size, min(config.mc_pairs, ds.size), replace=False))
    heldout = None
    if diag and _needs_heldout(config, kind):
        heldout = behaviour_heldout(jax.random.fold_in(key, 5000), env_id, base.beta,
                                    base_cfg.policy, config.heldout_steps or ds.size,
                                    seed=50_000 + 1000 * cell.seed)  # fmt: skip
    data = _CellData(env_id, ds, base, key, 10_000 * (cell.seed + 1),
                     float(gen.references["random_return"]),
                     float(gen.references["expert_return"]), jnp.asarray(kl_obs),
                     pairs, heldout)  # fmt: skip
    out: Metrics = {
        "dataset_size": float(ds.size),
        "dataset_return": float(gen.dataset_returns.get(kind, float("nan"))),
        "random_return": data.ref_min,
        "expert_return": data.ref_max,
        "datasets_cached": float(kind in gen.cached),
    }
    for i, (algo, name, value) in enumerate(runs_of(config, kind)):
        out.update(_run_policy(config, data, i, algo, _offline_config(config, algo, name, value),
                               run_key(algo, value)))  # fmt: skip
    return out


def _run_policy(
    config: OfflineMujocoConfig, c: _CellData, i: int, algo: str, cfg: Any, prefix: str
) -> Metrics:
    """Fit the ``i``-th policy of a cell from the shared beta_hat and Q^beta; evaluate and
    (on a diagnostic dataset) diagnose it at checkpoints and at the end."""
    from frugalrl.offline import fit, kl_to_behaviour, normalized_score
    from frugalrl.offline.diagnostics import (
        chain_hooks,
        diagnose_policy,
        diagnosis_hook,
        score_hook,
        summarize_diagnoses,
    )
    from frugalrl.offline.evaluation import evaluate_fit, first_step_q_errors
    from frugalrl.offline.scores import mean_score

    improves = cfg.op.improves  # trains a policy: curves, KL and diagnostics apply
    run_diag = c.pairs is not None and algo in config.diag_algos and improves
    k_diag = jax.random.fold_in(c.key, 3000 + i)
    diag_args = {"env_id": c.env_id, "beta_params": c.base.beta, "cfg": cfg,
                 "kl_obs": c.kl_obs, "pairs": c.pairs, "rollouts": config.mc_rollouts,
                 "horizon": config.mc_horizon, "seed": c.eval_seed,
                 "heldout_steps": heldout_q_steps(config)}  # fmt: skip
    curve = score_hook(config.curve_every, cfg.pi_steps, beta=c.base.beta, cfg=cfg,
                       env_id=c.env_id, episodes=config.eval_episodes, key=c.key,
                       seed=c.eval_seed, ref_min=c.ref_min, ref_max=c.ref_max)  # fmt: skip
    curve_heldout = c.heldout if algo in config.heldout_curve_algos else None
    tracked = diagnosis_hook(k_diag, config.diag_every, cfg.pi_steps, heldout=curve_heldout,
                             **diag_args)  # fmt: skip
    hooks = chain_hooks(curve, tracked) if run_diag else curve
    result = fit(c.key, c.ds, cfg, warm_start=c.base,
                 critic_checkpoint=hooks if improves else None)  # fmt: skip
    roll = evaluate_fit(result, cfg, c.env_id, config.eval_episodes,
                        key=jax.random.fold_in(c.key, 1000 + i), seed=c.eval_seed)  # fmt: skip
    score = mean_score(roll.returns, ref_min=c.ref_min, ref_max=c.ref_max)
    out: Metrics = {f"{prefix}:return": float(roll.returns.mean()), f"{prefix}:score": score}
    if improves:
        points = [*curve.rows, (cfg.pi_steps, score)]
        out[f"{prefix}:curve_steps"] = [float(d) for d, _ in points]
        out[f"{prefix}:curve_score"] = [v for _, v in points]
    out[f"{prefix}:d4rl_score"] = float(normalized_score(roll.returns, c.env_id).mean())
    if result.q is not None:
        out[f"{prefix}:q_minus_mc"] = first_step_q_errors(result.q, roll).tolist()
    kl_key = jax.random.fold_in(c.key, 2000 + i)
    if improves:
        kl = kl_to_behaviour(kl_key, result.policy, result.beta, c.kl_obs, cfg.policy)
        out[f"{prefix}:kl"] = float(kl)
    if run_diag:
        independent = algo in config.heldout_algos or algo in config.heldout_curve_algos
        final = diagnose_policy(jax.random.fold_in(k_diag, cfg.pi_steps),
                                pi_params=result.policy, q_params=result.q, kl_key=kl_key,
                                heldout=c.heldout if independent else None,
                                **diag_args)  # fmt: skip
        rows = [*tracked.rows, (cfg.pi_steps, final)]
        summary = summarize_diagnoses(rows, algo in config.heldout_curve_algos)
        out.update({f"{prefix}:{k}": v for k, v in summary.items()})
    return out


# ---------------------------------------------------------------- aggregation and claims


def _values(metrics: dict[str, Metrics], env: str, kind: str, name: str) -> list[float]:
    return [
        float(m[name])
        for cid, m in sorted(metrics.items())
        if cid.startswith(f"{env}-{kind}-seed") and name in m
    ]


def table(config: OfflineMujocoConfig, metrics: dict[str, Metrics]) -> dict[tuple[str, str], Any]:
    """``{(env, kind): {algo: {"best": value, "mean": score, "std": ..., "by_value": {...}}}}``.

    Scores are means over seeds; each algorithm reports its best hyperparameter value
    (tuned as in Tables 7.1/7.2).
    """
    rows: dict[tuple[str, str], Any] = {}
    for env in config.envs:
        for kind in _all_kinds(config):
            entry: dict[str, Any] = {}
            for algo, _, value in runs_of(config, kind):
                scores = _values(metrics, env, kind, f"{run_key(algo, value)}:score")
                if not scores:
                    continue
                a = entry.setdefault(algo, {"by_value": {}})
                a["by_value"][value] = (float(np.mean(scores)), float(np.std(scores)), len(scores))
            for a in entry.values():
                best = max(a["by_value"], key=lambda v: a["by_value"][v][0])
                a["best"], (a["mean"], a["std"], a["n"]) = best, a["by_value"][best]
            if entry:
                rows[(env, kind)] = entry
    return rows


def _compare(
    rows: dict[tuple[str, str], Any], kind: str, better: str, worse: str
) -> dict[str, float]:
    ev: dict[str, float] = {}
    wins = tested = 0
    for (env, k), entry in rows.items():
        if k != kind or better not in entry or worse not in entry:
            continue
        tested += 1
        b, w = entry[better]["mean"], entry[worse]["mean"]
        ev[f"{env}:{better}"], ev[f"{env}:{worse}"] = b, w
        wins += int(b > w if kind == "random" else b >= w)
    ev["datasets_tested"], ev["datasets_supporting"] = float(tested), float(wins)
    return ev


def _spread(entry: dict[str, Any]) -> float:
    means = [v[0] for v in entry["by_value"].values()]
    return float(max(means) - min(means))


def _seed_of(cell_id: str) -> int:
    return int(cell_id.rsplit("-seed", 1)[1])


def _by_seed(metrics: dict[str, Metrics], env: str, kind: str, name: str) -> dict[int, float]:
    """``{seed: value}`` of a scalar metric over the cells of ``(env, kind)``."""
    return {
        _seed_of(cid): float(m[name])
        for cid, m in metrics.items()
        if cid.startswith(f"{env}-{kind}-seed") and name in m
    }


def _paired_part(name: str, a: dict[int, float], b: dict[int, float]) -> Part | None:
    """The part "mean of ``a - b`` above 0" over the seeds both have (``None``: none)."""
    seeds = sorted(set(a) & set(b))
    if not seeds:
        return None
    return compare(name, [a[s] for s in seeds], [b[s] for s in seeds])


def _spread_by_seed(
    metrics: dict[str, Metrics], env: str, kind: str, algo: str, entry: dict[str, Any]
) -> dict[int, float]:
    """Per seed: the score at the best minus at the worst alpha (by seed mean): its mean
    over seeds is :func:`_spread`."""
    by_value = entry["by_value"]
    worst = min(by_value, key=lambda v: by_value[v][0])
    hi = _by_seed(metrics, env, kind, f"{run_key(algo, entry['best'])}:score")
    lo = _by_seed(metrics, env, kind, f"{run_key(algo, worst)}:score")
    return {s: hi[s] - lo[s] for s in sorted(set(hi) & set(lo))}


Decision = tuple[bool, str, dict[str, float]]


def _decide_all(parts: list[Part], unit: str) -> Decision:
    """:func:`~frugalrl.runner.evidence.decide` of "every part holds"."""
    if not parts:
        return False, f"no {unit} tested", {}
    return decide(parts)


def _decide_most(parts: list[Part], unit: str) -> Decision:
    """Decisiveness of "more than half of the parts hold" (each part's mean on the claimed
    side of its threshold): decided for when more than half of the 95% intervals lie wholly
    on the claimed side, against when at least half lie wholly on the wrong side (then no
    draw of the others can make a majority)."""
    if not parts:
        return False, f"no {unit} tested", {}
    decisive, why, evidence = decide(parts)
    seeds = int(evidence["interval_seeds"])
    if seeds < MIN_SEEDS:
        return decisive, why, evidence
    n = len(parts)
    won = sum(p.decided and p.holds for p in parts)
    lost = sum(p.decided and not p.holds for p in parts)
    if won > n / 2:
        why = f"the 95% intervals of {won} of {n} {unit} lie wholly on the claimed side"
        return True, f"{why} ({seeds} seeds)", evidence
    if lost >= n / 2:
        why = f"the 95% intervals of {lost} of {n} {unit} lie wholly on the wrong side"
        return True, f"{why} ({seeds} seeds): no majority is possible", evidence
    why = f"{won} of {n} {unit} decided for, {lost} against, {n - won - lost} straddle"
    return False, f"{why} the threshold over {seeds} seeds", evidence


def _diag_datasets(config: OfflineMujocoConfig) -> list[tuple[str, str]]:
    return [(e, k) for e in config.envs for k in _all_kinds(config) if diagnoses(config, e, k)]


def _mean_of(metrics: dict[str, Metrics], env: str, kind: str, name: str) -> float | None:
    vals = _values(metrics, env, kind, name)
    return float(np.mean(vals)) if vals else None


def _paired(
    config: OfflineMujocoConfig,
    metrics: dict[str, Metrics],
    first: tuple[str, str],
    second: tuple[str, str],
    label: tuple[str, str],
    context: tuple[str, ...] = (),
) -> dict[str, float]:
    """Per diagnostic dataset and alpha: the seed means of ``first`` and ``second``
    (``(algo, metric)``); a pair supports when the first is larger. ``context``: algos
    whose mean Monte-Carlo Q^pi is reported beside them (the scale of the errors)."""
    ev: dict[str, float] = {}
    tested = wins = 0
    for env, kind in _diag_datasets(config):
        for value in config.sweeps["revkl"]:
            a = _mean_of(metrics, env, kind, f"{run_key(first[0], value)}:{first[1]}")
            b = _mean_of(metrics, env, kind, f"{run_key(second[0], value)}:{second[1]}")
            if a is None or b is None:
                continue
            at = f"{env}:{kind}:alpha={value:g}"
            ev[f"{at}:{label[0]}"], ev[f"{at}:{label[1]}"] = a, b
            for algo in context:
                mc = _mean_of(metrics, env, kind, f"{run_key(algo, value)}:mc_q")
                if mc is not None:
                    ev[f"{at}:{algo}:mc_q"] = mc
            tested += 1
            wins += int(a > b)
    ev["pairs_tested"], ev["pairs_supporting"] = float(tested), float(wins)
    return ev


def kl_mse_points(
    config: OfflineMujocoConfig, metrics: dict[str, Metrics], algo: str = "iterative-revkl"
) -> list[tuple[float, float]]:
    """``(KL, MSE of the independently trained Q)`` of every diagnosed ``algo`` policy
    (checkpoints where they were diagnosed with one, else the final policies; Fig 7.3
    left)."""
    points: list[tuple[float, float]] = []
    for env, kind in _diag_datasets(config):
        for value in config.sweeps["revkl"]:
            p = run_key(algo, value)
            for cid, m in sorted(metrics.items()):
                if not cid.startswith(f"{env}-{kind}-seed") or f"{p}:kl_curve" not in m:
                    continue
                if f"{p}:heldout_mse_curve" in m:
                    points += zip(m[f"{p}:kl_curve"], m[f"{p}:heldout_mse_curve"], strict=True)
                elif f"{p}:heldout_mse" in m:
                    points.append((m[f"{p}:kl_curve"][-1], m[f"{p}:heldout_mse"]))
    return [(float(a), float(b)) for a, b in points]


def _diag_claims(config: OfflineMujocoConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """§7.6.2/7.6.3 (Fig 7.3, 7.5) on the diagnostic datasets."""
    from scipy.stats import spearmanr

    note = (
        ""
        if config.scale == "paper"
        else f" ({config.scale} scale: {config.mc_pairs} state-actions x {config.mc_rollouts} "
        f"rollouts, independent Q^pi trained {heldout_q_steps(config)} FQE steps, "
        f"Q^beta {config.q_steps})"
    )
    it, one = "iterative-revkl", "onestep-revkl"
    indep = _paired(config, metrics, (it, "train_overest"), (it, "heldout_overest"),
                    ("training_q", "independent_q"), (it,))  # fmt: skip
    vs_one = _paired(config, metrics, (it, "train_overest"), (one, "train_overest"),
                     ("iterative", "onestep"), (it, one))  # fmt: skip
    points = kl_mse_points(config, metrics)
    corr: dict[str, float] = {"policies": float(len(points))}
    if len(points) >= 3:
        res = spearmanr([p[0] for p in points], [p[1] for p in points])
        corr["spearman"], corr["p_value"] = float(res.statistic), float(res.pvalue)
    rising: dict[str, float] = {}
    r_tested = r_ok = 0
    for env, kind in _diag_datasets(config):
        for value in config.sweeps["revkl"]:
            name = f"{run_key(it, value)}:heldout_mse_curve"
            here = [m for cid, m in sorted(metrics.items()) if cid.startswith(f"{env}-{kind}-seed")]
            curves = [m[name] for m in here if len(m.get(name, ())) >= 2]
            if not curves:
                continue
            first = float(np.mean([c[0] for c in curves]))
            last = float(np.mean([c[-1] for c in curves]))
            at = f"{env}:{kind}:alpha={value:g}"
            rising[f"{at}:first_mse"], rising[f"{at}:final_mse"] = first, last
            r_tested += 1
            r_ok += int(last > first)
    rising["pairs_tested"], rising["pairs_supporting"] = float(r_tested), float(r_ok)

    def most(ev: dict[str, float]) -> bool:
        t, w = ev["pairs_tested"], ev["pairs_supporting"]
        return t > 0 and w > t / 2

    def per_alpha(first: tuple[str, str], second: tuple[str, str], label: str) -> Decision:
        """Per diagnostic dataset and alpha, ``first - second`` paired by seed."""
        parts = []
        for env, kind in _diag_datasets(config):
            for value in config.sweeps["revkl"]:
                a = _by_seed(metrics, env, kind, f"{run_key(first[0], value)}:{first[1]}")
                b = _by_seed(metrics, env, kind, f"{run_key(second[0], value)}:{second[1]}")
                got = _paired_part(f"{env}:{kind}:alpha={value:g}:{label}", a, b)
                if got is not None:
                    parts.append(got)
        return _decide_most(parts, "alphas")

    d_indep = per_alpha((it, "train_overest"), (it, "heldout_overest"),
                        "training_minus_independent")  # fmt: skip
    d_vs_one = per_alpha((it, "train_overest"), (one, "train_overest"),
                         "iterative_minus_onestep")  # fmt: skip
    rise_parts = []
    for env, kind in _diag_datasets(config):
        for value in config.sweeps["revkl"]:
            name = f"{run_key(it, value)}:heldout_mse_curve"
            by_seed = {
                _seed_of(cid): m[name]
                for cid, m in metrics.items()
                if cid.startswith(f"{env}-{kind}-seed") and len(m.get(name, ())) >= 2
            }
            got = _paired_part(
                f"{env}:{kind}:alpha={value:g}:final_minus_first_mse",
                {k: float(c[-1]) for k, c in by_seed.items()},
                {k: float(c[0]) for k, c in by_seed.items()},
            )
            if got is not None:
                rise_parts.append(got)
    d_rising = _decide_most(rise_parts, "alphas")

    rho = corr.get("spearman", float("nan"))
    reproduced_corr = len(points) >= 3 and rho > 0
    rhos = []
    for seed in sorted({_seed_of(cid) for cid in metrics}):
        mine = kl_mse_points(config, {c: m for c, m in metrics.items() if _seed_of(c) == seed})
        if len(mine) >= 3 and len({p[0] for p in mine}) > 1 and len({p[1] for p in mine}) > 1:
            rhos.append(float(spearmanr([p[0] for p in mine], [p[1] for p in mine]).statistic))
    if rhos:
        p_rho = part("spearman_per_seed", rhos, 0.0, above=True)
        d_corr: Decision = decide([p_rho])
        if d_corr[0] and p_rho.holds != reproduced_corr:
            why = "the per-seed rank correlations and the pooled one disagree in sign"
            d_corr = (False, why, d_corr[2])
        elif d_corr[0]:
            d_corr = (True, f"{d_corr[1]} (per-seed Spearman of KL and MSE)", d_corr[2])
    else:
        d_corr = (False, "no seed has 3 diagnosed policies with distinct KL and MSE", {})
    fig75 = "Fig 7.5, halfcheetah-medium, 1000 state-actions x 3 rollouts"
    return [
        Claim(
            id="training-q-overestimates-more",
            statement=(
                "On medium data the iterative algorithm's training Q over-estimates the "
                "Monte-Carlo Q^pi of its final policy more (mean Q - Q_MC at the same "
                "state-actions) than a Q^pi trained from scratch on held-out data, for most "
                "alphas tested: 'These independently trained Q functions do not have the "
                f"same overestimation bias' (§7.6.3, Fig 7.5){note}."
            ),
            reproduced=most(indep),
            evidence={**indep, **d_indep[2]},
            decisive=d_indep[0],
            why=d_indep[1],
            thesis=f"{fig75}: the training Q's errors lean to over-estimation, the "
            "independent Q^pi's do not (histograms; no numbers in the text)",
        ),
        Claim(
            id="iterative-overestimates-more-than-onestep",
            statement=(
                "On medium data the iterative algorithm's training Q over-estimates its final "
                "policy's Monte-Carlo Q^pi more than one-step's Q^beta does for the one-step "
                "policy, at the same alpha, for most alphas tested: iterative error "
                "exploitation 'introduces a bias towards overestimation at each step' and "
                "'is particular to multi-step and iterative algorithms' (§7.6, §7.6.3)"
                f"{note}."
            ),
            reproduced=most(vs_one),
            evidence={**vs_one, **d_vs_one[2]},
            decisive=d_vs_one[0],
            why=d_vs_one[1],
            thesis="§7.6.3: over-estimation is 'particular to multi-step and iterative "
            "algorithms', one-step's Q^beta error 'has small magnitude' (no numbers)",
        ),
        Claim(
            id="kl-mse-correlated",
            statement=(
                "Over the iterative algorithm's diagnosed policies (alphas, seeds, "
                "checkpoints) on medium data, KL(pi || beta_hat) and the MSE of a Q^pi "
                "trained from scratch on held-out data are positively rank-correlated: "
                f"'The results show a correlation between KL and MSE' (§7.6.2, Fig 7.3){note}."
            ),
            reproduced=reproduced_corr,
            evidence={**corr, **d_corr[2]},
            decisive=d_corr[0],
            why=d_corr[1],
            thesis="Fig 7.3 left, halfcheetah-medium: 90 iterative policies (alphas, 3 seeds, "
            "checkpoints), KL and MSE correlated (no coefficient given)",
        ),
        Claim(
            id="mse-increases-over-training",
            statement=(
                "On medium data the MSE of the independently trained Q^pi of the iterative "
                "algorithm's policy is larger at the end of training than at its first "
                "checkpoint (seed means), for most alphas tested: 'the MSE generally "
                f"increases over training' (§7.6.2, Fig 7.3){note}."
            ),
            reproduced=most(rising),
            evidence={**rising, **d_rising[2]},
            decisive=d_rising[0],
            why=d_rising[1],
            thesis="Fig 7.3 centre, halfcheetah-medium, 100k policy steps, 3 seeds: the MSE "
            "'generally increases over training', least at large alpha (no numbers)",
        ),
    ]


def claims(config: OfflineMujocoConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Tables 7.1/7.2, Fig 7.2 and (§7.6) Fig 7.3/7.5 on this run's datasets."""
    rows = table(config, metrics)
    medium = _compare(rows, "medium", "onestep-revkl", "iterative-revkl")
    random = _compare(rows, "random", "iterative-revkl", "onestep-revkl")
    robust: dict[str, float] = {}
    r_tested = r_ok = 0
    for (env, kind), entry in rows.items():
        if kind != "medium" or "onestep-revkl" not in entry or "iterative-revkl" not in entry:
            continue
        s1, si = _spread(entry["onestep-revkl"]), _spread(entry["iterative-revkl"])
        robust[f"{env}:onestep_spread"], robust[f"{env}:iterative_spread"] = s1, si
        r_tested += 1
        r_ok += int(s1 < si)
    robust["datasets_tested"], robust["datasets_supporting"] = float(r_tested), float(r_ok)

    def majority(ev: dict[str, float], all_needed: bool) -> bool:
        t, s = ev["datasets_tested"], ev["datasets_supporting"]
        return t > 0 and (s == t if all_needed else s > t / 2)

    one, it = "onestep-revkl", "iterative-revkl"

    def tuned(env: str, kind: str, entry: dict[str, Any], algo: str) -> dict[int, float]:
        """Per-seed scores of ``algo`` at its tuned (best seed-mean) alpha."""
        return _by_seed(metrics, env, kind, f"{run_key(algo, entry[algo]['best'])}:score")

    p_medium, p_random, p_robust = [], [], []
    for (env, kind), entry in rows.items():
        if one not in entry or it not in entry:
            continue
        if kind == "medium":
            p_medium.append(
                _paired_part(
                    f"{env}:onestep_minus_iterative",
                    tuned(env, kind, entry, one),
                    tuned(env, kind, entry, it),
                )
            )
            p_robust.append(
                _paired_part(
                    f"{env}:iterative_minus_onestep_spread",
                    _spread_by_seed(metrics, env, kind, it, entry[it]),
                    _spread_by_seed(metrics, env, kind, one, entry[one]),
                )
            )
        elif kind == "random":
            p_random.append(
                _paired_part(
                    f"{env}:iterative_minus_onestep",
                    tuned(env, kind, entry, it),
                    tuned(env, kind, entry, one),
                )
            )
    d_medium = _decide_all([p for p in p_medium if p is not None], "tasks")
    d_random = _decide_most([p for p in p_random if p is not None], "tasks")
    d_robust = _decide_most([p for p in p_robust if p is not None], "tasks")

    scale_note = {"paper": "", "quick": " (quick scale: a weak SAC expert)"}.get(
        config.scale,
        f" ({config.scale} scale: a {config.generation.sac_steps}-step SAC expert, "
        f"{config.pi_steps} policy steps)",
    )
    return [
        Claim(
            id="onestep-geq-iterative-medium",
            statement=(
                "On medium data one-step reverse-KL scores at least as high as iterative "
                "reverse-KL, each tuned over its alpha set, on every task tested "
                f"(Table 7.2){scale_note}."
            ),
            reproduced=majority(medium, all_needed=True),
            evidence={**medium, **d_medium[2]},
            decisive=d_medium[0],
            why=d_medium[1],
            thesis="Table 7.2, medium, one-step vs iterative rev. KL: halfcheetah 55.2 vs "
            "51.2, walker2d 85.9 vs 74.8, hopper 83.7 vs 54.7",
        ),
        Claim(
            id="iterative-beats-onestep-random",
            statement=(
                "On random data iterative reverse-KL scores higher than one-step on most "
                f"tasks tested (Tables 7.1/7.2, §7.5){scale_note}."
            ),
            reproduced=majority(random, all_needed=False),
            evidence={**random, **d_random[2]},
            decisive=d_random[0],
            why=d_random[1],
            thesis="Table 7.2, random, iterative vs one-step rev. KL: halfcheetah 21.2 vs "
            "8.8, hopper 9.7 vs 7.9, walker2d 5.4 vs 6.2",
        ),
        Claim(
            id="onestep-robust-to-alpha",
            statement=(
                "On medium data one-step's score varies less across the alpha set (best minus "
                "worst seed-mean score) than iterative's, on most tasks tested (Fig 7.2, "
                f"§7.6.1){scale_note}."
            ),
            reproduced=majority(robust, all_needed=False),
            evidence={**robust, **d_robust[2]},
            decisive=d_robust[0],
            why=d_robust[1],
            thesis="Fig 7.2, halfcheetah-medium, 3 seeds: iterative and multi-step 'degrade "
            "very rapidly with the wrong setting', one-step is more stable (no numbers)",
        ),
        *_diag_claims(config, metrics),
    ]


# ---------------------------------------------------------------- plots


def plots(config: OfflineMujocoConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Score vs alpha per dataset (Fig 7.2 right), best scores (Tables 7.1/7.2), learning
    curves per alpha (Fig 7.2 left), the mixture curve (Fig 7.6), the iterative Q's
    over-estimation at the evaluation episodes' first steps, and Fig 7.3/7.5."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = table(config, metrics)
    if not rows:
        return []
    paths: list[Path] = []
    revkl = ("onestep-revkl", "multistep-revkl", "iterative-revkl")
    base = [(ek, e) for ek, e in rows.items() if not ek[1].startswith("mixture-")]
    fig, axes = plt.subplots(1, len(base), figsize=(3.6 * len(base), 3.0), squeeze=False)
    for ax, ((env, kind), entry) in zip(axes[0], base, strict=True):
        for algo in revkl:
            if algo in entry:
                vals = sorted(entry[algo]["by_value"])
                ax.plot(vals, [entry[algo]["by_value"][v][0] for v in vals], "o-", label=algo)
        ax.set_xscale("log")
        ax.set_xlabel("alpha")
        ax.set_title(f"{env} {kind}", fontsize=9)
    axes[0][0].set_ylabel("normalised score")
    axes[0][0].legend(fontsize=7)
    path = outdir / "score_vs_alpha.png"
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    paths.append(path)

    fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(base), 3.0))
    algos = sorted({a for _, e in base for a in e})
    width = 0.8 / max(len(algos), 1)
    for j, algo in enumerate(algos):
        xs = [i + j * width for i, (_, e) in enumerate(base) if algo in e]
        ys = [e[algo]["mean"] for _, e in base if algo in e]
        err = [e[algo]["std"] for _, e in base if algo in e]
        ax.bar(xs, ys, width, yerr=err, label=algo)
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(base))])
    ax.set_xticklabels([f"{e}\n{k}" for (e, k), _ in base], fontsize=7)
    ax.set_ylabel("best normalised score")
    ax.legend(fontsize=6)
    path = outdir / "best_scores.png"
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    paths.append(path)

    curves = [(ek, a) for ek, e in base for a in revkl if a in e]
    if curves:
        ncol = len({a for _, a in curves})
        nrow = len(base)
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 2.6 * nrow), squeeze=False)
        cols = sorted({a for _, a in curves}, key=revkl.index)
        for r, ((env, kind), _) in enumerate(base):
            for c, algo in enumerate(cols):
                ax = axes[r][c]
                for algo_, _, value in runs_of(config, kind):
                    if algo_ != algo:
                        continue
                    key = f"{run_key(algo, value)}:curve_score"
                    rows_ = [m for cid, m in sorted(metrics.items())
                             if cid.startswith(f"{env}-{kind}-seed") and key in m]  # fmt: skip
                    if not rows_:
                        continue
                    steps = rows_[0][f"{run_key(algo, value)}:curve_steps"]
                    ys = np.mean([np.asarray(m[key], float) for m in rows_], axis=0)
                    ax.plot(steps, ys, label=f"alpha={value:g}")
                ax.set_title(f"{algo} {env} {kind}", fontsize=8)
                ax.set_xlabel("policy steps", fontsize=8)
        axes[0][0].set_ylabel("normalised score")
        axes[0][0].legend(fontsize=6)
        fig.tight_layout()
        path = outdir / "learning_curves.png"
        fig.savefig(path, dpi=70)
        plt.close(fig)
        paths.append(path)

    if config.mixtures:
        fig, ax = plt.subplots(figsize=(4.5, 3.2))
        for env in config.envs:
            for algo in config.mixture_algos:
                ps = [p for p in config.mixtures if (env, _mixture_kind(p)) in rows]
                ys = [rows[(env, _mixture_kind(p))].get(algo, {}).get("mean", np.nan) for p in ps]
                ax.plot(ps, ys, "o-", label=f"{env} {algo}")
        ax.set_xlabel("fraction of medium trajectories p_m")
        ax.set_ylabel("best normalised score")
        ax.legend(fontsize=6)
        path = outdir / "mixtures.png"
        fig.savefig(path, dpi=80, bbox_inches="tight")
        plt.close(fig)
        paths.append(path)

    errors = [
        x
        for m in metrics.values()
        for k, v in m.items()
        if k.startswith("iterative-revkl@") and k.endswith(":q_minus_mc")
        for x in v
    ]
    if errors:
        fig, ax = plt.subplots(figsize=(4.0, 3.0))
        ax.hist(errors, bins=30)
        ax.axvline(0.0, c="k", lw=0.8)
        ax.set_xlabel("Q(s0, a0) - Monte-Carlo return (iterative rev-KL)")
        ax.set_ylabel("episodes")
        path = outdir / "iterative_overestimation.png"
        fig.savefig(path, dpi=80, bbox_inches="tight")
        plt.close(fig)
        paths.append(path)
    paths += _diag_plots(config, metrics, outdir, plt)
    return paths


def _diag_plots(
    config: OfflineMujocoConfig, metrics: dict[str, Metrics], outdir: Path, plt: Any
) -> list[Path]:
    """Fig 7.3 (KL vs independent-Q MSE; MSE and KL curves per algorithm and alpha) and
    Fig 7.5 (histograms of training and independent Q minus Monte-Carlo Q)."""
    from frugalrl.offline.diagnostics import shared_histograms

    datasets = _diag_datasets(config)
    algos = [a for a in config.diag_algos if a in ("onestep-revkl", "multistep-revkl",
                                                     "iterative-revkl")]  # fmt: skip
    colours = {"onestep-revkl": "C0", "multistep-revkl": "C1", "iterative-revkl": "C2"}
    values = list(config.sweeps["revkl"])

    def curve(env: str, kind: str, p: str, name: str) -> tuple[list[float], np.ndarray] | None:
        here = [m for cid, m in sorted(metrics.items())
                if cid.startswith(f"{env}-{kind}-seed") and f"{p}:{name}" in m]  # fmt: skip
        if not here:
            return None
        n = min(len(m[f"{p}:{name}"]) for m in here)
        ys = np.mean([np.asarray(m[f"{p}:{name}"][:n], float) for m in here], axis=0)
        return [float(x) for x in here[0][f"{p}:diag_steps"][:n]], ys

    paths: list[Path] = []
    if any(curve(e, k, run_key(a, v), "kl_curve") for e, k in datasets for a in algos
           for v in values):  # fmt: skip
        fig, axes = plt.subplots(len(datasets), 4, figsize=(14, 3.0 * len(datasets)),
                                 squeeze=False)  # fmt: skip
        points = kl_mse_points(config, metrics)
        for r, (env, kind) in enumerate(datasets):
            ax = axes[r][0]
            if points:
                ax.scatter([p[0] for p in points], [p[1] for p in points], s=12, c="C2")
            ax.set_xlabel("KL(pi || beta_hat)")
            ax.set_ylabel("MSE, independent Q^pi")
            ax.set_title(f"iterative policies, {env} {kind}", fontsize=8)
            for j, v in enumerate(values):
                shade = 0.35 + 0.65 * (j + 1) / len(values)
                got = curve(env, kind, run_key("iterative-revkl", v), "heldout_mse_curve")
                if got:
                    axes[r][1].plot(*got, c="C2", alpha=shade, label=f"alpha={v:g}")
                for algo in algos:
                    for col, name in ((2, "mse_curve"), (3, "kl_curve")):
                        got = curve(env, kind, run_key(algo, v), name)
                        if got:
                            axes[r][col].plot(*got, c=colours[algo], alpha=shade,
                                              label=f"{algo} alpha={v:g}")  # fmt: skip
            for col, title in ((1, "MSE, independent Q^pi (iterative)"),
                               (2, "MSE, training Q"), (3, "KL(pi || beta_hat)")):  # fmt: skip
                axes[r][col].set_title(title, fontsize=8)
                axes[r][col].set_xlabel("policy steps", fontsize=8)
            axes[r][2].set_yscale("log")
        axes[0][1].legend(fontsize=6)
        axes[0][3].legend(fontsize=5)
        fig.tight_layout()
        path = outdir / "fig7_3_mse_kl.png"
        fig.savefig(path, dpi=70)
        plt.close(fig)
        paths.append(path)

    def pooled(algo: str, name: str) -> list[float]:
        out: list[float] = []
        for e, k in datasets:
            for v in values:
                for cid, m in sorted(metrics.items()):
                    if cid.startswith(f"{e}-{k}-seed"):
                        out += m.get(f"{run_key(algo, v)}:{name}", [])
        return out

    lists = {f"{a} {label}": pooled(a, name) for a in ("iterative-revkl", "onestep-revkl")
             for label, name in (("training Q", "train_q_errors"),
                                 ("independent Q", "heldout_q_errors"))}  # fmt: skip
    errs = {k: np.asarray(v, float) for k, v in lists.items() if v}
    if any(k.startswith("iterative-revkl") for k in errs):
        edges, counts = shared_histograms(errs, bins=30)
        fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.0), sharex=True)
        for ax, label in zip(axes, ("training Q", "independent Q"), strict=True):
            for algo, style in (("iterative-revkl", "bar"), ("onestep-revkl", "step")):
                name = f"{algo} {label}"
                if name in counts:
                    ax.hist(edges[:-1], bins=edges, weights=counts[name], histtype=style,
                            color=colours[algo], alpha=0.7 if style == "bar" else 1.0,
                            label=f"{algo} (mean {errs[name].mean():.3g})")  # fmt: skip
            ax.axvline(0.0, c="k", lw=0.8)
            ax.set_title(f"{label}: Q - Monte-Carlo Q^pi", fontsize=9)
            ax.legend(fontsize=6)
        axes[0].set_ylabel("state-actions")
        path = outdir / "fig7_5_overestimation.png"
        fig.savefig(path, dpi=80, bbox_inches="tight")
        plt.close(fig)
        paths.append(path)
    return paths


EXPERIMENT = Experiment(
    name="offline-mujoco",
    summary="One-step vs multi-step vs iterative offline RL on generated MuJoCo data (Table 7.2).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
