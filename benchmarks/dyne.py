"""Benchmark: DynE model training samples/s, PixelStack frames/s, DynE-TD3 vs TD3 env-steps/s.

Four measurements on PointMass (thesis ch. 5), medians over ``--repeats``:

1. Low-d DynE (2x400 SELU MLPs, batch 128): training samples/s of the update
   :func:`frugalrl.dyne.train_dyne` runs (its loss, Adam, one ``lax.scan``), compiled once
   and then timed (``train_dyne`` itself compiles inside every call).
2. Pixel DynE (:func:`frugalrl.dyne.train_pixel_model`, SA-DynE on 64x64 PointMass frames,
   the ``quick`` preset or ``--paper-model``): samples/s of one training run, the median
   over its chunks after the first (which includes compilation), timed by the progress
   callback.
3. Rendering: env steps/s of ``PixelStack(PointMass, 64, 4)`` against the bare env (the
   ratio is the cost of rendering). Needs EGL (``MUJOCO_GL=egl``, the default set by
   :mod:`frugalrl.dyne.pixels`); without it the pixel model trains on synthetic frames and
   the render figures are ``null``.
4. DynE-TD3 (:func:`frugalrl.dyne.train_dyne_td3`) against TD3 (frugalrl's training loop),
   both the ``quick`` DynE-TD3 preset (64-64 networks, batch 100) with one update per
   env step: env-steps/s from the difference of runs of ``S1 < S2`` steps,
   ``(S2 - S1) / (t(S2) - t(S1))``, after an untimed run that compiles (the replay buffer
   is ``S1`` long so every run has the same shapes). Skipped when ``frugalrl.dyne.td3`` is
   absent.

    python benchmarks/dyne.py [--quick] [--repeats 3] [--paper-model]

The default run takes about two minutes on two CPU cores, ``--quick`` about twenty
seconds. The last line printed is one JSON object with the headline figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import statistics
import time
from collections.abc import Callable
from typing import Any

import jax
import numpy as np
from gymnasium.wrappers import TimeLimit

import frugalrl.dyne.pixels  # noqa: F401  (sets MUJOCO_GL=egl before mujoco is imported)
from frugalrl.dyne import (
    DecoderConfig,
    DynEConfig,
    collect_random_windows,
    train_decoder,
    train_dyne,
)
from frugalrl.dyne.model import _train_scan, _whiten_dataset, _whitened, init_dyne_params
from frugalrl.dyne.pixel_model import PIXEL_PRESETS, train_pixel_model
from frugalrl.dyne.pixels import PixelStack, PixelWindowDataset, collect_pixel_windows
from frugalrl.envs.pointmass import PointMassEnv

SIZES = {
    # name: (lowd steps, pixel chunk, pixel chunks, render steps, td3 S1, S2, warmup)
    "quick": (100, 3, 3, 200, 200, 500, 100),
    "default": (400, 5, 6, 500, 400, 1400, 200),
}


def median_time(fn: Callable[[], Any], repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def lowd_samples_per_s(data: Any, steps: int, repeats: int) -> float:
    """Training samples/s of the low-d DynE model (2x400 SELU, batch 128).

    :func:`frugalrl.dyne.train_dyne`'s own jitted scan (its loss, Adam, uniform
    minibatches), compiled once and then timed without the host-side whitening.
    """
    cfg = DynEConfig(steps=steps)
    batch_all = _whitened(_whiten_dataset(data), data)
    params = init_dyne_params(jax.random.key(0), data.state_dim, data.action_dim, data.k, cfg)
    jax.block_until_ready(_train_scan(params, batch_all, jax.random.key(1), cfg))  # compile
    elapsed = median_time(lambda: _train_scan(params, batch_all, jax.random.key(2), cfg), repeats)
    return cfg.batch_size * steps / elapsed


def pixel_data(num_steps: int) -> tuple[PixelWindowDataset, bool]:
    """PointMass frame windows (rendered), or synthetic frames when rendering fails."""
    try:
        env = PixelStack(TimeLimit(PointMassEnv(render_mode="rgb_array"), 100), 64, 4)
        return collect_pixel_windows(env, num_steps=num_steps, k=4, seed=0), True
    except RuntimeError:
        rng = np.random.default_rng(0)
        n = max(num_steps - 3, 1)
        obs = rng.integers(0, 256, (n, 64, 64, 12), dtype=np.uint8)
        tgt = rng.integers(0, 256, (n, 64, 64, 6), dtype=np.uint8)
        acts = rng.uniform(-1, 1, (n, 4, 2)).astype(np.float32)
        return PixelWindowDataset.from_arrays(obs, acts, tgt, -np.ones(2), np.ones(2)), False


def pixel_samples_per_s(data: PixelWindowDataset, chunk: int, chunks: int, paper: bool) -> float:
    """SA-DynE training samples/s: median over the chunks after the first (which compiles)."""
    cfg = PIXEL_PRESETS["paper" if paper else "quick"]
    cfg = dataclasses.replace(cfg, steps=chunk * chunks)
    stamps: list[float] = []
    train_pixel_model(
        data,
        jax.random.key(0),
        cfg,
        log_every=chunk,
        progress=lambda step, info: stamps.append(time.perf_counter()),
    )
    return cfg.batch_size * chunk / statistics.median(np.diff(stamps).tolist())


def env_steps_per_s(env: Any, steps: int, repeats: int) -> float:
    """Random-action env steps/s (resets included when episodes end)."""
    rng = np.random.default_rng(0)

    def run() -> None:
        env.reset(seed=0)
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            if term or trunc:
                env.reset()

    return steps / median_time(run, repeats)


def td3_rates(s1: int, s2: int, warmup: int, repeats: int) -> dict[str, float] | None:
    """Env-steps/s of DynE-TD3 and TD3 on PointMass, or ``None`` without frugalrl.dyne.td3."""
    if importlib.util.find_spec("frugalrl.dyne.td3") is None:
        return None
    from frugalrl.agents import get_agent
    from frugalrl.dyne.td3 import DYNE_TD3_PRESETS, train_dyne_td3
    from frugalrl.envs import env_spec, make_env
    from frugalrl.loop.learner import AgentLearner
    from frugalrl.loop.online import OnlineLoop
    from frugalrl.loop.run_config import run_config

    windows = collect_random_windows(TimeLimit(PointMassEnv(), 100), num_steps=2000, k=4)
    model, _ = train_dyne(windows, jax.random.key(0), DynEConfig(hidden=(64, 64), steps=100))
    embedding, _ = train_decoder(
        model, windows, jax.random.key(1), DecoderConfig(hidden=(64, 64), steps=100)
    )
    # buffer smaller than every run: the same array shapes in every run, so the jitted
    # updates compile once (in the untimed first call) and runs differ only in length
    cfg = dataclasses.replace(DYNE_TD3_PRESETS["quick"], warmup_steps=warmup, buffer_size=s1)

    def dyne(steps: int) -> Callable[[], Any]:
        env = TimeLimit(PointMassEnv(), 100)
        return lambda: train_dyne_td3(env, embedding, 0, cfg, steps)[0]

    agent = get_agent("td3")
    env_id = "frugalrl/PointMass-v0"

    def td3(steps: int) -> Callable[[], Any]:
        def run() -> Any:
            run_cfg = run_config(agent, cfg, "quick", env_id, steps, 0, steps, 1)
            env, eval_env = make_env(env_id), make_env(env_id)
            learner = AgentLearner(agent, cfg)
            loop = OnlineLoop(learner, env_spec(env), env, eval_env, run_cfg, None, 0)
            for _ in range(steps):
                loop.step()
            return loop.state

        return run

    out = {}
    for name, make in (("dyne_td3", dyne), ("td3", td3)):
        jax.block_until_ready(make(s1)())  # compile
        t1, t2 = median_time(make(s1), repeats), median_time(make(s2), repeats)
        out[name] = (s2 - s1) / max(t2 - t1, 1e-9)
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the benchmark; prints lines of results and, last, one JSON object."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a ~20 s run")
    parser.add_argument("--repeats", type=int, default=None, help="repeats per figure")
    parser.add_argument("--paper-model", action="store_true", help="App. 5.B pixel model size")
    parser.add_argument("--skip-td3", action="store_true", help="skip DynE-TD3 vs TD3")
    args = parser.parse_args(argv)
    scale = "quick" if args.quick else "default"
    repeats = args.repeats or (1 if args.quick else 3)
    lowd_steps, chunk, chunks, render_steps, t1, t2, warmup = SIZES[scale]
    result: dict[str, Any] = {"scale": scale, "repeats": repeats, "device": str(jax.devices()[0])}

    clock = time.perf_counter()
    seconds: dict[str, float] = {}

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        seconds[name] = round(now - clock, 1)
        clock = now

    windows = collect_random_windows(TimeLimit(PointMassEnv(), 100), num_steps=2000, k=4)
    result["dyne_lowd_samples_per_s"] = lowd_samples_per_s(windows, lowd_steps, repeats)
    print(f"low-d DynE training: {result['dyne_lowd_samples_per_s']:.0f} samples/s")

    lap("lowd")
    data, rendered = pixel_data(300 if args.quick else 600)
    result["pixel_frames"] = "pointmass" if rendered else "synthetic (no EGL)"
    result["pixel_model"] = "paper" if args.paper_model else "quick"
    result["pixel_model_samples_per_s"] = pixel_samples_per_s(data, chunk, chunks, args.paper_model)
    print(
        f"pixel SA-DynE ({result['pixel_model']} preset, 64x64, {result['pixel_frames']}): "
        f"{result['pixel_model_samples_per_s']:.0f} samples/s"
    )

    lap("pixel_model")
    result["render_frames_per_s"] = result["render_overhead_ratio"] = None
    if rendered:
        raw = env_steps_per_s(TimeLimit(PointMassEnv(), 100), render_steps, repeats)
        env = PixelStack(TimeLimit(PointMassEnv(render_mode="rgb_array"), 100), 64, 4)
        pix = env_steps_per_s(env, render_steps, repeats)
        result["render_frames_per_s"] = pix
        result["raw_env_steps_per_s"] = raw
        result["render_overhead_ratio"] = raw / pix
        print(
            f"PixelStack(PointMass): {pix:.0f} frames/s; bare env {raw:.0f} steps/s "
            f"(x{raw / pix:.1f})"
        )

    lap("render")
    td3 = None if args.skip_td3 else td3_rates(t1, t2, warmup, repeats)
    result["dyne_td3_steps_per_s"] = td3["dyne_td3"] if td3 else None
    result["td3_steps_per_s"] = td3["td3"] if td3 else None
    result["dyne_td3_vs_td3_ratio"] = td3["dyne_td3"] / td3["td3"] if td3 else None
    if td3:
        print(
            f"DynE-TD3 {td3['dyne_td3']:.0f} env-steps/s vs TD3 {td3['td3']:.0f} "
            f"(ratio {td3['dyne_td3'] / td3['td3']:.2f})"
        )
    lap("td3")
    result["section_seconds"] = seconds
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
