import math

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.represent.data import prepare_probe_data


def _xy(n=50, d=3, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, d)) * np.array([1.0, 5.0, 0.1])[:d] + 3.0
    y = (x[:, 0] > 3.0).astype(int)
    return x, y


def _bad_cases():
    x, y = _xy()
    x_nan = x.copy()
    x_nan[7, 1] = np.nan
    x_inf = x.copy()
    x_inf[4, 0] = np.inf
    y_frac = y.astype(float)
    y_frac[3] = 0.5
    return [
        (dict(features=x, labels=y[:-1]), "labels", "differs"),
        (dict(features=x_nan, labels=y), "features", "NaN at row 7"),
        (dict(features=x_inf, labels=y), "features", "inf at row 4"),
        (dict(features=x, labels=y_frac), "labels", "non-integer"),
        (dict(features=x, labels=np.array(["a"] * 50)), "labels", "integers"),
        (dict(features=x[:0], labels=y[:0]), "features", "empty"),
        (dict(features=x[:, 0], labels=y), "features", "2-D"),
        (dict(features=x[None], labels=y), "features", "2-D"),
        (dict(features=x, labels=y[:, None]), "labels", "1-D"),
        (dict(features=x, labels=y, val_fraction=0.0), "val_fraction", "(0, 1)"),
        (dict(features=x, labels=y, val_fraction=1.0), "val_fraction", "(0, 1)"),
        (dict(features=x, labels=y, val_fraction=-0.3), "val_fraction", "(0, 1)"),
        (dict(features=x, labels=y, val_fraction=0.001), "val_fraction", "empty"),
        (dict(features=x, labels=y, task="ranking"), "task", "ranking"),
        (dict(features=lambda b: b, labels=y), "inputs", "callable"),
        (dict(features=x, labels=y, inputs=x), "inputs", "only used"),
        (dict(features=x, labels=y, val_labels=y), "val_labels", "without"),
        (dict(features=x, labels=y, val_features=x), "val_labels", "required"),
        (dict(features=x, labels=y, val_features=x[:, :2], val_labels=y), "val_features", "2"),
        (dict(features=x, labels=y, val_features=x, val_labels=y[:10]), "val_labels", "differs"),
        (dict(features=x, labels=y, val_features=x_nan, val_labels=y), "val_features", "NaN"),
        (
            dict(features=x, labels=np.zeros(50, int), val_features=x, val_labels=y),
            "val_labels",
            "class 1",
        ),
        (dict(features=x, labels=np.full(50, np.nan), task="regression"), "labels", "NaN"),
        (dict(features=x, labels=np.zeros((50, 2, 2)), task="regression"), "labels", "(N, T)"),
        (dict(features=lambda b: b[:, 0], labels=y, inputs=x), "features", "callable"),
        (dict(features=x, labels=y, whiten="pca"), "whiten", "pca"),
        (dict(features=x, labels=y, whiten="Global"), "whiten", "per_feature"),
        (dict(features=x, labels=y, whiten=None), "whiten", "None"),
        (dict(features=x, labels=y, whiten=True), "whiten", "True"),
    ]


@pytest.mark.parametrize("kwargs,arg,fragment", _bad_cases())
def test_bad_inputs_raise_input_error_naming_the_argument(kwargs, arg, fragment):
    with pytest.raises(InputError) as info:
        prepare_probe_data(**kwargs)
    message = str(info.value)
    assert message.startswith(arg + ":"), message
    assert fragment in message, message


def test_class_only_in_random_validation_split_is_rejected():
    x, _ = _xy(n=20)
    y = np.zeros(20, int)
    y[5] = 1  # a single example of class 1 lands in one split only
    errors = 0
    for seed in range(6):
        try:
            data = prepare_probe_data(x, y, seed=seed, val_fraction=0.5)
            assert data.num_classes == 2
        except InputError as e:
            assert str(e).startswith("labels:") and "validation split" in str(e)
            errors += 1
    assert 0 < errors < 6


def test_standardisation_uses_training_statistics_only_and_copies():
    x, y = _xy(n=60)
    xv = x[:20] * 3.0 + 10.0
    x[:, 2] = 4.2  # a constant column
    xv[:, 2] = 7.0
    x_before, xv_before, y_before = x.copy(), xv.copy(), y.copy()
    data = prepare_probe_data(x, y, val_features=xv, val_labels=y[:20])
    np.testing.assert_array_equal(x, x_before)
    np.testing.assert_array_equal(xv, xv_before)
    np.testing.assert_array_equal(y, y_before)
    assert data.x_train.dtype == np.float32 and data.x_val.dtype == np.float32
    mean, std = x.mean(0), x.std(0)
    std[2] = 1.0
    np.testing.assert_allclose(data.x_train.mean(0), 0.0, atol=1e-5)
    np.testing.assert_allclose(data.x_train[:, :2].std(0), 1.0, atol=1e-5)
    np.testing.assert_allclose(data.x_train[:, 2], 0.0, atol=1e-6)
    np.testing.assert_allclose(data.x_val, (xv - mean) / std, rtol=1e-5, atol=1e-5)
    # Validation statistics are not those of the training set.
    assert abs(float(data.x_val[:, 0].mean())) > 1.0


