"""Env-steps/s of SAC+DEEP vs SAC on one task, with the ``paper`` and ``fast`` presets,
and where the time of one env step goes.

Protocol (one process, same invocation for every method): a replay buffer and the
pseudo-count table are pre-filled with ``--prefill`` uniform-random steps (so every
learner is past its warm-up and the table holds real keys), then ``--steps`` env steps
of the full online loop are timed ``--repeats`` times: act (DEEP: the SNIS behaviour
over the task policy's candidates), env step, observe (count insert), replay add, and
the updates of that step (SAC: 1 update; DEEP: the task SAC's update and 2 exploration
updates). Each phase is timed with ``block_until_ready``, so the breakdown adds up to
the step. Figures are medians over repeats; compare ratios, not absolute speeds.

The default task SAC is 2x256 (SB3/jaxrl); ``--task-sac deep-paper`` uses the thesis's
2x1024, batch-1024 SAC, which dominates the step on a CPU. Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import jax
import numpy as np

from _kernels import kernel_split  # benchmarks/_kernels.py
from _rollout import observation_bounds  # benchmarks/_rollout.py
from frugalrl.agents import get_agent
from frugalrl.core.replay import ReplayBuffer
from frugalrl.envs import env_spec, make_env
from frugalrl.explore import DEEP_PRESETS, DEEPConfig, KernelCounter, deep, plain

PHASES = ("act", "env", "observe", "add", "train")


def _ready(x: Any) -> Any:
    return jax.block_until_ready(x)


def explore_q_flops(config: DEEPConfig, obs_dim: int, action_dim: int) -> float:
    """Float32 matmul FLOPs of DEEP's exploration-Q updates in one env step (a floor).

    Per update: the online and the target Q over ``batch x candidates`` (next state,
    candidate) pairs, with the first layer's state part once per state and its action
    part once per candidate (as ``DEEP._grid_values`` runs them), and the regressed
    ``Q(s, a)`` forward and backward (``6 x batch x weights``). The count queries, the
    behaviour's candidates and the insert are left out, so the figure is a lower bound.
    """
    h = config.hidden
    b, k = config.batch_size, int(config.update_candidates or 1)
    deep_weights = sum(x * y for x, y in zip(h, (*h[1:], 1), strict=True))
    grid = 2 * (b * obs_dim * h[0] + k * action_dim * h[0] + b * k * deep_weights)
    regressed = 6 * b * ((obs_dim + action_dim) * h[0] + deep_weights)
    return float(config.updates_per_step * (2 * grid + regressed))


def matmul_peak(n: int = 2048, tries: int = 5) -> float:
    """Best float32 GFLOP/s of a jitted ``n x n`` matmul on this process's cores."""
    rng = np.random.default_rng(0)
    a = jax.numpy.asarray(rng.standard_normal((n, n)), np.float32)
    mm = jax.jit(jax.numpy.matmul)
    mm(a, a).block_until_ready()
    best = np.inf
    for _ in range(tries):
        t = time.perf_counter()
        mm(a, a).block_until_ready()
        best = min(best, time.perf_counter() - t)
    return 2.0 * n**3 / best / 1e9


def make_methods(env_id: str, task_sac: str, seed: int) -> dict[str, Any]:
    env = make_env(env_id)
    dim = int(np.prod(env.action_space.shape))
    env.close()
    low, high = observation_bounds(env_id, 2000, seed)
    counter = KernelCounter(tuple(low), tuple(high), (-1.0,) * dim, (1.0,) * dim,
                            merge_threshold=0.9)  # fmt: skip
    sac_cfg = get_agent("sac").preset(task_sac)
    return {
        "sac": plain("sac", config=sac_cfg),
        "deep_paper": deep("sac", counter, task_config=sac_cfg, config=DEEP_PRESETS["paper"]),
        "deep_fast": deep("sac", counter, task_config=sac_cfg, config=DEEP_PRESETS["fast"]),
    }


