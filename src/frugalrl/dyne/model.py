"""The DynE model (thesis §5.2.2, eq. 5.1-5.3; App. 5.B).

An action-sequence encoder ``e_a(a_1..a_k)`` and an optional state encoder ``e_s(s)``
output diagonal Gaussians; a predictor ``f(z_s, z_a)`` predicts the whitened state
change ``(s_{t+k} - s_t - mean) / std``. The loss per example is

    NLL(Δs | f(z_s, z_a)) / state_dim  +  β KL(e_s(s) || N(0, I))  +  γ KL(e_a(a) || N(0, I))

with ``z ~ e(.)`` by reparameterisation. The prediction density is an isotropic Gaussian
with fixed variance ``prediction_variance``; the default ½ makes the term equal to the
squared error divided by the state dimension (plus a constant), the authors' scaling, so
their KL weights carry over. Without a state encoder the predictor sees the whitened
state itself, ``f(s, z_a)``: the conditional predictor ``p(s' | s, a^k)`` of eq. 5.1
(the default, ``condition_on_state=True``). The authors' released code instead sets the
first state of every window to the zero delta before whitening and feeds that constant
to the predictor, so their flat-state model is action-only; ``condition_on_state=False``
reproduces it with a zero state input (the same widths; a constant input differs from
theirs only by a bias). ``deterministic=True`` is the ablation of §5.6.2: no noise and
no KL. Actions enter the encoder rescaled from the action space's bounds to ``[-1, 1]``.

Training (:func:`train_dyne`) is one jitted ``lax.scan`` over Adam steps on minibatches
drawn uniformly with replacement from a :class:`~frugalrl.dyne.collect.WindowDataset`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from frugalrl.core.errors import InputError
from frugalrl.core.networks import ACTIVATIONS, MLPParams, mlp_apply, mlp_init
from frugalrl.dyne.collect import WindowDataset


@dataclass(frozen=True)
class DynEConfig:
    """Hyperparameters of the DynE model and its training (App. 5.B)."""

    hidden: tuple[int, ...] = (400, 400)
    """Hidden widths of the encoders and the predictor (two layers of 400)."""
    activation: str = "selu"
    """Hidden activation (the authors use SELU)."""
    action_embed_dim: int | None = None
    """Size of z_a; ``None`` = one action's dimension |A| (App. 5.B)."""
    state_embed_dim: int | None = None
    """Size of z_s; ``None`` = no state encoder (the predictor sees the whitened state)."""
    kl_action: float = 1e-4
    """γ, weight of KL(e_a) (eq. 5.3; the authors' code uses 1e-4)."""
    kl_state: float = 1e-3
    """β, weight of KL(e_s) (eq. 5.2; App. 5.B: 1e-3 on states)."""
    prediction_variance: float = 0.5
    """Fixed variance of the Gaussian p(Δs | z_s, z_a) in whitened units."""
    deterministic: bool = False
    """Ablation: latents are the encoder means, no KL terms."""
    condition_on_state: bool = True
    """``True``: the predictor sees the state, ``f(s, z_a)`` (eq. 5.1, the thesis); ``False``:
    it sees a zero state, ``f(0, z_a)``, the authors' code's action-only predictor (needs
    ``state_embed_dim=None``)."""
    learning_rate: float = 1e-4
    """Adam step size."""
    batch_size: int = 128
    """Windows per minibatch."""
    steps: int = 20000
    """Adam updates."""


@dataclass(frozen=True)
class DynEModel:
    """A trained DynE model: parameters plus the fixed normalisation it was trained with.

    Attributes:
      config: the config it was trained with.
      params: ``{"action_encoder", "predictor"[, "state_encoder"]}`` MLP parameters.
      k: action-sequence length.
      action_low, action_high: bounds of one raw action, shape ``(|A|,)``.
      state_mean, state_std: whitening of the state inputs, shape ``(S,)``.
      delta_mean, delta_std: whitening of the target ``s_{t+k} - s_t``, shape ``(S,)``.
    """

    config: DynEConfig
    params: dict[str, MLPParams]
    k: int
    action_low: np.ndarray
    action_high: np.ndarray
    state_mean: np.ndarray
    state_std: np.ndarray
    delta_mean: np.ndarray
    delta_std: np.ndarray

    @property
    def action_dim(self) -> int:
        """|A|, one raw action's dimension."""
        return int(self.action_low.shape[0])

    @property
    def state_dim(self) -> int:
        """The state dimension S."""
        return int(self.state_mean.shape[0])

    @property
    def embed_dim(self) -> int:
        """Size of the action embedding z_a."""
        return int(self.params["action_encoder"][-1]["b"].shape[0]) // 2


