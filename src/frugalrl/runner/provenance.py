"""Where a run's numbers came from: code version, command, machine, library versions, cost.

Every invocation of ``frugalrl run`` that computes cells appends one *session* to the run
directory's ``sessions.json`` as it starts, and keeps it current after each cell: the
command, the git commit of the code, the start date, wall and CPU seconds, the cells it
finished, the CPU model, instruction-set features and usable cores, the ``XLA_*``/``JAX_*``
environment variables, and the versions of the numerical libraries: the facts that, with
the same code and seeds, can still change a number (docs/determinism.md says which do). A
run too long for one sitting is continued by rerunning the same command, so a run can hold
several sessions, a sitting cut off mid-way included; ``result.json`` summarises them
(:func:`summarise`). Re-rendering (``frugalrl report``) adds none.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import shlex
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from frugalrl._version import __version__
from frugalrl.core.io import atomic_write_json, read_json
from frugalrl.core.machine import cpu_model, library_versions, usable_cores

SESSIONS_FILE = "sessions.json"
"""The per-run list of sessions, beside ``config.json``."""

LIBRARIES = (
    "jax",
    "jaxlib",
    "numpy",
    "scipy",
    "mujoco",
    "mujoco-core",
    "dm_control",
    "gymnasium",
    "shimmy",
    "flax",
    "optax",
    "scikit-learn",
    "mlxtend",
)
"""Libraries whose versions can change a result; recorded with every session."""

CPU_FEATURES = (
    "sse4_2",
    "avx",
    "avx2",
    "fma",
    "avx512f",
    "avx512_bf16",
    "avx512_fp16",
    "amx_tile",
    "asimd",
    "sve",
)
"""Instruction-set features that select kernels (XLA's codegen targets the host CPU;
YNNPACK and MuJoCo pick SIMD paths at run time), so two CPUs can round differently."""

NUMERIC_ENV_PREFIXES = ("XLA_", "JAX_")
"""Environment variables that can change compiled numerics (``XLA_FLAGS`` above all)."""

_COMPARED_FACTS = ("cpu_model", "cpu_features", "usable_cores", "numeric_env", "libraries")
"""Session facts that :func:`summarise` checks for agreement across sessions."""


def git_commit(path: Path | None = None) -> str | None:
    """The commit of the checkout holding frugalrl's source (``+dirty`` if modified).

    ``None`` when frugalrl is not installed from a git checkout (e.g. from a wheel).
    """
    where = path or Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "-C", str(where), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(where), "status", "--porcelain", "--untracked-files=no", ":(top)src"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "") if head else None


def cpu_features() -> list[str]:
    """The :data:`CPU_FEATURES` this CPU has (``/proc/cpuinfo``; empty where unreadable)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.lower().startswith(("flags", "features")):
                    have = set(line.split(":", 1)[1].split())
                    return [name for name in CPU_FEATURES if name in have]
    except OSError:
        pass
    return []


def numeric_env() -> dict[str, str]:
    """The ``XLA_*`` and ``JAX_*`` environment variables of this process, sorted by name."""
    return {k: os.environ[k] for k in sorted(os.environ) if k.startswith(NUMERIC_ENV_PREFIXES)}


def command_line(argv: Sequence[str] | None = None) -> str:
    """The command as a user would retype it (``frugalrl ...`` for the console script)."""
    args = list(sys.argv if argv is None else argv)
    if not args:
        return "(python API)"
    prog = Path(args[0]).name
    if prog in ("frugalrl", "__main__.py", "-m"):
        prog = "frugalrl"
    elif prog.endswith(".py") or prog in ("-c", ""):
        return "(python API: " + shlex.join([prog, *args[1:]]) + ")"
    return shlex.join([prog, *args[1:]])


