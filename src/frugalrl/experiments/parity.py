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

import math
from dataclasses import dataclass
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.experiments._common import (
    aggregate_curves,
    curve_measures,
    paired,
    per_seed_measure,
    plot_curves,
    probe_config,
    unanimous_decision,
)
from frugalrl.represent.curves import LossDataCurve, loss_data_curve
from frugalrl.represent.data import prepare_probe_data
from frugalrl.represent.measures import esc, mdl, sdl, va
from frugalrl.runner.evidence import compare, decide
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics

REPRESENTATIONS = ("noisy_label", "raw_bits")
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


def binary_entropy(p: float) -> float:
    """``H(p)`` in nats: the loss floor of the noisy-label representation."""
    if p <= 0.0 or p >= 1.0:
        return 0.0
    return float(-p * math.log(p) - (1 - p) * math.log(1 - p))


def parity_data(
    bits: int, n: int, noise: float, seed: int, weight: int | None = None
) -> dict[str, np.ndarray]:
    """Draw ``n`` examples of the §4.3.1 task.

    Args:
      bits: input dimension ``d``.
      n: number of examples.
      noise: flip probability ``alpha`` of the noisy label.
      seed: seed of ``s``, the inputs and the noise.
      weight: number of ones of ``s`` (random positions); ``None``: uniform nonzero ``s``.

    Returns:
      ``{"s": (d,), "x": (n, d), "y": (n,), "z": (n,)}`` int32 arrays with
      ``y = <x, s> mod 2`` and ``z = y xor e``, ``e ~ Bernoulli(noise)``; ``s`` is nonzero.
    """
    if bits < 1:
        raise InputError(f"bits: must be at least 1, got {bits}")
    if weight is not None and not 1 <= weight <= bits:
        raise InputError(f"weight: must be in [1, {bits}], got {weight}")
    k_s, k_x, k_e = jax.random.split(jax.random.key(seed), 3)
    if weight is None:
        code = jax.random.randint(k_s, (), 1, 2**bits)  # uniform over nonzero s
        s = (code >> jnp.arange(bits)) & 1
    else:
        s = (jax.random.permutation(k_s, bits) < weight).astype(jnp.int32)
    x = jax.random.bernoulli(k_x, 0.5, (n, bits)).astype(jnp.int32)
    y = (x @ s) % 2
    e = jax.random.bernoulli(k_e, noise, (n,)).astype(jnp.int32)
    return {
        "s": np.asarray(s, np.int32),
        "x": np.asarray(x, np.int32),
        "y": np.asarray(y, np.int32),
        "z": np.asarray(y ^ e, np.int32),
    }