def test_random_split_is_seeded_and_reproducible():
    n = 100
    x = np.arange(n, dtype=float)[:, None] * np.array([[1.0, -1.0]])
    y = np.arange(n) % 3
    a = prepare_probe_data(x, y, seed=1, val_fraction=0.25)
    b = prepare_probe_data(x, y, seed=1, val_fraction=0.25)
    c = prepare_probe_data(x, y, seed=2, val_fraction=0.25)
    np.testing.assert_array_equal(a.x_val, b.x_val)
    np.testing.assert_array_equal(a.y_train, b.y_train)
    assert not np.array_equal(a.x_val, c.x_val)
    assert a.x_val.shape == (25, 2) and a.x_train.shape == (75, 2)


def test_random_split_keeps_each_row_with_its_label():
    n = 90
    ids = np.arange(n, dtype=float)
    x = np.stack([ids, ids**2], axis=1)
    y = np.arange(n) % 4
    data = prepare_probe_data(x, y, seed=3, val_fraction=0.2)
    # Invert the standardisation with the training statistics.
    all_std = np.concatenate([data.x_train[:, 0], data.x_val[:, 0]])
    all_y = np.concatenate([data.classes[data.y_train], data.classes[data.y_val]])
    rank = np.argsort(np.argsort(all_std))  # monotone in the row id
    np.testing.assert_array_equal(all_y, rank % 4)
    val_rows = rank[data.x_train.shape[0] :]
    assert val_rows.size == 18
    assert not np.array_equal(np.sort(val_rows), np.arange(n - 18, n))  # shuffled, not a tail


def test_callable_features_are_applied_in_batches_to_inputs():
    x, y = _xy(n=41)
    calls = []

    def phi(batch):
        calls.append(len(batch))
        return np.asarray(batch)[:, :2] * 2.0

    xv = x[:9] + 1.0
    via_fn = prepare_probe_data(phi, y, inputs=x, val_inputs=xv, val_labels=y[:9], batch_size=8)
    via_arr = prepare_probe_data(x[:, :2] * 2.0, y, val_features=xv[:, :2] * 2.0, val_labels=y[:9])
    assert calls == [8, 8, 8, 8, 8, 1, 8, 1]
    np.testing.assert_array_equal(via_fn.x_train, via_arr.x_train)
    np.testing.assert_array_equal(via_fn.x_val, via_arr.x_val)


def test_class_labels_are_reindexed_and_uniform_cost_is_log_classes():
    x, _ = _xy(n=30)
    y = np.array([3, 7, 9] * 10, dtype=float)
    data = prepare_probe_data(x, y, seed=0)
    assert data.num_classes == 3 and data.out_dim == 3
    np.testing.assert_array_equal(data.classes, [3, 7, 9])
    assert data.y_train.dtype == np.int32 and set(np.unique(data.y_train)) == {0, 1, 2}
    assert data.uniform_cost() == pytest.approx(math.log(3))


def test_regression_targets_are_standardised_with_training_statistics():
    x, _ = _xy(n=80)
    y = np.stack([x[:, 0] * 10 + 5, np.full(80, 2.0)], axis=1)
    y_before = y.copy()
    data = prepare_probe_data(x, y, task="regression", seed=0)
    np.testing.assert_array_equal(y, y_before)
    assert data.task == "regression" and data.num_classes is None and data.out_dim == 2
    assert data.y_train.dtype == np.float32 and data.y_train.shape == (64, 2)
    np.testing.assert_allclose(data.y_train[:, 0].mean(), 0.0, atol=1e-5)
    np.testing.assert_allclose(data.y_train[:, 0].std(), 1.0, atol=1e-5)
    np.testing.assert_allclose(data.y_train[:, 1], 0.0)
    assert data.target_std[1] == 1.0
    raw_val = data.y_val * data.target_std + data.target_mean
    assert np.all(np.isin(np.round(raw_val[:, 0], 3), np.round(y[:, 0], 3)))
    # Gaussian NLL under N(mean_train, var_train): 0.5 (log 2 pi + 1) for the varying dim,
    # 0.5 log 2 pi for the constant one (standardised to exactly 0).
    expected = 0.5 * (math.log(2 * math.pi) + 1) + 0.5 * math.log(2 * math.pi)
    assert data.uniform_cost() == pytest.approx(expected, rel=1e-5)
    one_d = prepare_probe_data(x, y[:, 0], task="regression")
    assert one_d.y_train.shape == (64, 1)


