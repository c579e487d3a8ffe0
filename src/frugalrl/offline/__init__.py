"""Offline RL from logged data: the one-step template and its multi-step and iterative
relatives (thesis ch. 7, App. 7.A-7.D).

Data (D4RL and Minari HDF5, the local generator, normalised scores), the pieces of
Alg. 3 (truncated-normal behaviour cloning, fitted Q evaluation, improvement
operators), the drivers, a d3rlpy-like :class:`OfflineAgent`, and the exact tabular
grid-world study of Figures 7.4 and 7.7.
"""

from frugalrl.offline.api import OfflineAgent, evaluate_policy
from frugalrl.offline.bc import (
    PolicyConfig,
    bc_loss,
    policy_head,
    policy_init,
    policy_log_prob,
    policy_mode,
    policy_sample,
)
from frugalrl.offline.dataset import OfflineDataset, concatenate, make_dataset, mix_episodes
from frugalrl.offline.diagnostics import kl_to_behaviour, monte_carlo_q, q_errors
from frugalrl.offline.drivers import (
    ALGOS,
    SWEEPS,
    FitResult,
    OfflineConfig,
    act,
    fit,
    make_config,
)
from frugalrl.offline.fqe import QConfig, fqe_loss, q_apply, q_init, soft_update, td_target
from frugalrl.offline.generate import collect, default_data_dir, generate_random
from frugalrl.offline.loaders import (
    detect_format,
    load_d4rl,
    load_dataset,
    load_minari,
    minari_root,
)
from frugalrl.offline.operators import (
    OPERATORS,
    LossContext,
    Operator,
    easy_bcq_select,
    exp_weighted_loss,
    exp_weights,
    get_operator,
    register_operator,
    reverse_kl_loss,
    unregister_operator,
)
from frugalrl.offline.scores import D4RL_REF, normalized_score, reference_returns
from frugalrl.offline.truncated_normal import (
    truncnorm_log_prob,
    truncnorm_mean,
    truncnorm_sample,
    truncnorm_var,
)
from frugalrl.offline.writer import write_d4rl, write_minari

__all__ = [
    "ALGOS",
    "D4RL_REF",
    "OPERATORS",
    "SWEEPS",
    "FitResult",
    "LossContext",
    "OfflineAgent",
    "OfflineConfig",
    "OfflineDataset",
    "Operator",
    "PolicyConfig",
    "QConfig",
    "act",
    "bc_loss",
    "collect",
    "concatenate",
    "default_data_dir",
    "detect_format",
    "easy_bcq_select",
    "evaluate_policy",
    "exp_weighted_loss",
    "exp_weights",
    "fit",
    "fqe_loss",
    "generate_random",
    "get_operator",
    "kl_to_behaviour",
    "load_d4rl",
    "load_dataset",
    "load_minari",
    "make_config",
    "make_dataset",
    "minari_root",
    "mix_episodes",
    "monte_carlo_q",
    "normalized_score",
    "policy_head",
    "policy_init",
    "policy_log_prob",
    "policy_mode",
    "policy_sample",
    "q_apply",
    "q_errors",
    "q_init",
    "reference_returns",
    "register_operator",
    "reverse_kl_loss",
    "soft_update",
    "td_target",
    "truncnorm_log_prob",
    "truncnorm_mean",
    "truncnorm_sample",
    "truncnorm_var",
    "unregister_operator",
    "write_d4rl",
    "write_minari",
]
