"""Value smoothness of several representations at once, and the pixel representation."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.dyne import knn_value_variance, standardise, tsne_2d
from frugalrl.dyne.representation_smoothness import (
    compare_representations,
    frame_pixels,
    smoothness_measures,
)


def test_frame_pixels_keep_the_current_frame_in_unit_range():
    frames = np.zeros((2, 3, 3, 12), np.uint8)
    frames[..., -3:] = 255  # the last 3 channels are the current frame
    frames[1, 0, 0, -1] = 51
    px = frame_pixels(frames)
    assert px.shape == (2, 27) and px.dtype == np.float32
    assert px[0].min() == 1.0 and px[1, 2] == pytest.approx(0.2)
    with pytest.raises(InputError, match="^frames"):
        frame_pixels(np.zeros((2, 3, 3, 4), np.uint8))


def test_smoothness_measures_are_the_three_ratios_and_the_width():
    rng = np.random.default_rng(0)
    x, values, other = rng.normal(size=(50, 3)), rng.normal(size=50), rng.normal(size=50)
    got = smoothness_measures(x, values, other, 4)
    assert got == {
        "knn_var_ratio": knn_value_variance(x, values, 4),
        "knn_var_ratio_unscaled": knn_value_variance(x, values, 4, scale=False),
        "knn_var_ratio_other_value": knn_value_variance(x, other, 4),
        "dims": 3.0,
    }


def test_compare_representations_measures_all_states_and_maps_a_subset():
    rng = np.random.default_rng(1)
    reps = {"a": rng.normal(size=(70, 2)), "b": rng.normal(size=(70, 5))}
    values, other = rng.normal(size=70), rng.normal(size=70)
    got = compare_representations(
        reps, values, other, 5, tsne_points=40, tsne_iterations=250, seed=3
    )
    sub = np.sort(np.random.default_rng(3 + 99).permutation(70)[:40])
    np.testing.assert_array_equal(got["tsne_value"], values[sub])
    per_rep = [
        "knn_var_ratio_{}", "knn_var_ratio_unscaled_{}", "knn_var_ratio_other_value_{}",
        "dims_{}", "tsne_{}_x", "tsne_{}_y",
    ]  # fmt: skip
    assert list(got) == ["tsne_value"] + [k.format(n) for n in ("a", "b") for k in per_rep]
    assert got["knn_var_ratio_b"] == knn_value_variance(reps["b"], values, 5)
    xy = tsne_2d(standardise(reps["a"][sub]), 3, 250)
    np.testing.assert_array_equal(got["tsne_a_x"], xy[:, 0])
    with pytest.raises(InputError, match="^tsne_points"):
        compare_representations(reps, values, other, 5, tsne_points=1, tsne_iterations=250, seed=0)
