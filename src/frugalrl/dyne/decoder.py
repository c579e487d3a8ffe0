"""The action decoder: minimum-norm one-sided inverse of a frozen e_a (thesis eq. 5.4).

With the encoder fixed, ``d_a`` minimises

    E_z [ ||e_a(d_a(z)) - z||² + λ Σ_i ||d_a(z)_i|| ]            (eq. 5.4, λ = 1e-4)

where ``z`` are encoder means of the random-policy action sequences (the encoder's
marginal, as in the authors' code), whitened per dimension with their mean and std, and
``e_a`` is also read in those whitened units; the norm penalty sums the Euclidean norm
of each of the k decoded actions, unsquared, as the authors' code does
(``norm_penalty="per_step"``, the default). Eq. 5.4 as printed penalises the squared
norm of the whole sequence, ``λ ||d_a(z)||² = λ Σ_i ||d_a(z)_i||²``
(``norm_penalty="squared"``). ``d_a`` is an MLP whose outputs go through ``tanh``,
so decoded actions lie in ``[-1, 1]`` and are mapped linearly onto the action space's
bounds. The embedded action space an agent sees is the box
``[-max_embedding, max_embedding]^{z_a}`` of whitened z (``max_embedding`` = the
largest whitened |z| seen), rescaled to ``[-1, 1]`` by the wrapper.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from frugalrl.core.errors import InputError
from frugalrl.core.networks import ACTIVATIONS, MLPParams, mlp_apply, mlp_init
from frugalrl.dyne.collect import WindowDataset
from frugalrl.dyne.model import (
    DynEModel,
    check_action_sequences,
    encode_actions_raw,
    normalise_actions,
)

NORM_PENALTIES = ("per_step", "squared")
"""Forms of eq. 5.4's action-norm penalty (:attr:`DecoderConfig.norm_penalty`)."""


@dataclass(frozen=True)
class DecoderConfig:
    """Hyperparameters of the action decoder (eq. 5.4)."""

    hidden: tuple[int, ...] = (400, 400)
    """Hidden widths of d_a."""
    activation: str = "selu"
    """Hidden activation."""
    norm_weight: float = 1e-4
    """λ, weight of the action-norm penalty."""
    norm_penalty: str = "per_step"
    """``"per_step"``: ``Σ_i ||a_i||``, the authors' code (unsquared norm of each decoded
    action); ``"squared"``: ``||a||² = Σ_i ||a_i||²``, eq. 5.4 as printed."""
    learning_rate: float = 1e-4
    """Adam step size."""
    batch_size: int = 128
    """z per minibatch."""
    steps: int = 10000
    """Adam updates."""


@dataclass(frozen=True)
class ActionEmbedding:
    """A trained DynE action space: frozen encoder, decoder and the z whitening.

    Attributes:
      k: raw actions per embedded action.
      action_low, action_high: ``(|A|,)`` bounds of one raw action.
      encoder: e_a parameters (``k|A| -> 2 z_a``, inputs in ``[-1, 1]``).
      decoder: d_a parameters (whitened ``z_a -> k|A|``, tanh outputs).
      z_mean, z_std: ``(z_a,)`` whitening of the encoder means.
      max_embedding: half-width of the embedded action box (whitened units).
      activation: hidden activation of both networks.
    """

    k: int
    action_low: np.ndarray
    action_high: np.ndarray
    encoder: MLPParams
    decoder: MLPParams
    z_mean: np.ndarray
    z_std: np.ndarray
    max_embedding: float
    activation: str = "selu"

    @property
    def action_dim(self) -> int:
        """|A|."""
        return int(self.action_low.shape[0])

    @property
    def embed_dim(self) -> int:
        """Size of the embedded action z."""
        return int(self.z_mean.shape[0])

    def encode(self, actions: Any) -> np.ndarray:
        """Whitened embedding (posterior mean) of raw sequences ``(..., k, |A|)``."""
        a = check_action_sequences(actions, self.k, self.action_dim)
        unit = normalise_actions(a, self.action_low, self.action_high)
        mu, _ = encode_actions_raw(self.encoder, unit, self.activation)
        return (np.asarray(mu) - self.z_mean) / self.z_std

    def decode(self, z: Any) -> np.ndarray:
        """Raw action sequences ``(..., k, |A|)`` for whitened embeddings ``(..., z_a)``."""
        zz = np.asarray(z, np.float32)
        if zz.ndim < 1 or zz.shape[-1] != self.embed_dim:
            raise InputError(f"z: expected shape (..., {self.embed_dim}), got {np.shape(z)}")
        if not np.all(np.isfinite(zz)):
            raise InputError("z: contains NaN or inf")
        unit = np.asarray(_decode_unit(self.decoder, jnp.asarray(zz), self.activation, self.k))
        return self.action_low + (unit + 1.0) * 0.5 * (self.action_high - self.action_low)


def _decode_unit(params: MLPParams, z: jax.Array, activation: str, k: int) -> jax.Array:
    out = jnp.tanh(mlp_apply(params, z, activation))
    return out.reshape((*out.shape[:-1], k, -1))


