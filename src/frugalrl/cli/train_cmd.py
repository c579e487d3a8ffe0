"""``frugalrl train LEARNER --env ID`` and ``frugalrl envs``: online training from the shell."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from frugalrl.cli import _args

LEARNER_NAMES = (
    "sac",
    "td3",
    "ddqn",
    "deep-sac",
    "deep-ddqn",
    "bbe-sac",
    "bbe-ddqn",
    "sac2q",
    "dyne-td3",
)
"""The names of :data:`frugalrl.loop.learners.LEARNERS` (kept here so ``--help`` imports no
JAX; a test checks the two agree)."""

AGENT_PRESETS = {
    "sac": ("default", "deep-paper"),
    "td3": ("default", "paper"),
    "ddqn": ("default", "deep-explore"),
}
"""Each agent's presets (``--help`` without JAX; a test checks them against the agents)."""
EXPLORE_PRESETS = ("paper", "fast", "gridworld")
"""DEEP's presets (:data:`frugalrl.explore.DEEP_PRESETS`)."""

EVAL_EPISODES = 5
"""``--eval-episodes`` default."""
MIN_EVAL_EVERY = 1000
"""``--eval-every`` default: ``max(steps // 10, MIN_EVAL_EVERY)``."""


def default_eval_every(steps: int) -> int:
    """``--eval-every``'s default: ten evaluations a run, none closer than 1000 steps."""
    return max(steps // 10, MIN_EVAL_EVERY)


def _int(minimum: int) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be an integer >= {minimum}, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {value}")
        return value

    return parse


MAX_GROUP = 64
"""The most seeds of one ``--seeds`` (:data:`frugalrl.loop.seeds.MAX_GROUP`)."""


def _seed_list(text: str) -> list[int]:
    """argparse type of ``--seeds``: 1 to 64 distinct comma-separated seeds."""
    parts = [p.strip() for p in text.split(",")]
    if not text.strip() or any(not p for p in parts):
        raise argparse.ArgumentTypeError(
            f"must be comma-separated seeds like 0,1,2,3, got {text!r}"
        )
    seeds = [_args.seed(p) for p in parts]
    if len(seeds) > MAX_GROUP:
        raise argparse.ArgumentTypeError(
            f"at most {MAX_GROUP} seeds in one process, got {len(seeds)}"
        )
    repeated = sorted({s for s in seeds if seeds.count(s) > 1})
    if repeated:
        raise argparse.ArgumentTypeError(
            f"each seed once, got {', '.join(map(str, repeated))} twice"
        )
    return seeds


def _default_out(args: argparse.Namespace) -> Path:
    env = args.env.replace(":", "_").replace("/", "_")
    if args.seeds is None:
        return Path("runs") / f"{args.agent}-{env}-seed{args.seed}"
    seeds = args.seeds
    name = "_".join(map(str, seeds)) if len(seeds) <= 8 else f"{seeds[0]}..{seeds[-1]}x{len(seeds)}"
    return Path("runs") / f"{args.agent}-{env}-seeds{name}"


def _train(args: argparse.Namespace) -> int:
    from frugalrl.core.errors import InputError
    from frugalrl.core.paths import check_output_dir
    from frugalrl.loop import train
    from frugalrl.loop.learners import AGENT_NAMES, LearnerOptions
    from frugalrl.loop.overrides import parse_overrides

    explore = args.agent not in AGENT_NAMES
    flags = (
        ("--explore-preset", args.explore_preset),
        ("--bonus-scale", args.bonus_scale),
        ("--embedding", args.embedding),
    )
    given = [flag for flag, value in flags if value is not None]
    if given and not explore:
        raise InputError(f"{given[0]}: only the exploration learners take it, not {args.agent}")
    options = (
        LearnerOptions(
            preset=args.preset or "default",
            explore_preset=args.explore_preset or "paper",
            bonus_scale=1.0 if args.bonus_scale is None else args.bonus_scale,
            embedding=None if args.embedding is None else str(Path(args.embedding).resolve()),
        )
        if explore
        else None
    )

    overrides = parse_overrides(args.set or [])
    out = Path(args.out) if args.out else _default_out(args)
    check_output_dir(out, "--out")  # before any environment or agent is built
    common: dict[str, Any] = {
        "steps": args.steps,
        "out": out,
        "eval_every": args.eval_every or default_eval_every(args.steps),
        "eval_episodes": args.eval_episodes,
        "checkpoint_every": args.checkpoint_every,
        "resume": args.resume,
        "progress": not args.no_progress,
        "preset": None if explore else args.preset,
        "stop_at_return": args.stop_at_return,
        "options": options,
        "overrides": overrides,
        "skip_warmup_evals": not args.eval_in_warmup,
    }
    if args.seeds is not None:
        return _train_group(args, out, common)
    if args.strategy is not None:
        raise InputError("--strategy: only with --seeds")
    if args.vmap_blocks is not None:
        raise InputError("--vmap-blocks: only with --seeds")
    metrics = train(args.agent, None, args.env, seed=args.seed, **common)
    stopped = " (reached --stop-at-return)" if metrics["stopped_early"] else ""
    print(
        f"{args.agent} on {args.env}: final evaluation return {metrics['final_eval_return']:.2f} "
        f"(best {metrics['best_eval_return']:.2f}) after {metrics['steps']} steps{stopped}, "
        f"{metrics['env_steps_per_s']:.0f} env-steps/s -> {out}"
    )
    return 0


def _train_group(args: argparse.Namespace, out: Path, common: dict[str, Any]) -> int:
    from frugalrl.core.errors import InputError
    from frugalrl.loop.run_folder import seed_dir
    from frugalrl.loop.train import train_seeds

    strategy = args.strategy or "auto"
    if args.vmap_blocks is not None and strategy != "vmap":
        raise InputError("--vmap-blocks: only with --strategy vmap")
    results = train_seeds(
        args.agent, None, args.env, seeds=args.seeds, strategy=strategy,
        blocks=args.vmap_blocks, **common,
    )  # fmt: skip
    for s, m in results.items():
        stopped = " (reached --stop-at-return)" if m["stopped_early"] else ""
        print(
            f"{args.agent} on {args.env} seed {s}: final evaluation return "
            f"{m['final_eval_return']:.2f} (best {m['best_eval_return']:.2f}) after "
            f"{m['steps']} steps{stopped} -> {seed_dir(out, s)}"
        )
    total = sum(m["env_steps_per_s"] for m in results.values())
    print(f"{len(results)} seeds in one process: {total:.0f} env-steps/s in total -> {out}")
    return 0


def _envs(args: argparse.Namespace) -> int:
    from frugalrl.envs import FRUGALRL_ENVS, NAMESPACE

    print(f"frugalrl environments ({NAMESPACE}/ namespace):")
    if FRUGALRL_ENVS:
        width = max(len(k) for k in FRUGALRL_ENVS)
        for env_id, entry in sorted(FRUGALRL_ENVS.items()):
            print(f"  {env_id:<{width}}  {entry.summary}")
    else:
        print("  (none registered yet)")
    print(
        "Also accepted by `frugalrl train --env`: every Gymnasium id (e.g. Pendulum-v1, "
        "CartPole-v1, HalfCheetah-v5) and every DeepMind Control task as dmc:DOMAIN-TASK "
        "(e.g. dmc:cheetah-run)."
    )
    if args.all:
        from frugalrl.envs import dmc_ids, gymnasium_ids

        print("\nGymnasium:")
        for env_id in gymnasium_ids():
            print(f"  {env_id}")
        print("\nDeepMind Control:")
        for env_id in dmc_ids():
            print(f"  {env_id}")
    else:
        print("Run `frugalrl envs --all` to list them.")
    return 0


def register(sub: argparse._SubParsersAction[Any]) -> None:
    """Add ``train`` and ``envs`` to ``sub``."""
    p = sub.add_parser(
        "train",
        help="train a learner (SAC, TD3, DDQN; DEEP or BBE around SAC or DDQN; SAC 2Q; DynE-TD3)",
    )
    p.add_argument(
        "agent",
        metavar="LEARNER",
        choices=LEARNER_NAMES,
        help=f"the learner: {', '.join(LEARNER_NAMES)}",
    )
    p.add_argument("--env", required=True, type=_args.text, help="Gymnasium id or dmc:DOMAIN-TASK")
    presets = "; ".join(f"{a}: {', '.join(n)}" for a, n in AGENT_PRESETS.items())
    p.add_argument(
        "--preset",
        type=_args.text,
        help=f"the (task) agent's preset (default: default; {presets})",
    )
    p.add_argument(
        "--explore-preset",
        type=_args.text,
        help=f"deep-*: DEEP's preset, {', '.join(EXPLORE_PRESETS)} (default paper)",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override one hyperparameter of the (task) agent's preset, e.g. "
        "--set batch_size=64 --set actor_hidden=[64,64] (repeatable; VALUE is JSON where "
        "it parses, else text); deep-*: explore.KEY=VALUE for DEEP's config; recorded "
        "as preset PRESET+overrides, --resume needs the same --set",
    )
    p.add_argument(
        "--bonus-scale",
        type=float,
        help="bbe-*: the bonus scale; sac2q: the exploration value's weight (default 1)",
    )
    p.add_argument(
        "--embedding",
        type=_args.text,
        metavar="DIR",
        help="dyne-td3: the folder of a saved DynE embedding (frugalrl.dyne.save_embedding)",
    )
    p.add_argument("--steps", type=_int(1), default=100_000, help="env steps (default 100000)")
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument(
        "--seed", type=_args.seed, default=0, help=f"seed in [0, {_args.MAX_SEED}] (default 0)"
    )
    seeds.add_argument(
        "--seeds",
        type=_seed_list,
        metavar="S,S,...",
        help=f"train up to {MAX_GROUP} seeds in lock-step in one process; each writes "
        "OUT/seedS/ (a single-seed run folder)",
    )
    p.add_argument(
        "--strategy",
        choices=("auto", "calls", "vmap"),
        help="--seeds: each learner's calls in turn, or one vmapped program for all "
        "(agents only); auto (default): vmap for an agent with layers of at most 128 "
        "units or on an accelerator, else calls",
    )
    p.add_argument(
        "--vmap-blocks",
        type=_int(1),
        metavar="K",
        help="--strategy vmap: cut the seeds into K vmapped blocks, each block's update "
        "running while the next block's envs step (default 1)",
    )
    p.add_argument("--out", help="run directory (default runs/AGENT-ENV-seedS, or ...-seedsS_S_S)")
    p.add_argument(
        "--eval-every",
        type=_int(1),
        help=f"env steps between evaluations (default max(steps/10, {MIN_EVAL_EVERY})); "
        "none before the learner's random warm-up ends, the last step always",
    )
    p.add_argument(
        "--eval-episodes",
        type=_int(1),
        default=EVAL_EPISODES,
        help=f"episodes per evaluation (default {EVAL_EPISODES})",
    )
    p.add_argument(
        "--eval-in-warmup",
        action="store_true",
        help="also evaluate during the random warm-up (its policy does not act yet)",
    )
    p.add_argument(
        "--checkpoint-every",
        type=_int(0),
        default=10_000,
        help="env steps between checkpoints (default 10000; 0: only at the end)",
    )
    p.add_argument(
        "--stop-at-return",
        type=float,
        metavar="R",
        help="stop at the first evaluation whose mean return is >= R (default: run --steps)",
    )
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_train)

    p = sub.add_parser("envs", help="list the environment ids frugalrl registers")
    p.add_argument("--all", action="store_true", help="also list Gymnasium and dm_control ids")
    p.set_defaults(func=_envs)
