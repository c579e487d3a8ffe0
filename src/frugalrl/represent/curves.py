"""Loss-data curves (thesis §4.2, App. 4.A) and recursive εSC refinement (§4.4.2).

A loss-data curve is the validation loss of a probe trained on n examples, for n on a
grid, averaged over seeds. Each seed is a probe initialisation *and* a random subset of n
training examples drawn without replacement (a prefix of a random permutation).

Keys: from one root key, the probe for size n and seed index s uses
``k = fold_in(fold_in(root, n), s)``, then ``subset_key, probe_key = split(k)``. Keys
depend on the size *value* n (not its position on the grid) and never on chunking, so a
size that appears on two grids (e.g. in :func:`refine_esc`) gets identical results.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from frugalrl.core.errors import InputError
from frugalrl.core.progress import interactive
from frugalrl.represent.data import ProbeData, Task
from frugalrl.represent.probes import (
    DEFAULT_PROBE_CONFIG,
    ProbeConfig,
    per_example_losses,
    train_probes,
)


@dataclass(frozen=True)
class LossDataCurve:
    """Validation loss as a function of training-set size, per seed (§4.2)."""

    name: str
    """Name of the representation."""
    sizes: np.ndarray
    """(K,) int64 training-set sizes n, strictly increasing."""
    losses: dict[str, np.ndarray]
    """Metric -> (K, S) validation loss per size and seed ("nll" and "error" or "mse")."""
    task: Task
    """"classification" or "regression"."""
    num_classes: int | None
    """Number of classes (classification only)."""
    uniform_cost: float
    """Per-example nats of the first MDL block (:meth:`ProbeData.uniform_cost`)."""

    def mean(self, metric: str = "nll") -> np.ndarray:
        """(K,) mean over seeds of ``metric``."""
        if metric not in self.losses:
            raise InputError(f"metric: must be one of {sorted(self.losses)}, got {metric!r}")
        return self.losses[metric].mean(axis=1)


def default_sizes(n_train: int, num: int = 10, smallest: int = 10) -> np.ndarray:
    """Log-uniform grid of ``num`` integer sizes from ``smallest`` to ``n_train`` (App. 4.A).

    Sizes are rounded and de-duplicated, so a short range can give fewer than ``num``; the
    grid always ends at ``n_train`` (``smallest`` is clipped to ``n_train``).

    Returns:
      (K,) int64, strictly increasing, ``K <= num``.
    """
    if int(n_train) < 1:
        raise InputError(f"n_train: must be at least 1, got {n_train}")
    if int(num) < 1:
        raise InputError(f"num: must be at least 1, got {num}")
    if int(smallest) < 1:
        raise InputError(f"smallest: must be at least 1, got {smallest}")
    lo = min(int(smallest), int(n_train))
    if num == 1 or lo == n_train:
        return np.array([int(n_train)], np.int64)
    grid = np.round(np.geomspace(lo, int(n_train), int(num))).astype(np.int64)
    grid[-1] = int(n_train)
    return np.unique(grid)


def check_sizes(sizes: Sequence[int] | np.ndarray, n_train: int, name: str = "sizes") -> np.ndarray:
    """Validate a grid of sizes: integers, strictly increasing, in [1, n_train]."""
    arr = np.asarray(sizes)
    if arr.ndim != 1 or arr.size == 0:
        raise InputError(f"{name}: expected a non-empty 1-D sequence of sizes")
    if not (np.issubdtype(arr.dtype, np.integer) or np.all(arr == np.round(arr))):
        raise InputError(f"{name}: sizes must be integers, got {arr.tolist()}")
    arr = arr.astype(np.int64)
    if arr.min() < 1:
        raise InputError(f"{name}: sizes must be at least 1, got {int(arr.min())}")
    if arr.max() > n_train:
        raise InputError(f"{name}: size {int(arr.max())} exceeds the {n_train} training examples")
    if np.any(np.diff(arr) <= 0):
        raise InputError(f"{name}: must be strictly increasing, got {arr.tolist()}")
    return arr


def probe_keys(root: jax.Array, sizes: np.ndarray, seeds: int) -> tuple[jax.Array, jax.Array]:
    """(subset_keys, probe_keys), each (K * S,) in row-major (size, seed) order."""

    def one(n, s):
        return jax.random.split(jax.random.fold_in(jax.random.fold_in(root, n), s))

    ns = jnp.repeat(jnp.asarray(sizes, jnp.uint32), seeds)
    ss = jnp.tile(jnp.arange(seeds, dtype=jnp.uint32), len(sizes))
    pairs = jax.vmap(one)(ns, ss)
    return pairs[:, 0], pairs[:, 1]


@partial(jax.jit, static_argnames=("n_train",))
def _permutations(keys: jax.Array, n_train: int) -> jax.Array:
    return jax.vmap(lambda k: jax.random.permutation(k, n_train))(keys)


def _root(key: jax.Array | None, seed: int) -> jax.Array:
    if key is None:
        return jax.random.key(seed)
    if not jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        return jax.random.wrap_key_data(key)
    return key


def loss_data_curve(
    data: ProbeData,
    *,
    name: str = "representation",
    sizes: Sequence[int] | np.ndarray | None = None,
    seeds: int = 5,
    config: ProbeConfig = DEFAULT_PROBE_CONFIG,
    key: jax.Array | None = None,
    seed: int = 0,
    progress: bool = True,
) -> LossDataCurve:
    """Estimate the loss-data curve L(A_phi, n) of one representation (§4.2, App. 4.A).

    For every size n and seed s a probe trains on n training examples drawn without
    replacement, then is scored on the whole validation split; all probes train in
    vmapped chunks (:func:`train_probes`).

    Args:
      data: probe data from :func:`prepare_probe_data`.
      name: representation name stored on the curve.
      sizes: strictly increasing sizes in [1, N]; default :func:`default_sizes` (N).
      seeds: number of seeds S per size.
      config: probe configuration.
      key: root PRNG key; default ``jax.random.key(seed)``.
      seed: seed of the root key when ``key`` is None.
      progress: show a progress bar over probe chunks on stderr (default) while a
        terminal or notebook is watching (a pipe, a log file or a test gets none);
        ``False``: no bar.

    Returns:
      A :class:`LossDataCurve` with (K, S) mean validation losses per metric.
    """
    grid = default_sizes(data.n_train) if sizes is None else check_sizes(sizes, data.n_train)
    if isinstance(seeds, bool) or not isinstance(seeds, int | np.integer) or seeds < 1:
        raise InputError(f"seeds: must be a positive integer, got {seeds!r}")
    seeds = int(seeds)
    subset_keys, keys = probe_keys(_root(key, seed), grid, seeds)
    perms = np.asarray(_permutations(subset_keys, data.n_train))
    subsets = [perms[i, :n] for i, n in enumerate(np.repeat(grid, seeds))]
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    # on stderr, and only where someone watches: stdout stays the caller's, and a
    # script's log gets no bar (on by default)
    shown = bool(progress) and interactive()
    console = Console(stderr=True)
    with Progress(*columns, console=console, disable=not shown) as bar:
        task_id = bar.add_task(f"{name}: probes", total=len(subsets))
        params = train_probes(
            data, subsets, keys, config, progress=lambda k: bar.advance(task_id, k)
        )
    per_ex = per_example_losses(params, data.x_val, data.y_val, data.task, data.num_classes, config)
    losses = {
        k: v.astype(np.float64).mean(axis=1).reshape(len(grid), seeds) for k, v in per_ex.items()
    }
    return LossDataCurve(
        name=name,
        sizes=grid,
        losses=losses,
        task=data.task,
        num_classes=data.num_classes,
        uniform_cost=data.uniform_cost(),
    )


def refine_esc(
    data: ProbeData,
    curve: LossDataCurve,
    eps: float,
    *,
    metric: str = "nll",
    precision: int = 1,
    points: int = 10,
    config: ProbeConfig = DEFAULT_PROBE_CONFIG,
    key: jax.Array | None = None,
    seed: int = 0,
    max_rounds: int = 3,
    progress: bool = True,
) -> tuple[int, bool]:
    """Refine εSC (eq. 4.12) by recursive grid search (§4.4.2, App. 4.A.2).

    Finds the first grid interval (n_lo, n_hi] where the mean curve goes from above ``eps``
    to at most ``eps``, trains ``points`` log-spaced sizes strictly inside it (same config
    and seed count as ``curve``; pass the curve's ``key``/``seed`` so shared sizes match),
    narrows to the first new crossing, and repeats for at most ``max_rounds`` rounds or
    until ``n_hi - n_lo <= precision``.

    Args:
      data: the probe data the curve was computed on.
      curve: a loss-data curve of ``data``.
      eps: loss tolerance ε.
      metric: the loss used ("nll", or "error" / "mse").
      precision: stop once the bracket is at most this wide.
      points: sizes trained per round.
      config: probe configuration (should be the curve's).
      key, seed: root key as in :func:`loss_data_curve`.
      max_rounds: most refinement rounds (0 = the grid estimate).
      progress: show a progress bar for each round, as :func:`loss_data_curve` does
        (default); ``False``: no bar.

    Returns:
      ``(n, False)``: the smallest size measured with mean loss <= eps (after refinement;
      when the first grid size already reaches eps it is returned unrefined), or
      ``(largest n of the curve, True)`` meaning εSC > n when the curve never reaches eps.
    """
    if not np.isfinite(eps):
        raise InputError(f"eps: must be finite, got {eps}")
    for arg, value, least in (
        ("precision", precision, 1),
        ("points", points, 1),
        ("max_rounds", max_rounds, 0),
    ):
        if not isinstance(value, int | np.integer) or value < least:
            raise InputError(f"{arg}: must be an integer >= {least}, got {value!r}")
    means = curve.mean(metric)
    sizes = check_sizes(curve.sizes, data.n_train, name="curve.sizes")
    below = np.flatnonzero(means <= eps)
    if below.size == 0:
        return int(sizes[-1]), True
    first = int(below[0])
    if first == 0:
        return int(sizes[0]), False
    n_lo, n_hi = int(sizes[first - 1]), int(sizes[first])
    seeds = int(curve.losses[metric].shape[1])
    for _ in range(int(max_rounds)):
        if n_hi - n_lo <= precision:
            break
        inner = np.unique(np.round(np.geomspace(n_lo, n_hi, int(points) + 2)).astype(np.int64))
        inner = inner[(inner > n_lo) & (inner < n_hi)]
        if inner.size == 0:
            break
        sub = loss_data_curve(
            data,
            name=curve.name,
            sizes=inner,
            seeds=seeds,
            config=config,
            key=key,
            seed=seed,
            progress=progress,
        )
        sub_means = sub.mean(metric)
        hit = np.flatnonzero(sub_means <= eps)
        if hit.size == 0:
            n_lo = int(inner[-1])
        else:
            j = int(hit[0])
            n_hi = int(inner[j])
            if j > 0:
                n_lo = int(inner[j - 1])
    return n_hi, False
