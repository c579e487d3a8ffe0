"""Kernel pseudo-counts for DEEP's per-env-step query pattern vs the brute-force kernel sum.

Pattern (thesis App. 3.C/3.E) on a full 2^15-entry table with d_s = 24, d_a = 6
(walker's dimensions): per env step, 2 exploration updates, each querying counts at
128 (s, a) pairs and at 128 next states x 64 uniform candidate actions, plus the behaviour
policy's 64 candidates at the current state. ``fast`` = :class:`KernelCounter` queries
(factorised kernel, table walked in cache-sized chunks: per chunk one matmul per kernel
factor, one polynomial ``exp`` per factor entry and ``(M, T_c) @ (T_c, K)``); ``dense`` =
the previous implementation (the same factorisation over the whole table at once, XLA's
``exp``), kept here for the before/after ratio; ``brute`` = the direct sum
``sum_i w_i exp(-1/2 |x - x_i|^2)`` over concatenated keys in JAX (jitted, chunked over
queries to bound memory); ``keops`` = the same direct sum as a KeOps ``LazyTensor``
reduction on the CPU, when ``pykeops`` is installed (it is not a frugalrl dependency:
``pip install pykeops``; it compiles its kernel with the system C++ compiler on first
use, and that first call is not timed). Errors are relative to a float64 numpy direct
sum (each count against its own reference value; the smallest counts here are ~1e-9).

Throughput counts the matmul FLOPs of the factorised queries (``2 M T d`` per kernel
factor, ``2 M K T`` per grid product; the ``exp`` is not counted) and is given as a
fraction of the float32 matmul peak measured in the same run (best of a few jitted
2048 x 2048 matmuls, timed between the query repeats). Times are medians over
``--reps`` repeats, interleaved across the methods, in wall-clock time and in CPU time
of this process (``*_cpu``: unaffected by other jobs sharing the core, which stretch the
wall-clock times of long calls more than the best of the short peak matmuls).

A ``jax.profiler`` trace of the ``fast`` queries splits their kernel time into matmul
kernels and elementwise ones (the ``exp`` passes, products, distance sums); with the
matmuls at peak and the elementwise time as measured, the step's floor bounds the
fraction of peak any schedule of these kernels can reach.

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

from _kernels import kernel_split  # benchmarks/_kernels.py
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


def _sqdist(x: jax.Array, y: jax.Array) -> jax.Array:
    d = jnp.sum(x * x, axis=-1)[:, None] + jnp.sum(y * y, axis=-1)[None, :] - 2.0 * (x @ y.T)
    return jnp.maximum(d, 0.0)


def dense_pairs(counter: KernelCounter, t: KernelCountState, obs, act) -> jax.Array:
    """The previous ``KernelCounter.pairs``: whole-table matrices, XLA's ``exp``."""
    d2 = _sqdist(counter.state_key(obs), t.state_keys)
    d2 = d2 + _sqdist(counter.action_key(act), t.action_keys)
    return jnp.exp(-0.5 * d2) @ t.weights


def dense_grid(counter: KernelCounter, t: KernelCountState, obs, actions) -> jax.Array:
    """The previous ``KernelCounter.grid``."""
    u = t.weights[None, :] * jnp.exp(-0.5 * _sqdist(counter.state_key(obs), t.state_keys))
    ka = jnp.exp(-0.5 * _sqdist(counter.action_key(actions), t.action_keys))
    return u @ ka.T


