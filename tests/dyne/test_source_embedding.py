"""A DynE action space trained on a source task and cached: norm weight, digest, cache."""

from __future__ import annotations

import hashlib
import json

import jax
import numpy as np
import pytest

from frugalrl.core.networks import mlp_init
from frugalrl.dyne.decoder import ActionEmbedding
from frugalrl.dyne.source_embedding import (
    EmbeddingConfig,
    cached_embedding,
    config_digest,
    decoder_norm_weight,
    train_source_embedding,
)


def _embedding(seed: int) -> ActionEmbedding:
    """A hand-built k = 2, |A| = 1, z_a = 1 embedding (untrained networks)."""
    k_enc, k_dec = jax.random.split(jax.random.key(seed))
    return ActionEmbedding(
        k=2,
        action_low=np.array([-1.0], np.float32),
        action_high=np.array([1.0], np.float32),
        encoder=mlp_init(k_enc, [2, 4, 2]),
        decoder=mlp_init(k_dec, [1, 4, 2]),
        z_mean=np.zeros(1, np.float32),
        z_std=np.ones(1, np.float32),
        max_embedding=1.5 + seed,
    )


def test_decoder_norm_weight_follows_the_authors_scaling():
    assert decoder_norm_weight(EmbeddingConfig(), 2) == pytest.approx(1e-4 * 128 * 2)
    assert decoder_norm_weight(EmbeddingConfig(), 7) == pytest.approx(1e-4 * 128 * 7)
    assert decoder_norm_weight(EmbeddingConfig(norm_weight=1e-4), 2) == 1e-4


def test_config_digest_is_sorted_json_sha256():
    what = {"b": [1, 2], "a": "x"}
    want = hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:12]
    assert config_digest(what) == want == config_digest({"a": "x", "b": [1, 2]})
    assert config_digest({"a": "y", "b": [1, 2]}) != want


def test_cached_embedding_trains_once(tmp_path):
    calls = []

    def train() -> ActionEmbedding:
        calls.append(1)
        return _embedding(len(calls))

    first, was_cached = cached_embedding(tmp_path / "emb", train)
    second, again = cached_embedding(tmp_path / "emb", train)
    assert (was_cached, again, len(calls)) == (False, True, 1)
    assert second.max_embedding == first.max_embedding == 2.5
    z = np.array([[0.3], [-0.2]], np.float32)
    np.testing.assert_array_equal(second.decode(z), first.decode(z))


@pytest.mark.slow
def test_train_source_embedding_on_reacher_joint_states():
    from frugalrl.envs import make_env

    tiny = EmbeddingConfig(data_steps=60, hidden=(4,), model_steps=2, decoder_steps=2)
    emb = train_source_embedding(tiny, make_env("frugalrl/ReacherVertical-v0"), 3, seed=0)
    assert emb.k == 3 and emb.action_dim == 2 and emb.embed_dim == 2
    assert emb.decode(np.zeros((1, 2))).shape == (1, 3, 2)
