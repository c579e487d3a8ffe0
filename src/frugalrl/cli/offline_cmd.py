"""``frugalrl offline train | evaluate | generate``: offline RL on HDF5 data (thesis ch. 7)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from frugalrl.cli import _args

MAX_WIDTH = 65_536
"""The widest hidden layer accepted."""


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {value}")
    return value


def _hidden(text: str) -> tuple[int, ...]:
    try:
        out = tuple(int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected widths like 256,256, got {text!r}") from None
    if not out or min(out) < 1 or max(out) > MAX_WIDTH:
        raise argparse.ArgumentTypeError(f"expected widths in [1, {MAX_WIDTH}], got {text!r}")
    return out


_OPTION = {"temperature": "tau", "pi_steps": "steps", "normalize_obs": "normalize"}
"""Config field -> the CLI option that sets it (for error messages)."""


def register(sub: Any) -> None:
    """Add ``offline train``, ``offline evaluate`` and ``offline generate`` to the parser."""
    from frugalrl.offline.drivers import ALGOS

    p = sub.add_parser("offline", help="offline RL on a logged HDF5 dataset (D4RL or Minari)")
    osub = p.add_subparsers(dest="offline_command", metavar="SUBCOMMAND")
    osub.required = True
    t = osub.add_parser("train", help="train BC / one-step / multi-step / iterative on a dataset")
    t.add_argument("--data", required=True, help="D4RL-layout .hdf5, Minari .hdf5 or folder")
    t.add_argument("--algo", required=True, choices=sorted(ALGOS))
    t.add_argument("--format", choices=("auto", "d4rl", "minari"), default="auto")
    t.add_argument("--preset", choices=("quick", "paper"), default="quick")
    t.add_argument("--alpha", type=float, help="reverse-KL strength (eq. 7.4)")
    t.add_argument("--M", type=int, help="Easy BCQ candidates (eq. 7.3)")
    t.add_argument("--tau", type=float, help="exp-weighted imitation temperature (eq. 7.5)")
    t.add_argument("--steps", type=_positive_int, help="policy gradient steps (pi_steps)")
    t.add_argument("--bc-steps", type=_positive_int, help="behaviour-cloning steps")
    t.add_argument("--q-steps", type=_positive_int, help="SARSA FQE steps for Q^beta")
    t.add_argument("--multi-q-steps", type=_positive_int, help="multi-step FQE steps per step")
    t.add_argument("--batch-size", type=_args.int_range(1))
    t.add_argument("--hidden", type=_hidden, help="hidden widths of both networks, e.g. 256,256")
    t.add_argument("--normalize", action="store_true", help="standardise observations")
    t.add_argument("--rescale-actions", action="store_true",
                   help="map the data's action range linearly onto [-1, 1]")  # fmt: skip
    t.add_argument("--seed", type=_args.seed, default=0)
    t.add_argument(
        "--env", type=_args.text, help="check before training that this env's spaces fit the data"
    )
    t.add_argument("--out", help="run folder (default runs/offline-ALGO)")
    t.add_argument("--force", action="store_true", help="replace an agent already in --out")
    t.add_argument("--no-progress", action="store_true")
    t.set_defaults(func=_train)
    e = osub.add_parser("evaluate", help="roll out a trained agent in an environment")
    e.add_argument("--run", required=True, help="folder written by 'offline train'")
    e.add_argument("--env", required=True, type=_args.text, help="environment id, e.g. Hopper-v5")
    e.add_argument("--episodes", type=_args.int_range(1, 100_000), default=10)
    e.add_argument("--seed", type=_args.seed, default=0)
    e.add_argument("--ref-min", type=float, help="own random-policy return for the score")
    e.add_argument("--ref-max", type=float, help="own expert return for the score")
    e.set_defaults(func=_evaluate)
    g = osub.add_parser("generate", help="generate D4RL-style datasets locally with SAC")
    g.add_argument(
        "--env", required=True, type=_args.text, help="continuous-action env id, e.g. Hopper-v5"
    )
    g.add_argument("--kinds", default="random,medium,medium-replay,expert,medium-expert",
                   help="comma-separated: random, medium, medium-replay, expert, "
                   "medium-expert, mixture-P, mixtures, all")  # fmt: skip
    g.add_argument("--preset", choices=("quick", "paper"), default="quick")
    g.add_argument("--sac-steps", type=_positive_int, help="SAC environment steps")
    g.add_argument("--steps", type=_positive_int, help="transitions per dataset")
    g.add_argument("--eval-every", type=_positive_int, help="SAC evaluation period (steps)")
    g.add_argument("--eval-episodes", type=_positive_int, help="episodes per evaluation")
    g.add_argument("--seed", type=_args.seed, default=0)
    g.add_argument("--out", help="dataset folder (default: under the user data directory)")
    g.set_defaults(func=_generate)


def _train(args: argparse.Namespace) -> int:
    from frugalrl.core.errors import InputError
    from frugalrl.core.paths import check_output_dir
    from frugalrl.offline.api import OfflineAgent
    from frugalrl.offline.loaders import load_dataset
    from frugalrl.runner.rundir import locked

    out = check_output_dir(args.out or f"runs/offline-{args.algo}", "--out")  # before training
    if (out / "agent.json").exists() and not args.force and not _interrupted(out):
        raise InputError(f"--out: {out} already holds a trained agent; pass --force to replace it")
    overrides: dict[str, Any] = {}
    for opt, field in (("alpha", "alpha"), ("M", "M"), ("tau", "temperature"),
                       ("steps", "pi_steps"), ("bc_steps", "bc_steps"), ("q_steps", "q_steps"),
                       ("multi_q_steps", "multi_q_steps"), ("batch_size", "batch_size"),
                       ("hidden", "hidden")):  # fmt: skip
        if getattr(args, opt) is not None:
            overrides[field] = getattr(args, opt)
    if args.normalize:
        overrides["normalize_obs"] = True
    try:
        agent = OfflineAgent(args.algo, preset=args.preset, seed=args.seed, **overrides)
    except InputError as err:  # name the CLI option rather than the config field
        field, _, rest = str(err).partition(":")
        option = _OPTION.get(field, field.replace("_", "-"))
        raise InputError(f"--{option}:{rest}") from None
    try:
        ds = load_dataset(args.data, format=args.format, rescale_actions=bool(args.rescale_actions))
    except InputError as err:  # a key inside the file: say which file it is in
        head = str(err).partition(":")[0]
        if head in ("data", "format", "rescale_actions"):
            raise
        raise InputError(f"--data: {args.data}: {err}") from None
    if args.batch_size is not None and args.batch_size > ds.size:
        raise InputError(f"--batch-size: {args.batch_size} exceeds the {ds.size} steps of the data")
    print(
        f"{args.algo}: {ds.size} steps, {ds.num_episodes} episodes, obs {ds.obs_dim}, "
        f"act {ds.act_dim} from {args.data}"
    )
    if args.env is not None:
        _check_env_fits(args.env, ds.obs_dim, ds.act_dim)
    with locked(out, "--out"):  # held until the run's last file is written
        if _interrupted(out):
            print(f"{out} holds an interrupted training run (no train.json): training again")
        for path in out.glob(".*.tmp"):  # what a run killed mid-write left
            if any(path.name.startswith(f".{name}.") for name in _TRAIN_FILES):
                path.unlink(missing_ok=True)
        _fit_and_save(args, agent, ds, out)
    return 0


_TRAIN_FILES = ("history.jsonl", "params.npz", "agent.json", "train.json")
"""What ``offline train`` writes into ``--out``, in that order: ``train.json`` last."""


def _interrupted(out: Path) -> bool:
    """Whether ``out`` holds what an ``offline train`` killed before it ended leaves.

    ``history.jsonl`` is written first and ``train.json`` last; an agent saved from
    Python (:meth:`OfflineAgent.save`) has neither, and is not replaced without --force.
    """
    return (out / "history.jsonl").exists() and not (out / "train.json").exists()


def _fit_and_save(args: argparse.Namespace, agent: Any, ds: Any, out: Path) -> None:
    from frugalrl.core.io import atomic_write_json, atomic_write_text

    t0 = time.perf_counter()
    agent.fit(ds, progress=not args.no_progress)
    wall = time.perf_counter() - t0
    # The agent being replaced goes first, marker files first (train.json, agent.json; its
    # evaluation too): a kill from here on leaves no agent rather than new parameters
    # under the old agent.json, and the same command then finishes the run.
    for name in ("train.json", "eval.json", "agent.json"):
        (out / name).unlink(missing_ok=True)
    lines = [json.dumps(row) for row in agent.history]
    atomic_write_text(out / "history.jsonl", "\n".join(lines) + ("\n" if lines else ""))
    agent.save(out)  # params.npz, then agent.json
    atomic_write_json(
        out / "train.json",
        {
            "data": str(args.data),
            "algo": args.algo,
            "preset": args.preset,
            "steps": ds.size,
            "episodes": ds.num_episodes,
            "dataset_metadata": {k: v for k, v in ds.metadata.items() if not isinstance(v, list)},
            "mean_episode_return": float(ds.episode_returns().mean()),
            "wall_seconds": wall,
            "final": agent.history[-1] if agent.history else {},
        },
    )
    print(f"trained in {wall:.1f} s -> {out}")


def _check_env_fits(env_id: str, obs_dim: int, act_dim: int) -> None:
    """Refuse (before any training) an env whose spaces differ from the data's."""
    from frugalrl.core.errors import InputError
    from frugalrl.envs import env_spec, make_env

    try:
        env = make_env(env_id)
    except InputError as err:
        raise InputError(f"--env: {str(err).partition(': ')[2] or err}") from None
    try:
        spec = env_spec(env)
    finally:
        env.close()
    if spec.discrete or spec.obs_dim != obs_dim or spec.action_dim != act_dim:
        raise InputError(
            f"--env: {env_id} has obs_dim {spec.obs_dim}, "
            f"{'discrete actions' if spec.discrete else f'act_dim {spec.action_dim}'}; "
            f"the data has obs_dim {obs_dim}, act_dim {act_dim}"
        )


