"""Benchmark: SAC/TD3 env-steps/s on HalfCheetah-v5 vs Stable-Baselines3, and SAC update FLOP/s.

Part 1, throughput (1 gradient update per env step, same hyperparameters: 2x256 MLPs,
batch 256, Adam 3e-4, tau 0.005; TD3 policy delay 2, target noise 0.2 clip 0.5,
exploration noise 0.1). frugalrl runs its real training loop
(:class:`frugalrl.loop.online.OnlineLoop`: act, env step, replay add, sample, fused update);
SB3 runs ``model.learn`` on CPU PyTorch. Both first take ``--warmup`` random steps and
``--settle`` learning steps (compilation, allocator warm-up), untimed; then ``--steps``
learning steps are timed. Evaluation is not part of either.

Part 2, arithmetic efficiency of one SAC update at the ``default`` preset (2x256, batch 256)
and the ``deep-paper`` preset (2x1024, batch 1024) on HalfCheetah's shapes: matmul FLOPs of
one update counted layer by layer (see :func:`sac_update_flops`) divided by the measured
time of ``update_many`` with ``U`` fused updates, against this machine's float32 matmul
peak (best of a few jitted ``2048 x 2048`` matmuls). The machine is shared and noisy, so
the peak and every update variant are measured interleaved in ``--repeats`` rounds and the
medians of the per-round ratios are reported. At 2x256 the update is also timed as it was
before the broadcast-input twin critics (``*_shared``: the critics' pass traced with
:func:`frugalrl.agents.common.apply_ensemble_shared`), with the per-round time ratio
``*_speedup_vs_shared``; ``--shared-loop`` also times part 1's loop that way.

SB3 and PyTorch are not frugalrl dependencies; install them for this benchmark only:

    pip install torch==2.13.0 stable-baselines3
    taskset -c 0 python benchmarks/agents.py [--steps 2000] [--skip-sb3] [--shared-loop] [--profile]

The last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from collections.abc import Sequence
from typing import Any
from unittest import mock

import jax
import jax.numpy as jnp
import numpy as np

from _kernels import kernel_split  # benchmarks/_kernels.py
from frugalrl.agents import common, get_agent
from frugalrl.agents.sac import learner as sac_learner
from frugalrl.agents.td3 import learner as td3_learner
from frugalrl.core.networks import mlp_flops_per_example
from frugalrl.core.types import Transition
from frugalrl.envs import env_spec, make_env
from frugalrl.loop.learner import AgentLearner
from frugalrl.loop.online import OnlineLoop
from frugalrl.loop.run_config import run_config

ENV = "HalfCheetah-v5"


def frugalrl_steps_per_s(
    agent_name: str, steps: int, warmup: int, settle: int, ensemble: str = "batched"
) -> float:
    """Env steps/s of frugalrl's training loop after warm-up and compilation.

    ``ensemble="shared"`` runs the loop with the update traced with the shared-input twin
    critics (:func:`frugalrl.agents.common.apply_ensemble_shared`, the old path).
    """
    agent = get_agent(agent_name)
    if ensemble == "shared":
        learner = sac_learner if agent_name == "sac" else td3_learner
        patch = mock.patch.object(common, "apply_ensemble", common.apply_ensemble_shared)
        patch.start()  # traced on the first update, inside the warm-up below
        update_many = common.make_update_fns(learner.update_step)[1]
        agent = dataclasses.replace(agent, update_many=update_many)
    try:
        return _loop_steps_per_s(agent, steps, warmup, settle)
    finally:
        if ensemble == "shared":
            patch.stop()


def _loop_steps_per_s(agent: Any, steps: int, warmup: int, settle: int) -> float:
    config = dataclasses.replace(agent.presets["default"], warmup_steps=warmup)
    total = warmup + settle + steps
    run = run_config(agent, config, "default", ENV, total, 0, total, 1)
    env, eval_env = make_env(ENV), make_env(ENV)
    loop = OnlineLoop(AgentLearner(agent, config), env_spec(env), env, eval_env, run, None, 0)
    for _ in range(warmup + settle):
        loop.step()
    jax.block_until_ready(loop.state)
    start = time.perf_counter()
    for _ in range(steps):
        loop.step()
    jax.block_until_ready(loop.state)
    elapsed = time.perf_counter() - start
    env.close()
    eval_env.close()
    return steps / elapsed


def sb3_steps_per_s(
    agent_name: str, steps: int, warmup: int, settle: int, width: int = 256, batch: int = 256
) -> float:
    """Env steps/s of Stable-Baselines3's ``learn`` with the same hyperparameters (CPU;
    2 x ``width`` networks, batch ``batch``)."""
    import gymnasium
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    class Clock(BaseCallback):
        def __init__(self, start_at: int) -> None:
            super().__init__()
            self.start_at, self.start = start_at, 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps == self.start_at:
                self.start = time.perf_counter()
            return True

    env = gymnasium.make(ENV)
    common: dict[str, Any] = {
        "learning_rate": 3e-4,
        "buffer_size": warmup + settle + steps,
        "learning_starts": warmup,
        "batch_size": batch,
        "tau": 0.005,
        "gamma": 0.99,
        "train_freq": 1,
        "gradient_steps": 1,
        "policy_kwargs": {"net_arch": [width, width]},
        "device": "cpu",
        "seed": 0,
        "verbose": 0,
    }
    if agent_name == "sac":
        model: Any = SAC("MlpPolicy", env, ent_coef="auto", **common)
    else:
        noise = NormalActionNoise(np.zeros(6), 0.1 * np.ones(6))
        model = TD3(
            "MlpPolicy",
            env,
            action_noise=noise,
            policy_delay=2,
            target_policy_noise=0.2,
            target_noise_clip=0.5,
            **common,
        )
    clock = Clock(warmup + settle)
    model.learn(total_timesteps=warmup + settle + steps, callback=clock)
    elapsed = time.perf_counter() - clock.start
    env.close()
    return steps / elapsed


def _layer_flops(sizes: Sequence[int], *, weight_grads: bool, input_grad: bool) -> int:
    """Matmul FLOPs per example of forward + backward through one MLP."""
    fwd = mlp_flops_per_example(sizes)
    if not weight_grads and not input_grad:
        return fwd
    first = 2 * sizes[0] * sizes[1]
    total = fwd
    if weight_grads:
        total += fwd  # dL/dW = h^T delta, one matmul per layer
    # dL/dh_in = delta W^T per layer; the first layer's only when the input needs a gradient
    total += fwd if input_grad else fwd - first
    return total


def sac_update_flops(
    obs: int, act: int, actor: Sequence[int], critic: Sequence[int], batch: int
) -> int:
    """Matmul FLOPs of one SAC gradient step (critic, actor, temperature, target).

    Counted per example, times ``batch``; biases, activations, Adam and Polyak updates
    (O(parameters), not O(batch x parameters)) are left out:

    - critic step: policy forward on ``s'`` (no gradient), 2 target critics forward,
      2 critics forward + backward (weight gradients, no input gradient);
    - actor step: policy forward + backward (weight gradients), 2 critics forward +
      backward to their action input (input gradients only, the critics are not trained
      here);
    - temperature step: no matmul (reuses the policy's log-probabilities).
    """
    a = (obs, *actor, 2 * act)
    q = (obs + act, *critic, 1)
    critic_step = (
        _layer_flops(a, weight_grads=False, input_grad=False)
        + 2 * _layer_flops(q, weight_grads=False, input_grad=False)
        + 2 * _layer_flops(q, weight_grads=True, input_grad=False)
    )
    actor_step = _layer_flops(a, weight_grads=True, input_grad=False) + 2 * (
        mlp_flops_per_example(q) * 2
    )
    return batch * (critic_step + actor_step)


def matmul_peak(n: int = 2048, repeats: int = 10) -> float:
    """Best float32 FLOP/s of a jitted ``n x n @ n x n`` matmul."""
    x = jax.random.normal(jax.random.PRNGKey(0), (n, n), jnp.float32)
    f = jax.jit(lambda a: a @ a)
    f(x).block_until_ready()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        f(x).block_until_ready()
        best = min(best, time.perf_counter() - t)
    return 2 * n**3 / best


class UpdateClock:
    """One compiled ``update_many`` of SAC at ``preset`` on HalfCheetah shapes, ``fused``
    updates per call, on a fixed random batch; :meth:`seconds` times calls of it.

    ``ensemble="shared"`` traces the update with the twin critics applied by
    :func:`frugalrl.agents.common.apply_ensemble_shared` (the update as it was before
    the broadcast-input critics: same math, the first layers merged by XLA into one
    matmul and transposed) instead of the current ``apply_ensemble``.
    """

    def __init__(self, preset: str, fused: int, ensemble: str = "batched") -> None:
        agent = get_agent("sac")
        config = agent.presets[preset]
        env = make_env(ENV)
        spec = env_spec(env)
        env.close()
        b = config.batch_size
        assert spec.action_dim is not None
        self.key = jax.random.PRNGKey(0)
        rng = np.random.default_rng(0)
        self.batch = jax.device_put(
            Transition(
                obs=rng.standard_normal((fused, b, spec.obs_dim)).astype(np.float32),
                action=rng.uniform(-1, 1, (fused, b, spec.action_dim)).astype(np.float32),
                reward=rng.standard_normal((fused, b)).astype(np.float32),
                next_obs=rng.standard_normal((fused, b, spec.obs_dim)).astype(np.float32),
                terminated=np.zeros((fused, b), np.float32),
                truncated=np.zeros((fused, b), np.float32),
            )
        )
        self.state = agent.init(self.key, spec, config)
        self.fused = fused
        if ensemble == "shared":
            with mock.patch.object(common, "apply_ensemble", common.apply_ensemble_shared):
                many = common.make_update_fns(sac_learner.update_step)[1]
                self.fn = many.lower(self.state, self.batch, self.key).compile()
        else:
            self.fn = agent.update_many.lower(self.state, self.batch, self.key).compile()
        self.state, _ = self.fn(self.state, self.batch, self.key)  # allocator warm-up
        jax.block_until_ready(self.state)
        self.calls = 0
        self.shapes = {
            "obs": spec.obs_dim,
            "act": spec.action_dim,
            "actor": config.actor_hidden,
            "critic": config.critic_hidden,
            "batch": b,
        }

    def flops(self) -> int:
        """Matmul FLOPs of one update (:func:`sac_update_flops`)."""
        sh = self.shapes
        return sac_update_flops(sh["obs"], sh["act"], sh["actor"], sh["critic"], sh["batch"])

    def run_once(self) -> None:
        """One call, waited for (what :func:`kernel_split` traces)."""
        self.calls += 1
        self.state, _ = self.fn(self.state, self.batch, jax.random.fold_in(self.key, self.calls))
        jax.block_until_ready(self.state)

    def seconds(self, calls: int) -> float:
        """Best seconds per update over ``calls`` calls."""
        best = float("inf")
        for _ in range(calls):
            self.calls += 1
            key = jax.random.fold_in(self.key, self.calls)
            t = time.perf_counter()
            self.state, _ = self.fn(self.state, self.batch, key)
            jax.block_until_ready(self.state)
            best = min(best, time.perf_counter() - t)
        return best / self.fused


def efficiency(
    clocks: dict[str, UpdateClock], repeats: int, calls: int
) -> tuple[dict[str, dict[str, float]], dict[str, list[float]]]:
    """Fractions of matmul peak, measured interleaved: each of ``repeats`` rounds measures
    the peak and then every clock (best of ``calls``), so a round's ratios share one state
    of the (shared, noisy) machine. Returns the medians over rounds per clock and each
    clock's seconds per update, round by round (for paired ratios)."""
    times: dict[str, list[float]] = {name: [] for name in clocks}
    fractions: dict[str, list[float]] = {name: [] for name in clocks}
    for _ in range(repeats):
        peak = matmul_peak(repeats=3)
        for name, clock in clocks.items():
            seconds = clock.seconds(calls)
            times[name].append(seconds)
            fractions[name].append(clock.flops() / seconds / peak)
    out = {}
    for name, clock in clocks.items():
        seconds = float(np.median(times[name]))
        out[name] = {
            "ms_per_update": seconds * 1e3,
            "gflops": clock.flops() / seconds / 1e9,
            "fraction_of_peak": float(np.median(fractions[name])),
        }
    return out, times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=2000, help="timed learning steps per agent")
    ap.add_argument("--warmup", type=int, default=1000, help="random steps before learning")
    ap.add_argument("--settle", type=int, default=200, help="untimed learning steps")
    ap.add_argument("--agents", default="sac,td3")
    ap.add_argument("--fused", type=int, default=8, help="updates per update_many call")
    ap.add_argument("--repeats", type=int, default=9, help="interleaved rounds of part 2")
    ap.add_argument("--skip-sb3", action="store_true")
    ap.add_argument(
        "--shared-loop",
        action="store_true",
        help="also time the loop with the old shared-input twin critics",
    )
    ap.add_argument("--skip-throughput", action="store_true")
    ap.add_argument(
        "--profile", action="store_true", help="split each update by kernel kind (jax.profiler)"
    )
    ap.add_argument("--skip-deep-paper", action="store_true", help="time only the 2x256 update")
    ap.add_argument(
        "--torch-threads",
        default="1",
        help="comma list of torch.set_num_threads values SB3 is timed with; the best counts "
        "(default 1: on a busy 2-core machine PyTorch's default 2 threads oversubscribe and "
        "SB3 SAC drops to ~5 env-steps/s)",
    )
    args = ap.parse_args()
    threads = [int(x) for x in args.torch_threads.split(",")]
    result: dict[str, Any] = {
        "env": ENV,
        "cpu_count": os.cpu_count(),
        "cpus_usable": len(os.sched_getaffinity(0)),
        "load_avg_1min": os.getloadavg()[0],
        "jax": jax.__version__,
    }
    if not args.skip_throughput:
        for name in args.agents.split(","):
            ours = frugalrl_steps_per_s(name, args.steps, args.warmup, args.settle)
            result[f"{name}_frugalrl_steps_per_s"] = round(ours, 1)
            print(f"{name}: frugalrl {ours:.1f} env-steps/s", flush=True)
            shared = 0.0
            if args.shared_loop:
                shared = frugalrl_steps_per_s(name, args.steps, args.warmup, args.settle, "shared")
                result[f"{name}_frugalrl_shared_steps_per_s"] = round(shared, 1)
                print(
                    f"{name}: frugalrl, shared-input critics {shared:.1f} env-steps/s", flush=True
                )
            if not args.skip_sb3:
                import torch

                best = 0.0
                for n in threads:
                    torch.set_num_threads(n)
                    theirs = sb3_steps_per_s(name, args.steps, args.warmup, args.settle)
                    result[f"{name}_sb3_torch{n}_steps_per_s"] = round(theirs, 1)
                    print(f"{name}: SB3 ({n} torch threads) {theirs:.1f} env-steps/s", flush=True)
                    best = max(best, theirs)
                result[f"{name}_sb3_steps_per_s"] = round(best, 1)
                result[f"{name}_speedup_vs_sb3"] = round(ours / best, 2)
                if shared:
                    result[f"{name}_shared_speedup_vs_sb3"] = round(shared / best, 2)
                print(f"{name}: frugalrl / best SB3 = x{ours / best:.2f}", flush=True)
    fused = sorted({1, args.fused})
    groups = {"default": [(u, e) for u in fused for e in ("batched", "shared")]}
    if not args.skip_deep_paper:
        groups["deep-paper"] = [(u, "batched") for u in fused]
    for preset, cases in groups.items():
        tag = f"sac_{preset.replace('-', '_')}"
        clocks = {
            f"{tag}_u{u}{'_shared' if e == 'shared' else ''}": UpdateClock(preset, u, e)
            for u, e in cases
        }
        big = preset == "deep-paper"
        stats, times = efficiency(clocks, 3 if big else args.repeats, 2 if big else 5)
        result[f"{tag}_gflop_per_update"] = round(next(iter(clocks.values())).flops() / 1e9, 3)
        for name, st in stats.items():
            result[f"{name}_ms_per_update"] = round(st["ms_per_update"], 3)
            result[f"{name}_gflops"] = round(st["gflops"], 1)
            result[f"{name}_fraction_of_peak"] = round(st["fraction_of_peak"], 3)
            print(
                f"{name}: {st['ms_per_update']:.2f} ms/update, {st['gflops']:.1f} GFLOP/s, "
                f"{st['fraction_of_peak']:.0%} of matmul peak (medians of interleaved rounds)",
                flush=True,
            )
        if args.profile:
            for name, clock in clocks.items():
                if name.endswith("_shared"):
                    continue
                split = kernel_split(clock.run_once)
                per = {k: v / clock.fused for k, v in split.items()}
                result[f"{name}_kernels"] = {k: round(v, 3) for k, v in per.items()}
                print(
                    f"{name} (traced, per update): matmul kernels {per['matmul_ms']:.2f} ms, "
                    f"{per['elementwise_kernels']:.0f} elementwise kernels "
                    f"{per['elementwise_ms']:.2f} ms",
                    flush=True,
                )
        if preset == "default":
            for u in fused:
                old, new = times[f"{tag}_u{u}_shared"], times[f"{tag}_u{u}"]
                rel = float(np.median(np.array(old) / np.array(new)))
                result[f"{tag}_u{u}_speedup_vs_shared"] = round(rel, 3)
                print(f"{tag}_u{u}: shared / broadcast-input update time {rel:.3f}", flush=True)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
