"""The parity task of thesis §4.3.1 and its two representations.

``y = <x, s> mod 2`` for ``x`` uniform on ``{0,1}^d`` and a fixed nonzero ``s``. The
``noisy_label`` representation is ``z = y xor e`` with ``e ~ Bernoulli(alpha)``: one
feature whose loss floor is ``H(alpha)`` and which a probe learns from a handful of
examples. The ``raw_bits`` representation is ``x`` itself: zero loss in the limit, but a
probe must see most of the ``2^d`` inputs to get there.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.errors import InputError

PARITY_REPRESENTATIONS = ("noisy_label", "raw_bits")
"""The two representations of §4.3.1."""


def binary_entropy(p: float) -> float:
    """``H(p)`` in nats: the loss floor of the noisy-label representation."""
    if p <= 0.0 or p >= 1.0:
        return 0.0
    return float(-p * math.log(p) - (1 - p) * math.log(1 - p))


def parity_data(
    bits: int, n: int, noise: float, seed: int, weight: int | None = None
) -> dict[str, np.ndarray]:
    """Draw ``n`` examples of the §4.3.1 task.

    Args:
      bits: input dimension ``d``.
      n: number of examples.
      noise: flip probability ``alpha`` of the noisy label.
      seed: seed of ``s``, the inputs and the noise.
      weight: number of ones of ``s`` (random positions); ``None``: uniform nonzero ``s``.

    Returns:
      ``{"s": (d,), "x": (n, d), "y": (n,), "z": (n,)}`` int32 arrays with
      ``y = <x, s> mod 2`` and ``z = y xor e``, ``e ~ Bernoulli(noise)``; ``s`` is nonzero.
    """
    if bits < 1:
        raise InputError(f"bits: must be at least 1, got {bits}")
    if weight is not None and not 1 <= weight <= bits:
        raise InputError(f"weight: must be in [1, {bits}], got {weight}")
    k_s, k_x, k_e = jax.random.split(jax.random.key(seed), 3)
    if weight is None:
        code = jax.random.randint(k_s, (), 1, 2**bits)  # uniform over nonzero s
        s = (code >> jnp.arange(bits)) & 1
    else:
        s = (jax.random.permutation(k_s, bits) < weight).astype(jnp.int32)
    x = jax.random.bernoulli(k_x, 0.5, (n, bits)).astype(jnp.int32)
    y = (x @ s) % 2
    e = jax.random.bernoulli(k_e, noise, (n,)).astype(jnp.int32)
    return {
        "s": np.asarray(s, np.int32),
        "x": np.asarray(x, np.int32),
        "y": np.asarray(y, np.int32),
        "z": np.asarray(y ^ e, np.int32),
    }


def parity_features(data: dict[str, np.ndarray], representation: str) -> np.ndarray:
    """The features of one representation: ``z`` as a 1-D float column, or the raw bits.

    Args:
      data: from :func:`parity_data`.
      representation: ``"noisy_label"`` or ``"raw_bits"``.

    Returns:
      ``(n, 1)`` or ``(n, d)`` float32 features.
    """
    if representation == "noisy_label":
        return data["z"].astype(np.float32)[:, None]
    if representation == "raw_bits":
        return data["x"].astype(np.float32)
    raise InputError(
        f"representation: must be one of {PARITY_REPRESENTATIONS}, got {representation!r}"
    )