def gaussian_nll_per_dim(mean: jax.Array, target: jax.Array, variance: float) -> jax.Array:
    """Isotropic Gaussian NLL divided by the dimension (eq. 5.1 with App. 5.B's scaling).

    Args:
      mean: predicted means ``(..., D)``.
      target: observed values ``(..., D)``.
      variance: the fixed variance of every dimension.

    Returns:
      ``(...,)``: ``mean_d [ (t_d - m_d)^2 / (2 var) + ½ log(2π var) ]``.
    """
    sq = (target - mean) ** 2 / (2.0 * variance)
    return jnp.mean(sq, axis=-1) + 0.5 * math.log(2.0 * math.pi * variance)


def kl_diag_gaussian_std_normal(mu: jax.Array, log_var: jax.Array) -> jax.Array:
    """KL(N(mu, diag exp(log_var)) || N(0, I)) summed over the last axis (eq. 5.2-5.3).

    Args:
      mu: means ``(..., D)``.
      log_var: log variances ``(..., D)``.

    Returns:
      ``(...,)``: ``½ Σ_d (mu² + σ² - 1 - log σ²)``.
    """
    return 0.5 * jnp.sum(mu**2 + jnp.exp(log_var) - 1.0 - log_var, axis=-1)


def _check_config(config: DynEConfig) -> None:
    if config.activation not in ACTIVATIONS:
        raise InputError(f"config.activation: unknown {config.activation!r}")
    if not config.hidden or any(int(h) < 1 for h in config.hidden):
        raise InputError(f"config.hidden: must be positive widths, got {config.hidden}")
    for name in ("action_embed_dim", "state_embed_dim"):
        v = getattr(config, name)
        if v is not None and int(v) < 1:
            raise InputError(f"config.{name}: must be >= 1 or None, got {v}")
    for name in ("kl_action", "kl_state"):
        if not getattr(config, name) >= 0:
            raise InputError(f"config.{name}: must be >= 0, got {getattr(config, name)}")
    if not config.prediction_variance > 0:
        raise InputError(
            f"config.prediction_variance: must be > 0, got {config.prediction_variance}"
        )
    if not config.learning_rate > 0:
        raise InputError(f"config.learning_rate: must be > 0, got {config.learning_rate}")
    if config.batch_size < 1 or config.steps < 1:
        raise InputError("config.batch_size, config.steps: must be >= 1")
    if not isinstance(config.condition_on_state, bool | np.bool_):
        raise InputError(
            f"config.condition_on_state: must be True or False, got {config.condition_on_state!r}"
        )
    if not config.condition_on_state and config.state_embed_dim is not None:
        raise InputError(
            "config.condition_on_state: False (an action-only predictor) leaves no input for "
            f"the state encoder of state_embed_dim={config.state_embed_dim}; use "
            "state_embed_dim=None"
        )


def _predictor_state(z_s: jax.Array, config: DynEConfig) -> jax.Array:
    """What the predictor sees of the state: ``z_s`` itself, or zeros when action-only."""
    return z_s if config.condition_on_state else jnp.zeros_like(z_s)


def init_dyne_params(
    key: jax.Array, state_dim: int, action_dim: int, k: int, config: DynEConfig
) -> dict[str, MLPParams]:
    """Initialise the encoders and the predictor.

    Args:
      key: PRNG key.
      state_dim: S.
      action_dim: |A|.
      k: action-sequence length (>= 1).
      config: the model config.

    Returns:
      ``{"action_encoder": k|A| -> hidden -> 2 z_a, "predictor": (z_s | S) + z_a -> hidden
      -> S[, "state_encoder": S -> hidden -> 2 z_s]}``.
    """
    if int(k) != k or k < 1:
        raise InputError(f"k: must be an integer >= 1, got {k!r}")
    _check_config(config)
    hidden = tuple(int(h) for h in config.hidden)
    za = config.action_embed_dim or action_dim
    k1, k2, k3 = jax.random.split(key, 3)
    params = {"action_encoder": mlp_init(k1, (k * action_dim, *hidden, 2 * za))}
    zs = state_dim
    if config.state_embed_dim is not None:
        zs = config.state_embed_dim
        params["state_encoder"] = mlp_init(k3, (state_dim, *hidden, 2 * zs))
    params["predictor"] = mlp_init(k2, (zs + za, *hidden, state_dim))
    return params


def _gaussian_head(out: jax.Array) -> tuple[jax.Array, jax.Array]:
    mu, log_var = jnp.split(out, 2, axis=-1)
    return mu, jnp.clip(log_var, -20.0, 10.0)