def _evaluate(args: argparse.Namespace) -> int:
    import numpy as np

    from frugalrl.core.errors import InputError
    from frugalrl.core.io import atomic_write_json
    from frugalrl.core.paths import check_output_file
    from frugalrl.offline.api import OfflineAgent, evaluate_policy
    from frugalrl.offline.scores import normalized_score, reference_returns

    if args.episodes < 1:
        raise InputError(f"--episodes: must be >= 1, got {args.episodes}")
    agent = OfflineAgent.load(args.run)
    check_output_file(Path(args.run) / "eval.json", "--run")  # before the rollouts
    returns = evaluate_policy(agent, args.env, episodes=args.episodes, seed=args.seed)
    result: dict[str, Any] = {
        "env": args.env,
        "episodes": args.episodes,
        "returns": returns.tolist(),
        "mean_return": float(returns.mean()),
        "std_return": float(returns.std()),
    }
    try:
        ref = reference_returns(args.env, args.ref_min, args.ref_max)
    except InputError:
        ref = None
    if ref is not None:
        scores = normalized_score(returns, ref_min=ref["min"], ref_max=ref["max"])
        result.update(normalized_score=float(np.mean(scores)), reference=ref)
    atomic_write_json(Path(args.run) / "eval.json", result)
    msg = f"{args.env}: mean return {result['mean_return']:.2f} ± {result['std_return']:.2f}"
    if ref is not None:
        msg += f", normalised score {result['normalized_score']:.1f} ({ref['source']})"
    print(msg)
    return 0


