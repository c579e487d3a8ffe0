"""Building blocks shared by every capability: functional networks, distributions,
target-network updates, transitions and the replay buffer, atomic file I/O, errors."""

from frugalrl.core.distributions import (
    boltzmann_log_probs,
    boltzmann_probs,
    boltzmann_sample,
    gaussian_log_prob,
    softmax_expectation,
    squash_log_std,
    tanh_gaussian_log_prob,
    tanh_gaussian_log_prob_of_action,
    tanh_gaussian_mode,
    tanh_gaussian_reparam,
    tanh_gaussian_sample,
    tanh_log_det_jacobian,
)
from frugalrl.core.errors import InputError
from frugalrl.core.io import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    exclusive_lock,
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
from frugalrl.core.replay import ReplayBuffer
from frugalrl.core.targets import hard_update, periodic_update, soft_update
from frugalrl.core.types import EnvSpec, Transition, bootstrap_mask

__all__ = [
    "ACTIVATIONS",
    "EnvSpec",
    "InputError",
    "MLPParams",
    "ReplayBuffer",
    "Transition",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "boltzmann_log_probs",
    "boltzmann_probs",
    "boltzmann_sample",
    "bootstrap_mask",
    "exclusive_lock",
    "gaussian_log_prob",
    "hard_update",
    "mlp_apply",
    "mlp_flops_per_example",
    "mlp_init",
    "periodic_update",
    "read_json",
    "soft_update",
    "softmax_expectation",
    "squash_log_std",
    "tanh_gaussian_log_prob",
    "tanh_gaussian_log_prob_of_action",
    "tanh_gaussian_mode",
    "tanh_gaussian_reparam",
    "tanh_gaussian_sample",
    "tanh_log_det_jacobian",
    "to_jsonable",
]
