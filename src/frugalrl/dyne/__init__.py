"""Dynamics-aware embeddings (DynE, thesis ch. 5): a learned k-step action space.

Pipeline: :func:`collect_random_windows` (uniform random policy) -> :func:`train_dyne`
(eq. 5.1-5.3) -> :func:`train_decoder` (eq. 5.4) -> :func:`save_embedding` /
:func:`load_embedding` -> :class:`DynEActionWrapper` around any env.
"""

from frugalrl.dyne.collect import WindowDataset, collect_random_windows
from frugalrl.dyne.decoder import ActionEmbedding, DecoderConfig, decoder_loss, train_decoder
from frugalrl.dyne.model import (
    DynEConfig,
    DynEModel,
    dyne_loss,
    encode_actions,
    gaussian_nll_per_dim,
    init_dyne_params,
    kl_diag_gaussian_std_normal,
    predict_delta,
    train_dyne,
)
from frugalrl.dyne.pixel_config import PIXEL_PRESETS, PixelDynEConfig
from frugalrl.dyne.pixel_encode import encode as encode_pixels
from frugalrl.dyne.pixel_encode import predict_future_frames
from frugalrl.dyne.pixel_losses import pixel_loss
from frugalrl.dyne.pixel_params import PixelModel
from frugalrl.dyne.pixel_storage import load_pixel_model, save_pixel_model
from frugalrl.dyne.pixel_train import train_pixel_model
from frugalrl.dyne.pixel_wrapper import PixelEmbeddingWrapper
from frugalrl.dyne.pixels import PixelStack, PixelWindowDataset, collect_pixel_windows
from frugalrl.dyne.state_wrapper import DynEStateWrapper, encode_states
from frugalrl.dyne.storage import check_compatible, load_embedding, save_embedding
from frugalrl.dyne.td3 import (
    DYNE_TD3_PRESETS,
    TARGET_SMOOTHINGS,
    DynETD3State,
    authors_target_smoothing,
    init_dyne_td3,
)
from frugalrl.dyne.td3_learner import (
    DynETD3History,
    DynETD3Learner,
    DynETD3LearnerState,
    evaluate_dyne_td3,
    train_dyne_td3,
)
from frugalrl.dyne.td3_losses import PlanBatch, plan_targets
from frugalrl.dyne.value_smoothness import (
    active_dims,
    collect_reacher_states,
    final_distance,
    knn_value_variance,
    linear_r2,
    neighbours,
    reacher_policy_values,
    standardise,
    td3_state_values,
    tsne_2d,
)
from frugalrl.dyne.wrapper import DynEActionWrapper

__all__ = [
    "PIXEL_PRESETS",
    "PixelDynEConfig",
    "PixelEmbeddingWrapper",
    "PixelModel",
    "PixelStack",
    "PixelWindowDataset",
    "collect_pixel_windows",
    "encode_pixels",
    "load_pixel_model",
    "pixel_loss",
    "predict_future_frames",
    "save_pixel_model",
    "train_pixel_model",
    "DYNE_TD3_PRESETS",
    "TARGET_SMOOTHINGS",
    "DynETD3History",
    "DynETD3Learner",
    "DynETD3LearnerState",
    "DynETD3State",
    "DynEStateWrapper",
    "PlanBatch",
    "authors_target_smoothing",
    "encode_states",
    "evaluate_dyne_td3",
    "init_dyne_td3",
    "plan_targets",
    "train_dyne_td3",
    "ActionEmbedding",
    "DecoderConfig",
    "DynEActionWrapper",
    "DynEConfig",
    "DynEModel",
    "WindowDataset",
    "check_compatible",
    "collect_random_windows",
    "decoder_loss",
    "dyne_loss",
    "encode_actions",
    "gaussian_nll_per_dim",
    "init_dyne_params",
    "kl_diag_gaussian_std_normal",
    "load_embedding",
    "predict_delta",
    "save_embedding",
    "train_decoder",
    "train_dyne",
    "active_dims",
    "collect_reacher_states",
    "final_distance",
    "knn_value_variance",
    "linear_r2",
    "neighbours",
    "reacher_policy_values",
    "standardise",
    "td3_state_values",
    "tsne_2d",
]