_GEN_OPTION = {"dataset_steps": "steps", "kinds": "kinds"}
"""GenerateConfig field -> the CLI option that sets it (for error messages)."""


def _generate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from frugalrl.core.errors import InputError
    from frugalrl.core.paths import check_output_dir
    from frugalrl.offline.behaviour import PRESETS, generate

    if args.out is not None:
        check_output_dir(args.out, "--out")  # before any SAC step
    overrides = {
        field: getattr(args, field)
        for field in ("sac_steps", "eval_every", "eval_episodes")
        if getattr(args, field) is not None
    }
    if args.steps is not None:
        overrides["dataset_steps"] = args.steps
    try:
        config = replace(PRESETS[args.preset], **overrides)
        result = generate(args.env, args.kinds, seed=args.seed, out_dir=args.out,
                          config=config, log=print)  # fmt: skip
    except InputError as err:  # name the CLI option rather than the config field
        field, sep, rest = str(err).partition(":")
        if sep and (field in _GEN_OPTION or field in overrides):
            raise InputError(
                f"--{_GEN_OPTION.get(field, field.replace('_', '-'))}:{rest}"
            ) from None
        raise
    ref = result.references
    for kind, path in result.paths.items():
        note = " (cached)" if kind in result.cached else ""
        mean = result.dataset_returns.get(kind, float("nan"))
        print(f"{kind}: {path} (mean episode return {mean:.1f}){note}")
    msg = f"reference returns: random {ref['random_return']:.1f}"
    if "expert_return" in ref:
        msg += f", expert {ref['expert_return']:.1f} (medium {ref['medium_return']:.1f} "
        msg += f"at SAC step {ref['medium_step']})"
    print(f"{msg}; done in {result.wall_s:.1f} s -> {result.out_dir}")
    return 0