def decoder_loss(
    params: MLPParams,
    z: jax.Array,
    encoder: MLPParams,
    z_mean: jax.Array,
    z_std: jax.Array,
    k: int,
    activation: str,
    norm_weight: float,
    norm_penalty: str = "per_step",
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Eq. 5.4 on a batch of whitened z ``(B, z_a)``, averaged over the batch.

    Returns:
      ``(loss, {"recon", "norm"})``: recon = ``||white(e_a(d(z))) - z||²``, norm =
      ``Σ_i ||d(z)_i||`` (``norm_penalty="per_step"``) or ``Σ_i ||d(z)_i||²``
      (``"squared"``), decoded actions in ``[-1, 1]`` units.
    """
    if norm_penalty not in NORM_PENALTIES:
        raise InputError(f"norm_penalty: must be one of {NORM_PENALTIES}, got {norm_penalty!r}")
    a = _decode_unit(params, z, activation, k)
    mu, _ = encode_actions_raw(encoder, a, activation)
    z_hat = (mu - z_mean) / z_std
    recon = jnp.sum((z_hat - z) ** 2, axis=-1).mean()
    if norm_penalty == "squared":
        norm = jnp.sum(a**2, axis=(-2, -1)).mean()
    else:
        norm = jnp.sum(jnp.linalg.norm(a, axis=-1), axis=-1).mean()
    return recon + norm_weight * norm, {"recon": recon, "norm": norm}


@functools.partial(jax.jit, static_argnames=("k", "config"))
def _train_scan(
    params: Any,
    z_all: jax.Array,
    encoder: Any,
    z_mean: jax.Array,
    z_std: jax.Array,
    key: jax.Array,
    k: int,
    config: DecoderConfig,
) -> tuple[Any, jax.Array]:
    """``config.steps`` Adam steps of :func:`decoder_loss` on random minibatches of ``z_all``.

    Data and encoder are arguments rather than closed-over constants, so one compilation
    (and the persistent compile cache) serves every model of the same shapes.
    """
    opt = optax.adam(config.learning_rate)
    n = z_all.shape[0]

    def step(carry: Any, key: jax.Array) -> tuple[Any, jax.Array]:
        params, opt_state = carry
        z = z_all[jax.random.randint(key, (config.batch_size,), 0, n)]
        (loss, _), grads = jax.value_and_grad(decoder_loss, has_aux=True)(
            params,
            z,
            encoder,
            z_mean,
            z_std,
            k,
            config.activation,
            config.norm_weight,
            config.norm_penalty,
        )
        updates, opt_state = opt.update(grads, opt_state, params)
        return (optax.apply_updates(params, updates), opt_state), loss

    (params, _), losses = jax.lax.scan(
        step, (params, opt.init(params)), jax.random.split(key, config.steps)
    )
    return params, losses


def train_decoder(
    model: DynEModel,
    data: WindowDataset,
    key: jax.Array,
    config: DecoderConfig = DecoderConfig(),
) -> tuple[ActionEmbedding, np.ndarray]:
    """Fit d_a to a frozen e_a (eq. 5.4) on the encoder's marginal over ``data``.

    Args:
      model: a trained DynE model (its action encoder is held fixed).
      data: windows whose action sequences define the z distribution.
      key: PRNG key (initialisation and minibatches).
      config: hyperparameters.

    Returns:
      ``(embedding, losses)`` with the per-step loss ``(steps,)``.
    """
    if config.activation not in ACTIVATIONS:
        raise InputError(f"config.activation: unknown {config.activation!r}")
    if not config.norm_weight >= 0 or not config.learning_rate > 0:
        raise InputError("config.norm_weight, config.learning_rate: must be >= 0 and > 0")
    if config.batch_size < 1 or config.steps < 1:
        raise InputError("config.batch_size, config.steps: must be >= 1")
    if config.norm_penalty not in NORM_PENALTIES:
        raise InputError(
            f"config.norm_penalty: must be one of {NORM_PENALTIES}, got {config.norm_penalty!r}"
        )
    if data.k != model.k or data.action_dim != model.action_dim:
        raise InputError(
            f"data: windows of k={data.k}, |A|={data.action_dim} for a model of "
            f"k={model.k}, |A|={model.action_dim}"
        )
    act, k = model.config.activation, model.k
    if config.activation != act:
        raise InputError(
            f"config.activation: the decoder shares the encoder's activation {act!r}, "
            f"got {config.activation!r}"
        )
    encoder = jax.tree_util.tree_map(jnp.asarray, model.params["action_encoder"])
    unit = normalise_actions(data.actions, model.action_low, model.action_high)
    mu = np.asarray(encode_actions_raw(encoder, unit, act)[0])
    z_mean, z_std = mu.mean(0), mu.std(0)
    z_std = np.where(z_std > 1e-8, z_std, 1.0)
    z_all = jnp.asarray((mu - z_mean) / z_std, jnp.float32)
    max_embedding = float(np.abs(np.asarray(z_all)).max())
    k_init, k_train = jax.random.split(key)
    hidden = tuple(int(h) for h in config.hidden)
    params = mlp_init(k_init, (model.embed_dim, *hidden, k * model.action_dim))
    params, losses = _train_scan(
        params, z_all, encoder, jnp.asarray(z_mean), jnp.asarray(z_std), k_train, k, config
    )
    emb = ActionEmbedding(
        k=k,
        action_low=np.asarray(model.action_low, np.float32),
        action_high=np.asarray(model.action_high, np.float32),
        encoder=jax.tree_util.tree_map(np.asarray, model.params["action_encoder"]),
        decoder=jax.tree_util.tree_map(np.asarray, params),
        z_mean=np.asarray(z_mean, np.float32),
        z_std=np.asarray(z_std, np.float32),
        max_embedding=max_embedding,
        activation=act,
    )
    return emb, np.asarray(losses)
