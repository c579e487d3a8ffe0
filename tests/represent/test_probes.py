from dataclasses import replace

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.represent.data import prepare_probe_data
from frugalrl.represent.probes import (
    ProbeConfig,
    metric_names,
    per_example_losses,
    train_probe,
    train_probes,
)

# Tiny probes: batch 16, so n=8 is full-batch (own group), n=16 is full-batch inside the
# random-batch group, n=40 and 70 draw random batches; max_parallel=2 forces two chunks
# (the second padded) for the 3-probe group.
CFG = ProbeConfig(
    hidden=(16,), steps=60, batch_size=16, learning_rate=1e-2, max_parallel=2, eval_batch_size=7
)
SIZES = {"classification": (40, 8, 70, 16), "regression": (40, 70, 16)}


def _data(task):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(120, 4))
    if task == "classification":
        y = (x[:, 0] + 0.5 * x[:, 1] > 0).astype(int) + (x[:, 2] > 1).astype(int)
    else:
        y = np.stack([x[:, 0] * 2 + x[:, 1] ** 2, np.sin(x[:, 2])], axis=1)
    return prepare_probe_data(x, y, task=task, seed=0)


def _subsets(n_train, task):
    rng = np.random.default_rng(1)
    return [rng.permutation(n_train)[:n] for n in SIZES[task]]


@pytest.mark.parametrize("task", ["classification", "regression"])
def test_vmapped_probes_equal_probes_trained_one_at_a_time(task):
    data = _data(task)
    subsets = _subsets(data.n_train, task)
    keys = jax.random.split(jax.random.key(3), len(subsets))
    counted = []
    stacked = train_probes(data, subsets, keys, CFG, progress=counted.append)
    assert sum(counted) == len(subsets)
    singles = [train_probe(data, subset, keys[i], CFG) for i, subset in enumerate(subsets)]
    for i, single in enumerate(singles):
        for a, b in zip(jax.tree.leaves(stacked), jax.tree.leaves(single), strict=True):
            np.testing.assert_allclose(np.asarray(a[i]), np.asarray(b), rtol=1e-4, atol=1e-5)
    looped = jax.tree.map(lambda *leaves: np.stack(leaves), *singles)
    loss_v = per_example_losses(stacked, data.x_val, data.y_val, task, data.num_classes, CFG)
    loss_1 = per_example_losses(looped, data.x_val, data.y_val, task, data.num_classes, CFG)
    for m in metric_names(task):
        np.testing.assert_allclose(loss_v[m], loss_1[m], rtol=1e-4, atol=1e-5)
    # Different subsets and keys give different probes.
    w = np.asarray(stacked[0]["w"])
    assert not np.allclose(w[0], w[1])


def _numpy_forward(params, i, x):
    h = x
    for layer in params[:-1]:
        h = np.maximum(h @ np.asarray(layer["w"][i]) + np.asarray(layer["b"][i]), 0.0)
    return h @ np.asarray(params[-1]["w"][i]) + np.asarray(params[-1]["b"][i])


@pytest.mark.parametrize("task", ["classification", "regression"])
def test_per_example_losses_match_numpy_reference(task):
    data = _data(task)
    cfg = ProbeConfig(hidden=(5, 6), max_parallel=2, eval_batch_size=7)
    sizes = (data.x_train.shape[1], 5, 6, data.out_dim)
    from frugalrl.core.networks import mlp_init

    params = jax.vmap(lambda k: mlp_init(k, sizes))(jax.random.split(jax.random.key(0), 3))
    got = per_example_losses(params, data.x_val, data.y_val, task, data.num_classes, cfg)
    assert set(got) == set(metric_names(task))
    for i in range(3):
        out = _numpy_forward(params, i, data.x_val.astype(np.float64))
        if task == "classification":
            logz = np.log(np.exp(out - out.max(1, keepdims=True)).sum(1)) + out.max(1)
            nll = logz - out[np.arange(len(out)), data.y_val]
            err = (out.argmax(1) != data.y_val).astype(float)
            np.testing.assert_allclose(got["nll"][i], nll, rtol=1e-4, atol=1e-5)
            np.testing.assert_allclose(got["error"][i], err)
        else:
            r2 = (out - data.y_val) ** 2
            nll = 0.5 * np.sum(r2 + np.log(2 * np.pi), axis=1)
            np.testing.assert_allclose(got["nll"][i], nll, rtol=1e-4, atol=1e-5)
            np.testing.assert_allclose(got["mse"][i], r2.mean(1), rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize(
    "kwargs,arg",
    [
        (dict(steps=0), "config.steps"),
        (dict(batch_size=-1), "config.batch_size"),
        (dict(max_parallel=0), "config.max_parallel"),
        (dict(hidden=(8, 0)), "config.hidden"),
        (dict(activation="swish"), "config.activation"),
        (dict(learning_rate=0.0), "config.learning_rate"),
    ],
)
def test_bad_config_raises(kwargs, arg):
    with pytest.raises(InputError, match=arg):
        ProbeConfig(**kwargs)


def test_bad_subsets_and_keys_raise():
    data = _data("classification")
    keys = jax.random.split(jax.random.key(0), 2)
    with pytest.raises(InputError, match=r"subsets\[1\]"):
        train_probes(data, [np.arange(5), np.array([0, data.n_train])], keys, CFG)
    with pytest.raises(InputError, match=r"subsets\[0\]"):
        train_probes(data, [np.array([], int), np.arange(3)], keys, CFG)
    with pytest.raises(InputError, match="keys"):
        train_probes(data, [np.arange(5)], keys, CFG)


def test_fixed_batch_schedule_matches_loop_and_draws_with_replacement():
    """``small_batches=False`` (reprieve's schedule): batch_size draws at every n."""
    data = _data("classification")
    cfg = ProbeConfig(
        hidden=(16,), steps=30, batch_size=16, learning_rate=1e-2, small_batches=False
    )
    subsets = _subsets(data.n_train, "classification")
    keys = jax.random.split(jax.random.key(5), len(subsets))
    stacked = train_probes(data, subsets, keys, cfg)
    for i, subset in enumerate(subsets):
        single = train_probe(data, subset, keys[i], cfg)
        for a, b in zip(jax.tree.leaves(stacked), jax.tree.leaves(single), strict=True):
            np.testing.assert_allclose(np.asarray(a[i]), np.asarray(b), rtol=1e-4, atol=1e-5)
    # The n=8 probe differs from its full-batch counterpart: the schedule really changed.
    full = train_probe(data, subsets[1], keys[1], replace(cfg, small_batches=True))
    assert not np.allclose(np.asarray(full[0]["w"]), np.asarray(stacked[0]["w"][1]))
