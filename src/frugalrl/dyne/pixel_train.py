"""Training the pixel DynE models and the per-frame VAE on random-policy windows."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from frugalrl.core.conv import check_size
from frugalrl.core.errors import InputError
from frugalrl.dyne.pixel_config import PixelDynEConfig, check_config
from frugalrl.dyne.pixel_losses import cyclic_kl_weight, pixel_loss
from frugalrl.dyne.pixel_params import PixelModel, init_pixel_params
from frugalrl.dyne.pixels import PixelWindowDataset

ProgressFn = Callable[[int, dict[str, float]], None]


def train_pixel_model(
    data: PixelWindowDataset,
    key: jax.Array,
    config: PixelDynEConfig = PixelDynEConfig(),  # noqa: B008 - frozen dataclass, safe default
    *,
    progress: ProgressFn | None = None,
    log_every: int = 100,
) -> tuple[PixelModel, np.ndarray]:
    """Train S-DynE, SA-DynE, an ablation or the per-frame VAE on random-policy windows.

    Minibatches are drawn uniformly with replacement: windows for the DynE methods, single
    frames (every stored frame) for the VAE. Each update is one jitted call (step ``t``
    uses the key ``fold_in(k_train, t)``); a rolled ``lax.scan`` would save the dispatch
    but XLA's CPU backend runs these convolutions ~5x slower inside a loop. Every
    ``log_every`` steps ``progress(step, means)`` gets those steps' mean ``loss``, ``nll``,
    ``kl_state``, ``kl_action`` and ``kl_weight``.

    Args:
      data: from :func:`~frugalrl.dyne.pixels.collect_pixel_windows` (or built by hand).
      key: PRNG key (initialisation, minibatches, reparameterisation noise).
      config: hyperparameters.
      progress: optional callback.
      log_every: steps per chunk (>= 1).

    Returns:
      ``(model, losses)`` with ``losses`` the per-step training loss ``(steps,)``.
    """
    if not isinstance(data, PixelWindowDataset):
        raise InputError(f"data: expected a PixelWindowDataset, got {type(data).__name__}")
    check_config(config)
    if isinstance(log_every, bool) or int(log_every) != log_every or log_every < 1:
        raise InputError(f"log_every: must be an integer >= 1, got {log_every!r}")
    size = check_size(data.size)
    k_init, k_train = jax.random.split(key)
    params = init_pixel_params(
        k_init,
        config,
        size=size,
        stack=data.stack,
        action_dim=data.action_dim,
        k=data.k,
        predict_frames=data.predict_frames,
    )
    frames = jnp.asarray(data.frames)
    obs_index, target_index = jnp.asarray(data.obs_index), jnp.asarray(data.target_index)
    low, high = data.action_low, data.action_high
    actions = jnp.asarray(2.0 * (data.actions - low) / (high - low) - 1.0, jnp.float32)
    n_windows, n_frames = len(data), data.frames.shape[0]
    opt = optax.adam(config.learning_rate)
    total = config.steps

    def gather(index: jax.Array) -> jax.Array:
        x = frames[index]  # (B, F, H, W, 3)
        x = jnp.moveaxis(x, 1, 3)
        return x.reshape(*x.shape[:3], -1).astype(jnp.float32) / 255.0

    def step(carry: Any, inp: tuple[jax.Array, jax.Array]) -> tuple[Any, dict[str, jax.Array]]:
        params, opt_state = carry
        t, key = inp
        k_idx, k_noise = jax.random.split(key)
        if config.method == "vae":
            idx = jax.random.randint(k_idx, (config.batch_size,), 0, n_frames)
            img = frames[idx].astype(jnp.float32) / 255.0
            batch = (img, actions[: config.batch_size], img)
        else:
            idx = jax.random.randint(k_idx, (config.batch_size,), 0, n_windows)
            batch = (gather(obs_index[idx]), actions[idx], gather(target_index[idx]))
        w = cyclic_kl_weight(t, total, config.kl_cycles, config.kl_ramp)
        (loss, parts), grads = jax.value_and_grad(pixel_loss, has_aux=True)(
            params, batch, k_noise, config, w
        )
        updates, opt_state = opt.update(grads, opt_state, params)
        return (optax.apply_updates(params, updates), opt_state), {
            "loss": loss,
            "kl_weight": w,
            **parts,
        }

    @jax.jit
    def update(carry: Any, t: jax.Array) -> tuple[Any, dict[str, jax.Array]]:
        return step(carry, (t, jax.random.fold_in(k_train, t)))

    carry = (params, opt.init(params))
    losses = []
    done = 0
    while done < total:
        n = min(int(log_every), total - done)
        infos = []
        for t in range(done, done + n):
            carry, info = update(carry, jnp.asarray(t, jnp.int32))
            infos.append(info)
        done += n
        chunk = {name: np.asarray([i[name] for i in infos]) for name in infos[0]}
        losses.append(chunk["loss"])
        if progress is not None:
            progress(done, {name: float(np.mean(v)) for name, v in chunk.items()})
    model = PixelModel(
        config=config,
        params=jax.tree_util.tree_map(np.asarray, carry[0]),
        size=size,
        stack=data.stack,
        k=data.k,
        predict_frames=data.predict_frames,
        action_low=np.asarray(low, np.float32),
        action_high=np.asarray(high, np.float32),
    )
    return model, np.concatenate(losses)
