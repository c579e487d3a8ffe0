"""Suite-wide settings: the runner's compiled-program cache goes to a temporary folder."""

import os
import tempfile
from pathlib import Path

# Test workers share compiled programs through this folder instead of the user's cache.
os.environ.setdefault(
    "FRUGALRL_JAX_CACHE", str(Path(tempfile.gettempdir()) / "frugalrl-tests-jax-cache")
)
