"""A comparison of representations and its outputs: JSON, a loss-data plot, Table 4.1.

:class:`Comparison` holds one loss-data curve and one list of measures per representation
(built by :func:`frugalrl.represent.evaluate.evaluate_representations`). It renders:

- :meth:`Comparison.to_json`: a plain dict (schema below), strict-JSON ready;
- :meth:`Comparison.plot`: Fig. 4.3-style log-log loss-data curves, mean over seeds with a
  bootstrap band, dashed lines at each ``eps``;
- :meth:`Comparison.markdown_table`: Table 4.1's layout, rows ``n x measure``, one column
  per representation, lower bounds written ``> x``.

JSON schema::

    {"convention": "left"|"right", "whiten": "per_feature"|"global"|"none",
     "representations": [{"name": str,
        "curve": [{"n": int, "loss_mean": float, "loss_ci": [lo, hi], "losses": [per seed]}],
        "measures": [{"measure": "VA"|"MI"|"MDL"|"SDL"|"eSC", "n": int|null,
                      "eps": float|null, "value": float, "lower_bound": bool, "ci": [lo, hi]}]}]}
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.core.io import atomic_write_bytes
from frugalrl.represent.data import Whiten
from frugalrl.represent.measures import Convention, Measure, compute_measures, mean_curve_ci

if TYPE_CHECKING:
    from frugalrl.represent.curves import LossDataCurve


@dataclass(frozen=True)
class Comparison:
    """Loss-data curves and measures of several representations on one task (thesis §4.5)."""

    curves: dict[str, LossDataCurve]  # representation name -> its loss-data curve
    measures: dict[str, list[Measure]]  # representation name -> measures (same order for all)
    eps: list[float]  # loss tolerances used for SDL / eSC
    metric: str = "nll"  # the loss the measures and the plot use
    notes: list[str] = field(default_factory=list)  # caveats, e.g. where eps="auto" came from
    n_boot: int = 1000  # bootstrap resamples for the curve bands (same as the measures')
    ci: float = 0.95  # confidence level of every interval
    seed: int = 0  # numpy seed of the bootstrap
    convention: Convention = "left"  # Riemann sum of MDL/SDL: "left" (App. 4.A's text) or "right"
    whiten: Whiten = "per_feature"  # feature whitening: "per_feature", "global" or "none"

    def curve_band(self, name: str) -> np.ndarray:
        """``(K, 2)`` bootstrap interval of the mean loss of representation ``name``."""
        curve = self.curves[name]
        return mean_curve_ci(
            curve.losses[self.metric], n_boot=self.n_boot, seed=self.seed, ci=self.ci
        )

    def to_json(self) -> dict[str, Any]:
        """The comparison as a plain dict (schema in the module docstring)."""
        return comparison_to_json(self)

    def plot(self, path: str | os.PathLike[str]) -> None:
        """Write the loss-data curves as a PNG to ``path`` (atomic write)."""
        plot_comparison(self, path)

    def markdown_table(self, small_n: int | None = None, large_n: int | None = None) -> str:
        """Table 4.1: VA, MDL, SDL and eSC at ``small_n`` and ``large_n`` per representation.

        Args:
          small_n: a grid size common to all curves; default the smallest measured size.
          large_n: a grid size common to all curves; default the largest measured size.
        """
        return markdown_table(self, small_n, large_n)


def comparison_to_json(comparison: Comparison) -> dict[str, Any]:
    """Convert a :class:`Comparison` to the JSON schema of this module.

    Args:
      comparison: the comparison.

    Returns:
      ``{"convention": ..., "whiten": ..., "representations": [...]}`` with plain Python
      numbers only.
    """
    reps = []
    for name, curve in comparison.curves.items():
        losses = np.asarray(curve.losses[comparison.metric], dtype=np.float64)
        band = comparison.curve_band(name)
        points = [
            {
                "n": int(n),
                "loss_mean": float(losses[k].mean()),
                "loss_ci": [float(band[k, 0]), float(band[k, 1])],
                "losses": [float(v) for v in losses[k]],
            }
            for k, n in enumerate(np.asarray(curve.sizes))
        ]
        measures = [
            {
                "measure": m.measure,
                "n": None if m.n is None else int(m.n),
                "eps": None if m.eps is None else float(m.eps),
                "value": float(m.value),
                "lower_bound": bool(m.lower_bound),
                "ci": [float(m.ci[0]), float(m.ci[1])],
            }
            for m in comparison.measures.get(name, [])
        ]
        reps.append({"name": name, "curve": points, "measures": measures})
    return {
        "convention": comparison.convention,
        "whiten": comparison.whiten,
        "representations": reps,
    }


def plot_comparison(comparison: Comparison, path: str | os.PathLike[str]) -> None:
    """Fig. 4.3: log-log loss-data curves (mean + bootstrap band) and dashed ``eps`` lines.

    Args:
      comparison: the comparison to draw.
      path: PNG file to write (atomically; parent folders are created).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.2), dpi=120)
    FigureCanvasAgg(fig)  # Agg canvas: no display and no global pyplot state
    ax = fig.add_subplot(1, 1, 1)
    colors = [f"C{i % 10}" for i in range(len(comparison.curves))]
    for color, (name, curve) in zip(colors, comparison.curves.items(), strict=True):
        sizes = np.asarray(curve.sizes)
        mean = np.asarray(curve.losses[comparison.metric], dtype=np.float64).mean(axis=1)
        band = comparison.curve_band(name)
        ax.plot(sizes, mean, marker="o", markersize=3, color=color, label=name)
        ax.fill_between(sizes, band[:, 0], band[:, 1], color=color, alpha=0.2, linewidth=0)
    for e in comparison.eps:
        ax.axhline(e, color="0.3", linestyle="--", linewidth=1)
        ax.annotate(
            f"eps={e:.3g}",
            (1.0, e),
            xycoords=("axes fraction", "data"),
            xytext=(-4, 3),
            textcoords="offset points",
            ha="right",
            fontsize=8,
        )
    ax.set_xscale("log")
    ax.set_yscale("log", nonpositive="clip")
    ax.set_xlabel("evaluation set size n")
    ax.set_ylabel(f"validation loss ({comparison.metric})")
    ax.set_title("Loss-data curves")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write_bytes(path, buf.getvalue())