def normalise_actions(actions: Any, low: Any, high: Any) -> jax.Array:
    """Map raw actions from ``[low, high]`` to ``[-1, 1]`` (per dimension)."""
    low, high = jnp.asarray(low), jnp.asarray(high)
    return 2.0 * (jnp.asarray(actions) - low) / (high - low) - 1.0


def encode_actions_raw(
    params: MLPParams, actions_unit: jax.Array, activation: str
) -> tuple[jax.Array, jax.Array]:
    """``e_a`` on action sequences already in ``[-1, 1]``: ``(..., k, |A|) -> (mu, log_var)``."""
    flat = actions_unit.reshape((*actions_unit.shape[:-2], -1))
    return _gaussian_head(mlp_apply(params, flat, activation))


def dyne_loss(
    params: dict[str, MLPParams],
    batch: tuple[jax.Array, jax.Array, jax.Array],
    key: jax.Array,
    config: DynEConfig,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """The DynE objective (eq. 5.1-5.3) on a whitened minibatch, averaged over it.

    Args:
      params: from :func:`init_dyne_params`.
      batch: ``(states_white (B, S), actions_unit (B, k, |A|), delta_white (B, S))``.
      key: PRNG key for the reparameterised samples.
      config: the model config.

    Returns:
      ``(loss, {"nll", "kl_action", "kl_state"})`` (batch means).
    """
    s, a, target = batch
    act = config.activation
    ka, ks = jax.random.split(key)
    mu_a, lv_a = encode_actions_raw(params["action_encoder"], a, act)
    if config.deterministic:
        z_a = mu_a
    else:
        z_a = mu_a + jnp.exp(0.5 * lv_a) * jax.random.normal(ka, mu_a.shape)
    kl_a = kl_diag_gaussian_std_normal(mu_a, lv_a)
    kl_s = jnp.zeros_like(kl_a)
    if "state_encoder" in params:
        mu_s, lv_s = _gaussian_head(mlp_apply(params["state_encoder"], s, act))
        z_s = mu_s
        if not config.deterministic:
            z_s = mu_s + jnp.exp(0.5 * lv_s) * jax.random.normal(ks, mu_s.shape)
        kl_s = kl_diag_gaussian_std_normal(mu_s, lv_s)
    else:
        z_s = s
    z_s = _predictor_state(z_s, config)
    pred = mlp_apply(params["predictor"], jnp.concatenate([z_s, z_a], axis=-1), act)
    nll = gaussian_nll_per_dim(pred, target, config.prediction_variance)
    parts = {"nll": nll.mean(), "kl_action": kl_a.mean(), "kl_state": kl_s.mean()}
    loss = parts["nll"]
    if not config.deterministic:
        loss = loss + config.kl_state * parts["kl_state"] + config.kl_action * parts["kl_action"]
    return loss, parts


def _whiten_dataset(data: WindowDataset) -> dict[str, np.ndarray]:
    delta = data.next_states - data.states
    s_mean, s_std = data.states.mean(0), data.states.std(0)
    d_mean, d_std = delta.mean(0), delta.std(0)
    s_std = np.where(s_std > 1e-8, s_std, 1.0)
    d_std = np.where(d_std > 1e-8, d_std, 1.0)
    return {
        "state_mean": s_mean,
        "state_std": s_std,
        "delta_mean": d_mean,
        "delta_std": d_std,
    }


def _whitened(
    stats: dict[str, np.ndarray], data: WindowDataset
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The dataset in the model's units: ``(states_white, actions_unit, delta_white)``."""
    s = (data.states - stats["state_mean"]) / stats["state_std"]
    d = (data.next_states - data.states - stats["delta_mean"]) / stats["delta_std"]
    a = normalise_actions(data.actions, data.action_low, data.action_high)
    return jnp.asarray(s, jnp.float32), jnp.asarray(a, jnp.float32), jnp.asarray(d, jnp.float32)


@functools.partial(jax.jit, static_argnames=("config",))
def _train_scan(
    params: Any, batch_all: tuple[jax.Array, ...], key: jax.Array, config: DynEConfig
) -> tuple[Any, jax.Array]:
    """``config.steps`` Adam steps on random minibatches of ``batch_all`` (one ``lax.scan``).

    The data are arguments rather than closed-over constants, so one compilation (and the
    persistent compile cache) serves every dataset of the same shapes.
    """
    opt = optax.adam(config.learning_rate)
    n = batch_all[0].shape[0]

    def step(carry: Any, key: jax.Array) -> tuple[Any, jax.Array]:
        params, opt_state = carry
        k_idx, k_noise = jax.random.split(key)
        idx = jax.random.randint(k_idx, (config.batch_size,), 0, n)
        batch = tuple(x[idx] for x in batch_all)
        (loss, _), grads = jax.value_and_grad(dyne_loss, has_aux=True)(
            params, batch, k_noise, config
        )
        updates, opt_state = opt.update(grads, opt_state, params)
        return (optax.apply_updates(params, updates), opt_state), loss

    (params, _), losses = jax.lax.scan(
        step, (params, opt.init(params)), jax.random.split(key, config.steps)
    )
    return params, losses


def train_dyne(
    data: WindowDataset, key: jax.Array, config: DynEConfig = DynEConfig()
) -> tuple[DynEModel, np.ndarray]:
    """Train DynE on uniform-random-policy windows (§5.2.2, App. 5.B).

    Args:
      data: windows ``(s_t, a_t..a_{t+k-1}, s_{t+k})`` from :func:`collect_random_windows`.
      key: PRNG key (initialisation, minibatches, reparameterisation noise).
      config: hyperparameters.

    Returns:
      ``(model, losses)`` with ``losses`` the per-step training loss ``(steps,)``.
    """
    if not isinstance(data, WindowDataset):
        raise InputError(f"data: expected a WindowDataset, got {type(data).__name__}")
    _check_config(config)
    stats = _whiten_dataset(data)
    batch_all = _whitened(stats, data)
    k_init, k_train = jax.random.split(key)
    params = init_dyne_params(k_init, data.state_dim, data.action_dim, data.k, config)
    params, losses = _train_scan(params, batch_all, k_train, config)
    model = DynEModel(
        config=config,
        params=jax.tree_util.tree_map(np.asarray, params),
        k=data.k,
        action_low=np.asarray(data.action_low, np.float32),
        action_high=np.asarray(data.action_high, np.float32),
        **{name: np.asarray(v, np.float32) for name, v in stats.items()},
    )
    return model, np.asarray(losses)


def check_action_sequences(actions: Any, k: int, action_dim: int) -> np.ndarray:
    """Validate raw action sequences ``(..., k, |A|)``; returns them as float32.

    Raises:
      InputError naming ``actions`` when the trailing shape is not ``(k, |A|)`` or values
      are not finite.
    """
    a = np.asarray(actions, dtype=np.float32)
    if a.ndim < 2 or a.shape[-2:] != (k, action_dim):
        raise InputError(
            f"actions: expected shape (..., k={k}, |A|={action_dim}), got {np.shape(actions)}"
        )
    if not np.all(np.isfinite(a)):
        raise InputError("actions: contains NaN or inf")
    return a


def encode_actions(model: DynEModel, actions: Any) -> tuple[np.ndarray, np.ndarray]:
    """``e_a`` of raw action sequences: ``(..., k, |A|) -> (mu, log_var)`` each ``(..., z_a)``.

    Args:
      model: a trained model.
      actions: raw action sequences in the action space's units.

    Returns:
      The posterior mean and log variance of the action embedding.
    """
    a = check_action_sequences(actions, model.k, model.action_dim)
    unit = normalise_actions(a, model.action_low, model.action_high)
    mu, lv = encode_actions_raw(model.params["action_encoder"], unit, model.config.activation)
    return np.asarray(mu), np.asarray(lv)


def predict_delta(model: DynEModel, states: Any, actions: Any) -> np.ndarray:
    """Predicted ``s_{t+k} - s_t`` (un-whitened) from the posterior means (no noise).

    Args:
      model: a trained model.
      states: ``(B, S)`` raw states.
      actions: ``(B, k, |A|)`` raw action sequences.

    Returns:
      ``(B, S)`` predicted state changes in the environment's units.
    """
    s = np.asarray(states, np.float32)
    if s.ndim != 2 or s.shape[1] != model.state_dim:
        raise InputError(f"states: expected shape (B, {model.state_dim}), got {s.shape}")
    a = check_action_sequences(actions, model.k, model.action_dim)
    if a.shape[0] != s.shape[0]:
        raise InputError(f"actions: {a.shape[0]} sequences for {s.shape[0]} states")
    mu_a, _ = encode_actions(model, a)
    sw = (s - model.state_mean) / model.state_std
    act = model.config.activation
    if "state_encoder" in model.params:
        z_s, _ = _gaussian_head(mlp_apply(model.params["state_encoder"], jnp.asarray(sw), act))
    else:
        z_s = jnp.asarray(sw)
    z_s = _predictor_state(z_s, model.config)
    out = mlp_apply(model.params["predictor"], jnp.concatenate([z_s, mu_a], axis=-1), act)
    return np.asarray(out) * model.delta_std + model.delta_mean
