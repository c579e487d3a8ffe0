"""A DynE action space trained once on a source task, cached on disk, reused elsewhere.

Thesis §5.6.1: per task family the action space (eq. 5.1-5.4) is trained on
uniform-random data of the simplest task, with the joint states as the state
(:class:`~frugalrl.dyne.joint_state.JointState`), and transferred unchanged to the other
tasks. :func:`train_source_embedding` does the training; :func:`cached_embedding` shares
the result between processes through a file-locked folder (the first caller trains and
saves, the others load), named by :func:`config_digest` of everything it depends on.

The decoder's action-norm weight follows the authors' code rather than the literal
λ = 1e-4 of :class:`~frugalrl.dyne.DecoderConfig`: their penalty is the norm summed over a
batch of 128 plans while the reconstruction term is averaged over batch and dimensions,
i.e. λ = 1e-4 · 128 · z_a in frugalrl's per-plan units (:func:`decoder_norm_weight`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax

from frugalrl.core.io import exclusive_lock
from frugalrl.dyne.collect import collect_random_windows
from frugalrl.dyne.decoder import ActionEmbedding, DecoderConfig, train_decoder
from frugalrl.dyne.joint_state import JointState
from frugalrl.dyne.model import DynEConfig, train_dyne
from frugalrl.dyne.storage import load_embedding, save_embedding

AUTHORS_NORM_WEIGHT = 1e-4
"""λ of eq. 5.4 in the authors' code, on a norm summed over the batch."""
AUTHORS_BATCH = 128
"""The authors' decoder batch size."""


@dataclass(frozen=True)
class EmbeddingConfig:
    """How the DynE action space of a family is trained (App. 5.B)."""

    data_steps: int = 4_000
    """Uniform-random-policy steps on the source task (thesis: 100K)."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden widths of encoder, predictor and decoder (thesis: 400, 400)."""
    model_steps: int = 1_200
    """Adam updates of the DynE model."""
    decoder_steps: int = 1_000
    """Adam updates of the decoder (eq. 5.4)."""
    learning_rate: float = 1e-3
    """Adam step size of both (thesis: 1e-4)."""
    norm_weight: float | None = None
    """λ of the decoder's action-norm penalty (eq. 5.4) in
    :func:`~frugalrl.dyne.decoder_loss`'s units; ``None``: ``1e-4 · 128 · z_a``, the
    weight the authors' code applies (λ = 1e-4 on the norm SUMMED over a batch of 128,
    against a reconstruction error AVERAGED over batch and the z_a dimensions)."""


PAPER_EMBEDDING = EmbeddingConfig(
    data_steps=100_000,
    hidden=(400, 400),
    model_steps=50_000,
    decoder_steps=20_000,
    learning_rate=1e-4,
)
"""App. 5.B's DynE training: 100K random steps, 400-unit networks, Adam 1e-4."""


def decoder_norm_weight(embedding: EmbeddingConfig, embed_dim: int) -> float:
    """λ of the decoder: ``embedding.norm_weight`` or the authors' ``1e-4 · 128 · z_a``."""
    if embedding.norm_weight is not None:
        return float(embedding.norm_weight)
    return AUTHORS_NORM_WEIGHT * AUTHORS_BATCH * int(embed_dim)


def config_digest(what: Mapping[str, Any]) -> str:
    """12 hex digits of the SHA-256 of ``what`` as sorted JSON: a cache folder's name part,
    so that a changed config never reuses a stale cache."""
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:12]


def train_source_embedding(
    embedding: EmbeddingConfig, env: Any, k: int, seed: int
) -> ActionEmbedding:
    """Train a DynE action space on uniform-random data of ``env``'s joint states.

    Args:
      embedding: training sizes.
      env: the source task (a MuJoCo env; wrapped in
        :class:`~frugalrl.dyne.joint_state.JointState` here, closed on return).
      k: plan length.
      seed: seeds the data collection and both trainings.

    Returns:
      The :class:`~frugalrl.dyne.ActionEmbedding`.
    """
    env = JointState(env)
    try:
        data = collect_random_windows(env, num_steps=embedding.data_steps, k=k, seed=seed)
    finally:
        env.close()
    key_model, key_dec = jax.random.split(jax.random.key(seed))
    hidden = tuple(int(h) for h in embedding.hidden)
    lr = float(embedding.learning_rate)
    model, _ = train_dyne(
        data, key_model, DynEConfig(hidden=hidden, steps=embedding.model_steps, learning_rate=lr)
    )
    dec_cfg = DecoderConfig(
        hidden=hidden,
        steps=embedding.decoder_steps,
        learning_rate=lr,
        norm_weight=decoder_norm_weight(embedding, model.embed_dim),
        batch_size=AUTHORS_BATCH,
    )
    emb, _ = train_decoder(model, data, key_dec, dec_cfg)
    return emb


def cached_embedding(
    folder: str | Path, train: Callable[[], ActionEmbedding]
) -> tuple[ActionEmbedding, bool]:
    """The embedding saved in ``folder``, or ``train()``'s, saved there first.

    Callers take turns through a file lock on ``folder``, so it is trained once however
    many processes ask at the same time.

    Args:
      folder: the embedding's cache folder (created if missing).
      train: trains the embedding when the folder holds none.

    Returns:
      ``(embedding, was_cached)``.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with exclusive_lock(folder / ".lock"):
        if (folder / "embedding.json").is_file():
            return load_embedding(folder), True
        emb = train()
        save_embedding(folder, emb)
        return emb, False
