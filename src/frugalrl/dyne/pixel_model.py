"""DynE from pixels: S-DynE, SA-DynE, their deterministic ablations and a per-frame VAE
(thesis §5.6.2, App. 5.A.1, App. 5.B "Training on pixels").

Networks (DCGAN style, Radford et al. 2015, from :mod:`frugalrl.core.conv`; channel-last
``(B, H, W, C)`` frames):

* state encoder ``e_s``: 4x4 stride-2 convolutions ``size -> size/2 -> ... -> 4`` with
  ``base_channels * 2^i`` channels and leaky-ReLU(0.2), a dense layer of ``hidden`` units,
  then a diagonal-Gaussian head ``(mu, log_var)`` of size ``state_embed_dim`` (100 in the
  paper preset);
* action encoder ``e_a`` (SA-DynE): an MLP ``k|A| -> hidden -> hidden -> 2 z_a`` (SELU),
  ``z_a`` = |A| by default (App. 5.B);
* predictor ``f``: an MLP ``-> hidden -> hidden`` (ReLU), a dense layer to a 4x4 map and
  4x4 stride-2 transposed convolutions back to ``size x size`` with ``3P`` output channels:
  the logits of the ``P`` = 2 latest frames of the stack at ``t+k`` (App. 5.B).

Methods (``PixelDynEConfig.method``):

* ``"s-dyne"``: ``f(z_s, a_1..a_k)``, the raw actions (rescaled to [-1, 1]) feed the
  predictor directly; KL on ``z_s`` only;
* ``"sa-dyne"``: ``f(z_s, z_a)`` with ``z_a ~ e_a(a_1..a_k)``; KL on both (eq. 5.1-5.3);
* ``"vae"``: the single-frame baseline: ``e_s`` of ONE frame, ``f(z)`` reconstructs that
  frame; a stack is encoded frame by frame and the means concatenated (§5.6.2);
* ``deterministic=True`` (S-/SA-Deterministic): the same prediction objective, latents are
  the encoder means, no noise and no KL.

Loss per example (:mod:`frugalrl.dyne.pixel_losses`): ``NLL(target | logits)`` summed over
pixels (divided by their number when ``nll_per_dim``) ``+ w_t (β KL(e_s) + γ KL(e_a))`` with
the cyclic annealing weight ``w_t`` (Liu et al. 2019a, App. 5.B). The likelihood is Bernoulli
on pixels in [0, 1] (the authors' binary cross-entropy) or an isotropic Gaussian with
fixed variance on ``sigmoid(logits)``. Defaults follow the thesis text, β = γ = 1 on a
summed likelihood, i.e. a variational lower bound on p(s'|s, a); the authors' code instead
divides the likelihood by the pixel count and uses β = γ = 5e-7 (set ``nll_per_dim=True``
to follow it). Departures: no batch normalisation (the authors' DCGAN nets have it), one
predictor emitting both frames (theirs has one per frame).

The S-/SA-DynE predictor always sees the state, ``f(z_s, ·)`` with ``z_s ~ e_s`` of the
real frame stack at ``t``: that encoder is what the pixel experiments keep. The authors'
pixel code feeds the real stack too (their pixel data are neither deltas nor whitened),
so the action-only question of the flat-state model (``DynEConfig.condition_on_state``)
does not arise here and the pixel config has no such option.

The pieces live in modules with one job each, and this module re-exports their public
names: :mod:`~frugalrl.dyne.pixel_config` (config, presets, validation),
:mod:`~frugalrl.dyne.pixel_params` (parameter trees, :class:`PixelModel`),
:mod:`~frugalrl.dyne.pixel_losses` (the objective), :mod:`~frugalrl.dyne.pixel_encode`
(representation and prediction), :mod:`~frugalrl.dyne.pixel_train` (training) and
:mod:`~frugalrl.dyne.pixel_storage` (save and load); the conv nets are
:mod:`frugalrl.core.conv`.
"""

from frugalrl.core.conv import (
    check_size,
    conv_decoder_apply,
    conv_encoder_apply,
    init_conv_decoder,
    init_conv_encoder,
)
from frugalrl.dyne.model import kl_diag_gaussian_std_normal
from frugalrl.dyne.pixel_config import (
    LIKELIHOODS,
    METHODS,
    PIXEL_PRESETS,
    PixelDynEConfig,
    check_config,
)
from frugalrl.dyne.pixel_encode import encode, predict_future_frames, state_embedding
from frugalrl.dyne.pixel_losses import bernoulli_nll, cyclic_kl_weight, gaussian_nll, pixel_loss
from frugalrl.dyne.pixel_params import Params, PixelModel, init_pixel_params
from frugalrl.dyne.pixel_storage import FORMAT, VERSION, load_pixel_model, save_pixel_model
from frugalrl.dyne.pixel_train import ProgressFn, train_pixel_model

kl_std_normal = kl_diag_gaussian_std_normal
"""The earlier name of :func:`~frugalrl.dyne.model.kl_diag_gaussian_std_normal`, kept so
code written against this module still runs."""

__all__ = [
    "FORMAT",
    "LIKELIHOODS",
    "METHODS",
    "PIXEL_PRESETS",
    "VERSION",
    "Params",
    "PixelDynEConfig",
    "PixelModel",
    "ProgressFn",
    "bernoulli_nll",
    "check_config",
    "check_size",
    "conv_decoder_apply",
    "conv_encoder_apply",
    "cyclic_kl_weight",
    "encode",
    "gaussian_nll",
    "init_conv_decoder",
    "init_conv_encoder",
    "init_pixel_params",
    "kl_std_normal",
    "load_pixel_model",
    "pixel_loss",
    "predict_future_frames",
    "save_pixel_model",
    "state_embedding",
    "train_pixel_model",
]
