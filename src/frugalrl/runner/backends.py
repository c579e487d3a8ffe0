"""Where cells run: in-process, local worker processes, or Ray tasks.

Every backend calls the same module-level :func:`execute_cell` with the experiment's
*module path* (resolved from the registry by the caller), so a spawned process or a
Ray worker imports the experiment itself and computes exactly the numbers an
in-process run would: same seed, same result. The caller writes the run directory;
workers only compute (and write artifacts into the cell's own folder).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from frugalrl.core.compile_cache import enable_compilation_cache
from frugalrl.core.errors import InputError
from frugalrl.core.extras import require
from frugalrl.core.io import to_jsonable
from frugalrl.runner.experiment import Cell
from frugalrl.runner.registry import load_module_experiment
from frugalrl.runner.rundir import validate_metrics

BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class CellOutcome:
    """What running one cell produced.

    Attributes:
      cell_id: the cell.
      metrics: its validated JSON-able metrics, or ``None`` if it failed.
      error: the traceback text of a failure, else ``None``.
    """

    cell_id: str
    metrics: dict[str, Any] | None
    error: str | None


def execute_cell(module: str, config: Any, cell: Cell, workdir: str) -> CellOutcome:
    """Run one cell of the experiment defined in ``module``; never raises ``Exception``.

    Args:
      module: module path of the experiment (defines ``EXPERIMENT``).
      config: the resolved config.
      cell: the cell to run.
      workdir: the cell's folder (created here), passed to ``run_cell``.

    Returns:
      The cell's outcome; an exception inside the cell becomes ``error``.
    """
    try:
        enable_compilation_cache()  # workers share compiled programs (not results)
        folder = Path(workdir)
        folder.mkdir(parents=True, exist_ok=True)
        experiment = load_module_experiment(module)
        metrics = validate_metrics(experiment.run_cell(config, cell, folder))
        return CellOutcome(cell.id, metrics, None)
    except Exception:  # recorded in the cell's error.txt
        return CellOutcome(cell.id, None, traceback.format_exc())


def execute_group(
    module: str, config: Any, cells: Sequence[Cell], workdirs: Sequence[str]
) -> list[CellOutcome]:
    """Run a seed group (cells equal but for their seeds) with the experiment's
    ``run_seed_group``, or one cell with :func:`execute_cell`; never raises ``Exception``.

    A failure inside the group fails each of its cells with the same traceback.
    """
    if len(cells) == 1:
        return [execute_cell(module, config, cells[0], workdirs[0])]
    try:
        enable_compilation_cache()
        folders = [Path(w) for w in workdirs]
        for folder in folders:
            folder.mkdir(parents=True, exist_ok=True)
        experiment = load_module_experiment(module)
        assert experiment.run_seed_group is not None
        metrics = experiment.run_seed_group(config, cells, folders)
        if len(metrics) != len(cells):
            raise RuntimeError(f"run_seed_group gave {len(metrics)} results for {len(cells)} cells")
        return [
            CellOutcome(cell.id, validate_metrics(m), None)
            for cell, m in zip(cells, metrics, strict=True)
        ]
    except Exception:  # recorded in each cell's error.txt
        error = traceback.format_exc()
        return [CellOutcome(cell.id, None, error) for cell in cells]


def seed_groups(cells: Sequence[Cell], size: int) -> list[list[int]]:
    """Indices of ``cells`` in groups of at most ``size`` with equal ``params`` (cells that
    differ only by seed), in the order each group's first cell comes."""
    by_params: dict[str, list[int]] = {}
    for i, cell in enumerate(cells):
        by_params.setdefault(json.dumps(to_jsonable(cell.params), sort_keys=True), []).append(i)
    return [
        members[j : j + size]
        for members in by_params.values()
        for j in range(0, len(members), size)
    ]


OnDone = Callable[[CellOutcome], None]

Unit = tuple[list[Cell], list[str]]
"""What one worker runs with :func:`execute_group`: a single cell, or a seed group of
cells, with their folders."""


