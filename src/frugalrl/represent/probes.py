"""Probe training: many (subset, seed) MLP probes in one vmapped, jitted program.

A probe is an MLP trained with Adam on a subset of the training split for the *same number
of updates* whatever the subset size n (App. 4.A). Each step uses a batch of
``min(n, batch_size)`` examples: the whole subset when ``n <= batch_size``, otherwise
positions drawn uniformly (with replacement) from the probe's own subset.

Probes are grouped by the static batch width of their program: ``batch_size`` for every
``n >= batch_size``, and for smaller n the next power of two (rows past n masked out of the
loss), so a few compiled programs serve any grid of sizes. All probes of
a group train in one ``jax.vmap`` of a ``lax.scan`` over steps; the group is cut into
chunks of at most ``max_parallel`` probes, the last chunk padded (by repeating a probe,
whose result is discarded) so every chunk of a group has one shape and the jitted program
compiles once per group shape. Each chunk is one call of the jitted program. Inside the
random-batch group (``b == batch_size``) the subset size n is a per-probe traced value and
index arrays are padded to N, so the compiled shape does not depend on the grid of sizes;
the bucketed full-batch groups pad each subset to the bucket width.

Losses (natural units): classification -> "nll" (cross-entropy, nats) and "error" (0-1);
regression -> "nll" (Gaussian NLL with a *fixed unit variance* in standardised target
units, summed over target dims: ``0.5 * sum_d (log 2 pi + r_d^2)``) and "mse" (squared
error averaged over target dims, standardised units). Regression probes train on the NLL,
which is equivalent to training on the squared error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from frugalrl.core.errors import InputError
from frugalrl.core.networks import ACTIVATIONS, MLPParams, mlp_apply, mlp_init
from frugalrl.represent.data import ProbeData

ProbeParams = MLPParams
"""MLP parameters; from :func:`train_probes` every leaf has a leading probe axis."""

_LOG_2PI = math.log(2 * math.pi)


@dataclass(frozen=True)
class ProbeConfig:
    """Probe architecture and training (App. 4.A; defaults follow the reprieve code)."""

    hidden: tuple[int, ...] = (512, 512)
    """Hidden layer widths of the MLP probe (2 x 512 ReLU)."""
    activation: str = "relu"
    """Hidden activation, a key of ``frugalrl.core.networks.ACTIVATIONS``."""
    learning_rate: float = 1e-4
    """Adam learning rate."""
    steps: int = 4000
    """Number of Adam updates, the same at every subset size n (App. 4.A)."""
    batch_size: int = 256
    """Minibatch size; the effective batch is ``min(n, batch_size)``."""
    small_batches: bool = True
    """Use the whole subset as the batch when ``n <= batch_size`` (small-n probes cost
    less). ``False`` is reprieve's schedule: ``batch_size`` examples drawn with
    replacement at every n, whatever its size."""
    max_parallel: int = 64
    """Most probes trained (and evaluated) in one vmapped chunk; bounds memory."""
    eval_batch_size: int = 4096
    """Examples per evaluation batch."""

    def __post_init__(self) -> None:
        for name in ("steps", "batch_size", "max_parallel", "eval_batch_size"):
            value = getattr(self, name)
            if not isinstance(value, int | np.integer) or value < 1:
                raise InputError(f"config.{name}: must be a positive integer, got {value!r}")
        if any(not isinstance(h, int | np.integer) or h < 1 for h in self.hidden):
            raise InputError(f"config.hidden: widths must be positive integers, got {self.hidden}")
        if self.activation not in ACTIVATIONS:
            raise InputError(
                f"config.activation: must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}"
            )
        if not (self.learning_rate > 0 and math.isfinite(self.learning_rate)):
            raise InputError(f"config.learning_rate: must be positive, got {self.learning_rate}")


DEFAULT_PROBE_CONFIG = ProbeConfig()
"""The App. 4.A / reprieve probe: 2 x 512 ReLU, Adam 1e-4, 4000 steps, batch 256."""


def metric_names(task: str) -> tuple[str, str]:
    """The metrics reported for ``task``: ("nll", "error") or ("nll", "mse")."""
    return ("nll", "error") if task == "classification" else ("nll", "mse")


def _example_losses(out: jax.Array, y: jax.Array, task: str) -> dict[str, jax.Array]:
    """Per-example losses of network outputs ``out`` (B, K) against labels ``y``."""
    if task == "classification":
        logp = jax.nn.log_softmax(out, axis=-1)
        nll = -jnp.take_along_axis(logp, y[:, None], axis=-1)[:, 0]
        error = (jnp.argmax(out, axis=-1) != y).astype(out.dtype)
        return {"nll": nll, "error": error}
    sq = (out - y) ** 2
    return {"nll": 0.5 * jnp.sum(sq + _LOG_2PI, axis=-1), "mse": jnp.mean(sq, axis=-1)}


def _static(config: ProbeConfig) -> ProbeConfig:
    """The config with fields that do not change the training program normalised, so
    configs differing only in chunking or evaluation batch share compiled programs."""
    return replace(config, batch_size=1, max_parallel=1, eval_batch_size=1)


def _sizes(data: ProbeData, config: ProbeConfig) -> tuple[int, ...]:
    return (int(data.x_train.shape[1]), *(int(h) for h in config.hidden), data.out_dim)


def _init(key: jax.Array, sizes: tuple[int, ...], config: ProbeConfig):
    """Split a probe key into (initial params, Adam state, minibatch key)."""
    init_key, batch_key = jax.random.split(key)
    params = mlp_init(init_key, sizes)
    opt_state = optax.adam(config.learning_rate).init(params)
    return params, opt_state, batch_key


def _adam_step(params, opt_state, xb, yb, task: str, config: ProbeConfig, mask=None):
    def loss_fn(p):
        nll = _example_losses(mlp_apply(p, xb, config.activation), yb, task)["nll"]
        if mask is None:
            return jnp.mean(nll)
        # Padded rows of a bucketed full batch carry zero weight.
        return jnp.sum(jnp.where(mask, nll, 0.0)) / jnp.sum(mask)

    loss, grads = jax.value_and_grad(loss_fn)(params)
    updates, opt_state = optax.adam(config.learning_rate).update(grads, opt_state, params)
    return optax.apply_updates(params, updates), opt_state, loss


def _train_one(key, idx, n, x, y, *, sizes, task, config, batch):
    """Train one probe on ``x[idx[:n]]`` (idx padded beyond n).

    ``batch`` is the group's static batch width. A probe whose whole subset is its batch
    (``n <= batch`` with small batches, or ``n == batch``) uses the first ``batch`` rows of
    ``idx`` with rows past ``n`` masked out; otherwise it draws ``batch`` positions.
    """
    params, opt_state, batch_key = _init(key, sizes, config)
    full = jnp.arange(batch)
    whole = (n <= batch) if config.small_batches else (n == batch)
    mask = jnp.where(whole, full < n, True)

    def step(carry, t):
        params, opt_state = carry
        drawn = jax.random.randint(jax.random.fold_in(batch_key, t), (batch,), 0, n)
        rows = idx[jnp.where(whole, full, drawn)]
        params, opt_state, _ = _adam_step(params, opt_state, x[rows], y[rows], task, config, mask)
        return (params, opt_state), None

    (params, _), _ = jax.lax.scan(step, (params, opt_state), jnp.arange(config.steps))
    return params


@partial(jax.jit, static_argnames=("sizes", "task", "config", "batch"))
def _train_chunk(keys, idx, ns, x, y, *, sizes, task, config, batch):
    fn = partial(_train_one, sizes=sizes, task=task, config=config, batch=batch)
    return jax.vmap(fn, in_axes=(0, 0, 0, None, None))(keys, idx, ns, x, y)


def _group_width(n: int, config: ProbeConfig) -> int:
    """Static batch width of the compiled program that trains a size-``n`` probe.

    Full-batch probes are bucketed to the next power of two (rows past n masked), so a
    handful of programs serve every grid of sizes -- refinement rounds and prequential
    blocks included -- instead of one compile per distinct small n.
    """
    if not config.small_batches or n >= config.batch_size:
        return config.batch_size
    return min(1 << (int(n) - 1).bit_length(), config.batch_size)


def _typed_keys(keys: jax.Array) -> jax.Array:
    keys = jnp.asarray(keys) if not isinstance(keys, jax.Array) else keys
    if not jnp.issubdtype(keys.dtype, jax.dtypes.prng_key):
        keys = jax.random.wrap_key_data(keys)
    return keys


def _check_subset(i: int, s: Any, n_train: int) -> np.ndarray:
    arr = np.asarray(s)
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
        raise InputError(f"subsets[{i}]: must be a non-empty 1-D integer array")
    if arr.min() < 0 or arr.max() >= n_train:
        raise InputError(f"subsets[{i}]: indices must lie in [0, {n_train})")
    return arr.astype(np.int32)


def train_probes(
    data: ProbeData,
    subsets: Sequence[np.ndarray],
    keys: jax.Array,
    config: ProbeConfig,
    progress: Callable[[int], None] | None = None,
) -> ProbeParams:
    """Train one probe per (subset, key) pair, all in vmapped chunks (App. 4.A).

    Args:
      data: probe data; probes train on ``data.x_train[subset]``.
      subsets: P index arrays into the training split (typically without repeats).
      keys: P PRNG keys (typed keys or raw ``(P, 2)`` uint32); each is split into the
        initialisation key and the minibatch key, so a probe's result depends only on its
        own subset and key, never on how probes are grouped or chunked.
      config: probe configuration.
      progress: called with the number of probes finished after each chunk.

    Returns:
      Stacked MLP parameters, leading axis = probe, in the order of ``subsets``.
    """
    keys = _typed_keys(keys)
    if keys.ndim != 1 or keys.shape[0] != len(subsets):
        raise InputError(f"keys: expected {len(subsets)} keys, got shape {keys.shape}")
    if len(subsets) == 0:
        raise InputError("subsets: no probes to train")
    subs = [_check_subset(i, s, data.n_train) for i, s in enumerate(subsets)]
    sizes = _sizes(data, config)
    x, y = jnp.asarray(data.x_train), jnp.asarray(data.y_train)
    batches = np.array([_group_width(s.size, config) for s in subs])
    results: list[tuple[np.ndarray, ProbeParams]] = []
    for b in np.unique(batches):
        members = np.flatnonzero(batches == b)
        # The batch_size group pads indices to N so its compiled shape is independent of
        # the grid of sizes; bucketed full-batch groups (n <= b) need exactly b indices.
        width = data.n_train if b == config.batch_size else int(b)
        chunk = min(config.max_parallel, members.size)
        for start in range(0, members.size, chunk):
            real = members[start : start + chunk]
            padded = np.concatenate([real, np.repeat(real[-1:], chunk - real.size)])
            idx = np.zeros((chunk, width), np.int32)
            for row, i in enumerate(padded):
                idx[row, : subs[i].size] = subs[i]
            ns = np.array([subs[i].size for i in padded], np.int32)
            params = _train_chunk(
                keys[padded],
                jnp.asarray(idx),
                jnp.asarray(ns),
                x,
                y,
                sizes=sizes,
                task=data.task,
                config=_static(config),
                batch=int(b),
            )
            results.append((real, jax.tree.map(lambda a, k=real.size: a[:k], params)))
            if progress is not None:
                progress(int(real.size))
    order = np.argsort(np.concatenate([r for r, _ in results]))
    stacked = jax.tree.map(lambda *leaves: jnp.concatenate(leaves)[order], *[p for _, p in results])
    return stacked


@partial(jax.jit, static_argnames=("sizes", "task", "config"))
def _train_single_step(params, opt_state, xb, yb, *, sizes, task, config):
    del sizes
    params, opt_state, _ = _adam_step(params, opt_state, xb, yb, task, config)
    return params, opt_state


def train_probe(data: ProbeData, subset: np.ndarray, key: jax.Array, config: ProbeConfig):
    """Train a single probe with a plain Python loop over steps (reference for the vmap).

    Same algorithm and key use as :func:`train_probes`: ``init_key, batch_key =
    split(key)``; at step t the batch is the whole subset if ``n <= batch_size``, else
    ``subset[randint(fold_in(batch_key, t), (batch_size,), 0, n)]``.

    Returns:
      MLP parameters of the one probe (no leading probe axis).
    """
    sub = _check_subset(0, subset, data.n_train)
    key = _typed_keys(key)
    sizes = _sizes(data, config)
    params, opt_state, batch_key = _init(key, sizes, config)
    x, y = jnp.asarray(data.x_train), jnp.asarray(data.y_train)
    n, static = sub.size, _static(config)
    for t in range(config.steps):
        if n == config.batch_size or (n < config.batch_size and config.small_batches):
            rows = sub
        else:
            draw = jax.random.randint(jax.random.fold_in(batch_key, t), (config.batch_size,), 0, n)
            rows = sub[np.asarray(draw)]
        params, opt_state = _train_single_step(
            params, opt_state, x[rows], y[rows], sizes=sizes, task=data.task, config=static
        )
    return params


@partial(jax.jit, static_argnames=("task", "activation"))
def _eval_chunk(params, xb, yb, *, task, activation):
    def one(p):
        return _example_losses(mlp_apply(p, xb, activation), yb, task)

    return jax.lax.map(one, params)


def per_example_losses(
    params_stacked: ProbeParams,
    x: np.ndarray,
    y: np.ndarray,
    task: str,
    num_classes: int | None,
    config: ProbeConfig,
) -> dict[str, np.ndarray]:
    """Per-example validation losses of each stacked probe.

    Probes are evaluated one after another (``lax.map``) within chunks of
    ``config.max_parallel``, on example batches of ``config.eval_batch_size``; the last
    chunk and batch are padded so each shape compiles once.

    Args:
      params_stacked: parameters with a leading probe axis (from :func:`train_probes`).
      x: (M, D) features (standardised like the training split).
      y: (M,) class indices or (M, T) standardised targets.
      task: "classification" or "regression".
      num_classes: number of classes (classification); checked against the probe output.
      config: probe configuration (activation, chunk and batch sizes).

    Returns:
      ``{metric: (P, M) float32 array}`` with the metrics of :func:`metric_names`.
    """
    leaves = jax.tree.leaves(params_stacked)
    n_probes = int(leaves[0].shape[0])
    out_dim = int(params_stacked[-1]["b"].shape[-1])
    if task == "classification" and num_classes is not None and out_dim != num_classes:
        raise InputError(f"num_classes: {num_classes} differs from the probe output {out_dim}")
    m = int(np.shape(x)[0])
    if m == 0 or int(np.shape(y)[0]) != m:
        raise InputError(f"y: expected {m} labels for {m} examples, got {np.shape(y)[0]}")
    chunk = min(config.max_parallel, n_probes)
    batch = min(config.eval_batch_size, m)
    n_chunks = -(-n_probes // chunk)
    n_batches = -(-m // batch)
    pad_p = n_chunks * chunk - n_probes
    pad_m = n_batches * batch - m
    params = jax.tree.map(
        lambda a: jnp.concatenate([a, jnp.repeat(a[-1:], pad_p, 0)]), params_stacked
    )
    xs = np.concatenate(
        [np.asarray(x, np.float32), np.zeros((pad_m, *np.shape(x)[1:]), np.float32)]
    )
    y_arr = np.asarray(y)
    ys = np.concatenate([y_arr, np.zeros((pad_m, *y_arr.shape[1:]), y_arr.dtype)])
    out = {
        k: np.zeros((n_chunks * chunk, n_batches * batch), np.float32) for k in metric_names(task)
    }
    for c in range(n_chunks):
        p = jax.tree.map(lambda a, c=c: a[c * chunk : (c + 1) * chunk], params)
        for j in range(n_batches):
            sl = slice(j * batch, (j + 1) * batch)
            res = _eval_chunk(
                p, jnp.asarray(xs[sl]), jnp.asarray(ys[sl]), task=task, activation=config.activation
            )
            for k, v in res.items():
                out[k][c * chunk : (c + 1) * chunk, sl] = np.asarray(v)
    return {k: v[:n_probes, :m] for k, v in out.items()}
