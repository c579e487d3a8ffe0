"""N seeds of SAC / TD3 in one process, through the real seed group (frugalrl.loop.seeds).

Every figure is total env-steps/s summed over the seeds of one process, on HalfCheetah-v5
(1 update per env step, a replay buffer per seed). For each agent and network width
(``--widths``, 2xW networks, batch ``--batch`` or W), it runs

* ``single``: one :class:`~frugalrl.loop.online.OnlineLoop` stepped alone (``loop.step()``,
  what ``frugalrl train`` does), the baseline;
* for each N of ``--seeds`` and each strategy: a :class:`~frugalrl.loop.seeds.SeedGroup`
  of N loops (seeds 0..N-1), one group step at a time (``step_calls``: each seed's jitted
  calls in turn, dispatch overlapping; ``step_vmap``: one vmapped act and update;
  ``vmapK``: the seeds in K blocks, one block's update overlapping the next's envs).

All runners are built first; each runs ``--warmup`` random steps and a few learning steps
(compilation); then ``--repeats`` rounds time ``--steps`` steps of every runner in turn,
so the machine's drift hits all alike. A ratio is group rate / single rate of the same
round; the figures are medians over the rounds. The last line printed is one JSON
object: ``<agent>_<W>_n<N>_<strategy>`` rates (env-steps/s) and ``..._ratio`` ratios.

    python benchmarks/seeds.py                      # sac, 2x64 and 2x256, N = 1, 4, 8
    python benchmarks/seeds.py --agents sac,td3 --n16
    python benchmarks/seeds.py --agents sac,deep-fast --widths 64 --sb3

``deep-fast`` is SAC+DEEP with the ``fast`` preset around the 2xW SAC (``calls`` only:
``vmap`` runs the agents alone). ``--sb3`` also times Stable-Baselines3 with the same
networks and batch (``benchmarks/agents.py``; torch and SB3 installed for it): N seeds
one after another run at its one-seed rate, so ``..._vs_sb3`` is the group's total
env-steps/s over that rate.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from collections.abc import Callable
from typing import Any

import jax
import numpy as np

from _rollout import observation_bounds  # benchmarks/_rollout.py
from frugalrl.agents import get_agent
from frugalrl.envs import env_spec, make_env
from frugalrl.explore import DEEP_PRESETS, KernelCounter, deep
from frugalrl.loop.learner import AgentLearner
from frugalrl.loop.online import OnlineLoop
from frugalrl.loop.seeds import SeedGroup

ENV = "HalfCheetah-v5"


def _learner(name: str, width: int, batch: int, budget: int, warmup: int) -> Any:
    """``sac`` / ``td3`` (an :class:`AgentLearner`) or ``deep-fast`` (SAC+DEEP with the
    ``fast`` preset around that SAC; its count table bounded by a random rollout)."""
    agent = get_agent("sac" if name == "deep-fast" else name)
    config = dataclasses.replace(
        agent.presets["default"],
        actor_hidden=(width, width),
        critic_hidden=(width, width),
        batch_size=batch,
        warmup_steps=warmup,
        buffer_size=budget,
    )
    if name != "deep-fast":
        return AgentLearner(agent, config)
    low, high = observation_bounds(ENV)
    env = make_env(ENV)
    dim = int(np.prod(env.action_space.shape))
    env.close()
    counter = KernelCounter(tuple(low), tuple(high), (-1.0,) * dim, (1.0,) * dim)
    return deep(agent, counter, task_config=config, config=DEEP_PRESETS["fast"])


def _loops(name: str, width: int, batch: int, n: int, args: argparse.Namespace) -> list[OnlineLoop]:
    budget = args.warmup + args.compile + args.repeats * args.steps + 10
    learner = _learner(name, width, batch, budget, args.warmup)
    loops = []
    for seed in range(n):
        env, eval_env = make_env(ENV), make_env(ENV)
        run = {"seed": seed, "env": ENV, "steps": budget, "eval_episodes": 1}  # never evaluates
        loops.append(OnlineLoop(learner, env_spec(env), env, eval_env, run, None, 0))
    return loops


class Runner:
    """One timed configuration: a single loop or a group of ``n`` with a strategy."""

    def __init__(self, name: str, width: int, batch: int, n: int, strategy: str,
                 args: argparse.Namespace) -> None:  # fmt: skip
        self.n, self.loops = n, _loops(name, width, batch, n, args)
        if strategy == "single":
            self.group = None
            step: Callable[[], Any] = self.loops[0].step
        else:
            # "vmapK": the vmap strategy with the seeds cut into K blocks ("vmap": one)
            blocks = int(strategy[4:] or 1) if strategy.startswith("vmap") else None
            self.group = SeedGroup(self.loops, strategy[:4] if blocks else strategy, blocks)
            fn = self.group.step_calls if strategy == "calls" else self.group.step_vmap
            step = lambda: fn(self.loops)  # noqa: E731
        self._step = step
        for _ in range(args.warmup + args.compile):
            self._step()
        self.wait()

    def wait(self) -> None:
        group = self.group
        if group is not None and group.strategy == "vmap":
            jax.block_until_ready([stack.state for stack in group._stacks])
        else:
            jax.block_until_ready([loop.state for loop in self.loops])

    def rate(self, steps: int) -> float:
        """Total env-steps/s of ``steps`` steps (of every seed), finished computations."""
        t = time.perf_counter()
        for _ in range(steps):
            self._step()
        self.wait()
        return self.n * steps / (time.perf_counter() - t)

    def close(self) -> None:
        for loop in self.loops:
            loop.env.close()
            loop.eval_env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--agents", default="sac", help="comma-separated: sac, td3, deep-fast (calls only)"
    )
    parser.add_argument(
        "--sb3",
        action="store_true",
        help="also time Stable-Baselines3 (same nets and batch; N seeds one after another "
        "run at its one-seed rate)",
    )
    parser.add_argument("--widths", default="64,256", help="comma-separated hidden widths")
    parser.add_argument("--batch", type=int, help="batch size (default: the width)")
    parser.add_argument("--seeds", default="1,4,8", help="comma-separated N values")
    parser.add_argument("--n16", action="store_true", help="also N = 16")
    parser.add_argument(
        "--strategies", default="calls,vmap,vmap2", help="calls, vmap, vmapK (K vmapped blocks)"
    )
    parser.add_argument("--steps", type=int, default=100, help="timed steps per round")
    parser.add_argument("--warmup", type=int, default=300, help="random steps first")
    parser.add_argument("--compile", type=int, default=5, help="untimed learning steps")
    parser.add_argument("--repeats", type=int, default=5, help="timed rounds")
    args = parser.parse_args()
    ns = [int(x) for x in args.seeds.split(",")] + ([16] if args.n16 else [])
    out: dict[str, Any] = {"env": ENV, "backend": jax.default_backend(), "steps": args.steps,
                           "repeats": args.repeats}  # fmt: skip
    for name in args.agents.split(","):
        for width in (int(w) for w in args.widths.split(",")):
            batch = args.batch or width
            tag = f"{name}_{width}"
            runners = {"single": Runner(name, width, batch, 1, "single", args)}
            for n in ns:
                for strategy in args.strategies.split(","):
                    if name == "deep-fast" and strategy != "calls":
                        continue  # vmap runs the agents only
                    runners[f"n{n}_{strategy}"] = Runner(name, width, batch, n, strategy, args)
            rates: dict[str, list[float]] = {k: [] for k in runners}
            for _ in range(args.repeats):
                for key, runner in runners.items():
                    rates[key].append(runner.rate(args.steps))
            single = np.asarray(rates["single"])
            out[f"{tag}_single"] = round(float(np.median(single)), 1)
            print(f"{name} 2x{width} batch {batch}: one seed {np.median(single):7.1f} env-steps/s")
            for key in runners:
                if key == "single":
                    continue
                rate = float(np.median(rates[key]))
                ratio = float(np.median(np.asarray(rates[key]) / single))
                out[f"{tag}_{key}"] = round(rate, 1)
                out[f"{tag}_{key}_ratio"] = round(ratio, 3)
                print(f"  {key:>10}: {rate:7.1f} env-steps/s in total (x{ratio:.2f} one seed)")
            for runner in runners.values():
                runner.close()
            if args.sb3 and name != "deep-fast":
                from agents import sb3_steps_per_s  # benchmarks/agents.py

                theirs = sb3_steps_per_s(
                    name, args.repeats * args.steps, args.warmup, args.compile, width, batch
                )
                out[f"{tag}_sb3"] = round(theirs, 1)
                print(f"  {'SB3':>10}: {theirs:7.1f} env-steps/s (one seed; N seeds in turn)")
                for key in runners:
                    ratio = out[f"{tag}_{key}"] / theirs
                    out[f"{tag}_{key}_vs_sb3"] = round(ratio, 3)
                    print(f"  {key:>10}: x{ratio:.2f} SB3 running the same seeds one by one")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
