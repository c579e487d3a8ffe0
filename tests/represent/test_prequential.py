import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.represent.curves import default_sizes
from frugalrl.represent.data import prepare_probe_data
from frugalrl.represent.prequential import prequential_codelength
from frugalrl.represent.probes import ProbeConfig, per_example_losses, train_probe

CFG = ProbeConfig(hidden=(16,), steps=60, batch_size=16, learning_rate=1e-2, max_parallel=4)
ENDS = (16, 40, 80, 150)


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(190, 4))
    y = (x[:, 0] - x[:, 2] > 0).astype(int)
    return prepare_probe_data(x, y, seed=0)


def test_prequential_matches_brute_force_loop(data):
    code = prequential_codelength(data, block_ends=ENDS, config=CFG, seed=4)
    # Documented derivation: order_key, probe_root = split(key(seed)).
    order_key, probe_root = jax.random.split(jax.random.key(4))
    order = np.asarray(jax.random.permutation(order_key, data.n_train))
    expected = [np.log(2) * ENDS[0]]
    for lo, hi in zip(ENDS[:-1], ENDS[1:], strict=True):
        params = train_probe(data, order[:lo], jax.random.fold_in(probe_root, lo), CFG)
        stacked = jax.tree.map(lambda a: a[None], params)
        block = order[lo:hi]
        nll = per_example_losses(
            stacked, data.x_train[block], data.y_train[block], data.task, data.num_classes, CFG
        )["nll"][0]
        expected.append(float(np.sum(nll.astype(np.float64))))
    np.testing.assert_array_equal(code.block_ends, ENDS)
    np.testing.assert_allclose(code.block_codelengths, expected, rtol=1e-4)
    assert code.total == pytest.approx(sum(expected), rel=1e-4)
    assert code.total == pytest.approx(code.block_codelengths.sum())
    # A learnable labelling codes shorter than the uniform code.
    assert code.total < np.log(2) * ENDS[-1]
    again = prequential_codelength(data, block_ends=ENDS, config=CFG, seed=4)
    assert again.total == code.total


def test_default_blocks_and_regression(data):
    rng = np.random.default_rng(1)
    x = rng.normal(size=(100, 3))
    reg = prepare_probe_data(x, x[:, :1] * 3 + 1, task="regression", seed=0)
    cfg = ProbeConfig(hidden=(16,), steps=60, batch_size=8, learning_rate=1e-2, max_parallel=8)
    code = prequential_codelength(reg, config=cfg)  # one group: every block end >= 8
    np.testing.assert_array_equal(code.block_ends, default_sizes(reg.n_train))
    assert code.block_codelengths[0] == pytest.approx(reg.uniform_cost() * code.block_ends[0])
    assert np.all(np.isfinite(code.block_codelengths))


def test_bad_arguments_raise(data):
    with pytest.raises(InputError, match="block_ends"):
        prequential_codelength(data, block_ends=(40, 16), config=CFG)
    with pytest.raises(InputError, match="block_ends"):
        prequential_codelength(data, block_ends=(16, 10**5), config=CFG)
    with pytest.raises(InputError, match="metric"):
        prequential_codelength(data, metric="error", config=CFG)


def test_single_block_is_the_uniform_code(data):
    code = prequential_codelength(data, block_ends=(50,), config=CFG)
    assert code.total == pytest.approx(50 * np.log(2))
