"""``offline-mujoco`` (thesis §7.5-7.7, Tables 7.1/7.2, Fig 7.2, 7.5, 7.6): one-step vs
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
   (a Monte-Carlo ``Q^pi`` with one rollout): the over-estimation of Fig 7.5.

Algorithms are tuned as in Tables 7.1/7.2: per dataset, the hyperparameter with the
best mean score over seeds. Quick scale runs Hopper with a weak SAC "expert" (a few
thousand steps), small networks and the three algorithms the claims need, on a
three-value subset of the alpha set; paper scale runs the thesis's grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.agents.sac.config import SACConfig
from frugalrl.offline.behaviour import MIX_PROPORTIONS, PRESETS, GenerateConfig
from frugalrl.runner.experiment import Cell, Claim, Experiment, Metrics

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


def make_config(scale: str) -> OfflineMujocoConfig:
    """Quick: Hopper random/medium, small nets and budgets; paper: App. 7.C and Table 7.3."""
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
        )
    return OfflineMujocoConfig()


def _mixture_kind(p: float) -> str:
    return f"mixture-{p:g}"


def _all_kinds(config: OfflineMujocoConfig) -> list[str]:
    return [*config.kinds, *(_mixture_kind(p) for p in config.mixtures)]


def cells(config: OfflineMujocoConfig) -> list[Cell]:
    """One cell per (env, dataset kind, seed)."""
    return [
        Cell(id=f"{env}-{kind}-seed{s}", params={"env": env, "kind": kind}, seed=s)
        for env in config.envs
        for kind in _all_kinds(config)
        for s in range(config.seeds)
    ]


def _hyper_name(operator: str) -> str | None:
    return {"revkl": "alpha", "easybcq": "M", "expweight": "temperature"}.get(operator)


def runs_of(config: OfflineMujocoConfig, kind: str) -> list[tuple[str, str | None, float | None]]:
    """``(algo, hyperparameter name, value)`` of every policy a cell trains."""
    from frugalrl.offline import ALGOS

    algos = config.mixture_algos if kind.startswith("mixture-") else config.algos
    out: list[tuple[str, str | None, float | None]] = []
    for algo in algos:
        op = ALGOS[algo][1]
        name = _hyper_name(op)
        if name is None:
            out.append((algo, None, None))
        else:
            out.extend((algo, name, float(v)) for v in config.sweeps[op])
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
        "log_every": max(1, min(1000, config.pi_steps, config.curve_every)),
    }
    if name is not None:
        overrides[name] = int(value) if name == "M" else float(value)
    return offline_config(algo, config.preset, **overrides)


def run_cell(config: OfflineMujocoConfig, cell: Cell, workdir: Path) -> Metrics:
    """Generate (or reuse) the data, train beta_hat and Q^beta once, then every policy."""
    from frugalrl.offline import FitResult, fit, load_d4rl, normalized_score
    from frugalrl.offline.behaviour import generate
    from frugalrl.offline.diagnostics import kl_to_behaviour
    from frugalrl.offline.drivers import act
    from frugalrl.offline.evaluation import rollout_returns
    from frugalrl.offline.fqe import q_apply

    env_id, kind = str(cell.params["env"]), str(cell.params["kind"])
    data_dir = None if config.data_dir is None else Path(config.data_dir) / env_id
    gen = generate(
        env_id,
        _all_kinds(config),
        seed=config.data_seed,
        out_dir=data_dir,
        config=config.generation,
    )
    ref = gen.references
    ds = load_d4rl(gen.paths[kind])
    key = jax.random.PRNGKey(cell.seed)
    base = fit(key, ds, _offline_config(config, "onestep-easybcq", "M", 10))
    rng = np.random.default_rng(cell.seed)
    kl_obs = ds.observations[rng.choice(ds.size, min(config.kl_states, ds.size), replace=False)]
    out: Metrics = {
        "dataset_size": float(ds.size),
        "dataset_return": float(gen.dataset_returns.get(kind, float("nan"))),
        "random_return": float(ref["random_return"]),
        "expert_return": float(ref["expert_return"]),
        "datasets_cached": float(kind in gen.cached),
    }
    eval_seed = 10_000 * (cell.seed + 1)

    def evaluate(result: Any, cfg: Any, k: jax.Array) -> Any:
        """The policy mean of ``result`` on the evaluation episodes (all side by side)."""
        return rollout_returns(
            lambda o: np.asarray(act(result, jnp.asarray(o), cfg, key=k, deterministic=True)),
            env_id, config.eval_episodes, seed=eval_seed,
        )  # fmt: skip

    def score_of(returns: np.ndarray) -> float:
        lo, hi = ref["random_return"], ref["expert_return"]
        return float(normalized_score(returns, ref_min=lo, ref_max=hi).mean())

    for i, (algo, name, value) in enumerate(runs_of(config, kind)):
        cfg = _offline_config(config, algo, name, value)
        curve: list[tuple[int, float]] = []

        def checkpoint(done: int, params: Any, cfg: Any = cfg, curve: list = curve) -> None:
            last = curve[-1][0] if curve else 0
            if done >= cfg.pi_steps or done // config.curve_every <= last // config.curve_every:
                return  # the final policy is evaluated below
            partial = FitResult(base.beta, None, params, None, [])
            curve.append((done, score_of(evaluate(partial, cfg, key).returns)))

        improves = cfg.operator not in ("bc", "easybcq")
        result = fit(key, ds, cfg, warm_start=base,
                     policy_checkpoint=checkpoint if improves else None)  # fmt: skip
        roll = evaluate(result, cfg, jax.random.fold_in(key, 1000 + i))
        d4rl = normalized_score(roll.returns, env_id)
        prefix = run_key(algo, value)
        out[f"{prefix}:return"] = float(roll.returns.mean())
        out[f"{prefix}:score"] = score_of(roll.returns)
        if improves:
            curve.append((cfg.pi_steps, out[f"{prefix}:score"]))
            out[f"{prefix}:curve_steps"] = [float(d) for d, _ in curve]
            out[f"{prefix}:curve_score"] = [v for _, v in curve]
        out[f"{prefix}:d4rl_score"] = float(d4rl.mean())
        if result.q is not None:
            q0 = np.asarray(
                q_apply(result.q, jnp.asarray(roll.first_obs), jnp.asarray(roll.first_actions))
            )
            out[f"{prefix}:q_minus_mc"] = (q0 - roll.discounted).tolist()
        if improves:
            kl = kl_to_behaviour(jax.random.fold_in(key, 2000 + i), result.policy, result.beta,
                                 jnp.asarray(kl_obs), cfg.policy)  # fmt: skip
            out[f"{prefix}:kl"] = float(kl)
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


def claims(config: OfflineMujocoConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Tables 7.1/7.2 and Fig 7.2 on this run's datasets."""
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

    scale_note = "" if config.preset == "paper" else " (quick scale: a weak SAC expert)"
    return [
        Claim(
            id="onestep-geq-iterative-medium",
            statement=(
                "On medium data one-step reverse-KL scores at least as high as iterative "
                "reverse-KL, each tuned over its alpha set, on every task tested "
                f"(Table 7.2){scale_note}."
            ),
            reproduced=majority(medium, all_needed=True),
            evidence=medium,
        ),
        Claim(
            id="iterative-beats-onestep-random",
            statement=(
                "On random data iterative reverse-KL scores higher than one-step on most "
                f"tasks tested (Tables 7.1/7.2, §7.5){scale_note}."
            ),
            reproduced=majority(random, all_needed=False),
            evidence=random,
        ),
        Claim(
            id="onestep-robust-to-alpha",
            statement=(
                "On medium data one-step's score varies less across the alpha set (best minus "
                "worst seed-mean score) than iterative's, on most tasks tested (Fig 7.2, "
                f"§7.6.1){scale_note}."
            ),
            reproduced=majority(robust, all_needed=False),
            evidence=robust,
        ),
    ]


# ---------------------------------------------------------------- plots


def plots(config: OfflineMujocoConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Score vs alpha per dataset (Fig 7.2 right), best scores (Tables 7.1/7.2), learning
    curves per alpha (Fig 7.2 left), the mixture curve (Fig 7.6) and the iterative Q
    over-estimation histogram (Fig 7.5)."""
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
    return paths


EXPERIMENT = Experiment(
    name="offline-mujoco",
    summary="One-step vs multi-step vs iterative offline RL on generated MuJoCo data (Table 7.2).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
)
