import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.core.targets import hard_update, periodic_update, soft_update


def _tree(v):
    return {"w": jnp.full((2, 2), v, jnp.float32), "b": [jnp.full((3,), 2 * v, jnp.float32)]}


def test_soft_update_is_polyak_average():
    new = soft_update(_tree(1.0), _tree(3.0), 0.25)
    np.testing.assert_allclose(new["w"], 1.0 + 0.25 * 2.0)
    np.testing.assert_allclose(new["b"][0], 0.75 * 2.0 + 0.25 * 6.0)
    np.testing.assert_allclose(soft_update(_tree(1.0), _tree(3.0), 1.0)["w"], 3.0)
    assert new["w"].dtype == jnp.float32


def test_hard_update_copies():
    new = hard_update(_tree(1.0), _tree(5.0))
    np.testing.assert_array_equal(new["b"][0], 10.0)


def test_periodic_update_only_on_multiples():
    step_fn = jax.jit(lambda t, o, s: periodic_update(t, o, s, period=2, tau=0.5))
    target = _tree(0.0)
    seen = []
    for step in range(1, 5):
        target = step_fn(target, _tree(8.0), jnp.int32(step))
        seen.append(float(target["w"][0, 0]))
    assert seen == [0.0, 4.0, 4.0, 6.0]
    hard = jax.jit(lambda t, o, s: periodic_update(t, o, s, period=3))
    assert float(hard(_tree(0.0), _tree(8.0), jnp.int32(3))["w"][0, 0]) == 8.0
    assert float(hard(_tree(0.0), _tree(8.0), jnp.int32(4))["w"][0, 0]) == 0.0
    with pytest.raises(ValueError, match="period"):
        periodic_update(_tree(0.0), _tree(1.0), jnp.int32(1), period=0)
