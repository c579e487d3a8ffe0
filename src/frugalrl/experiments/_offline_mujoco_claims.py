"""The claims of offline-mujoco (private to :mod:`frugalrl.experiments.offline_mujoco`):
Tables 7.1/7.2 and Fig 7.2 on the tuned scores, §7.6 (Fig 7.3, 7.5) on the diagnostics."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from frugalrl.experiments._offline_mujoco_evidence import (
    by_seed,
    compare_best,
    kl_mse_points,
    paired_means,
    paired_part,
    seed_of,
    spread,
    spread_by_seed,
    table,
)
from frugalrl.offline.sweep import run_key
from frugalrl.runner.evidence import Decision, decide, decide_all, decide_most, part
from frugalrl.runner.experiment import Claim, Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.offline_mujoco import OfflineMujocoConfig


def _diag_claims(config: OfflineMujocoConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """§7.6.2/7.6.3 (Fig 7.3, 7.5) on the diagnostic datasets."""
    from scipy.stats import spearmanr

    note = (
        ""
        if config.scale == "paper"
        else f" ({config.scale} scale: {config.mc_pairs} state-actions x {config.mc_rollouts} "
        f"rollouts, independent Q^pi trained {config.independent_q_steps()} FQE steps, "
        f"Q^beta {config.q_steps})"
    )
    it, one = "iterative-revkl", "onestep-revkl"
    indep = paired_means(config, metrics, (it, "train_overest"), (it, "heldout_overest"),
                    ("training_q", "independent_q"), (it,))  # fmt: skip
    vs_one = paired_means(config, metrics, (it, "train_overest"), (one, "train_overest"),
                     ("iterative", "onestep"), (it, one))  # fmt: skip
    points = kl_mse_points(config, metrics)
    corr: dict[str, float] = {"policies": float(len(points))}
    if len(points) >= 3:
        res = spearmanr([p[0] for p in points], [p[1] for p in points])
        corr["spearman"], corr["p_value"] = float(res.statistic), float(res.pvalue)
    rising: dict[str, float] = {}
    r_tested = r_ok = 0
    for env, kind in config.diag_datasets():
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
        for env, kind in config.diag_datasets():
            for value in config.sweeps["revkl"]:
                a = by_seed(metrics, env, kind, f"{run_key(first[0], value)}:{first[1]}")
                b = by_seed(metrics, env, kind, f"{run_key(second[0], value)}:{second[1]}")
                got = paired_part(f"{env}:{kind}:alpha={value:g}:{label}", a, b)
                if got is not None:
                    parts.append(got)
        return decide_most(parts, "alphas")

    d_indep = per_alpha((it, "train_overest"), (it, "heldout_overest"),
                        "training_minus_independent")  # fmt: skip
    d_vs_one = per_alpha((it, "train_overest"), (one, "train_overest"),
                         "iterative_minus_onestep")  # fmt: skip
    rise_parts = []
    for env, kind in config.diag_datasets():
        for value in config.sweeps["revkl"]:
            name = f"{run_key(it, value)}:heldout_mse_curve"
            seed_curves = {
                seed_of(cid): m[name]
                for cid, m in metrics.items()
                if cid.startswith(f"{env}-{kind}-seed") and len(m.get(name, ())) >= 2
            }
            got = paired_part(
                f"{env}:{kind}:alpha={value:g}:final_minus_first_mse",
                {k: float(c[-1]) for k, c in seed_curves.items()},
                {k: float(c[0]) for k, c in seed_curves.items()},
            )
            if got is not None:
                rise_parts.append(got)
    d_rising = decide_most(rise_parts, "alphas")

    rho = corr.get("spearman", float("nan"))
    reproduced_corr = len(points) >= 3 and rho > 0
    rhos = []
    for seed in sorted({seed_of(cid) for cid in metrics}):
        mine = kl_mse_points(config, {c: m for c, m in metrics.items() if seed_of(c) == seed})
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
    medium = compare_best(rows, "medium", "onestep-revkl", "iterative-revkl")
    random = compare_best(rows, "random", "iterative-revkl", "onestep-revkl")
    robust: dict[str, float] = {}
    r_tested = r_ok = 0
    for (env, kind), entry in rows.items():
        if kind != "medium" or "onestep-revkl" not in entry or "iterative-revkl" not in entry:
            continue
        s1, si = spread(entry["onestep-revkl"]), spread(entry["iterative-revkl"])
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
        return by_seed(metrics, env, kind, f"{run_key(algo, entry[algo]['best'])}:score")

    p_medium, p_random, p_robust = [], [], []
    for (env, kind), entry in rows.items():
        if one not in entry or it not in entry:
            continue
        if kind == "medium":
            p_medium.append(
                paired_part(
                    f"{env}:onestep_minus_iterative",
                    tuned(env, kind, entry, one),
                    tuned(env, kind, entry, it),
                )
            )
            p_robust.append(
                paired_part(
                    f"{env}:iterative_minus_onestep_spread",
                    spread_by_seed(metrics, env, kind, it, entry[it]),
                    spread_by_seed(metrics, env, kind, one, entry[one]),
                )
            )
        elif kind == "random":
            p_random.append(
                paired_part(
                    f"{env}:iterative_minus_onestep",
                    tuned(env, kind, entry, it),
                    tuned(env, kind, entry, one),
                )
            )
    d_medium = decide_all([p for p in p_medium if p is not None], "tasks")
    d_random = decide_most([p for p in p_random if p is not None], "tasks")
    d_robust = decide_most([p for p in p_robust if p is not None], "tasks")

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
