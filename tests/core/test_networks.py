import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.core import mlp_apply, mlp_flops_per_example, mlp_init


def test_mlp_matches_numpy_reference():
    params = mlp_init(jax.random.key(0), (3, 5, 2))
    x = np.random.default_rng(0).normal(size=(4, 3)).astype(np.float32)
    w0, b0 = np.asarray(params[0]["w"]), np.asarray(params[0]["b"])
    w1, b1 = np.asarray(params[1]["w"]), np.asarray(params[1]["b"])
    expected = np.maximum(x @ w0 + b0, 0.0) @ w1 + b1
    np.testing.assert_allclose(np.asarray(mlp_apply(params, jnp.asarray(x))), expected, rtol=1e-5)


def test_mlp_init_is_keyed_and_vmappable():
    keys = jax.random.split(jax.random.key(1), 3)
    stacked = jax.vmap(lambda k: mlp_init(k, (2, 4, 1)))(keys)
    assert stacked[0]["w"].shape == (3, 2, 4)
    assert not np.allclose(stacked[0]["w"][0], stacked[0]["w"][1])
    single = mlp_init(keys[2], (2, 4, 1))
    np.testing.assert_allclose(stacked[0]["w"][2], single[0]["w"])


def test_mlp_init_rejects_bad_sizes():
    with pytest.raises(ValueError, match="sizes"):
        mlp_init(jax.random.key(0), (3,))
    with pytest.raises(ValueError, match="sizes"):
        mlp_init(jax.random.key(0), (3, 0, 1))


def test_flops_count():
    assert mlp_flops_per_example((10, 20, 3)) == 2 * (10 * 20 + 20 * 3)