def reference_f64(counter: KernelCounter, t: KernelCountState, queries) -> np.ndarray:
    """Float64 numpy direct sums for the query list ``[("pairs"|"grid", s, a), ...]``.

    ``grid`` multiplies float64 factors ``k_s`` and ``k_a`` (exact up to float64 rounding:
    the Gaussian factorises); every factor is a direct sum of squared differences.
    """
    keys_s = np.asarray(t.state_keys, np.float64)
    keys_a = np.asarray(t.action_keys, np.float64)
    w = np.asarray(t.weights, np.float64)
    h, ha = counter.bandwidth, counter.action_bandwidth
    lo, hi = np.asarray(counter.obs_low), np.asarray(counter.obs_high)
    alo, ahi = np.asarray(counter.action_low), np.asarray(counter.action_high)

    def factor(q: np.ndarray, keys: np.ndarray) -> np.ndarray:
        out = np.empty((q.shape[0], keys.shape[0]))
        for i in range(0, q.shape[0], 8):
            d2 = ((q[i : i + 8, None, :] - keys[None]) ** 2).sum(-1)
            out[i : i + 8] = np.exp(-0.5 * d2)
        return out

    out = []
    for kind, s, a in queries:
        qs = ((np.asarray(s, np.float64) - lo) / (hi - lo) - 0.5) / h
        qa = ((np.asarray(a, np.float64) - alo) / (ahi - alo) - 0.5) / ha
        if kind == "pairs":
            both = np.concatenate([keys_s, keys_a], -1)
            out.append(factor(np.concatenate([qs, qa], -1), both) @ w)
        else:
            out.append(((factor(qs, keys_s) * w) @ factor(qa, keys_a).T).reshape(-1))
    return np.concatenate(out)


def timed(fn, *args) -> tuple[float, float]:
    """``(wall, cpu)`` seconds of one blocking call (cpu: this process, all threads)."""
    t0, c0 = time.perf_counter(), time.process_time()
    fn(*args).block_until_ready()
    return time.perf_counter() - t0, time.process_time() - c0


