"""The §4.3.1 parity task: labels, noise rate, determinism, features, entropy floor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.represent.parity_task import (
    PARITY_REPRESENTATIONS,
    binary_entropy,
    parity_data,
    parity_features,
)


def test_labels_are_the_parity_and_noise_flips_at_rate_alpha():
    d = parity_data(bits=7, n=20000, noise=0.1, seed=0, weight=4)
    assert d["x"].shape == (20000, 7) and set(np.unique(d["x"])) == {0, 1}
    assert d["s"].sum() == 4
    np.testing.assert_array_equal(d["y"], (d["x"] @ d["s"]) % 2)
    flip = np.mean(d["z"] != d["y"])
    assert abs(flip - 0.1) < 0.01  # 4 standard deviations at n=20000
    assert abs(d["y"].mean() - 0.5) < 0.02


def test_parity_data_is_deterministic_by_seed():
    a = parity_data(6, 100, 0.2, seed=5)
    b = parity_data(6, 100, 0.2, seed=5)
    c = parity_data(6, 100, 0.2, seed=6)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    assert not np.array_equal(a["x"], c["x"])


def test_uniform_s_is_never_zero():
    for seed in range(20):
        assert parity_data(3, 4, 0.1, seed)["s"].sum() > 0
    with pytest.raises(InputError, match="weight"):
        parity_data(3, 4, 0.1, 0, weight=4)


def test_features_and_entropy_floor():
    d = parity_data(5, 10, 0.1, 0)
    assert parity_features(d, "noisy_label").shape == (10, 1)
    assert parity_features(d, "raw_bits").shape == (10, 5)
    with pytest.raises(InputError, match="representation"):
        parity_features(d, "pixels")
    assert binary_entropy(0.1) == pytest.approx(0.3251, abs=1e-4)
    assert binary_entropy(0.5) == pytest.approx(math.log(2))


def test_entropy_matches_a_direct_sum_and_is_zero_at_the_ends():
    for p in (0.01, 0.1, 0.3, 0.7):
        direct = -sum(q * math.log(q) for q in (p, 1 - p))
        assert binary_entropy(p) == pytest.approx(direct, rel=1e-12)
    assert binary_entropy(0.0) == binary_entropy(1.0) == 0.0


def test_features_are_the_label_column_or_the_bits_for_every_representation():
    d = parity_data(4, 32, 0.3, seed=1, weight=2)
    by_name = {r: parity_features(d, r) for r in PARITY_REPRESENTATIONS}
    np.testing.assert_array_equal(by_name["noisy_label"][:, 0], d["z"])
    np.testing.assert_array_equal(by_name["raw_bits"], d["x"])
    assert all(f.dtype == np.float32 for f in by_name.values())
    with pytest.raises(InputError, match="bits"):
        parity_data(0, 4, 0.1, 0)
