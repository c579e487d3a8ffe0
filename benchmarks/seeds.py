"""N seeds of SAC / TD3 in one process: vmapped over seeds vs run one after another.

Every agent's update is a pure function of ``(state, batch, key)``
(``frugalrl.agents.<name>.learner.update_step``), so ``jax.vmap`` turns ``N``
independent learners into one program: one act call and one update call per env step
for all seeds, instead of ``N`` of each. Both variants run the same online loop on ``N``
HalfCheetah-v5 envs (1 update per env step, a replay buffer per seed, 2x256 networks,
batch 256): per step, act, step each env, add to each replay, sample each replay, update.
Only the act and update calls differ. After ``--warmup`` random steps and a few untimed
learning steps (compilation), ``--steps`` learning steps are timed ``--repeats`` times;
the figure is the median total env-steps/s over all seeds.

The last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import importlib
import json
import time
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.agents import get_agent
from frugalrl.core.replay import ReplayBuffer
from frugalrl.core.types import Transition
from frugalrl.envs import env_spec, make_env

ENV = "HalfCheetah-v5"


class Seeds:
    """``n`` learners of one agent, their envs and replays, stepped in lock step."""

    def __init__(self, name: str, n: int, warmup: int, capacity: int) -> None:
        self.agent = get_agent(name)
        self.learner = importlib.import_module(f"frugalrl.agents.{name}.learner")
        self.config = self.agent.presets["default"]
        self.envs = [make_env(ENV) for _ in range(n)]
        self.spec = env_spec(self.envs[0])
        self.states = [self.agent.init(jax.random.PRNGKey(i), self.spec, self.config)
                       for i in range(n)]  # fmt: skip
        self.replays = [ReplayBuffer.for_spec(self.spec, capacity) for _ in range(n)]
        self.obs = [np.asarray(e.reset(seed=i)[0], np.float32) for i, e in enumerate(self.envs)]
        self.key = jax.random.PRNGKey(1234)
        rng = np.random.default_rng(0)
        for _ in range(warmup):
            self._env_step([rng.uniform(-1, 1, self.spec.action_dim) for _ in range(n)])
        update_step = self.learner.update_step
        self.v_update = jax.jit(jax.vmap(update_step))
        self.v_act = jax.jit(jax.vmap(lambda s, o, k: self.learner.act(s, o, k, False)))
        self.stacked = jax.tree.map(lambda *xs: jnp.stack(xs), *self.states)

    def _env_step(self, actions: list[Any]) -> None:
        for i, (env, a) in enumerate(zip(self.envs, actions, strict=True)):
            a = np.asarray(a, np.float32)
            nxt, r, term, trunc, _ = env.step(a)
            self.replays[i].add(self.obs[i], a, float(r), nxt, float(term), float(trunc))
            self.obs[i] = np.asarray(env.reset()[0] if term or trunc else nxt, np.float32)

    def _batches(self, keys: jax.Array) -> list[Transition]:
        b = self.config.batch_size
        return [r.sample(k, b) for r, k in zip(self.replays, keys, strict=True)]

    def step_sequential(self) -> None:
        """One env step of every seed, each learner called on its own."""
        self.key, k_act, k_batch, k_upd = jax.random.split(self.key, 4)
        n = len(self.envs)
        act_keys, upd_keys = jax.random.split(k_act, n), jax.random.split(k_upd, n)
        acts = [self.agent.act(s, o, k, False)
                for s, o, k in zip(self.states, self.obs, act_keys, strict=True)]  # fmt: skip
        self._env_step([np.asarray(a) for a in acts])
        batches = self._batches(jax.random.split(k_batch, n))
        self.states = [self.agent.update(s, b, k)[0]
                       for s, b, k in zip(self.states, batches, upd_keys, strict=True)]  # fmt: skip
        jax.block_until_ready(self.states)

    def step_vmapped(self) -> None:
        """One env step of every seed: one act call and one update call for all seeds."""
        self.key, k_act, k_batch, k_upd = jax.random.split(self.key, 4)
        n = len(self.envs)
        acts = np.asarray(self.v_act(self.stacked, jnp.asarray(np.stack(self.obs)),
                                     jax.random.split(k_act, n)))  # fmt: skip
        self._env_step(list(acts))
        batches = self._batches(jax.random.split(k_batch, n))
        batch = jax.tree.map(lambda *xs: jnp.stack(xs), *batches)
        self.stacked, _ = self.v_update(self.stacked, batch, jax.random.split(k_upd, n))
        jax.block_until_ready(self.stacked)


def steps_per_s(name: str, n: int, mode: str, args: argparse.Namespace) -> float:
    runs = Seeds(name, n, args.warmup, args.warmup + (args.repeats + 1) * args.steps + 10)
    step = runs.step_vmapped if mode == "vmapped" else runs.step_sequential
    for _ in range(5):
        step()  # compile
    rates = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        for _ in range(args.steps):
            step()
        rates.append(n * args.steps / (time.perf_counter() - t))
    return float(np.median(rates))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", default="sac,td3")
    parser.add_argument("--seeds", default="1,4,8", help="comma-separated N values")
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--warmup", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    out: dict[str, Any] = {"env": ENV}
    for name in args.agents.split(","):
        for n in (int(x) for x in args.seeds.split(",")):
            seq = steps_per_s(name, n, "sequential", args)
            vm = steps_per_s(name, n, "vmapped", args)
            print(f"{name} N={n}: sequential {seq:7.1f}  vmapped {vm:7.1f} env-steps/s "
                  f"(x{vm / seq:.2f})")  # fmt: skip
            out[f"{name}_n{n}_sequential_steps_per_s"] = round(seq, 1)
            out[f"{name}_n{n}_vmapped_steps_per_s"] = round(vm, 1)
            out[f"{name}_n{n}_vmap_speedup"] = round(vm / seq, 3)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
