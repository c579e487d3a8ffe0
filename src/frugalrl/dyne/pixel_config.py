"""Hyperparameters of the pixel DynE models (App. 5.B) and their validation.

The methods and likelihoods are described in :mod:`frugalrl.dyne.pixel_model`.
"""

from __future__ import annotations

from dataclasses import dataclass

from frugalrl.core.errors import InputError

METHODS = ("s-dyne", "sa-dyne", "vae")
LIKELIHOODS = ("bernoulli", "gaussian")


@dataclass(frozen=True)
class PixelDynEConfig:
    """Model and training hyperparameters of the pixel representations (App. 5.B)."""

    method: str = "sa-dyne"
    """``"s-dyne"``, ``"sa-dyne"`` or ``"vae"`` (see :mod:`frugalrl.dyne.pixel_model`)."""
    deterministic: bool = False
    """Ablation: encoder means as latents, no noise, no KL (S-/SA-Deterministic)."""
    state_embed_dim: int = 100
    """Size of z_s (App. 5.B: 100); for ``"vae"`` the size per frame."""
    action_embed_dim: int | None = None
    """Size of z_a for SA-DynE; ``None`` = one action's dimension |A|."""
    base_channels: int = 32
    """Channels of the first conv layer; doubled at every halving (authors: 32)."""
    hidden: int = 400
    """Width of the dense layers (App. 5.B: 400)."""
    kl_state: float = 1.0
    """β, weight of KL(e_s) (App. 5.B: 1)."""
    kl_action: float = 1.0
    """γ, weight of KL(e_a) (App. 5.B: 1)."""
    likelihood: str = "bernoulli"
    """Pixel likelihood: ``"bernoulli"`` or ``"gaussian"``."""
    pixel_variance: float = 0.01
    """Variance of the Gaussian likelihood (pixels in [0, 1])."""
    nll_per_dim: bool = False
    """Divide the summed NLL by the number of target pixels (the authors' scaling)."""
    kl_cycles: int = 4
    """Cycles of the KL annealing schedule over training; 0 = constant weight 1."""
    kl_ramp: float = 0.5
    """Fraction of each cycle over which the KL weight rises linearly from 0 to 1."""
    learning_rate: float = 1e-4
    """Adam step size (App. 5.B: 1e-4)."""
    batch_size: int = 128
    """Windows (or frames for the VAE) per minibatch."""
    steps: int = 4000
    """Adam updates."""


PIXEL_PRESETS: dict[str, PixelDynEConfig] = {
    "paper": PixelDynEConfig(),
    "quick": PixelDynEConfig(
        state_embed_dim=16,
        base_channels=8,
        hidden=64,
        batch_size=32,
        steps=300,
        learning_rate=1e-3,
    ),
}
"""``paper``: App. 5.B sizes (z_s = 100, DCGAN widths, 400-unit dense layers); ``quick``:
a small model for CPU smoke runs."""


def check_config(config: PixelDynEConfig) -> None:
    """Raise :class:`InputError` naming the first bad field of ``config``."""
    if not isinstance(config, PixelDynEConfig):
        raise InputError(f"config: expected a PixelDynEConfig, got {type(config).__name__}")
    if config.method not in METHODS:
        raise InputError(f"config.method: must be one of {METHODS}, got {config.method!r}")
    if config.likelihood not in LIKELIHOODS:
        raise InputError(
            f"config.likelihood: must be one of {LIKELIHOODS}, got {config.likelihood!r}"
        )
    for name in ("state_embed_dim", "base_channels", "hidden", "batch_size", "steps"):
        v = getattr(config, name)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InputError(f"config.{name}: must be an integer >= 1, got {v!r}")
    if config.action_embed_dim is not None and int(config.action_embed_dim) < 1:
        raise InputError(
            f"config.action_embed_dim: must be >= 1 or None, got {config.action_embed_dim}"
        )
    for name in ("kl_state", "kl_action"):
        if not getattr(config, name) >= 0:
            raise InputError(f"config.{name}: must be >= 0, got {getattr(config, name)}")
    if not config.pixel_variance > 0:
        raise InputError(f"config.pixel_variance: must be > 0, got {config.pixel_variance}")
    if not config.learning_rate > 0:
        raise InputError(f"config.learning_rate: must be > 0, got {config.learning_rate}")
    if int(config.kl_cycles) != config.kl_cycles or config.kl_cycles < 0:
        raise InputError(f"config.kl_cycles: must be an integer >= 0, got {config.kl_cycles}")
    if not 0 < config.kl_ramp <= 1:
        raise InputError(f"config.kl_ramp: must be in (0, 1], got {config.kl_ramp}")
