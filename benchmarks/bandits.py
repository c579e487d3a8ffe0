"""Benchmark: the 20-resample action-stability sweep as one vmapped program vs a loop.

Trains the policy-based learner of Fig 6.1 on 20 action resamplings of one synthetic
dataset (N=100, d=10, K=2, MLP 1×512, batch 10) either as one ``jax.vmap``-ed jitted
program or as 20 sequential single-member runs of the same jitted program. Both are
warmed up (compiled) first. The last line printed is one JSON object.

    python benchmarks/bandits.py [--epochs 100] [--resamples 20]
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import numpy as np

from frugalrl.bandits import (
    LearnerConfig,
    make_synthetic_problem,
    resample_actions,
    stack_datasets,
    train,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--epochs", type=int, default=100)
    ap.add_argument("--resamples", type=int, default=20)
    args = ap.parse_args()
    s = args.resamples
    prob = make_synthetic_problem(jax.random.PRNGKey(0))
    sets = [resample_actions(prob.train, k) for k in jax.random.split(jax.random.PRNGKey(1), s)]
    data = stack_datasets(sets)
    test = {
        "x": np.stack([prob.test.contexts] * s),
        "q_true": np.stack([prob.test.value_rewards()] * s),
    }
    cfg = LearnerConfig(objective="ips", epochs=args.epochs, curve_points=1)
    keys = jax.random.split(jax.random.PRNGKey(2), s)

    def one(i: int):
        sub = {k: v[i : i + 1] for k, v in data.items()}
        tst = {k: v[i : i + 1] for k, v in test.items()}
        return train(keys[i : i + 1], sub, cfg, tst)

    jax.block_until_ready(train(keys, data, cfg, test).params)  # compile
    jax.block_until_ready(one(0).params)
    t0 = time.perf_counter()
    vm = train(keys, data, cfg, test)
    jax.block_until_ready(vm.params)
    t_vmap = time.perf_counter() - t0
    t0 = time.perf_counter()
    loop = [one(i) for i in range(s)]
    jax.block_until_ready([r.params for r in loop])
    t_loop = time.perf_counter() - t0
    same = bool(
        np.allclose(
            vm.curves["test_value"][:, -1], [r.curves["test_value"][0, -1] for r in loop], atol=1e-3
        )
    )
    steps = args.epochs * 10 * s
    print(f"vmapped: {t_vmap:.2f} s, loop: {t_loop:.2f} s, same results: {same}")
    print(
        json.dumps(
            {
                "benchmark": "bandit-stability-sweep",
                "resamples": s,
                "epochs": args.epochs,
                "vmapped_s": round(t_vmap, 3),
                "loop_s": round(t_loop, 3),
                "speedup_loop_over_vmapped": round(t_loop / t_vmap, 2),
                "sgd_steps_per_s_vmapped": round(steps / t_vmap, 1),
                "same_results": same,
                "device": str(jax.devices()[0]),
            }
        )
    )


if __name__ == "__main__":
    main()
