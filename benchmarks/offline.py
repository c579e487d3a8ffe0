"""Benchmark: offline-RL gradient steps/s (BC, SARSA FQE, rev-KL policy step) vs PyTorch.

The paper network size (App. 7.C): 2x1024 ReLU MLPs, Adam 1e-4, batch 512, on Hopper's
shapes (obs 11, act 3) and a random dataset of ``--data`` transitions. frugalrl runs its
real jitted phases (:func:`frugalrl.offline.drivers.bc_phase`, ``sarsa_phase``,
``improve_phase``: ``lax.scan`` over ``n`` steps, minibatch sampling included); the
baseline is a plain PyTorch loop of the same networks, losses and batch on CPU:

- BC: ``-mean log pi(a|s)`` of the truncated normal on [-1, 1] (mu = tanh, log-sigma
  squashed to (-5, 0)), exact log-density;
- FQE: SARSA target ``r + gamma (1 - d) Q'(s', a')`` from a target network, MSE, soft
  target update tau 0.005 every 2 steps;
- rev-KL (eq. 7.4): 10 reparameterised samples per state through the inverse CDF, loss
  ``mean[-Q(s, a) + alpha (log pi(a|s) - log beta(a|s))]``.

Both are timed after an untimed warm-up (compilation, allocator); the same invocation
runs both, interleaved run by run (best of ``--repeats``), so that a busy machine slows
both alike. PyTorch is not a frugalrl dependency; install it for this benchmark only:

    pip install torch==2.13.0
    python benchmarks/offline.py [--steps 50] [--data 100000] [--skip-torch]

The last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import time
from collections.abc import Callable
from typing import Any

import jax
import numpy as np

from frugalrl.offline.bc import adam, new_state, policy_init
from frugalrl.offline.dataset import make_dataset
from frugalrl.offline.drivers import (
    bc_phase,
    device_data,
    improve_phase,
    improve_strength,
    make_config,
    sarsa_phase,
    step_config,
)
from frugalrl.offline.fqe import q_init

OBS, ACT = 11, 3  # Hopper-v5


def random_dataset(n: int, seed: int = 0) -> Any:
    """``n`` random transitions of Hopper's shapes in 1000-step episodes."""
    rng = np.random.default_rng(seed)
    tout = np.zeros(n, bool)
    tout[999::1000] = True
    return make_dataset(
        rng.normal(size=(n, OBS)).astype(np.float32),
        rng.uniform(-1, 1, (n, ACT)).astype(np.float32),
        rng.normal(size=n).astype(np.float32),
        np.zeros(n, bool),
        tout,
        next_observations=rng.normal(size=(n, OBS)).astype(np.float32),
    )


def jax_runners(n_data: int, steps: int) -> dict[str, Callable[[], None]]:
    """frugalrl's jitted phases: one call runs ``steps`` BC, SARSA FQE or rev-KL steps."""
    cfg = make_config("onestep-revkl", preset="paper")
    data = device_data(random_dataset(n_data))
    key = jax.random.PRNGKey(0)
    opt = adam(cfg.lr)
    beta = new_state(policy_init(key, OBS, ACT, cfg.policy), opt)
    q = new_state(q_init(key, OBS, ACT, cfg.q), opt, target=True)
    pi = new_state(policy_init(jax.random.PRNGKey(1), OBS, ACT, cfg.policy), opt)
    plain, improve = step_config(cfg, improves=False), step_config(cfg)
    runs = {
        "bc": lambda k, st: bc_phase(st, data, k, plain, steps),
        "fqe": lambda k, st: sarsa_phase(st, data, k, plain, steps),
        "revkl": lambda k, st: improve_phase(
            st, data, k, q.params, beta.params, improve_strength(cfg), improve, steps
        ),
    }
    starts: dict[str, Any] = {"bc": beta, "fqe": q, "revkl": pi}
    counter = {"r": 0}

    def runner(name: str) -> Callable[[], None]:
        def go() -> None:
            counter["r"] += 1
            st, info = runs[name](jax.random.fold_in(key, counter["r"]), starts[name])
            jax.block_until_ready((st, info))
            starts[name] = st

        go()  # compile
        return go

    return {name: runner(name) for name in runs}


