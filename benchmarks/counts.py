"""Kernel pseudo-counts for DEEP's per-env-step query pattern vs the brute-force kernel sum.

Pattern (thesis App. 3.C/3.E, SPEC §5) on a full 2^15-entry table with d_s = 24, d_a = 6
(walker's dimensions): per env step, 2 exploration updates, each querying counts at
128 (s, a) pairs and at 128 next states x 64 uniform candidate actions, plus the behaviour
policy's 64 candidates at the current state. ``fast`` = :class:`KernelCounter` queries
(factorised kernel: ``(M, T) @ (T, K)``); ``brute`` = the direct sum
``sum_i w_i exp(-1/2 |x - x_i|^2)`` over concatenated keys in JAX (jitted, chunked over
queries to bound memory); ``keops`` = the same direct sum as a KeOps ``LazyTensor``
reduction on the CPU, when ``pykeops`` is installed (it is not a frugalrl dependency:
``pip install pykeops``; it compiles its kernel with the system C++ compiler on first
use, and that first call is not timed). All are checked to give the same answers.

The table is filled with random keys and weights directly (inserting 2^15 entries one by
one would only time the insert). Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.explore.counts import KernelCounter, KernelCountState


def full_table(counter: KernelCounter, seed: int = 0) -> KernelCountState:
    rng = np.random.default_rng(seed)
    c = counter.capacity
    s = rng.uniform(-1, 1, (c, counter.obs_dim)).astype(np.float32)
    a = rng.uniform(-1, 1, (c, counter.action_dim)).astype(np.float32)
    return KernelCountState(
        state_keys=counter.state_key(s),
        action_keys=counter.action_key(a),
        weights=jnp.asarray(rng.uniform(0.5, 3.0, c), jnp.float32),
        size=jnp.asarray(c, jnp.int32),
        inserted=jnp.asarray(c, jnp.float32),
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--capacity", type=int, default=2**15)
    p.add_argument("--obs-dim", type=int, default=24)
    p.add_argument("--action-dim", type=int, default=6)
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--candidates", type=int, default=64)
    p.add_argument("--updates", type=int, default=2)
    p.add_argument("--reps", type=int, default=3)
    args = p.parse_args()
    ds, da, b, k, u = args.obs_dim, args.action_dim, args.batch, args.candidates, args.updates
    counter = KernelCounter(
        (-1.0,) * ds, (1.0,) * ds, (-1.0,) * da, (1.0,) * da, capacity=args.capacity
    )
    table = full_table(counter)
    rng = np.random.default_rng(1)
    obs = jnp.asarray(rng.uniform(-1, 1, (u, b, ds)), jnp.float32)
    act = jnp.asarray(rng.uniform(-1, 1, (u, b, da)), jnp.float32)
    nxt = jnp.asarray(rng.uniform(-1, 1, (u, b, ds)), jnp.float32)
    cand = jnp.asarray(rng.uniform(-1, 1, (u, k, da)), jnp.float32)
    s0 = jnp.asarray(rng.uniform(-1, 1, (1, ds)), jnp.float32)
    beh = jnp.asarray(rng.uniform(-1, 1, (k, da)), jnp.float32)

    @jax.jit
    def fast(t):
        out = []
        for i in range(u):
            out.append(counter.pairs(t, obs[i], act[i]))
            out.append(counter.grid(t, nxt[i], cand[i]).reshape(-1))
        out.append(counter.grid(t, s0, beh).reshape(-1))
        return jnp.concatenate(out)

    # the same queries as explicit (s, a) rows
    rows_s, rows_a = [], []
    for i in range(u):
        rows_s += [obs[i], jnp.repeat(nxt[i], k, 0)]
        rows_a += [act[i], jnp.tile(cand[i], (b, 1))]
    rows_s += [jnp.repeat(s0, k, 0)]
    rows_a += [beh]
    qs, qa = jnp.concatenate(rows_s), jnp.concatenate(rows_a)
    chunk = 64
    pad = (-qs.shape[0]) % chunk

    @jax.jit
    def brute(t):
        x = jnp.concatenate([counter.state_key(qs), counter.action_key(qa)], -1)
        x = jnp.pad(x, ((0, pad), (0, 0))).reshape(-1, chunk, ds + da)
        keys = jnp.concatenate([t.state_keys, t.action_keys], -1)

        def one(xc):
            d2 = jnp.sum((xc[:, None, :] - keys[None]) ** 2, -1)
            return jnp.exp(-0.5 * d2) @ t.weights

        return jax.lax.map(one, x).reshape(-1)[: qs.shape[0]]

    def timed(fn):
        fn(table).block_until_ready()
        ts = []
        for _ in range(args.reps):
            t0 = time.perf_counter()
            fn(table).block_until_ready()
            ts.append(time.perf_counter() - t0)
        return float(np.median(ts))

    def keops_sum() -> np.ndarray | None:
        """The direct sum as one KeOps reduction (``None`` without pykeops)."""
        if keops_in is None:
            return None
        xi, yj, wj = keops_in
        d2 = ((xi - yj) ** 2).sum(-1)
        return np.asarray(((-0.5 * d2).exp() * wj).sum(1)).reshape(-1)

    try:
        from pykeops.numpy import LazyTensor

        x = np.asarray(jnp.concatenate([counter.state_key(qs), counter.action_key(qa)], -1))
        keys = np.asarray(jnp.concatenate([table.state_keys, table.action_keys], -1))
        w = np.asarray(table.weights)[None, :, None]
        keops_in = (LazyTensor(x[:, None, :]), LazyTensor(keys[None, :, :]), LazyTensor(w))
    except ImportError:
        keops_in = None

    a_fast, a_brute = np.asarray(fast(table)), np.asarray(brute(table))
    same = bool(np.allclose(a_fast, a_brute, rtol=1e-3, atol=1e-5))
    max_rel = float(np.max(np.abs(a_fast - a_brute) / np.maximum(np.abs(a_brute), 1e-6)))
    t_fast, t_brute = timed(fast), timed(brute)
    a_keops = keops_sum()  # compiles on the first call
    keops: dict[str, object] = {"keops": "not installed"}
    if a_keops is not None:
        ts = []
        for _ in range(args.reps):
            t0 = time.perf_counter()
            keops_sum()
            ts.append(time.perf_counter() - t0)
        t_keops = float(np.median(ts))
        keops = {
            "keops_ms": t_keops * 1e3,
            "speedup_vs_keops": t_keops / t_fast,
            "brute_jax_vs_keops": t_keops / t_brute,
            "keops_allclose": bool(np.allclose(a_keops, a_brute, rtol=1e-3, atol=1e-5)),
        }
        print(f"keops : {t_keops * 1e3:8.2f} ms/env-step (CPU), same answers: "
              f"{keops['keops_allclose']}")  # fmt: skip
    n_pairs = int(qs.shape[0])
    flops_fast = (
        2.0 * args.capacity * (u * (b * (ds + da) + b * ds + k * da + b * k) + ds + k * da + k)
    )
    print(f"queries per env step: {n_pairs} (s, a) pairs on a {args.capacity}-entry table")
    print(f"fast  : {t_fast * 1e3:8.2f} ms/env-step")
    print(f"brute : {t_brute * 1e3:8.2f} ms/env-step")
    print(f"speedup {t_brute / t_fast:.1f}x, same answers: {same} (max rel diff {max_rel:.2e})")
    print(
        json.dumps(
            {
                "benchmark": "counts",
                "capacity": args.capacity,
                "obs_dim": ds,
                "action_dim": da,
                "pairs_per_step": n_pairs,
                "fast_ms": t_fast * 1e3,
                "brute_jax_ms": t_brute * 1e3,
                "speedup": t_brute / t_fast,
                "target_speedup": 20.0,
                "meets_target": t_brute / t_fast >= 20,
                "allclose": same,
                "max_rel_diff": max_rel,
                "fast_gflops": flops_fast / t_fast / 1e9,
                **keops,
            }
        )
    )


if __name__ == "__main__":
    main()