def _fmt(value: float, lower_bound: bool, integer: bool) -> str:
    text = (
        f"{int(round(value))}"
        if integer
        else f"{value:.2f}"
        if abs(value) >= 0.1
        else f"{value:.3g}"
    )
    return f"> {text}" if lower_bound else text


def _measures_at(comparison: Comparison, name: str, n: int) -> list[Measure]:
    have = [m for m in comparison.measures.get(name, []) if m.n == n]
    if have:
        return have
    curve = comparison.curves[name]
    if n not in {int(s) for s in np.asarray(curve.sizes)}:
        raise InputError(
            f"n: {n} is not on the grid of {name!r} ({np.asarray(curve.sizes).tolist()})"
        )
    return compute_measures(
        curve,
        eps=comparison.eps,
        at=[n],
        metric=comparison.metric,
        n_boot=0,
        convention=comparison.convention,
    )


def markdown_table(
    comparison: Comparison, small_n: int | None = None, large_n: int | None = None
) -> str:
    """Render Table 4.1's layout as Markdown.

    Args:
      comparison: the comparison.
      small_n: first block's evaluation-set size; default the smallest size the measures
        were computed at (``at`` of :func:`evaluate_representations`), else the smallest
        grid size common to all curves. Other grid sizes are computed on the fly.
      large_n: second block's size; default the largest such size.

    Returns:
      A Markdown table: a row per ``(n, measure)``, a column per representation; lower bounds
      are written ``> x``. Notes follow the table.
    """
    names = list(comparison.curves)
    if not names:
        raise InputError("comparison: has no representations")
    common = sorted(
        set.intersection(
            *({int(s) for s in np.asarray(c.sizes)} for c in comparison.curves.values())
        )
    )
    if not common:
        raise InputError("comparison: the curves share no grid size")
    measured = sorted(
        set.intersection(
            *({m.n for m in comparison.measures.get(nm, []) if m.n is not None} for nm in names)
        )
        & set(common)
    ) or [common[0], common[-1]]
    ns = [
        measured[0] if small_n is None else int(small_n),
        measured[-1] if large_n is None else int(large_n),
    ]
    ns = list(dict.fromkeys(ns))
    header = "| n | measure | " + " | ".join(names) + " |"
    lines = [header, "|" + "---|" * (len(names) + 2)]
    for n in ns:
        per_rep = {name: _measures_at(comparison, name, n) for name in names}
        rows: dict[str, dict[str, str]] = {}
        for name, ms in per_rep.items():
            for m in ms:
                if m.measure == "MI":
                    continue
                label = m.measure if m.eps is None else f"{m.measure}, eps={m.eps:.3g}"
                rows.setdefault(label, {})[name] = _fmt(m.value, m.lower_bound, m.measure == "eSC")
        for i, (label, cells) in enumerate(rows.items()):
            first = str(n) if i == 0 else ""
            lines.append(
                f"| {first} | {label} | " + " | ".join(cells.get(nm, "") for nm in names) + " |"
            )
    mi = {
        name: next((m for m in comparison.measures.get(name, []) if m.measure == "MI"), None)
        for name in names
    }
    if any(m is not None for m in mi.values()):
        mi_cells = [_fmt(m.value, False, False) if m is not None else "" for m in mi.values()]
        lines.append("| max n | MI (loss) | " + " | ".join(mi_cells) + " |")
    unit = "nats" if comparison.metric == "nll" else comparison.metric
    lines.append("")
    lines.append(
        f"VA and MI are validation losses ({comparison.metric}); MDL and SDL in {unit}; "
        'eSC in examples; "> x" is a lower bound (the curve did not reach eps).'
    )
    if comparison.convention != "left":
        lines.append(
            "Note: MDL and SDL are right-edge Riemann sums (reprieve's code, Table 4.1): "
            "block (n_{j-1}, n_j] at L(n_j), the first block at L(n_1)."
        )
    if comparison.whiten != "per_feature":
        lines.append(
            f"Note: features whitened with whiten={comparison.whiten!r} (default 'per_feature')."
        )
    lines.extend(f"Note: {note}" for note in comparison.notes)
    return "\n".join(lines) + "\n"
