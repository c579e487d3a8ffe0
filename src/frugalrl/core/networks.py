"""Small functional networks: parameters are plain pytrees so they vmap cleanly.

A population of networks (seeds, probes, hyperparameters) is ``jax.vmap(mlp_init)``
over keys; no module objects hold state.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp

MLPParams = list[dict[str, jax.Array]]

ACTIVATIONS: dict[str, Callable[[jax.Array], jax.Array]] = {
    "relu": jax.nn.relu,
    "tanh": jnp.tanh,
    "selu": jax.nn.selu,
    "elu": jax.nn.elu,
    "gelu": jax.nn.gelu,
}


def mlp_init(key: jax.Array, sizes: Sequence[int], dtype: jnp.dtype = jnp.float32) -> MLPParams:
    """Initialise an MLP with LeCun-normal weights and zero biases.

    Args:
      key: PRNG key.
      sizes: layer widths including input and output, e.g. ``(784, 512, 512, 10)``.
      dtype: parameter dtype.

    Returns:
      A list of ``{"w": (d_in, d_out), "b": (d_out,)}`` dicts, one per layer.
    """
    if len(sizes) < 2:
        raise ValueError(f"sizes must list at least an input and an output width, got {sizes}")
    if any(int(s) < 1 for s in sizes):
        raise ValueError(f"sizes must be positive, got {sizes}")
    keys = jax.random.split(key, len(sizes) - 1)
    params: MLPParams = []
    for k, d_in, d_out in zip(keys, sizes[:-1], sizes[1:], strict=True):
        w = jax.random.normal(k, (d_in, d_out), dtype) / jnp.sqrt(jnp.asarray(d_in, dtype))
        params.append({"w": w, "b": jnp.zeros((d_out,), dtype)})
    return params


def mlp_apply(params: MLPParams, x: jax.Array, activation: str = "relu") -> jax.Array:
    """Apply an MLP; the activation follows every layer except the last.

    Args:
      params: parameters from :func:`mlp_init`.
      x: inputs of shape ``(..., d_in)``.
      activation: one of ``ACTIVATIONS``.

    Returns:
      Outputs of shape ``(..., d_out)``.
    """
    act = ACTIVATIONS[activation]
    for layer in params[:-1]:
        x = act(x @ layer["w"] + layer["b"])
    last = params[-1]
    return x @ last["w"] + last["b"]


def mlp_flops_per_example(sizes: Sequence[int]) -> int:
    """Multiply-add FLOPs of one forward pass through an MLP (2 FLOPs per MAC, biases
    and activations not counted).

    Args:
      sizes: layer widths including input and output.

    Returns:
      FLOPs per example.
    """
    return int(sum(2 * a * b for a, b in zip(sizes[:-1], sizes[1:], strict=True)))
