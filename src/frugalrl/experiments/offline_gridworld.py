"""``offline-gridworld``: when one step beats many, and when it does not (thesis §7.6.3,
§7.7, App. 7.A, App. 7.C.3, Figures 7.4 and 7.7).

A 15x15 grid world with one deterministic good state and noisy bad walls; 100
trajectories of length 100 from a behaviour ``beta``; the learner estimates rewards and
``beta_hat`` and runs exact offline regularised policy iteration
(``pi_i ∝ beta_hat exp(Q_hat^{pi_{i-1}} / alpha)``, ``alpha = 0.1``, ``gamma = 0.9``).

Claims (each from the mean true return over seeds, one fresh dataset per seed):

- ``beta = 0.2 pi* + 0.8 u``: the one-step policy ``pi_1`` beats the multi-step ``pi_K``
  (Fig 7.4: errors on the many poorly covered noisy states are exploited iteratively);
- ``beta = 0.2 pi^- + 0.8 u``: ``pi_K`` beats ``pi_1`` (Fig 7.7: coverage of the noisy
  states shrinks the errors, and ``Q^beta`` propagates little signal).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.offline.tabular import (
    NUM_ACTIONS,
    GridWorld,
    behaviour,
    collect_grid_data,
    offline_policy_iteration,
    policy_return,
)
from frugalrl.runner.evidence import compare, decide
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

BEHAVIOURS = ("optimal", "worst")


@dataclass(frozen=True)
class GridStudyConfig:
    """Config of the grid-world study (App. 7.C.3)."""

    seeds: int = 20
    """Datasets (and so independent runs) per behaviour."""
    size: int = 15
    """Grid side (15x15)."""
    gamma: float = 0.9
    """Discount."""
    trajectories: int = 100
    """Logged trajectories per dataset."""
    length: int = 100
    """Steps per trajectory."""
    alpha: float = 0.1
    """Reverse-KL regularisation strength."""
    mix: float = 0.2
    """Weight of pi* (or pi^-) in the behaviour; the rest is uniform."""
    steps: int = 5
    """Improvement steps K of the multi-step algorithm (pi_K is "multi-step")."""
    sweeps: int = 100
    """DP sweeps per policy evaluation."""


def make_config(scale: str) -> GridStudyConfig:
    """Quick: 20 datasets per behaviour; standard and paper: 100 (the thesis shows one run).

    Standard is paper: the whole study is tabular dynamic programming, seconds per dataset.
    """
    if scale in ("standard", "paper"):
        return GridStudyConfig(seeds=100)
    if scale == "quick":
        return GridStudyConfig()
    raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")


def cells(config: GridStudyConfig) -> list[Cell]:
    """One cell per (behaviour, seed)."""
    return [
        Cell(id=f"{b}-seed{s}", params={"behaviour": b}, seed=s)
        for b in BEHAVIOURS
        for s in range(config.seeds)
    ]


def run_cell(config: GridStudyConfig, cell: Cell, workdir: Path) -> Metrics:
    """Collect one dataset, run K steps of offline policy iteration, return true returns."""
    mdp = GridWorld(size=config.size, gamma=config.gamma)
    kind = str(cell.params["behaviour"])
    beta = behaviour(mdp, kind, config.mix)
    # distinct streams per behaviour: seed s of "worst" is not seed s of "optimal"
    rng = np.random.default_rng([cell.seed, BEHAVIOURS.index(kind)])
    data = collect_grid_data(mdp, beta, rng, config.trajectories, config.length)
    res = offline_policy_iteration(
        mdp, data, alpha=config.alpha, steps=config.steps, sweeps=config.sweeps
    )
    out: Metrics = {
        "return_behaviour": policy_return(mdp, beta),
        "return_beta_hat": float(res.returns[0]),
        "return_onestep": float(res.returns[1]),
        "return_multistep": float(res.returns[-1]),
        "returns": res.returns.tolist(),
        "coverage": float((data.counts > 0).mean()),
    }
    if cell.seed == 0:  # the arrays of Fig 7.4 / 7.7, for one run per behaviour
        out["panel_pi"] = res.policies.ravel().tolist()
        out["panel_q"] = res.q_true.mean(2).ravel().tolist()
        out["panel_qerr"] = res.q_error.mean(2).ravel().tolist()
        out["reward_mean"] = mdp.mean_reward().mean(1).tolist()
        out["reward_error"] = res.reward_error.mean(1).tolist()
    return out


def _stats(config: GridStudyConfig, metrics: dict[str, Metrics], kind: str) -> dict[str, float]:
    rows = [m for c, m in metrics.items() if c.startswith(f"{kind}-")]
    if not rows:
        return {}
    one = np.array([m["return_onestep"] for m in rows])
    multi = np.array([m["return_multistep"] for m in rows])
    ev = {
        "datasets": float(len(rows)),
        "mean_return_onestep": float(one.mean()),
        "mean_return_multistep": float(multi.mean()),
        "mean_return_behaviour": float(np.mean([m["return_behaviour"] for m in rows])),
        "fraction_onestep_better": float((one > multi).mean()),
        "mean_difference_onestep_minus_multistep": float((one - multi).mean()),
        "stderr_difference": float((one - multi).std(ddof=1) / np.sqrt(len(rows)))
        if len(rows) > 1
        else float("nan"),
    }
    per_step = np.mean([m["returns"] for m in rows], axis=0)
    ev.update({f"mean_return_pi{i}": float(v) for i, v in enumerate(per_step)})
    return ev


def _decision(metrics: dict[str, Metrics], kind: str, onestep_wins: bool) -> dict[str, Any]:
    """``decisive``/``why`` and the interval of the paired per-dataset difference."""
    rows = [m for c, m in metrics.items() if c.startswith(f"{kind}-")]
    one = [m["return_onestep"] for m in rows]
    multi = [m["return_multistep"] for m in rows]
    winner, loser = (one, multi) if onestep_wins else (multi, one)
    name = "onestep_minus_multistep" if onestep_wins else "multistep_minus_onestep"
    decisive, why, evidence = decide([compare(name, winner, loser)])
    return {"decisive": decisive, "why": why, "evidence": evidence}


def claims(config: GridStudyConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Fig 7.4: one-step > multi-step under 0.2 pi* + 0.8 u; Fig 7.7: the reverse under pi^-."""
    a = _stats(config, metrics, "optimal")
    b = _stats(config, metrics, "worst")
    da = _decision(metrics, "optimal", onestep_wins=True)
    db = _decision(metrics, "worst", onestep_wins=False)
    k = config.steps
    return [
        Claim(
            id="onestep-beats-multistep-optimal-behaviour",
            statement=(
                f"Fig 7.4 (§7.6.3): with beta = {config.mix} pi* + {1 - config.mix:g} uniform, the "
                f"one-step policy pi_1 has a higher mean true return than the multi-step pi_{k} "
                f"(alpha {config.alpha}, {config.trajectories} trajectories of {config.length})."
            ),
            reproduced=bool(a) and a["mean_return_onestep"] > a["mean_return_multistep"],
            evidence={**a, **da["evidence"]},
            decisive=da["decisive"],
            why=da["why"],
            thesis="Fig 7.4, one run: the one-step policy pi_1 has the highest value",
        ),
        Claim(
            id="multistep-beats-onestep-worst-behaviour",
            statement=(
                f"Fig 7.7 (App. 7.A): with beta = {config.mix} pi^- + {1 - config.mix:g} uniform "
                f"(pi^- always goes down or left), the multi-step pi_{k} has a higher mean true "
                "return than the one-step pi_1."
            ),
            reproduced=bool(b) and b["mean_return_multistep"] > b["mean_return_onestep"],
            evidence={**b, **db["evidence"]},
            decisive=db["decisive"],
            why=db["why"],
            thesis="Fig 7.7, one run: multi-step is much better than one-step",
        ),
    ]


