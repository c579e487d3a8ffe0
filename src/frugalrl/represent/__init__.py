"""Representation evaluation with loss-data curves (thesis ch. 4).

Build a loss-data curve per representation (:func:`loss_data_curve`), read measures off it
(:func:`compute_measures`: VA, MI, MDL, SDL, eSC with bootstrap intervals), or do both for
several representations at once (:func:`evaluate_representations` -> :class:`Comparison`).
"""

from frugalrl.represent.curves import LossDataCurve, default_sizes, loss_data_curve, refine_esc
from frugalrl.represent.data import ProbeData, prepare_probe_data
from frugalrl.represent.encoders import (
    TrainConfig,
    VAEArchitecture,
    cnn_features,
    cnn_init,
    cnn_logits,
    cnn_loss,
    train_cnn,
    train_vae,
    vae_features,
    vae_init,
    vae_loss,
)
from frugalrl.represent.evaluate import auto_epsilon, evaluate_representations
from frugalrl.represent.measures import (
    Measure,
    bootstrap_means,
    compute_measures,
    esc,
    mdl,
    mean_curve_ci,
    mi_estimate,
    sdl,
    va,
)
from frugalrl.represent.prequential import PrequentialCode, prequential_codelength
from frugalrl.represent.probes import ProbeConfig, per_example_losses, train_probe, train_probes
from frugalrl.represent.report import Comparison

__all__ = [
    "Comparison",
    "LossDataCurve",
    "Measure",
    "PrequentialCode",
    "ProbeConfig",
    "ProbeData",
    "auto_epsilon",
    "bootstrap_means",
    "compute_measures",
    "default_sizes",
    "esc",
    "evaluate_representations",
    "loss_data_curve",
    "mdl",
    "mean_curve_ci",
    "mi_estimate",
    "per_example_losses",
    "prepare_probe_data",
    "prequential_codelength",
    "refine_esc",
    "sdl",
    "train_probe",
    "train_probes",
    "va",
    "TrainConfig",
    "VAEArchitecture",
    "cnn_features",
    "cnn_init",
    "cnn_logits",
    "cnn_loss",
    "train_cnn",
    "train_vae",
    "vae_features",
    "vae_init",
    "vae_loss",
]
