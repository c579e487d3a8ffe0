"""Orchestration: run one experiment into a run directory, reproduce all, re-render.

``run_experiment`` resolves the config, skips cells already finished in ``out``, runs
the rest on a backend, and writes the tables, claims, plots and report from whatever
finished. ``reproduce`` does that for every registered experiment and writes one
combined report. ``render`` redoes the outputs of a run directory without running
anything.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from frugalrl._version import __version__
from frugalrl.core.errors import InputError
from frugalrl.core.io import atomic_write_json, atomic_write_text, read_json, to_jsonable
from frugalrl.core.paths import check_output_dir
from frugalrl.runner import provenance, report, rundir
from frugalrl.runner.backends import BACKENDS, CellOutcome, run_cells
from frugalrl.runner.diagnoses import read_diagnoses
from frugalrl.runner.experiment import SCALES, Claim, Experiment
from frugalrl.runner.registry import (
    experiment_names,
    get_experiment,
    load_module_experiment,
    module_path,
)

REPRODUCE_MARKER = "reproduce.json"
"""The file that marks a :func:`reproduce` folder."""


@dataclass(frozen=True)
class RunResult:
    """The outcome of one experiment run (or re-render).

    Attributes:
      path: the run directory.
      experiment: registry name.
      scale: ``"quick"``, ``"standard"`` or ``"paper"``.
      claims: claims computed from the finished cells.
      failed: ids of cells that raised (their ``error.txt`` holds the traceback).
      missing: ids of cells without metrics (failed or never run).
      errors: stage (``"claims"``/``"plots"``) -> traceback, for stages that raised.
      set_aside: damaged cell ``metrics.json`` files this run renamed before running
        their cells again (:func:`frugalrl.runner.rundir.set_aside_damaged`).
    """

    path: Path
    experiment: str
    scale: str
    claims: list[Claim]
    failed: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    errors: dict[str, str] = field(default_factory=dict)
    set_aside: list[Path] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Every cell finished and claims and plots were computed."""
        return not self.missing and not self.errors

    @property
    def exit_code(self) -> int:
        """0 when :attr:`ok`, else 1 (claims not reproduced are results, not failures)."""
        return 0 if self.ok else 1