def features(data: dict[str, np.ndarray], representation: str) -> np.ndarray:
    """The features of one representation: ``z`` as a 1-D float column, or the raw bits."""
    if representation == "noisy_label":
        return data["z"].astype(np.float32)[:, None]
    if representation == "raw_bits":
        return data["x"].astype(np.float32)
    raise InputError(f"representation: must be one of {REPRESENTATIONS}, got {representation!r}")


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
    feats = features(data, rep)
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
    curves = aggregate_curves(metrics, REPRESENTATIONS)
    missing = [r for r in REPRESENTATIONS if r not in curves]
    if missing:
        return [
            Claim(
                id="incomplete",
                statement=f"§4.3.1 needs both representations; no finished cells for {missing}.",
                reproduced=False,
            )
        ]
    noisy, raw = curves["noisy_label"], curves["raw_bits"]
    sizes = noisy.sizes
    n_small, n_large = int(config.small_n), int(sizes[-1])
    u = noisy.uniform_cost

    def at(c: LossDataCurve, n: int) -> tuple[float, float]:
        return va(sizes, c.mean("nll"), n), mdl(sizes, c.mean("nll"), n, u)

    out: list[Claim] = []
    for cid, n, winner, loser in (
        ("small-n-prefers-noisy-label", n_small, noisy, raw),
        ("large-n-prefers-raw-bits", n_large, raw, noisy),
    ):
        va_w, mdl_w = at(winner, n)
        va_l, mdl_l = at(loser, n)
        name_w = "noisy_label" if winner is noisy else "raw_bits"
        name_l = "raw_bits" if winner is noisy else "noisy_label"
        parts = [
            compare(
                f"{kind.lower()}_{name_l}_minus_{name_w}",
                *paired(
                    per_seed_measure(metrics, name_l, kind, n),
                    per_seed_measure(metrics, name_w, kind, n),
                ),
            )
            for kind in ("VA", "MDL")
        ]
        decisive, why, intervals = decide(parts)
        out.append(
            Claim(
                id=cid,
                statement=(
                    f"§4.3.1: at n={n} both VA (validation NLL) and MDL rank {name_w} above "
                    f"{name_l} (d={config.bits}, alpha={config.noise})."
                ),
                reproduced=bool(va_w < va_l and mdl_w < mdl_l),
                evidence={
                    "n": n,
                    "seeds_noisy_label": float(noisy.losses["nll"].shape[1]),
                    "seeds_raw_bits": float(raw.losses["nll"].shape[1]),
                    f"va_{name_w}": va_w,
                    f"va_{name_l}": va_l,
                    f"mdl_{name_w}": mdl_w,
                    f"mdl_{name_l}": mdl_l,
                    **intervals,
                },
                decisive=decisive,
                why=why,
                thesis=(
                    "§4.3.1, a theoretical example (no numbers): the noisy label wins at small n, "
                    "raw bits at large n"
                ),
            )
        )
    floor = binary_entropy(config.noise)
    below = [e for e in config.eps if e < floor]
    evidence: dict[str, float] = {"noisy_label_floor_nats": floor, "n": n_large}
    ok = bool(below)
    for e in below:
        for name, c in (("noisy_label", noisy), ("raw_bits", raw)):
            s_val, s_lb = sdl(sizes, c.mean("nll"), e, n_large, u)
            e_val, e_lb = esc(sizes, c.mean("nll"), e, n_large)
            evidence[f"sdl_eps{e:g}_{name}"] = s_val
            evidence[f"sdl_eps{e:g}_{name}_lower_bound"] = float(s_lb)
            evidence[f"esc_eps{e:g}_{name}"] = e_val
            evidence[f"esc_eps{e:g}_{name}_lower_bound"] = float(e_lb)
            want_lb = name == "noisy_label"
            ok = ok and s_lb == want_lb and e_lb == want_lb
    decisive, why = unanimous_decision(_per_seed_bounds_as_claimed(metrics, below, n_large), ok)
    out.append(
        Claim(
            id="sdl-esc-lower-bound-below-floor",
            statement=(
                f"§4.3.1/§4.4: with eps below the noisy-label floor H(alpha)={floor:.3f} nats "
                f"(eps={', '.join(f'{e:g}' for e in below) or 'none configured'}), SDL and eSC at "
                f"n={n_large} report lower bounds ('> x') for noisy_label and finite values for "
                "raw_bits."
            ),
            reproduced=ok,
            evidence=evidence,
            decisive=decisive,
            why=why,
            thesis="§4.3.1/§4.4: with eps below the floor, SDL and eSC report '> x' lower bounds",
        )
    )
    return out


def _per_seed_bounds_as_claimed(
    metrics: dict[str, Metrics], below: list[float], n: int
) -> list[bool]:
    """Per seed: lower bounds for the noisy label and values for raw bits, on its own curves."""
    seeds = sorted({int(c.rsplit("-seed", 1)[1]) for c in metrics if "-seed" in c})
    verdicts = []
    for s in seeds:
        ok = bool(below)
        for name in REPRESENTATIONS:
            m = metrics.get(f"{name}-seed{s}")
            if m is None:
                ok = False
                continue
            sizes, nll = np.asarray(m["sizes"], np.int64), np.asarray(m["nll_mean"], np.float64)
            for e in below:
                want = name == "noisy_label"
                s_lb = sdl(sizes, nll, e, n, m["uniform_cost"])[1]
                e_lb = esc(sizes, nll, e, n)[1]
                ok = ok and s_lb == want and e_lb == want
        verdicts.append(ok)
    return verdicts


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
