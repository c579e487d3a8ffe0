"""Fixtures shared by the experiment tests."""

import json
import os
import subprocess
import sys

import pytest

from frugalrl.core import compile_cache


@pytest.fixture
def fresh_interpreter():
    """``run(script, *args) -> dict``: run ``script`` in a new Python process, with
    ``MUJOCO_GL`` and ``DISPLAY`` unset as for a user (mujoco reads ``MUJOCO_GL`` once, at
    its first import), and return the JSON the script printed after ``"RESULT "``."""

    def run(script: str, *args: object) -> dict:
        env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
        folder = compile_cache.cache_dir()  # the suite's compiled programs (tests/conftest.py)
        if folder is not None:
            env["JAX_COMPILATION_CACHE_DIR"] = str(folder)
            env["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = str(
                compile_cache.MIN_COMPILE_SECONDS
            )
        out = subprocess.run(
            [sys.executable, "-c", script, *map(str, args)],
            env=env,
            capture_output=True,
            text=True,
            # generous: a loaded 2-core machine has taken 314 s for the pixel cells
            timeout=900,
        )
        assert out.returncode == 0, out.stderr[-3000:]
        return json.loads(out.stdout.split("RESULT ", 1)[1])

    return run
