"""A persistent cache of compiled XLA programs shared by frugalrl's processes.

The experiment runner starts a fresh interpreter per worker, and every cell of an
experiment compiles the same jitted programs (same shapes, same static configs) again;
on a CPU that compilation is often a large part of a short cell. JAX can keep compiled
programs on disk, keyed by the program, its compile options and the JAX/XLA versions, so
a program compiled by one worker is loaded by the next instead. Only compiled code is
cached, never a result: every number is still computed by the run.

``$FRUGALRL_JAX_CACHE`` picks the folder (default ``<user cache dir>/frugalrl/jax``);
set it to ``off`` to disable the cache.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV_VAR = "FRUGALRL_JAX_CACHE"
MIN_COMPILE_SECONDS = 0.5
"""Programs that compile faster than this are not worth a disk round trip."""


def cache_dir() -> Path | None:
    """The cache folder, or ``None`` when ``$FRUGALRL_JAX_CACHE`` is ``off``."""
    value = os.environ.get(ENV_VAR, "").strip()
    if value.lower() in ("off", "0", "false", "none"):
        return None
    if value:
        return Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
    return Path(base) / "frugalrl" / "jax"


def enable_compilation_cache() -> Path | None:
    """Point JAX's persistent compilation cache at :func:`cache_dir` (idempotent).

    Returns:
      The folder in use, or ``None`` when disabled or the folder cannot be created (the
      run then simply compiles as usual).
    """
    folder = cache_dir()
    if folder is None:
        return None
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    import jax

    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_SECONDS)
    return folder