def time_method(method: Any, env_id: str, prefill: int, steps: int, repeats: int,
                seed: int, profile: bool = False) -> dict[str, Any]:  # fmt: skip
    """Median seconds per env step, per phase, over ``repeats`` blocks of ``steps``;
    with ``profile``, also :func:`kernel_split` of the learn calls."""
    env = make_env(env_id)
    spec = env_spec(env)
    key = jax.random.PRNGKey(seed)
    key, k0 = jax.random.split(key)
    state = method.init(k0, spec)
    replay = ReplayBuffer.for_spec(spec, prefill + steps * (repeats + 1) + 10)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    for _ in range(prefill):
        a = rng.uniform(-1, 1, spec.action_dim).astype(np.float32)
        nxt, r, term, trunc, _ = env.step(a)
        key, k = jax.random.split(key)
        state, logged = method.observe_transition(state, obs, a, float(r), k)
        replay.add(obs, a, logged, nxt, float(term), float(trunc))
        obs = nxt if not (term or trunc) else env.reset()[0]
    _ready(state)

    def block(n: int) -> dict[str, float]:
        nonlocal state, obs, key
        spent = dict.fromkeys(PHASES, 0.0)
        clock = time.perf_counter
        for _ in range(n):
            key, k_act, k_obs, k_sample, k_update = jax.random.split(key, 5)
            t0 = clock()
            a = np.asarray(_ready(method.act(state, np.asarray(obs, np.float32), k_act)))
            t1 = clock()
            nxt, r, term, trunc, _ = env.step(a)
            t2 = clock()
            state, logged = _ready(method.observe_transition(state, obs, a, float(r), k_obs))
            t3 = clock()
            replay.add(obs, a, logged, nxt, float(term), float(trunc))
            t4 = clock()
            learned = method.learn(
                state, replay, k_sample, k_update, step=len(replay), episodes_done=1
            )
            state = _ready(learned.state)
            t5 = clock()
            for phase, dt in zip(PHASES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4),
                                 strict=True):  # fmt: skip
                spent[phase] += dt
            obs = nxt if not (term or trunc) else env.reset()[0]
        return {p: v / n for p, v in spent.items()}

    block(max(5, steps // 10))  # compile everything first
    blocks = [block(steps) for _ in range(repeats)]
    out: dict[str, Any] = {}
    if profile:

        def learn_once() -> None:
            nonlocal state, key
            key, k_sample, k_update = jax.random.split(key, 3)
            learned = method.learn(
                state, replay, k_sample, k_update, step=len(replay), episodes_done=1
            )
            state = _ready(learned.state)

        out["learn_kernels"] = kernel_split(learn_once, 5)
    env.close()
    med = {p: float(np.median([b[p] for b in blocks])) for p in PHASES}
    total = float(np.median([sum(b.values()) for b in blocks]))
    return {"seconds_per_step": total, "steps_per_s": 1.0 / total, "phases": med, **out}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="dmc:ball_in_cup-catch")
    parser.add_argument("--task-sac", default="default", help="SAC preset of the task agent")
    parser.add_argument("--prefill", type=int, default=1500)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="fewer steps (a few minutes)")
    parser.add_argument(
        "--profile", action="store_true", help="split the learn calls by kernel kind"
    )
    args = parser.parse_args()
    if args.quick:
        args.prefill, args.steps, args.repeats = 1100, 40, 3
    warmup = get_agent("sac").preset(args.task_sac).warmup_steps
    if args.prefill < warmup:
        parser.error(f"--prefill: must reach the task SAC's warm-up ({warmup} steps)")
    methods = make_methods(args.env, args.task_sac, args.seed)
    peaks = [matmul_peak()]
    results = {}
    for name, method in methods.items():
        results[name] = time_method(method, args.env, args.prefill, args.steps, args.repeats,
                                    args.seed, args.profile)  # fmt: skip
        r = results[name]
        parts = ", ".join(f"{p} {1e3 * r['phases'][p]:.2f} ms" for p in PHASES)
        print(f"{name:>11}: {r['steps_per_s']:7.1f} env-steps/s  ({parts})")
        if "learn_kernels" in r:
            k = r["learn_kernels"]
            print(
                f"{'':>11}  learn (traced): matmul kernels {k['matmul_ms']:.2f} ms, "
                f"{k['elementwise_kernels']:.0f} elementwise kernels {k['elementwise_ms']:.2f} ms"
            )
    peaks.append(matmul_peak())
    sac = results["sac"]["steps_per_s"]
    # The floor of each preset: SAC's own step plus the exploration Q's matmuls at peak.
    peak = max(peaks)
    env = make_env(args.env)
    spec = env_spec(env)
    env.close()
    dims = (spec.obs_dim, int(spec.action_dim or 0))
    floor_s = {
        name: 1.0 / sac + explore_q_flops(DEEP_PRESETS[name], *dims) / (peak * 1e9)
        for name in ("fast", "paper")
    }
    for name, floor in floor_s.items():
        print(
            f"  {name} floor: {explore_q_flops(DEEP_PRESETS[name], *dims) / 1e9:.3f} GFLOP of "
            f"exploration-Q matmuls per env step; at {peak:.1f} GFLOP/s (this run's peak) "
            f"on top of SAC's step: at most {1.0 / floor:.1f} env-steps/s = "
            f"{1.0 / floor / sac:.2f}x SAC"
        )
    headline = {
        "env": args.env,
        "task_sac": args.task_sac,
        "table_entries_at_start": args.prefill,
        "sac_steps_per_s": round(sac, 2),
        "deep_paper_steps_per_s": round(results["deep_paper"]["steps_per_s"], 2),
        "deep_fast_steps_per_s": round(results["deep_fast"]["steps_per_s"], 2),
        "deep_paper_slowdown_vs_sac": round(sac / results["deep_paper"]["steps_per_s"], 3),
        "deep_fast_slowdown_vs_sac": round(sac / results["deep_fast"]["steps_per_s"], 3),
        "fast_speedup_vs_paper": round(
            results["deep_fast"]["steps_per_s"] / results["deep_paper"]["steps_per_s"], 3
        ),
        "matmul_peak_gflops": round(peak, 1),
        "deep_fast_bound_vs_sac": round(1.0 / floor_s["fast"] / sac, 3),
        "deep_paper_bound_steps_per_s": round(1.0 / floor_s["paper"], 2),
        "learn_kernels": {
            n: r["learn_kernels"] for n, r in results.items() if "learn_kernels" in r
        },
        "phase_fraction": {
            name: {p: round(r["phases"][p] / r["seconds_per_step"], 3) for p in PHASES}
            for name, r in results.items()
        },
    }
    print(json.dumps(headline))


if __name__ == "__main__":
    main()
