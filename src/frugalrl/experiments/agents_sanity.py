"""Sanity check of the online agents: SAC and TD3 on Pendulum-v1, DDQN on CartPole-v1.

Each agent must reach a stated evaluation return within a stated budget of environment
steps, the budgets published baselines reach (Pendulum-v1: about -150 to -200 within 20k
steps for SAC/TD3 in SB3's RL Zoo; CartPole-v1: the 500-step maximum for DQN variants
within 50k-100k steps). A cell is one (agent, seed): :func:`frugalrl.loop.train` with a
deterministic evaluation (mean over ``eval_episodes`` episodes with fixed start states)
every ``eval_every`` steps. "Reaches" means the best of those evaluations, the usual
reading of a learning curve; the final evaluation is reported beside it.

Quick scale uses smaller budgets (10k steps on Pendulum, 25k on CartPole, one seed) with
the same thresholds, and a run stops at its first evaluation that reaches the threshold
(the claim is decided there; ``steps_taken_mean`` in the evidence says when). The
thresholds are fields of the config and are printed in the report. A claim that fails is
reported as not reproduced, never tuned away.

Departures from the presets, all on Pendulum (a 200-step task): TD3 warms up for 1000
random steps instead of the 25k of its MuJoCo default (25k would exceed the budget).

Standard scale is paper: 5 seeds, the published budgets run to the end. Timed on one core
(CPU seconds, 2k -> 6k or 8k steps): SAC 6.5 ms, TD3 4.8 ms and DDQN 1.7 ms per step, so
about 1,800 s for the 15 cells, 15 minutes on 2 workers. A claim is decided
(``decisive``, :mod:`frugalrl.runner.evidence`) when the 95% bootstrap interval of the
per-seed best evaluation returns lies wholly on one side of its threshold.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.runner.evidence import decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

TASKS: dict[str, str] = {"sac": "Pendulum-v1", "td3": "Pendulum-v1", "ddqn": "CartPole-v1"}
"""Agent -> the environment it is checked on."""

PUBLISHED: dict[str, str] = {
    "Pendulum-v1": (
        "not a thesis claim: published baselines (SB3 RL Zoo) reach about -150 to -200 on "
        "Pendulum-v1 within 20k steps with SAC and TD3"
    ),
    "CartPole-v1": (
        "not a thesis claim: published DQN variants reach CartPole-v1's 500-step maximum "
        "within 50k-100k steps"
    ),
}
"""What the claim is checked against (the thesis states no such number)."""


@dataclass(frozen=True)
class AgentsSanityConfig:
    """Budgets and thresholds of the agents sanity check."""

    seeds: int
    """Seeds per agent."""
    sac_steps: int
    """SAC's budget of environment steps on Pendulum-v1."""
    td3_steps: int
    """TD3's budget of environment steps on Pendulum-v1."""
    ddqn_steps: int
    """DDQN's budget of environment steps on CartPole-v1."""
    pendulum_threshold: float
    """Evaluation return SAC and TD3 must reach on Pendulum-v1 (published: -250 in 20k)."""
    cartpole_threshold: float
    """Evaluation return DDQN must reach on CartPole-v1 (published: 475)."""
    pendulum_eval_every: int
    """Steps between evaluations on Pendulum-v1."""
    cartpole_eval_every: int
    """Steps between evaluations on CartPole-v1."""
    eval_episodes: int
    """Deterministic episodes per evaluation."""
    pendulum_warmup: int
    """Random warm-up steps of SAC and TD3 on Pendulum-v1 (TD3's MuJoCo default is 25k)."""
    hidden: tuple[int, ...] | None = None
    """Hidden widths of every network; ``None`` keeps the presets' (2x256). Tests only."""
    stop_at_threshold: bool = False
    """End a run at its first evaluation that reaches the threshold (the claim is then
    decided; the rest of the budget would only extend the plotted curve)."""