def _arrows(ax, pi: np.ndarray, n: int) -> None:
    row, col = np.divmod(np.arange(n * n), n)
    dirs = {0: (0, 1), 1: (0, -1), 2: (-1, 0), 3: (1, 0)}  # up, down, left, right in plot coords
    for a, (dx, dy) in dirs.items():
        ax.quiver(
            col, n - 1 - row, dx * pi[:, a], dy * pi[:, a],
            angles="xy", scale_units="xy", scale=2.2, width=0.006, color="k",
        )  # fmt: skip


def plots(config: GridStudyConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Fig 7.4 / 7.7 panels: pi_i arrows over Q^{pi_i} (top) and over Q_eps^{pi_i} (bottom),
    plus mean true return against the number of improvement steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n, s, kp1 = config.size, config.size**2, config.steps + 1
    paths = []
    for kind in BEHAVIOURS:
        m = metrics.get(f"{kind}-seed0")
        if m is None or "panel_pi" not in m:
            continue
        pis = np.asarray(m["panel_pi"]).reshape(kp1, s, NUM_ACTIONS)
        q = np.asarray(m["panel_q"]).reshape(kp1, s)
        qe = np.asarray(m["panel_qerr"]).reshape(kp1, s)
        fig, axes = plt.subplots(2, kp1 + 1, figsize=(2.2 * (kp1 + 1), 4.6))
        first = [np.asarray(m["reward_mean"]), np.asarray(m["reward_error"])]
        titles = ["reward r", "error eps"]
        for r_i, (vals, title) in enumerate(zip(first, titles, strict=True)):
            ax = axes[r_i, 0]
            ax.imshow(vals.reshape(n, n), cmap="coolwarm")
            ax.set_title(title, fontsize=8)
        for i in range(kp1):
            for r_i, grid in enumerate((q[i], qe[i])):
                ax = axes[r_i, i + 1]
                scale = q if r_i == 0 else qe  # one colour scale per row
                ax.imshow(grid.reshape(n, n)[::-1], cmap="viridis", origin="lower",
                          vmin=scale.min(), vmax=scale.max())  # fmt: skip
                _arrows(ax, pis[i], n)
                label = "Q^pi" if r_i == 0 else "Q_eps^pi"
                name = "beta_hat" if i == 0 else f"pi_{i}"
                ax.set_title(f"{name} over {label}", fontsize=8)
        for ax in axes.ravel():
            ax.set_xticks([])
            ax.set_yticks([])
        fig.suptitle(f"behaviour 0.2 pi{'*' if kind == 'optimal' else '^-'} + 0.8 u (seed 0)")
        fig.tight_layout()
        path = outdir / f"gridworld_{kind}.png"
        fig.savefig(path, dpi=80)
        plt.close(fig)
        paths.append(path)
    fig, ax = plt.subplots(figsize=(4, 3))
    for kind in BEHAVIOURS:
        rows = [m["returns"] for c, m in metrics.items() if c.startswith(f"{kind}-")]
        if rows:
            r = np.asarray(rows)
            ax.errorbar(
                np.arange(r.shape[1]), r.mean(0), r.std(0) / np.sqrt(len(r)), marker="o", label=kind
            )
    ax.set_xlabel("improvement steps i (0 = beta_hat, 1 = one-step)")
    ax.set_ylabel("true return J(pi_i)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = outdir / "gridworld_returns.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    paths.append(path)
    return paths


EXPERIMENT = Experiment(
    name="offline-gridworld",
    summary="Grid world (Fig 7.4/7.7): one-step beats multi-step unless the data covers the noise.",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
