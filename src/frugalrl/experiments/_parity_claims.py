"""Claims of the §4.3.1 parity experiment, on the loss-data curves averaged over seeds."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from frugalrl.experiments._common import (
    aggregate_curves,
    paired,
    per_seed_measure,
    unanimous_decision,
)
from frugalrl.represent.curves import LossDataCurve
from frugalrl.represent.measures import esc, mdl, sdl, va
from frugalrl.represent.parity_task import PARITY_REPRESENTATIONS as REPRESENTATIONS
from frugalrl.represent.parity_task import binary_entropy
from frugalrl.runner.evidence import compare, decide
from frugalrl.runner.experiment import Claim, Metrics

if TYPE_CHECKING:
    from frugalrl.experiments.parity import ParityConfig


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
