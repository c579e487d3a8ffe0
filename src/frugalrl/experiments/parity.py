"""The parity example of thesis §4.3.1: the VA / MDL ranking of two representations flips with n.

Task: ``y = <x, s> mod 2`` for ``x`` uniform on ``{0,1}^d`` and a fixed random nonzero
``s``. Representations: ``noisy_label``, the 1-D feature ``z = y xor e`` with
``e ~ Bernoulli(alpha)`` (loss floor ``H(alpha)`` nats, reached with a handful of examples),
and ``raw_bits``, ``x`` itself (zero loss in the limit, but an MLP probe only learns parity
once it has seen most of the ``2^d`` inputs -- the thesis's Gaussian-elimination argument
needs ``n > d``; a gradient-trained MLP needs far more, so ``d`` is small here).

Each cell is one (representation, seed); the seed fixes ``s``, the data and the noise (the
same for both representations) and the probes' initialisations and subsets. Measures are
read off the loss-data curve averaged over seeds (the thesis's 8 seeds per size); for VA
and MDL that equals the average of the per-seed measures.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.experiments import _parity_claims
from frugalrl.experiments._common import aggregate_curves, curve_measures, plot_curves, probe_config
from frugalrl.represent.curves import loss_data_curve
from frugalrl.represent.data import prepare_probe_data
from frugalrl.represent.parity_task import (
    PARITY_REPRESENTATIONS,
    parity_data,
    parity_features,
)
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

__all__ = [
    "EXPERIMENT",
    "REPRESENTATIONS",
    "ParityConfig",
    "cells",
    "claims",
    "make_config",
    "plots",
    "run_cell",
]

REPRESENTATIONS = PARITY_REPRESENTATIONS
"""The two representations of §4.3.1."""


@dataclass(frozen=True)
class ParityConfig:
    """Settings of the §4.3.1 parity experiment."""

    seeds: int
    """Number of seeds; each draws its own ``s``, data, noise, probe inits and subsets."""
    bits: int
    """Input dimension ``d``: ``2^d`` distinct inputs. Kept small (6 quick, 8 paper) so an
    MLP probe, which must see most inputs to learn parity, learns it within the grid."""
    weight: int | None
    """Number of ones in ``s`` (at seeded random positions); ``None`` draws ``s`` uniformly
    among nonzero vectors. A uniform ``s`` has weight 1 with probability ``d / (2^d - 1)``
    (10% at d=6), which makes ``y`` a copy of one input bit -- a linear task that raw bits
    learn from a few examples -- so both scales use the full parity (weight ``d``)."""
    noise: float
    """Flip probability ``alpha`` of the noisy-label representation (floor ``H(alpha)``)."""
    n_train: int
    """Training pool size: the largest evaluation-set size n."""
    n_val: int
    """Validation examples (fresh draws) used to estimate the population loss."""
    sizes: tuple[int, ...]
    """Evaluation-set sizes n of the loss-data curve, log-uniform, ending at ``n_train``."""
    small_n: int
    """The "small n" of the claims, a grid point after the first (at the first, the left-edge
    MDL is ``n_1 log 2`` for both representations by construction)."""
    probe_seeds: int
    """Probes per size within one cell (the cells' seeds are the thesis's seeds)."""
    hidden: tuple[int, ...]
    """Probe hidden widths (App. 4.A: 2 x 512 ReLU)."""
    learning_rate: float
    """Probe Adam learning rate (App. 4.A: 1e-4)."""
    steps: int
    """Probe updates, the same at every n (App. 4.A: 4000)."""
    batch_size: int
    """Probe minibatch size (effective ``min(n, batch_size)``)."""
    eps: tuple[float, ...]
    """Loss tolerances for SDL and eSC (nats); 0.1 is below the noisy-label floor H(0.1)=0.325."""


def make_config(scale: str) -> ParityConfig:
    """The ``quick`` (CPU minutes), ``standard`` (about an hour) or ``paper`` configuration.

    Quick departs from App. 4.A to fit 2 CPU cores in a few minutes: d=6 (64 inputs), a
    2x256 probe (not 2x512), Adam lr 1e-3 (not 1e-4) with 1000 steps (not 4000),
    128-example batches, sizes up to 4096, 3 seeds (not 8).
    Standard uses the App. 4.A probe (2x512, Adam 1e-4, 4000 steps, batch 256) and d=8
    (256 inputs), with 5 seeds (not 8) and sizes up to 2^14 (not 2^15): raw bits have seen
    every input many times over by 2^14, so the large-n end of the curve is already at
    its floor, and 5 seeds give per-seed measures for a bootstrap interval.
    Paper uses the App. 4.A probe (2x512, Adam 1e-4, 4000 steps, batch 256) with 8 seeds
    and d=8 (256 inputs). Both grids are powers of two from 4 and reach far past the point
    where raw bits are learned, so that MDL -- which keeps paying for the early, confidently
    wrong raw-bits predictions -- can be overtaken by the noisy label's ``n H(alpha)``.
    """
    if scale == "quick":
        return ParityConfig(
            seeds=3,
            bits=6,
            weight=6,
            noise=0.1,
            n_train=4096,
            n_val=1000,
            sizes=tuple(2**k for k in range(2, 13)),
            small_n=16,
            probe_seeds=1,
            hidden=(256, 256),
            learning_rate=1e-3,
            steps=1000,
            batch_size=128,
            eps=(0.1, 0.5),
        )
    if scale == "standard":
        return ParityConfig(
            seeds=5,
            bits=8,
            weight=8,
            noise=0.1,
            n_train=16384,
            n_val=4000,
            sizes=tuple(2**k for k in range(2, 15)),
            small_n=16,
            probe_seeds=1,
            hidden=(512, 512),
            learning_rate=1e-4,
            steps=4000,
            batch_size=256,
            eps=(0.1, 0.5),
        )
    if scale == "paper":
        return ParityConfig(
            seeds=8,
            bits=8,
            weight=8,
            noise=0.1,
            n_train=32768,
            n_val=4000,
            sizes=tuple(2**k for k in range(2, 16)),
            small_n=16,
            probe_seeds=1,
            hidden=(512, 512),
            learning_rate=1e-4,
            steps=4000,
            batch_size=256,
            eps=(0.1, 0.5),
        )
    raise InputError(f"scale: must be one of {SCALES}, got {scale!r}")


def cells(config: ParityConfig) -> list[Cell]:
    """One cell per (representation, seed)."""
    return [
        Cell(id=f"{rep}-seed{seed}", params={"representation": rep}, seed=seed)
        for rep in REPRESENTATIONS
        for seed in range(config.seeds)
    ]


def run_cell(config: ParityConfig, cell: Cell, workdir: Path) -> Metrics:
    """Loss-data curve (nll and 0-1 error) and measures of one representation and seed."""
    del workdir
    rep = str(cell.params["representation"])
    data = parity_data(
        config.bits, config.n_train + config.n_val, config.noise, cell.seed, config.weight
    )
    feats = parity_features(data, rep)
    tr, vl = slice(0, config.n_train), slice(config.n_train, None)
    probe_data = prepare_probe_data(
        feats[tr], data["y"][tr], val_features=feats[vl], val_labels=data["y"][vl]
    )
    curve = loss_data_curve(
        probe_data,
        name=rep,
        sizes=np.asarray(config.sizes),
        seeds=config.probe_seeds,
        config=probe_config(config),
        seed=cell.seed,
        progress=False,
    )
    metrics: Metrics = {"representation": rep, "bits": config.bits}
    metrics.update(
        curve_measures(
            curve.sizes,
            curve.mean("nll"),
            curve.mean("error"),
            curve.uniform_cost,
            config.eps,
            config.small_n,
        )
    )
    return metrics


def claims(config: ParityConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """§4.3.1's three claims, on the loss-data curves averaged over seeds."""
    return _parity_claims.claims(config, metrics)


def plots(config: ParityConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """Loss-data curves (NLL and 0-1 error, mean over seeds, log-log) of both representations."""
    curves = aggregate_curves(metrics, REPRESENTATIONS)
    if not curves:
        return []
    return plot_curves(curves, config.eps, Path(outdir), "parity")


EXPERIMENT = Experiment(
    name="parity",
    summary="§4.3.1: noisy-label vs raw-bits parity; the VA/MDL ranking flips with n",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
)
