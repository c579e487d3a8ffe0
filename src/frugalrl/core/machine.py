"""Facts of this process's machine and install that can change a result.

Shared by the runner's provenance (``sessions.json``) and the offline dataset
generator's manifest: the installed versions of the numerical libraries, the CPU model,
and the cores this process may use (XLA sizes its thread pool, and so how it splits
large reductions, by them).
"""

from __future__ import annotations

import os
import platform
from collections.abc import Sequence
from importlib import metadata


def library_versions(names: Sequence[str]) -> dict[str, str | None]:
    """Installed version of each distribution (``None`` when it is not installed)."""
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else ``platform.processor()``)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def usable_cores() -> int:
    """Cores this process may run on (its affinity mask where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1