def run_cells(
    module: str,
    config: Any,
    cells: Sequence[Cell],
    workdirs: Sequence[Path],
    on_done: OnDone,
    *,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    seed_group: int = 1,
) -> None:
    """Run ``cells`` on a backend, calling ``on_done`` in this process as each one ends.

    Args:
      module: module path of the experiment.
      config: the resolved config (pickled to workers).
      cells: the cells to run.
      workdirs: each cell's folder.
      on_done: called once per cell, in completion order.
      backend: ``"local"`` (worker processes; in this process with ``workers=1``) or
        ``"ray"``.
      workers: local processes / Ray CPUs; default ``min(len(cells), os.cpu_count())``.
      address: Ray cluster address (``ray.init(address=...)``); a local Ray instance if ``None``.
      seed_group: run up to this many cells that differ only by seed as one unit, in one
        process (:func:`execute_group`), when the experiment defines ``run_seed_group``
        (local backend only).
    """
    if not cells:
        return
    grouped = False
    if seed_group > 1:
        if backend != "local":
            raise InputError("--seed-group: seed groups run on the local backend only")
        grouped = load_module_experiment(module).run_seed_group is not None
    if backend == "ray":
        _run_ray(module, config, cells, workdirs, on_done, workers, address)
        return
    if backend != "local":
        raise InputError(f"backend: unknown backend {backend!r}; choose one of {BACKENDS}")
    members = seed_groups(cells, seed_group) if grouped else [[i] for i in range(len(cells))]
    units = [([cells[i] for i in m], [str(workdirs[i]) for i in m]) for m in members]
    if workers is not None and workers <= 1:  # asked for: run in this process
        for unit_cells, unit_dirs in units:
            for outcome in execute_group(module, config, unit_cells, unit_dirs):
                on_done(outcome)
        return
    # By default even a single cell gets a fresh worker process, so that what earlier
    # experiments of a `reproduce` loaded here (e.g. MuJoCo's OpenGL backend, chosen once
    # per process) cannot change how it runs.
    n = workers if workers is not None else min(len(units), os.cpu_count() or 1)
    _run_processes(module, config, units, on_done, max(n, 1))


def _exit_with_parent(parent: int, poll_s: float = 1.0) -> None:
    """Worker initialiser: end this worker soon after the process that started it is gone.

    A ``frugalrl run`` killed by SIGTERM or SIGKILL cannot stop its pool itself; without
    this its workers would go on computing cells that nobody collects (finished cells are
    on disk already, and a rerun resumes).
    """

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _run_processes(
    module: str,
    config: Any,
    units: Sequence[Unit],
    on_done: OnDone,
    workers: int,
) -> None:
    """Run each unit in a worker process, calling ``on_done`` for its cells as it ends; a
    worker that dies fails its unit's cells only."""
    # JAX is not fork-safe: always spawn fresh interpreters.
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(units)),
        mp_context=ctx,
        initializer=_exit_with_parent,
        initargs=(os.getpid(),),
    )
    try:
        futures: dict[Future[list[CellOutcome]], list[Cell]] = {
            pool.submit(execute_group, module, config, unit_cells, unit_dirs): unit_cells
            for unit_cells, unit_dirs in units
        }
        for fut in as_completed(futures):
            try:
                outcomes = fut.result()
            except Exception:  # e.g. a worker killed by the OS
                error = traceback.format_exc()
                outcomes = [CellOutcome(cell.id, None, error) for cell in futures[fut]]
            for outcome in outcomes:
                on_done(outcome)
    except BaseException:
        # Interrupted: stop the workers now rather than wait for their cells to end
        # (finished cells are already on disk; a rerun resumes).
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()
        raise
    pool.shutdown(wait=True)


def _run_ray(
    module: str,
    config: Any,
    cells: Sequence[Cell],
    workdirs: Sequence[Path],
    on_done: OnDone,
    workers: int | None,
    address: str | None,
) -> None:
    ray = require("ray", "ray", what="--backend ray")
    started = False
    if not ray.is_initialized():
        if address is not None:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(
                num_cpus=workers or os.cpu_count() or 1,
                include_dashboard=False,
                log_to_driver=False,
            )
        started = True
    refs: dict[Any, Cell] = {}
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(execute_cell)
        for cell, wd in zip(cells, workdirs, strict=True):
            refs[task.remote(module, config, cell, str(wd))] = cell
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    outcome = ray.get(ref)
                except Exception:  # a worker that died
                    outcome = CellOutcome(refs[ref].id, None, traceback.format_exc())
                on_done(outcome)
    except BaseException:
        for ref in refs:
            try:
                ray.cancel(ref, force=True)
            except Exception:  # already finished
                pass
        raise
    finally:
        if started:
            ray.shutdown()