@dataclass(frozen=True)
class ReproduceResult:
    """The outcome of :func:`reproduce`.

    Attributes:
      path: the folder holding one run directory per experiment.
      scale: the scale every experiment ran at.
      runs: each experiment's result.
      errors: experiment name -> traceback, for experiments that crashed outright.
      skipped: experiments that define no config at this scale.
    """

    path: Path
    scale: str
    runs: list[RunResult]
    errors: dict[str, str] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Every experiment ran all its cells."""
        return not self.errors and all(r.ok for r in self.runs)

    @property
    def exit_code(self) -> int:
        """0 when :attr:`ok`, else 1."""
        return 0 if self.ok else 1


def _check_count(value: int | None, arg: str) -> None:
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(f"{arg}: must be an integer >= 1, got {value!r}")


def _check_common(scale: str, backend: str, workers: int | None, address: str | None) -> None:
    if scale not in SCALES:
        raise InputError(f"scale: must be one of {', '.join(SCALES)}, got {scale!r}")
    if backend not in BACKENDS:
        raise InputError(f"backend: must be one of {', '.join(BACKENDS)}, got {backend!r}")
    _check_count(workers, "workers")
    if address is not None and backend != "ray":
        raise InputError("address: only used with backend='ray'")


def resolve_config(
    experiment: Experiment,
    scale: str,
    seeds: int | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> Any:
    """``make_config(scale)``, then ``seeds`` and any ``overrides`` via ``dataclasses.replace``.

    Raises:
      InputError: ``seeds`` < 1, or an override that is not a config field.
    """
    _check_count(seeds, "seeds")
    config = experiment.make_config(scale)
    names = {f.name for f in dataclasses.fields(config)}
    changes = dict(overrides or {})
    if seeds is not None:
        if "seeds" not in names:
            raise InputError(f"seeds: experiment {experiment.name!r} has no seeds setting")
        changes["seeds"] = seeds
    unknown = sorted(set(changes) - names)
    if unknown:
        raise InputError(f"overrides: {type(config).__name__} has no field(s) {', '.join(unknown)}")
    return dataclasses.replace(config, **changes) if changes else config


def check_scale(experiment: Experiment, scale: str) -> None:
    """Refuse a scale the experiment does not define.

    Raises:
      InputError: ``scale`` is not one of ``experiment.scales`` (names ``scale``).
    """
    if scale not in experiment.scales:
        raise InputError(
            f"scale: experiment {experiment.name!r} defines no {scale!r} scale "
            f"(it has {', '.join(experiment.scales)})"
        )


@contextlib.contextmanager
def _progress_bar(enabled: bool, label: str, total: int, done: int) -> Iterator[Any]:
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=Console(stderr=True)) as bar:
        task = bar.add_task(label, total=total, completed=done)
        yield lambda failed: bar.update(
            task, advance=1, description=label + (f" ({failed} failed)" if failed else "")
        )


def run_experiment(
    name: str,
    scale: str = "quick",
    seeds: int | None = None,
    out: str | Path | None = None,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    overrides: Mapping[str, Any] | None = None,
    seed_group: int = 1,
) -> RunResult:
    """Run a registered experiment into a run directory and report its claims.

    Args:
      name: registry name (see :func:`frugalrl.runner.experiment_names`).
      scale: ``"quick"`` (a smoke test in minutes), ``"standard"`` (hours on 2 cores,
        sized to decide the claims) or ``"paper"`` (the thesis's budget).
      seeds: number of seeds, replacing the preset's ``seeds`` when given.
      out: run directory; default ``runs/<name>-<scale>`` under the current directory.
        Finished cells already in ``out`` are kept and not rerun; a cell whose
        ``metrics.json`` is damaged (torn, not JSON) has it set aside as
        ``metrics.json.damaged`` and runs again (listed in ``RunResult.set_aside``).
      backend: ``"local"`` (worker processes) or ``"ray"``.
      workers: parallel workers (``1`` = sequential, in this process); default
        ``min(pending cells, cpu count)``.
      address: Ray cluster address; a local Ray instance when ``None``.
      progress: show a progress bar over cells (on stderr).
      overrides: config fields to replace (``dataclasses.replace``), e.g. ``{"steps": 100}``.
      seed_group: train up to this many cells that differ only by seed in one process,
        in lock-step, where the experiment supports it (its ``run_seed_group``); the
        numbers are those of separate cells (timings aside), so it is not part of the
        run's identity and a run may be continued with another value.

    Returns:
      The run's result; ``exit_code`` is 1 if any cell failed.

    Raises:
      InputError: bad arguments, or ``out`` holds a different run.
    """
    _check_common(scale, backend, workers, address)
    _check_count(seed_group, "seed_group")
    module = module_path(name)
    experiment = load_module_experiment(module)
    check_scale(experiment, scale)
    config = resolve_config(experiment, scale, seeds, overrides)
    cells = experiment.cells(config)
    rundir.check_cells(cells)
    root = Path(out) if out is not None else Path("runs") / f"{name}-{scale}"
    root = root.resolve()
    header = rundir.make_header(
        experiment=name,
        module=module,
        scale=scale,
        config=config,
        overrides=overrides or {},
        backend=backend,
        cells=cells,
    )
    rundir.check_target(root)
    with rundir.locked(root):
        rundir.prepare(root, header, upgrade=_filled_in(experiment, scale))
        set_aside = rundir.set_aside_damaged(root, [c.id for c in cells])
        pending = [c for c in cells if not rundir.is_done(root, c.id)]
        failed: list[str] = []
        finished = [0]
        clock = (
            provenance.SessionClock.start(root, backend=backend, workers=workers)
            if pending
            else None
        )

        with _progress_bar(progress, name, len(cells), len(cells) - len(pending)) as advance:

            def on_done(outcome: CellOutcome) -> None:
                if outcome.metrics is not None:
                    rundir.write_cell_metrics(root, outcome.cell_id, outcome.metrics)
                    finished[0] += 1
                else:
                    failed.append(outcome.cell_id)
                    rundir.write_cell_error(root, outcome.cell_id, outcome.error or "unknown error")
                if clock is not None:
                    clock.record(cells_run=finished[0])
                if advance is not None:
                    advance(len(failed))

            run_cells(
                module,
                config,
                pending,
                [rundir.cell_dir(root, c.id) for c in pending],
                on_done,
                backend=backend,
                workers=workers,
                address=address,
                seed_group=seed_group,
            )
        if clock is not None:
            clock.record(cells_run=finished[0])
        return dataclasses.replace(_finish(root, header, experiment, config), set_aside=set_aside)


def _filled_in(experiment: Experiment, scale: str) -> Callable[[dict[str, Any]], dict[str, Any]]:
    """A stored run's config with the fields it lacks filled in from ``scale``'s config.

    A field added to an experiment's config after a run was made keeps that run
    resumable as long as the field's value at each scale reproduces what the code did
    before it existed (the rule for adding one: docs/experiments.md). A stored config
    that no longer fits the dataclass is returned as stored (and so differs).
    """

    def fill(stored: dict[str, Any]) -> dict[str, Any]:
        try:
            return rundir.config_dict(_restore(experiment.make_config(scale), stored))
        except (InputError, TypeError, ValueError):
            return stored

    return fill


def _restore(template: Any, data: Any) -> Any:
    """Rebuild a config value from its JSON form, using ``template`` for the types."""
    if dataclasses.is_dataclass(template) and not isinstance(template, type):
        if not isinstance(data, dict):
            return data
        names = {f.name for f in dataclasses.fields(template) if f.init}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InputError(
                f"DIR: config.json has fields {', '.join(unknown)} that "
                f"{type(template).__name__} no longer has"
            )
        return dataclasses.replace(
            template, **{k: _restore(getattr(template, k), v) for k, v in data.items()}
        )
    if isinstance(template, tuple) and isinstance(data, list):
        protos = list(template) or [None]
        return tuple(_restore(protos[min(i, len(protos) - 1)], v) for i, v in enumerate(data))
    if isinstance(template, float) and not isinstance(data, bool):
        if isinstance(data, int):
            return float(data)
        if data is None or data in ("inf", "-inf"):
            return float("nan") if data is None else float(data)
    return data


def _finish(root: Path, header: dict[str, Any], experiment: Experiment, config: Any) -> RunResult:
    """Write tables, claims, plots, ``result.json`` and ``report.md`` from finished cells."""
    ids = [c["id"] for c in header["cells"]]
    metrics = rundir.load_metrics(root, ids)
    errors_by_cell = rundir.cell_errors(root, ids)
    missing = [c for c in ids if c not in metrics]
    rundir.write_tables(root, header["cells"], metrics)
    claims, claims_error = report.compute_claims(experiment, config, metrics)
    plots, plots_error = (
        report.make_plots(experiment, config, metrics, root) if metrics else ([], None)
    )
    errors = {k: v for k, v in (("claims", claims_error), ("plots", plots_error)) if v}
    result = report.result_dict(header, claims, list(errors_by_cell), missing, errors, len(metrics))
    result["provenance"] = provenance.summarise(provenance.read_sessions(root))
    text = report.render_report(
        header, experiment.summary, result, plots, errors_by_cell, read_diagnoses(root)
    )
    report.write_run_outputs(root, result, text)
    return RunResult(
        path=root,
        experiment=header["experiment"],
        scale=header["scale"],
        claims=claims,
        failed=list(errors_by_cell),
        missing=missing,
        errors=errors,
    )


def render_run(path: str | Path) -> RunResult:
    """Re-render a run directory's tables, claims, plots, result.json and report.md.

    Raises:
      InputError: ``path`` is not a run directory (names ``DIR``).
    """
    root = Path(path).resolve()
    header = rundir.read_header(root)
    name = header["experiment"]
    if name not in experiment_names(include_hidden=True):
        # A run folder names a module; importing it would run that code. Only experiments
        # registered in this process are rendered.
        raise InputError(
            f"DIR: {root} holds a run of {name!r}, which is not a registered experiment; "
            f"register it first (frugalrl.runner.register_experiment({name!r}, MODULE))"
        )
    experiment = get_experiment(name)
    config = _restore(experiment.make_config(header["scale"]), header["config"])
    return _finish(root, header, experiment, config)


def _write_combined(
    root: Path,
    scale: str,
    runs: list[RunResult],
    errors: dict[str, str],
    skipped: list[str] | None = None,
) -> None:
    results = [read_json(r.path / "result.json") for r in runs]
    skipped = list(skipped or [])
    payload = {"scale": scale, "experiments": results, "errors": errors, "skipped": skipped}
    atomic_write_text(root / "result.json", json.dumps(to_jsonable(payload), indent=2) + "\n")
    dirs = [r.path.relative_to(root).as_posix() for r in runs]
    text = report.render_combined(scale, results, dirs, errors, skipped)
    atomic_write_text(root / "report.md", text)


def reproduce(
    scale: str = "quick",
    out: str | Path | None = None,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> ReproduceResult:
    """Run every registered experiment into ``out/<name>/`` and write a combined report.

    Args:
      scale: ``"quick"``, ``"standard"`` or ``"paper"``; experiments that do not define
        it are listed as skipped in the combined report.
      out: the folder; default ``runs/reproduce-<scale>``.
      backend, workers, address, progress: as for :func:`run_experiment`.

    Returns:
      The combined result; ``exit_code`` 1 if any cell of any experiment failed or an
      experiment crashed (claims not reproduced are reported results, not failures).
    """
    import traceback

    _check_common(scale, backend, workers, address)
    root = (Path(out) if out is not None else Path("runs") / f"reproduce-{scale}").resolve()
    if is_reproduce_dir(root):
        old_scale = read_json(root / REPRODUCE_MARKER).get("scale")
        if old_scale != scale:
            raise InputError(f"--out: {root} holds a reproduce run at scale {old_scale!r}")
    else:
        check_output_dir(root, "--out")
        if rundir.is_foreign(root, REPRODUCE_MARKER):  # leftovers of a kill are not foreign
            raise InputError(f"--out: {root} is not empty and is not a frugalrl reproduce folder")
    atomic_write_json(root / REPRODUCE_MARKER, {"scale": scale, "version": __version__})
    runs: list[RunResult] = []
    errors: dict[str, str] = {}
    skipped: list[str] = []
    for name in experiment_names():
        try:
            if scale not in get_experiment(name).scales:
                skipped.append(name)
                continue
            runs.append(
                run_experiment(
                    name,
                    scale,
                    out=root / name,
                    backend=backend,
                    workers=workers,
                    address=address,
                    progress=progress,
                )
            )
        except InputError:
            raise
        except Exception:  # one broken experiment does not stop the others
            errors[name] = traceback.format_exc()
    _write_combined(root, scale, runs, errors, skipped)
    return ReproduceResult(root, scale, runs, errors, skipped)


def is_reproduce_dir(path: Path) -> bool:
    """Whether ``path`` is a :func:`reproduce` folder (it holds ``reproduce.json``)."""
    return (path / REPRODUCE_MARKER).is_file()


def render(path: str | Path) -> RunResult | ReproduceResult:
    """Re-render a run directory or a ``reproduce`` folder without running anything.

    Raises:
      InputError: ``path`` is neither (the message names ``DIR``).
    """
    root = Path(path).resolve()
    if not root.is_dir():
        raise InputError(f"DIR: {path} is not a directory")
    if not is_reproduce_dir(root):
        return render_run(root)
    scale = str(read_json(root / REPRODUCE_MARKER).get("scale", "quick"))
    subdirs = [p for p in sorted(root.iterdir()) if (p / rundir.CONFIG_FILE).is_file()]
    order = {n: i for i, n in enumerate(experiment_names(include_hidden=True))}
    subdirs.sort(key=lambda p: (order.get(p.name, len(order)), p.name))
    runs = [render_run(p) for p in subdirs]
    old = root / "result.json"
    errors: dict[str, str] = {}
    skipped: list[str] = []
    if old.is_file():
        with contextlib.suppress(ValueError, OSError, AttributeError, TypeError):
            previous = read_json(old)
            errors = dict(previous.get("errors") or {})
            skipped = [str(n) for n in previous.get("skipped") or []]
    _write_combined(root, scale, runs, errors, skipped)
    return ReproduceResult(root, scale, runs, errors, skipped)
