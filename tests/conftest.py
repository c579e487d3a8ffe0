"""Suite-wide settings: every test process shares one persistent compilation cache.

Many tests build fresh learners whose jitted closures compile the same programs again,
and the fresh-interpreter tests recompile what their parent already has; JAX's
persistent cache (``frugalrl.core.compile_cache``) turns those into loads. It holds
compiled code only, never a result, and lives in a temporary folder, not the user's.
"""

import os
import tempfile
from pathlib import Path

os.environ.setdefault(
    "FRUGALRL_JAX_CACHE", str(Path(tempfile.gettempdir()) / "frugalrl-tests-jax-cache")
)

from frugalrl.core.compile_cache import enable_compilation_cache  # noqa: E402

enable_compilation_cache()  # this process; tests/experiments' fresh interpreters too