def make_config(scale: str) -> AgentsSanityConfig:
    """Quick: 1 seed, 10k/10k/25k steps, stopping at the threshold; standard and paper: 5
    seeds, 20k/20k/50k steps (the published budgets; about 15 minutes on 2 cores);
    thresholds -250 / 475.

    Raises:
      InputError: unknown scale.
    """
    if scale not in SCALES:
        raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")
    if scale in ("standard", "paper"):
        return AgentsSanityConfig(
            seeds=5,
            sac_steps=20_000,
            td3_steps=20_000,
            ddqn_steps=50_000,
            pendulum_threshold=-250.0,
            cartpole_threshold=475.0,
            pendulum_eval_every=1000,
            cartpole_eval_every=2500,
            eval_episodes=10,
            pendulum_warmup=1000,
        )
    return AgentsSanityConfig(
        seeds=1,
        sac_steps=10_000,
        td3_steps=10_000,
        ddqn_steps=25_000,
        pendulum_threshold=-250.0,
        cartpole_threshold=475.0,
        pendulum_eval_every=1000,
        cartpole_eval_every=2500,
        eval_episodes=5,
        pendulum_warmup=1000,
        stop_at_threshold=True,
    )


def cells(config: AgentsSanityConfig) -> list[Cell]:
    """One cell per (agent, seed); DDQN's (the longest budget) first, so that with two
    workers SAC and TD3 run one after the other beside it."""
    order = sorted(TASKS, key=lambda agent: agent != "ddqn")
    return [
        Cell(
            id=f"{agent}-{TASKS[agent].split('-')[0].lower()}-seed{seed}",
            params={"agent": agent},
            seed=seed,
        )
        for agent in order
        for seed in range(config.seeds)
    ]


def agent_config(config: AgentsSanityConfig, agent: str) -> Any:
    """The agent config of a cell: the ``default`` preset, Pendulum warm-up overridden."""
    from frugalrl.agents import get_agent

    base = get_agent(agent).presets["default"]
    if config.hidden is not None:
        names = ("hidden",) if agent == "ddqn" else ("actor_hidden", "critic_hidden")
        base = dataclasses.replace(base, **dict.fromkeys(names, tuple(config.hidden)))
    if TASKS[agent] == "Pendulum-v1":
        return dataclasses.replace(base, warmup_steps=config.pendulum_warmup)
    return base


def _threshold(config: AgentsSanityConfig, agent: str) -> float:
    return config.cartpole_threshold if agent == "ddqn" else config.pendulum_threshold


def _budget(config: AgentsSanityConfig, agent: str) -> tuple[int, int]:
    steps = {"sac": config.sac_steps, "td3": config.td3_steps, "ddqn": config.ddqn_steps}[agent]
    every = config.cartpole_eval_every if agent == "ddqn" else config.pendulum_eval_every
    return steps, every


def run_cell(config: AgentsSanityConfig, cell: Cell, workdir: Path) -> Metrics:
    """Train one agent with one seed; a rerun of an interrupted cell resumes its checkpoint."""
    from frugalrl.loop import train

    agent = str(cell.params["agent"])
    steps, every = _budget(config, agent)
    out = workdir / "run"
    threshold = _threshold(config, agent)
    metrics = train(
        agent,
        agent_config(config, agent),
        TASKS[agent],
        steps=steps,
        seed=cell.seed,
        out=out,
        eval_every=every,
        eval_episodes=config.eval_episodes,
        checkpoint_every=every,
        resume=(out / "config.json").is_file(),
        progress=False,  # a runner cell: the runner draws its own bar over cells
        stop_at_return=threshold if config.stop_at_threshold else None,
    )
    return {k: v for k, v in metrics.items() if not k.startswith("train/")}


