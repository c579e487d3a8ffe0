"""Offline contextual bandits with overparameterised models (thesis ch. 6).

Data (§6.2.1, §6.6), learners (§6.2.3), off-policy value estimators (IPW, SNIPW, DM, DR
as in the Open Bandit Pipeline), the Definition 6.1 action-stability check, and the
chapter's diagnostics: action-stability test (Fig 6.1), regret decomposition into
approximation / estimation / bandit error (§6.3, Fig 6.2-6.3), learning curves.
"""

from frugalrl.bandits.classification import (
    LabelledData,
    classification_bandit,
    handcrafted_behaviour,
    load_digits_data,
    one_hot_rewards,
)
from frugalrl.bandits.data import (
    BanditDataset,
    make_dataset,
    resample_actions,
    sample_actions,
    stack_datasets,
)
from frugalrl.bandits.diagnostics import (
    RegretDecomposition,
    StabilityResult,
    action_stability,
    final_test_values,
    mean_off_diagonal,
    regret_decomposition,
    synthetic_datasets,
    synthetic_regret_decomposition,
    tv_distance_matrix,
)
from frugalrl.bandits.estimators import (
    dm_value,
    dr_value,
    in_sample_value,
    ips_value,
    snips_value,
    true_value,
)
from frugalrl.bandits.learners import (
    LearnerConfig,
    LearnerState,
    TrainResult,
    act,
    init,
    policy_probs,
    population_probs,
    population_q,
    q_values,
    train,
    train_dr,
    update,
)
from frugalrl.bandits.objectives import (
    dm_loss,
    dr_loss,
    dr_objective_coefficients,
    dr_objective_stable,
    full_feedback_loss,
    ips_loss,
    ips_objective_coefficients,
    linear_policy_objective_stable,
    policy_objective_stable,
    value_objective_stable,
)
from frugalrl.bandits.plots import plot_learning_curves, plot_regret_bars, plot_tv_heatmaps
from frugalrl.bandits.synthetic import SyntheticConfig, SyntheticProblem, make_synthetic_problem

__all__ = [
    "BanditDataset",
    "LabelledData",
    "LearnerConfig",
    "LearnerState",
    "RegretDecomposition",
    "StabilityResult",
    "SyntheticConfig",
    "SyntheticProblem",
    "TrainResult",
    "act",
    "action_stability",
    "classification_bandit",
    "dm_loss",
    "dm_value",
    "dr_loss",
    "dr_objective_coefficients",
    "dr_objective_stable",
    "dr_value",
    "full_feedback_loss",
    "handcrafted_behaviour",
    "in_sample_value",
    "init",
    "ips_loss",
    "ips_objective_coefficients",
    "ips_value",
    "linear_policy_objective_stable",
    "load_digits_data",
    "make_dataset",
    "make_synthetic_problem",
    "mean_off_diagonal",
    "one_hot_rewards",
    "plot_learning_curves",
    "plot_regret_bars",
    "plot_tv_heatmaps",
    "policy_objective_stable",
    "policy_probs",
    "population_probs",
    "population_q",
    "q_values",
    "regret_decomposition",
    "resample_actions",
    "sample_actions",
    "snips_value",
    "stack_datasets",
    "synthetic_datasets",
    "synthetic_regret_decomposition",
    "final_test_values",
    "train",
    "train_dr",
    "true_value",
    "tv_distance_matrix",
    "update",
    "value_objective_stable",
]