# ------------------------------------------------------------------- whitening modes


def _pixels(n=60, seed=0):
    """Image-like features: a near-constant "border" column and two varying columns."""
    rng = np.random.default_rng(seed)
    x = np.stack(
        [
            rng.uniform(0.0, 1.0, n),  # a digit pixel
            0.3 * rng.uniform(0.0, 1.0, n) + 0.5,  # another one
            np.where(rng.uniform(size=n) < 0.05, 1e-3, 0.0),  # a border pixel, almost 0
        ],
        axis=1,
    )
    return x, (x[:, 0] > 0.5).astype(int)


def _numpy_reference(x_tr, x_va, whiten):
    """Reference whitening, fitted on the training split only (float64, then float32)."""
    if whiten == "per_feature":
        mean, std = x_tr.mean(axis=0), x_tr.std(axis=0)
        std = np.where(std <= 1e-8 * np.maximum(1.0, np.abs(mean)), 1.0, std)
    elif whiten == "global":
        mean, std = x_tr.mean(), x_tr.std()  # one scalar each, over all N * D entries
    else:
        mean, std = 0.0, 1.0
    return ((x_tr - mean) / std).astype(np.float32), ((x_va - mean) / std).astype(np.float32)


@pytest.mark.parametrize("whiten", ["per_feature", "global", "none"])
def test_whiten_modes_match_numpy_reference_fitted_on_training_split(whiten):
    x, y = _pixels()
    xv = x[:25] * 2.0 + 0.7  # validation statistics differ from the training ones
    data = prepare_probe_data(x, y, val_features=xv, val_labels=y[:25], whiten=whiten)
    ref_tr, ref_va = _numpy_reference(x, xv, whiten)
    assert data.whiten == whiten
    assert data.x_train.dtype == np.float32 and data.x_val.dtype == np.float32
    np.testing.assert_allclose(data.x_train, ref_tr, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(data.x_val, ref_va, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("whiten", ["per_feature", "global", "none"])
def test_whiten_modes_on_the_random_split_use_its_training_rows_only(whiten):
    x, y = _pixels(n=80, seed=2)
    data = prepare_probe_data(x, y, seed=4, val_fraction=0.25, whiten=whiten)
    # the rows of each split, recovered from the unwhitened data (same seeded split)
    raw = prepare_probe_data(x, y, seed=4, val_fraction=0.25, whiten="none")
    ref_tr, ref_va = _numpy_reference(
        raw.x_train.astype(np.float64), raw.x_val.astype(np.float64), whiten
    )
    np.testing.assert_allclose(data.x_train, ref_tr, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(data.x_val, ref_va, rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(data.y_train, raw.y_train)
    np.testing.assert_array_equal(data.y_val, raw.y_val)


def test_default_whitening_is_per_feature_bit_for_bit():
    x, y = _pixels()
    default = prepare_probe_data(x, y, seed=0)
    explicit = prepare_probe_data(x, y, seed=0, whiten="per_feature")
    assert default.whiten == "per_feature"
    np.testing.assert_array_equal(default.x_train, explicit.x_train)
    np.testing.assert_array_equal(default.x_val, explicit.x_val)


def test_global_whitening_does_not_amplify_a_near_constant_pixel():
    x, y = _pixels()
    per = prepare_probe_data(x, y, seed=0, whiten="per_feature")
    glo = prepare_probe_data(x, y, seed=0, whiten="global")
    assert float(np.abs(per.x_train[:, 2]).max()) > 3.0  # 1e-3 blown up to many stds
    assert float(np.ptp(glo.x_train[:, 2])) < 0.01  # stays (almost) flat
    np.testing.assert_allclose(glo.x_train.mean(), 0.0, atol=1e-6)
    np.testing.assert_allclose(glo.x_train.std(), 1.0, atol=1e-5)


def test_global_whitening_of_constant_features_uses_std_one():
    x = np.full((30, 4), 2.5)
    y = np.arange(30) % 2
    data = prepare_probe_data(x, y, seed=0, whiten="global")
    np.testing.assert_array_equal(data.x_train, 0.0)
    np.testing.assert_array_equal(data.x_val, 0.0)


def test_whitening_leaves_regression_targets_standardised_per_dimension():
    x, _ = _pixels(n=50)
    y = np.stack([x[:, 0] * 10 + 5, x[:, 1] - 3], axis=1)
    ref = prepare_probe_data(x, y, task="regression", seed=0)
    for whiten in ("global", "none"):
        data = prepare_probe_data(x, y, task="regression", seed=0, whiten=whiten)
        np.testing.assert_array_equal(data.y_train, ref.y_train)
        np.testing.assert_array_equal(data.target_std, ref.target_std)
        assert data.uniform_cost() == ref.uniform_cost()
