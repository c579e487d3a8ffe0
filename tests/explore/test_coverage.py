"""Coverage measures: the grid coverage against a brute-force count, cell edges, the
farthest distance against a loop."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.explore.coverage import cell_indices, coverage_curve, max_distance_curve


def _brute_force_coverage(episodes, bins, low, high):
    """For every cell of the grid, whether some observation of the first n episodes lies in
    it (half-open cells, the last one closed at ``high``; outside points clipped)."""
    low, high = np.asarray(low, float), np.asarray(high, float)
    width = (high - low) / np.asarray(bins)
    out, points = [], []
    for ep in episodes:
        points.extend(np.clip(np.asarray(ep, float), low, high))
        hit = 0
        for i in range(bins[0]):
            for j in range(bins[1]):
                lo = low + width * np.array([i, j])
                last = np.array([i == bins[0] - 1, j == bins[1] - 1])
                hi = np.where(last, high, lo + width)
                for p in points:
                    inside = (p >= lo) & ((p < hi) | (last & (p <= hi)))
                    if inside.all():
                        hit += 1
                        break
        out.append(hit / (bins[0] * bins[1]))
    return np.asarray(out)


def test_coverage_matches_brute_force():
    rng = np.random.default_rng(0)
    bins = (8, 4)  # cell widths 0.25 x 0.5: the edges below are exact in binary
    low, high = np.array([-1.0, -2.0]), np.array([1.0, 0.0])
    edges = np.array([[-1.0, -2.0], [1.0, 0.0], [1.0, -2.0], [-0.75, -1.5], [0.25, -0.5]])
    episodes = [
        rng.uniform(low, high, size=(5, 2)),
        np.vstack([edges, rng.uniform(low - 0.3, high + 0.3, size=(6, 2))]),  # some outside
        rng.uniform(low, high, size=(1, 2)),
        np.repeat(rng.uniform(low, high, size=(1, 2)), 4, axis=0),  # one cell, four times
    ]
    got = coverage_curve(episodes, bins, low, high)
    want = _brute_force_coverage(episodes, bins, low, high)
    np.testing.assert_allclose(got, want)
    assert np.all(np.diff(got) >= 0) and got[-1] < 1.0


def test_cell_indices_edges_and_errors():
    idx = cell_indices(np.array([[-1.0, 1.0], [0.0, -0.01], [0.99, 5.0]]), (4, 2))
    np.testing.assert_array_equal(idx, [[0, 1], [2, 0], [3, 1]])
    with pytest.raises(InputError, match="^bins"):
        cell_indices(np.zeros((3, 2)), (4,))
    with pytest.raises(InputError, match="^high"):
        cell_indices(np.zeros((3, 2)), (4, 2), low=1.0, high=1.0)


def test_max_distance_curve_matches_a_loop():
    rng = np.random.default_rng(1)
    episodes = [rng.uniform(-1, 1, size=(n, 2)) for n in (3, 1, 5, 2)]
    got = max_distance_curve(episodes, dim=0, scale=2.0)
    start, best, want = episodes[0][0, 0] * 2.0, 0.0, []
    for ep in episodes:
        for o in ep:
            best = max(best, abs(o[0] * 2.0 - start))
        want.append(best)
    np.testing.assert_allclose(got, want)
    assert got[0] >= 0 and np.all(np.diff(got) >= 0)
    np.testing.assert_allclose(max_distance_curve([np.zeros((2, 2))], dim=1), [0.0])


def test_max_distance_curve_errors():
    with pytest.raises(InputError, match="^episodes"):
        max_distance_curve([])
    with pytest.raises(InputError, match="^episodes"):
        max_distance_curve([np.zeros((0, 2))])
    with pytest.raises(InputError, match="^dim"):
        max_distance_curve([np.zeros((2, 2))], dim=2)
