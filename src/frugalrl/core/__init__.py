"""Building blocks shared by every capability: functional networks and atomic file I/O."""

from frugalrl.core.errors import InputError
from frugalrl.core.io import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    read_json,
    to_jsonable,
)
from frugalrl.core.networks import (
    ACTIVATIONS,
    MLPParams,
    mlp_apply,
    mlp_flops_per_example,
    mlp_init,
)

__all__ = [
    "InputError",
    "ACTIVATIONS",
    "MLPParams",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "mlp_apply",
    "mlp_flops_per_example",
    "mlp_init",
    "read_json",
    "to_jsonable",
]