def matmul_peak(n: int = 2048, tries: int = 5) -> tuple[float, float]:
    """Best float32 GFLOP/s of a jitted ``n x n`` matmul: ``(wall, cpu)``."""
    rng = np.random.default_rng(0)
    a = jnp.asarray(rng.standard_normal((n, n)), jnp.float32)
    b = jnp.asarray(rng.standard_normal((n, n)), jnp.float32)
    mm = jax.jit(jnp.matmul)
    mm(a, b).block_until_ready()
    ts = np.array([timed(mm, a, b) for _ in range(tries)])
    return 2.0 * n**3 / ts[:, 0].min() / 1e9, 2.0 * n**3 / ts[:, 1].min() / 1e9


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--capacity", type=int, default=2**15)
    p.add_argument("--obs-dim", type=int, default=24)
    p.add_argument("--action-dim", type=int, default=6)
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--candidates", type=int, default=64)
    p.add_argument("--updates", type=int, default=2)
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--brute-reps", type=int, default=3, help="repeats of the slow brute force")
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

    def step_queries(pairs, grid):
        def run(t):
            out = []
            for i in range(u):
                out.append(pairs(t, obs[i], act[i]))
                out.append(grid(t, nxt[i], cand[i]).reshape(-1))
            out.append(grid(t, s0, beh).reshape(-1))
            return jnp.concatenate(out)

        return jax.jit(run)

    fast = step_queries(counter.pairs, counter.grid)
    dense = step_queries(
        lambda t, s, a: dense_pairs(counter, t, s, a), lambda t, s, a: dense_grid(counter, t, s, a)
    )
    queries = []
    for i in range(u):
        queries += [("pairs", obs[i], act[i]), ("grid", nxt[i], cand[i])]
    queries.append(("grid", s0, beh))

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

    ref = reference_f64(counter, table, queries)
    answers = {"fast": fast(table), "dense": dense(table), "brute": brute(table)}

    def rel_err(a) -> float:
        return float(np.max(np.abs(np.asarray(a, np.float64) - ref) / np.maximum(ref, 1e-30)))

    errs = {name: rel_err(a) for name, a in answers.items()}
    same = bool(np.allclose(answers["fast"], ref, rtol=1e-4, atol=0))

    times: dict[str, list[tuple[float, float]]] = {"fast": [], "dense": [], "brute": []}
    peaks = []
    for r in range(args.reps):  # interleaved so that load changes hit every method alike
        peaks.append(matmul_peak())
        times["fast"].append(timed(fast, table))
        times["dense"].append(timed(dense, table))
        if r < args.brute_reps:
            times["brute"].append(timed(brute, table))
    peaks.append(matmul_peak())
    med = {name: float(np.median([w for w, _ in ts])) for name, ts in times.items()}
    med_cpu = {name: float(np.median([c for _, c in ts])) for name, ts in times.items()}
    t_fast, t_dense, t_brute = med["fast"], med["dense"], med["brute"]
    peak, peak_cpu = max(p[0] for p in peaks), max(p[1] for p in peaks)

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
            "keops_max_rel_err_f64": rel_err(a_keops),
        }
        print(f"keops : {t_keops * 1e3:8.2f} ms/env-step (CPU), max rel err vs float64 "
              f"{keops['keops_max_rel_err_f64']:.2e}")  # fmt: skip
    n_pairs = int(qs.shape[0])
    flops = 2.0 * args.capacity * (u * (b * (ds + da) + b * ds + k * da + b * k) + ds + k * da + k)
    gflops = flops / t_fast / 1e9
    gflops_cpu = flops / med_cpu["fast"] / 1e9
    print(f"queries per env step: {n_pairs} (s, a) pairs on a {args.capacity}-entry table")
    print(f"matmul peak (2048^2 float32, best of {5 * len(peaks)}): {peak:.1f} GFLOP/s wall, "
          f"{peak_cpu:.1f} GFLOP/s per CPU second")  # fmt: skip
    for name, t in med.items():
        rate = flops / t / 1e9
        print(
            f"{name:6s}: {t * 1e3:8.2f} ms/env-step ({med_cpu[name] * 1e3:8.2f} CPU ms), "
            f"{rate:6.1f} GFLOP/s, max rel err vs float64 {errs[name]:.2e}"
        )
    frac, frac_cpu = gflops / peak, gflops_cpu / peak_cpu
    print(
        f"fast: {frac:.1%} of matmul peak ({frac_cpu:.1%} in CPU time), "
        f"{t_dense / t_fast:.1f}x the previous path, {t_brute / t_fast:.1f}x the brute force"
    )
    # What bounds it: with the matmuls at peak and the elementwise passes as measured,
    # the step could not take less than matmul_at_peak + elementwise.
    split = kernel_split(lambda: fast(table).block_until_ready())
    share = split["elementwise_ms"] / (split["elementwise_ms"] + split["matmul_ms"])
    elementwise_ms = share * med_cpu["fast"] * 1e3
    floor_ms = flops / peak_cpu / 1e6 + elementwise_ms
    bound = flops / (floor_ms / 1e3) / 1e9 / peak_cpu
    print(
        f"profile: matmul kernels {1 - share:.0%} of the kernel time, elementwise (exp, "
        f"products, distances) {share:.0%} = {elementwise_ms:.1f} CPU ms; with the matmuls "
        f"at peak the step takes >= {floor_ms:.1f} ms: at most {bound:.0%} of peak"
    )
    print(
        json.dumps(
            {
                "benchmark": "counts",
                "capacity": args.capacity,
                "obs_dim": ds,
                "action_dim": da,
                "pairs_per_step": n_pairs,
                "reps": args.reps,
                "fast_ms": t_fast * 1e3,
                "dense_ms_before": t_dense * 1e3,
                "brute_jax_ms": t_brute * 1e3,
                "speedup_vs_before": t_dense / t_fast,
                "speedup": t_brute / t_fast,
                "fast_gflops": gflops,
                "matmul_peak_gflops": float(peak),
                "fraction_of_peak": float(frac),
                "target_fraction_of_peak": 0.5,
                "meets_target": bool(frac >= 0.5),
                "fast_cpu_ms": med_cpu["fast"] * 1e3,
                "dense_cpu_ms_before": med_cpu["dense"] * 1e3,
                "brute_jax_cpu_ms": med_cpu["brute"] * 1e3,
                "speedup_vs_before_cpu": med_cpu["dense"] / med_cpu["fast"],
                "matmul_peak_gflops_cpu": float(peak_cpu),
                "fraction_of_peak_cpu": float(frac_cpu),
                "max_rel_err_f64": errs["fast"],
                "dense_max_rel_err_f64": errs["dense"],
                "brute_max_rel_err_f64": errs["brute"],
                "allclose_f64": same,
                "elementwise_share_of_kernel_time": share,
                "elementwise_cpu_ms": elementwise_ms,
                "fraction_of_peak_bound_matmuls_at_peak": bound,
                **keops,
            }
        )
    )


if __name__ == "__main__":
    main()