def environment() -> dict[str, Any]:
    """The code, machine and library facts of this process."""
    return {
        "frugalrl": __version__,
        "commit": git_commit(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_model": cpu_model(),
        "cpu_features": cpu_features(),
        "cpu_count": os.cpu_count(),
        "usable_cores": usable_cores(),
        "numeric_env": numeric_env(),
        "libraries": library_versions(LIBRARIES),
    }


def _cpu_seconds() -> float:
    """CPU seconds of this process and of its finished children (the cell workers)."""
    t = os.times()
    return float(t.user + t.system + t.children_user + t.children_system)


@dataclass
class SessionClock:
    """Measures one session, kept current in ``sessions.json`` while the cells run.

    :meth:`start` appends the session at once (no cells yet) and :meth:`record` rewrites
    that entry after every finished cell, so a sitting cut off mid-way (a session's hard
    end, SIGKILL) still leaves its wall and CPU seconds up to its last finished cell.
    """

    started: str
    wall0: float
    cpu0: float
    root: Path
    backend: str
    workers: int | None
    slot: int

    @classmethod
    def start(cls, root: Path, *, backend: str, workers: int | None) -> SessionClock:
        """A clock started now, its session appended to ``root/sessions.json``."""
        now = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        clock = cls(now, time.perf_counter(), _cpu_seconds(), root, backend, workers, 0)
        clock.slot = len(read_sessions(root))
        clock.record(cells_run=0)
        return clock

    def record(self, *, cells_run: int) -> None:
        """Rewrite this session's entry (atomically) with the time and cells so far."""
        session = {
            "started": self.started,
            "command": command_line(),
            "wall_s": round(time.perf_counter() - self.wall0, 3),
            "cpu_s": round(_cpu_seconds() - self.cpu0, 3),
            "cells_run": int(cells_run),
            "backend": self.backend,
            "workers": self.workers,
            **environment(),
        }
        sessions = read_sessions(self.root)[: self.slot]
        atomic_write_json(self.root / SESSIONS_FILE, [*sessions, session])


def read_sessions(root: Path) -> list[dict[str, Any]]:
    """The sessions recorded in ``root`` (an unreadable file reads as none)."""
    path = root / SESSIONS_FILE
    if not path.is_file():
        return []
    try:
        data = read_json(path)
    except (OSError, ValueError):
        return []
    return [s for s in data if isinstance(s, dict)] if isinstance(data, list) else []


def summarise(sessions: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The ``provenance`` block of ``result.json``.

    Totals over sessions (wall and CPU seconds, cells run), the facts of the latest
    session, and every distinct commit that contributed cells (a result computed by two
    code versions says so). ``mixed`` names the facts of :data:`_COMPARED_FACTS` on which
    contributing sessions disagree (e.g. ``["usable_cores"]``: some cells ran with another
    number of cores, which can change the last bits of large XLA reductions); a library
    counts only where both sessions recorded it. ``mixed_library_versions`` is
    ``"libraries" in mixed``.
    """
    if not sessions:
        return {"sessions": 0}
    last = sessions[-1]
    contributing = [s for s in sessions if s.get("cells_run")] or list(sessions)
    commits = sorted({str(s.get("commit")) for s in contributing})
    mixed = [
        k
        for k in _COMPARED_FACTS
        if _disagree([s.get(k) for s in contributing], shared_keys=k == "libraries")
    ]
    return {
        "sessions": len(sessions),
        "wall_s": round(sum(float(s.get("wall_s", 0.0)) for s in sessions), 1),
        "cpu_s": round(sum(float(s.get("cpu_s", 0.0)) for s in sessions), 1),
        "cells_run": sum(int(s.get("cells_run", 0)) for s in sessions),
        "first_started": sessions[0].get("started"),
        "last_started": last.get("started"),
        "command": last.get("command"),
        "frugalrl": last.get("frugalrl"),
        "commit": last.get("commit"),
        "commits": commits,
        "cpu_model": last.get("cpu_model"),
        "cpu_features": last.get("cpu_features"),
        "cpu_count": last.get("cpu_count"),
        "usable_cores": last.get("usable_cores"),
        "numeric_env": last.get("numeric_env"),
        "python": last.get("python"),
        "libraries": last.get("libraries"),
        "mixed": mixed,
        "mixed_library_versions": "libraries" in mixed,
    }


def _disagree(values: Sequence[Any], shared_keys: bool = False) -> bool:
    """Whether recorded values differ (``None``: not recorded, e.g. by an older session).

    With ``shared_keys`` two dicts are compared on the keys both hold (a library that one
    session did not list yet is no disagreement).
    """
    seen = [v for v in values if v is not None]
    for i, a in enumerate(seen):
        for b in seen[i + 1 :]:
            if shared_keys and isinstance(a, dict) and isinstance(b, dict):
                if any(a[k] != b[k] for k in a.keys() & b.keys()):
                    return True
            elif a != b:
                return True
    return False
