"""A tiny pure-numpy experiment that exercises the runner (hidden from ``frugalrl list``).

It lives inside the package so spawned and Ray worker processes can import it. Its
config can make chosen cells fail and leave one marker file per invocation, which the
runner's tests use to check failure handling and that reruns skip finished cells.
"""

from __future__ import annotations

import os
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from frugalrl.runner.evidence import decide, part
from frugalrl.runner.experiment import SCALES, Cell, Claim, Experiment, Metrics


@dataclass(frozen=True)
class SelfTestConfig:
    """Config of the self-test experiment."""

    seeds: int = 2
    """Seeds per grid point."""
    scales: tuple[float, ...] = (1.0, 2.0)
    """Grid: the scale of the numbers each cell draws."""
    draws: int = 4
    """Length of the array-valued metric ``values``."""
    fail: tuple[str, ...] = ()
    """Cell ids that raise an error."""
    fail_flag: str = ""
    """If set, cells in ``fail`` fail only while this file exists."""
    marker_dir: str = ""
    """If set, every invocation of ``run_cell`` writes one file here."""
    sleep_s: float = 0.0
    """Seconds every cell sleeps after writing its marker (a long-running cell)."""


def make_config(scale: str) -> SelfTestConfig:
    """Quick: 2 seeds x 2 points; standard: 5 seeds x 2 points; paper: 3 seeds x 3 points."""
    if scale == "paper":
        return SelfTestConfig(seeds=3, scales=(1.0, 2.0, 3.0))
    if scale == "standard":
        return SelfTestConfig(seeds=5)
    return SelfTestConfig()


def cells(config: SelfTestConfig) -> list[Cell]:
    """One cell per (scale, seed)."""
    return [
        Cell(id=f"s{i}-seed{seed}", params={"scale": s}, seed=seed)
        for i, s in enumerate(config.scales)
        for seed in range(config.seeds)
    ]


def run_cell(config: SelfTestConfig, cell: Cell, workdir: Path) -> Metrics:
    """Draw ``draws`` numbers seeded by the cell; optionally fail or leave a marker."""
    if config.marker_dir:
        Path(config.marker_dir).mkdir(parents=True, exist_ok=True)
        (Path(config.marker_dir) / f"{cell.id}.{uuid.uuid4().hex}").write_text(str(os.getpid()))
    time.sleep(config.sleep_s)
    if cell.id in config.fail and (not config.fail_flag or Path(config.fail_flag).exists()):
        raise RuntimeError(f"self-test failure in {cell.id}")
    rng = np.random.default_rng(cell.seed)
    values = float(cell.params["scale"]) * rng.random(config.draws)
    (workdir / "artifact.txt").write_text("ok")
    return {"mean": float(values.mean()), "values": values, "pid": os.getpid()}


def claims(config: SelfTestConfig, metrics: dict[str, Metrics]) -> list[Claim]:
    """Means grow with the scale; a claim needing every cell is not reproduced without them."""
    by_scale = {
        s: [m["mean"] for c, m in metrics.items() if c.startswith(f"s{i}-")]
        for i, s in enumerate(config.scales)
    }
    means = {f"mean_scale_{s:g}": float(np.mean(v)) for s, v in by_scale.items() if v}
    complete = len(metrics) == config.seeds * len(config.scales)
    ordered = list(means.values())
    decisive, why, intervals = decide(
        [part("mean", [m["mean"] for m in metrics.values()], 0, True)]
    )
    return [
        Claim(
            id="positive",
            statement="Every cell's mean is positive.",
            reproduced=bool(metrics) and all(m["mean"] > 0 for m in metrics.values()),
            evidence={**means, **intervals},
            decisive=decisive,
            why=why,
            thesis="(none: a self-test)",
        ),
        Claim(
            id="complete-and-increasing",
            statement="With every cell finished, the mean increases with the scale.",
            reproduced=complete and all(a < b for a, b in zip(ordered, ordered[1:], strict=False)),
            evidence={"cells_finished": float(len(metrics))},
        ),
    ]


def plots(config: SelfTestConfig, metrics: dict[str, Metrics], outdir: Path) -> list[Path]:
    """One PNG: the mean of every finished cell."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([m["mean"] for m in metrics.values()], "o")
    ax.set_ylabel("mean")
    path = outdir / "means.png"
    fig.savefig(path, dpi=50)
    plt.close(fig)
    return [path]


def run_seed_group(
    config: SelfTestConfig, cells: Sequence[Cell], workdirs: Sequence[Path]
) -> list[Metrics]:
    """The cells of one grid point in turn, in this one process (their ``pid`` shows it)."""
    return [run_cell(config, cell, wd) for cell, wd in zip(cells, workdirs, strict=True)]


EXPERIMENT = Experiment(
    name="_selftest",
    summary="Runner self-test (pure numpy).",
    make_config=make_config,
    cells=cells,
    run_cell=run_cell,
    claims=claims,
    plots=plots,
    scales=SCALES,
    run_seed_group=run_seed_group,
)
