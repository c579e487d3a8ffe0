"""Benchmark: SAC/TD3 env-steps/s on HalfCheetah-v5 vs Stable-Baselines3, and SAC update FLOP/s.

Part 1, throughput (1 gradient update per env step, same hyperparameters: 2x256 MLPs,
batch 256, Adam 3e-4, tau 0.005; TD3 policy delay 2, target noise 0.2 clip 0.5,
exploration noise 0.1). frugalrl runs its real training loop
(:class:`frugalrl.loop.train.TrainLoop`: act, env step, replay add, sample, fused update);
SB3 runs ``model.learn`` on CPU PyTorch. Both first take ``--warmup`` random steps and
``--settle`` learning steps (compilation, allocator warm-up), untimed; then ``--steps``
learning steps are timed. Evaluation is not part of either.

Part 2, arithmetic efficiency of one SAC update at the ``deep-paper`` preset (2x1024,
batch 1024) on HalfCheetah's shapes: matmul FLOPs of one update counted layer by layer
(see :func:`sac_update_flops`) divided by the measured time of ``update_many`` with
``U`` fused updates, against this machine's float32 matmul peak (best of a few jitted
``2048 x 2048`` matmuls).

SB3 and PyTorch are not frugalrl dependencies; install them for this benchmark only:

    pip install torch==2.13.0 stable-baselines3
    python benchmarks/agents.py [--steps 2000] [--skip-sb3]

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

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.agents import get_agent
from frugalrl.core.networks import mlp_flops_per_example
from frugalrl.core.types import Transition
from frugalrl.envs import env_spec, make_env
from frugalrl.loop.train import TrainLoop, run_config

ENV = "HalfCheetah-v5"


def frugalrl_steps_per_s(agent_name: str, steps: int, warmup: int, settle: int) -> float:
    """Env steps/s of frugalrl's training loop after warm-up and compilation."""
    agent = get_agent(agent_name)
    config = dataclasses.replace(agent.presets["default"], warmup_steps=warmup)
    total = warmup + settle + steps
    run = run_config(agent, config, "default", ENV, total, 0, total, 1)
    env, eval_env = make_env(ENV), make_env(ENV)
    loop = TrainLoop(agent, config, env_spec(env), env, eval_env, run, None, 0)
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


def sb3_steps_per_s(agent_name: str, steps: int, warmup: int, settle: int) -> float:
    """Env steps/s of Stable-Baselines3's ``learn`` with the same hyperparameters (CPU)."""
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
        "batch_size": 256,
        "tau": 0.005,
        "gamma": 0.99,
        "train_freq": 1,
        "gradient_steps": 1,
        "policy_kwargs": {"net_arch": [256, 256]},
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


def sac_update_time(preset: str, fused: int, repeats: int = 5) -> tuple[float, dict[str, Any]]:
    """Seconds per SAC update at ``preset`` on HalfCheetah shapes, ``fused`` per call."""
    agent = get_agent("sac")
    config = agent.presets[preset]
    env = make_env(ENV)
    spec = env_spec(env)
    env.close()
    b = config.batch_size
    assert spec.action_dim is not None
    key = jax.random.PRNGKey(0)
    state = agent.init(key, spec, config)
    rng = np.random.default_rng(0)
    batch = Transition(
        obs=rng.standard_normal((fused, b, spec.obs_dim)).astype(np.float32),
        action=rng.uniform(-1, 1, (fused, b, spec.action_dim)).astype(np.float32),
        reward=rng.standard_normal((fused, b)).astype(np.float32),
        next_obs=rng.standard_normal((fused, b, spec.obs_dim)).astype(np.float32),
        terminated=np.zeros((fused, b), np.float32),
        truncated=np.zeros((fused, b), np.float32),
    )
    state, _ = agent.update_many(state, batch, key)  # compile
    jax.block_until_ready(state)
    best = float("inf")
    for i in range(repeats):
        t = time.perf_counter()
        state, _ = agent.update_many(state, batch, jax.random.fold_in(key, i))
        jax.block_until_ready(state)
        best = min(best, time.perf_counter() - t)
    shapes = {
        "obs": spec.obs_dim,
        "act": spec.action_dim,
        "actor": config.actor_hidden,
        "critic": config.critic_hidden,
        "batch": b,
    }
    return best / fused, shapes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=2000, help="timed learning steps per agent")
    ap.add_argument("--warmup", type=int, default=1000, help="random steps before learning")
    ap.add_argument("--settle", type=int, default=200, help="untimed learning steps")
    ap.add_argument("--agents", default="sac,td3")
    ap.add_argument("--fused", type=int, default=8, help="updates per update_many call")
    ap.add_argument("--skip-sb3", action="store_true")
    ap.add_argument("--skip-throughput", action="store_true")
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
        "load_avg_1min": os.getloadavg()[0],
        "jax": jax.__version__,
    }
    if not args.skip_throughput:
        for name in args.agents.split(","):
            ours = frugalrl_steps_per_s(name, args.steps, args.warmup, args.settle)
            result[f"{name}_frugalrl_steps_per_s"] = round(ours, 1)
            print(f"{name}: frugalrl {ours:.1f} env-steps/s", flush=True)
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
                print(f"{name}: frugalrl / best SB3 = x{ours / best:.2f}", flush=True)
    peak = matmul_peak()
    result["matmul_peak_gflops"] = round(peak / 1e9, 1)
    print(f"float32 matmul peak: {peak / 1e9:.1f} GFLOP/s", flush=True)
    for preset in ("deep-paper", "default"):
        for fused in sorted({1, args.fused}):
            seconds, shapes = sac_update_time(preset, fused)
            flops = sac_update_flops(
                shapes["obs"], shapes["act"], shapes["actor"], shapes["critic"], shapes["batch"]
            )
            tag = f"sac_{preset.replace('-', '_')}_u{fused}"
            result[f"{tag}_ms_per_update"] = round(seconds * 1e3, 3)
            result[f"{tag}_gflops"] = round(flops / seconds / 1e9, 1)
            result[f"{tag}_fraction_of_peak"] = round(flops / seconds / peak, 3)
            result[f"sac_{preset.replace('-', '_')}_gflop_per_update"] = round(flops / 1e9, 3)
            print(
                f"SAC {preset} U={fused}: {seconds * 1e3:.2f} ms/update, "
                f"{flops / seconds / 1e9:.1f} GFLOP/s = {flops / seconds / peak:.0%} of "
                f"{peak / 1e9:.0f} GFLOP/s peak",
                flush=True,
            )
    # the machine may be shared: measure the peak again and keep the higher one
    peak2 = matmul_peak()
    if peak2 > peak:
        result["matmul_peak_gflops"] = round(peak2 / 1e9, 1)
        for key in [k for k in result if k.endswith("_fraction_of_peak")]:
            result[key] = round(result[key] * peak / peak2, 3)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