def torch_runners(n_data: int, steps: int) -> dict[str, Callable[[], None]]:
    """The same three updates as a plain PyTorch (CPU) loop (one call: ``steps`` steps)."""
    import torch
    from torch import nn

    torch.manual_seed(0)
    torch.set_num_threads(os.cpu_count() or 1)
    ds = random_dataset(n_data)
    obs, act = torch.from_numpy(ds.observations), torch.from_numpy(ds.actions)
    rew, nxt = torch.from_numpy(ds.rewards), torch.from_numpy(ds.next_observations)
    next_act = torch.from_numpy(ds.next_actions()[0])
    term = torch.from_numpy(ds.terminals.astype(np.float32))
    batch, lr, gamma, tau, alpha, n_samples = 512, 1e-4, 0.99, 0.005, 1.0, 10

    def mlp(inp: int, out: int) -> nn.Module:
        return nn.Sequential(nn.Linear(inp, 1024), nn.ReLU(), nn.Linear(1024, 1024), nn.ReLU(),
                             nn.Linear(1024, out))  # fmt: skip

    def head(net: nn.Module, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        o = net(s)
        mu = torch.tanh(o[..., :ACT])
        log_std = -5.0 + 2.5 * (torch.tanh(o[..., ACT:]) + 1.0)
        return mu, log_std

    def log_z(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        lb, la = torch.special.log_ndtr(b), torch.special.log_ndtr(a)
        return lb + torch.log1p(-torch.exp(la - lb).clamp(max=1 - 1e-7))

    def log_prob(net: nn.Module, s: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        return log_prob_of(*head(net, s), x)

    def log_prob_of(mu: torch.Tensor, log_std: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        std = log_std.exp()  # (B, d) broadcast against samples (n, B, d)
        z = (x - mu) / std
        lz = log_z((-1 - mu) / std, (1 - mu) / std)
        return (-0.5 * z**2 - 0.5 * np.log(2 * np.pi) - log_std - lz).sum(-1)

    def sample(mu: torch.Tensor, log_std: torch.Tensor, n: int) -> torch.Tensor:
        std = log_std.exp()
        ca, cb = torch.special.ndtr((-1 - mu) / std), torch.special.ndtr((1 - mu) / std)
        u = torch.rand((n, *mu.shape))
        p = (ca + u * (cb - ca)).clamp(1e-6, 1 - 1e-6)
        return (mu + std * torch.special.ndtri(p)).clamp(-1.0, 1.0)

    beta_net, pi_net = mlp(OBS, 2 * ACT), mlp(OBS, 2 * ACT)
    q_net, q_targ = mlp(OBS + ACT, 1), mlp(OBS + ACT, 1)
    q_targ.load_state_dict(q_net.state_dict())
    opts = {
        "bc": torch.optim.Adam(beta_net.parameters(), lr=lr),
        "fqe": torch.optim.Adam(q_net.parameters(), lr=lr),
        "revkl": torch.optim.Adam(pi_net.parameters(), lr=lr),
    }
    counter = {"fqe": 0}

    def bc_step() -> None:
        i = torch.randint(0, n_data, (batch,))
        loss = -log_prob(beta_net, obs[i], act[i]).mean()
        opts["bc"].zero_grad(set_to_none=True)
        loss.backward()
        opts["bc"].step()

    def fqe_step() -> None:
        i = torch.randint(0, n_data, (batch,))
        with torch.no_grad():
            nq = q_targ(torch.cat([nxt[i], next_act[i]], -1))[..., 0]
            y = rew[i] + gamma * (1 - term[i]) * nq
        q = q_net(torch.cat([obs[i], act[i]], -1))[..., 0]
        loss = ((q - y) ** 2).mean()
        opts["fqe"].zero_grad(set_to_none=True)
        loss.backward()
        opts["fqe"].step()
        counter["fqe"] += 1
        if counter["fqe"] % 2 == 0:
            with torch.no_grad():
                for pt, p in zip(q_targ.parameters(), q_net.parameters(), strict=True):
                    pt.lerp_(p, tau)

    def revkl_step() -> None:
        i = torch.randint(0, n_data, (batch,))
        s = obs[i]
        mu, log_std = head(pi_net, s)  # the policy runs once per state, as in frugalrl
        a = sample(mu, log_std, n_samples)  # (n, B, act)
        s_rep = s.expand(n_samples, *s.shape)
        q = q_frozen(torch.cat([s_rep, a], -1))[..., 0]
        lp, lb = log_prob_of(mu, log_std, a), log_prob_of(*head(beta_frozen, s), a)
        loss = (-q + alpha * (lp - lb)).mean()
        opts["revkl"].zero_grad(set_to_none=True)
        loss.backward()
        opts["revkl"].step()

    # rev-KL differentiates through Q and beta_hat but updates only pi (as frugalrl does)
    q_frozen, beta_frozen = copy.deepcopy(q_net), copy.deepcopy(beta_net)
    for p in list(q_frozen.parameters()) + list(beta_frozen.parameters()):
        p.requires_grad_(False)

    def runner(step: Callable[[], None]) -> Callable[[], None]:
        def go() -> None:
            for _ in range(steps):
                step()

        for _ in range(3):  # warm-up
            step()
        return go

    return {"bc": runner(bc_step), "fqe": runner(fqe_step), "revkl": runner(revkl_step)}


def best_steps_per_s(
    sides: dict[str, dict[str, Callable[[], None]]], steps: int, repeats: int
) -> dict[str, dict[str, float]]:
    """Best-of-``repeats`` steps/s, the sides interleaved so both see the same machine load."""
    best = {side: dict.fromkeys(runs, float("inf")) for side, runs in sides.items()}
    for _ in range(repeats):
        for name in ("bc", "fqe", "revkl"):
            for side, runs in sides.items():
                t0 = time.perf_counter()
                runs[name]()
                best[side][name] = min(best[side][name], time.perf_counter() - t0)
    return {side: {k: steps / t for k, t in times.items()} for side, times in best.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=50, help="timed gradient steps per run")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs (best is kept)")
    parser.add_argument("--data", type=int, default=100_000, help="dataset transitions")
    parser.add_argument("--skip-torch", action="store_true")
    args = parser.parse_args()
    sides = {"frugalrl": jax_runners(args.data, args.steps)}
    result: dict[str, Any] = {
        "benchmark": "offline",
        "network": "2x1024",
        "batch": 512,
        "steps_per_run": args.steps,
        "repeats": args.repeats,
        "cpus": os.cpu_count(),
        "load_avg_1m": os.getloadavg()[0],
        "jax_backend": jax.default_backend(),
    }
    if not args.skip_torch:
        import torch

        result["torch_version"] = torch.__version__
        sides["torch"] = torch_runners(args.data, args.steps)
    rates = best_steps_per_s(sides, args.steps, args.repeats)
    result["frugalrl_steps_per_s"] = rates["frugalrl"]
    print("frugalrl:", {k: round(v, 1) for k, v in rates["frugalrl"].items()})
    if "torch" in rates:
        result["torch_steps_per_s"] = rates["torch"]
        print("pytorch:", {k: round(v, 1) for k, v in rates["torch"].items()})
        result["ratio"] = {k: rates["frugalrl"][k] / rates["torch"][k] for k in rates["torch"]}
        result["target_ratio"] = 3.0
    print(json.dumps(result))


if __name__ == "__main__":
    main()
