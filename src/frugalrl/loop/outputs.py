"""What a training run writes besides checkpoints: CSV tables, TensorBoard, plot, report.

Run directory of :func:`frugalrl.loop.train` (every file written atomically)::

    OUT/config.json                the run config (agent, preset, agent config, env, seed, ...)
    OUT/metrics.csv                one row per evaluation: step, eval return stats, training
                                   return since the last evaluation, last update's losses
    OUT/episodes.csv               one row per training episode: episode, step, return, length
    OUT/checkpoint.npz             the latest checkpoint (agent, optimisers, replay, counters)
    OUT/summary.json               the final metrics (written when the run finishes)
    OUT/plots/learning_curve.png   evaluation and training returns against env steps
    OUT/report.md                  the run's summary with the learning curve
    OUT/tb/                        TensorBoard events (only when tensorboardX is installed)
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from frugalrl.core.io import atomic_write_bytes, atomic_write_text


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return value


def _csv(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(c, "")) for c in columns])
    return buf.getvalue()


def write_tables(
    root: Path, evals: Sequence[dict[str, Any]], episodes: Sequence[dict[str, Any]]
) -> None:
    """(Re)write ``metrics.csv`` and ``episodes.csv`` from the rows so far (atomic)."""
    columns = list(dict.fromkeys(k for row in evals for k in row))
    atomic_write_text(root / "metrics.csv", _csv(evals, columns))
    atomic_write_text(
        root / "episodes.csv", _csv(episodes, ["episode", "step", "return", "length"])
    )


def tensorboard_writer(root: Path) -> Any:
    """A ``tensorboardX.SummaryWriter`` on ``root/tb``, or ``None`` when not installed
    (``pip install "frugalrl[tensorboard]"``)."""
    try:
        from tensorboardX import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(str(root / "tb"))


def tensorboard_tag(key: str) -> str:
    """The TensorBoard tag of a metrics-row key, grouped by what it measures.

    ``eval_return`` -> ``eval/return`` (every ``eval_*`` likewise), ``train_return`` ->
    ``train/episode_return`` (mean over the episodes since the last evaluation), keys that
    already name a group (``train/critic_loss``) are kept, counters go to ``progress/``.
    """
    if "/" in key:
        return key
    if key.startswith("eval_"):
        return "eval/" + key[len("eval_") :]
    if key == "train_return":
        return "train/episode_return"
    return "progress/" + key


def log_tensorboard(writer: Any, row: dict[str, Any]) -> None:
    """Log one evaluation row's finite numbers at its step (tags: :func:`tensorboard_tag`;
    a NaN, e.g. no training episode since the last evaluation, is left out)."""
    for key, value in row.items():
        if key == "step" or not isinstance(value, int | float) or isinstance(value, bool):
            continue
        if math.isfinite(value):
            writer.add_scalar(tensorboard_tag(key), value, row["step"])
    writer.flush()


def log_tensorboard_episode(writer: Any, episode: dict[str, Any]) -> None:
    """Log one finished training episode: ``episode/return`` and ``episode/length``."""
    writer.add_scalar("episode/return", float(episode["return"]), int(episode["step"]))
    writer.add_scalar("episode/length", int(episode["length"]), int(episode["step"]))


class ProgressBar:
    """A rich progress bar over env steps with env-steps/s and the last evaluation return.

    Args:
      total: steps of the run.
      done: steps already done (a resumed run).
      enabled: ``False`` makes every method a no-op.
      title: label in front of the bar.
    """

    def __init__(self, total: int, done: int, *, enabled: bool, title: str = "train") -> None:
        self._progress: Any = None
        self._last = 0.0
        self._done0, self._t0 = done, time.perf_counter()
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._progress = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[sps]} env-steps/s"),
            TextColumn("eval {task.fields[ret]}"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=Console(stderr=True),  # stdout stays the program's own output
        )
        self._progress.start()
        self._task = self._progress.add_task(title, total=total, completed=done, sps="-", ret="-")

    def advance(self, step: int) -> None:
        """Report that ``step`` env steps are done (redrawn at most 10 times a second)."""
        if self._progress is None:
            return
        now = time.perf_counter()
        if now - self._last < 0.1:
            return
        self._last = now
        sps = (step - self._done0) / max(now - self._t0, 1e-9)
        self._progress.update(self._task, completed=step, sps=f"{sps:,.0f}")

    def set_eval(self, value: float) -> None:
        """Show the latest evaluation return."""
        if self._progress is not None:
            self._progress.update(self._task, ret=f"{value:.1f}")

    def close(self) -> None:
        """Stop drawing."""
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


def plot_learning_curve(
    evals: Sequence[dict[str, Any]],
    episodes: Sequence[dict[str, Any]],
    title: str,
) -> bytes:
    """A PNG of evaluation returns (mean +- std) and training episode returns vs env steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(6, 3.5))
    if episodes:
        ax.plot(
            [e["step"] for e in episodes],
            [e["return"] for e in episodes],
            ".",
            ms=2,
            alpha=0.4,
            color="gray",
            label="training episodes",
        )
    if evals:
        x = np.asarray([e["step"] for e in evals], float)
        m = np.asarray([e["eval_return"] for e in evals], float)
        s = np.asarray([e["eval_return_std"] for e in evals], float)
        ax.plot(x, m, "o-", color="C0", label="evaluation (deterministic)")
        ax.fill_between(x, m - s, m + s, color="C0", alpha=0.2)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def write_report(
    root: Path,
    run: dict[str, Any],
    evals: Sequence[dict[str, Any]],
    episodes: Sequence[dict[str, Any]],
    metrics: dict[str, Any],
) -> None:
    """Write ``plots/learning_curve.png``, the CSV tables and ``report.md`` (atomic)."""
    write_tables(root, evals, episodes)
    if "learner" in run:  # an exploration learner built by name: its options, its config
        who, preset = str(run["learner"]), str((run["options"] or {}).get("preset", "custom"))
        config = run["learner_config"]
    else:
        who, preset, config = str(run["agent"]), str(run["preset"]), run["agent_config"]
    title = f"{who} ({preset}) on {run['env']}, seed {run['seed']}"
    atomic_write_bytes(
        root / "plots" / "learning_curve.png", plot_learning_curve(evals, episodes, title)
    )
    lines = [
        f"# {title}",
        "",
        "| run | |",
        "|---|---|",
        f"| learner | `{who}` |",
        f"| preset | `{preset}` |",
        f"| environment | `{run['env']}` |",
        f"| seed | {run['seed']} |",
        f"| env steps | {metrics['steps']} |",
        f"| episodes | {metrics['episodes']} |",
        f"| gradient updates | {metrics['updates']} |",
        f"| final evaluation return | {metrics['final_eval_return']:.2f} |",
        f"| best evaluation return | {metrics['best_eval_return']:.2f} |",
        f"| last 10 training episodes | {metrics['final_train_return']:.2f} |",
        f"| wall time | {metrics['wall_s']:.1f} s ({metrics['env_steps_per_s']:.0f} env-steps/s) |",
        "",
        "![learning curve](plots/learning_curve.png)",
        "",
        "## Evaluations",
        "",
        "| step | eval return | std | train return |",
        "|---|---|---|---|",
        *(
            f"| {e['step']} | {e['eval_return']:.2f} | {e['eval_return_std']:.2f} "
            f"| {e['train_return']:.2f} |"
            for e in evals
        ),
        "",
        "<details><summary>Config</summary>",
        "",
        "| field | value |",
        "|---|---|",
        *(f"| {k} | `{json.dumps(v)}` |" for k, v in config.items()),
        "",
        "</details>",
        "",
    ]
    atomic_write_text(root / "report.md", "\n".join(lines))