def run_seed_group(
    config: AgentsSanityConfig, cells: Sequence[Cell], workdirs: Sequence[Path]
) -> list[Metrics]:
    """Cells of one agent, their seeds trained in lock-step in this process
    (:func:`frugalrl.loop.train_seeds`, ``calls``: each seed's numbers are its cell's).

    The group's run folders are ``seed<s>/`` in the first cell's folder; a rerun of the
    same group resumes them.
    """
    from frugalrl.loop.train import train_seeds

    agent = str(cells[0].params["agent"])
    steps, every = _budget(config, agent)
    out = workdirs[0] / ("group-" + "-".join(str(c.seed) for c in cells))
    threshold = _threshold(config, agent)
    by_seed = train_seeds(
        agent,
        agent_config(config, agent),
        TASKS[agent],
        steps=steps,
        seeds=[c.seed for c in cells],
        out=out,
        eval_every=every,
        eval_episodes=config.eval_episodes,
        checkpoint_every=every,
        resume=out.is_dir(),
        progress=False,  # a runner cell: the runner draws its own bar over cells
        stop_at_return=threshold if config.stop_at_threshold else None,
        strategy="calls",
    )
    return [{k: v for k, v in by_seed[c.seed].items() if not k.startswith("train/")} for c in cells]


def _cells_of(metrics: dict[str, Metrics], agent: str) -> list[Metrics]:
    return [m for cid, m in metrics.items() if cid.startswith(f"{agent}-")]


def claims(config: AgentsSanityConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Per agent: the mean over seeds of the best evaluation return reaches the threshold."""
    out = []
    for agent, env in TASKS.items():
        done = _cells_of(metrics, agent)
        steps, _ = _budget(config, agent)
        threshold = _threshold(config, agent)
        best = [float(m["best_eval_return"]) for m in done]
        final = [float(m["final_eval_return"]) for m in done]
        evidence: dict[str, float] = {
            "threshold": threshold,
            "budget_steps": float(steps),
            "seeds_finished": float(len(done)),
        }
        decisive, why, intervals = decide(
            [part(f"{agent}_best_eval_return", best, threshold, True)]
        )
        evidence.update(intervals)
        if done:
            evidence.update(
                best_eval_return_mean=float(np.mean(best)),
                best_eval_return_min=float(np.min(best)),
                final_eval_return_mean=float(np.mean(final)),
                steps_taken_mean=float(np.mean([m["steps"] for m in done])),
                env_steps_per_s=float(np.mean([m["env_steps_per_s"] for m in done])),
            )
        out.append(
            Claim(
                id=f"{agent}-{env.split('-')[0].lower()}",
                statement=(
                    f"{agent.upper()} reaches a deterministic evaluation return >= "
                    f"{threshold:g} on {env} within {steps} environment steps (best evaluation "
                    f"of the learning curve, mean over {config.seeds} seed(s))."
                ),
                reproduced=len(done) == config.seeds and float(np.mean(best)) >= threshold,
                evidence=evidence,
                decisive=decisive,
                why=why,
                thesis=PUBLISHED[env],
            )
        )
    return out


def plots(config: AgentsSanityConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """One PNG: every cell's evaluation curve, one panel per agent, thresholds dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(TASKS), figsize=(4 * len(TASKS), 3))
    for ax, (agent, env) in zip(axes, TASKS.items(), strict=True):
        for cid, m in metrics.items():
            if cid.startswith(f"{agent}-"):
                ax.plot(m["eval_step"], m["eval_return"], "o-", ms=3, label=cid.split("-")[-1])
        threshold = _threshold(config, agent)
        ax.axhline(threshold, ls="--", color="k", lw=1)
        ax.set_title(f"{agent.upper()} on {env}")
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation return")
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = outdir / "agents_sanity.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return [path]


EXPERIMENT = Experiment(
    name="agents-sanity",
    summary="SAC and TD3 reach -250 on Pendulum-v1, DDQN 475 on CartPole-v1 (stated budgets).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
    run_seed_group=run_seed_group,
)
