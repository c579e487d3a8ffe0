"""Measures on hand-computed loss-data curves (thesis eq. 4.2-4.12, App. 4.A)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.represent.measures import (
    Measure,
    bootstrap_means,
    compute_measures,
    esc,
    mdl,
    mean_curve_ci,
    mi_estimate,
    sdl,
    va,
)

SIZES = np.array([10, 20, 40])
LOSSES = np.array([1.0, 0.5, 0.2])
LOG2 = math.log(2.0)


def _curve(losses, sizes=SIZES, uniform_cost=LOG2, metric="nll"):
    from frugalrl.represent.curves import LossDataCurve

    return LossDataCurve(
        name="rep",
        sizes=np.asarray(sizes, dtype=np.int64),
        losses={metric: np.asarray(losses, dtype=np.float64)},
        task="classification",
        num_classes=2,
        uniform_cost=uniform_cost,
    )


def test_va_and_mi_read_the_curve():
    assert va(SIZES, LOSSES, 10) == 1.0
    assert va(SIZES, LOSSES, 20) == 0.5
    assert mi_estimate(SIZES, LOSSES) == 0.2


def test_mdl_left_edge_riemann_sum_by_hand():
    # First block [0, 10) at uniform cost; chunk [10, 20) at L(10); chunk [20, 40) at L(20).
    assert mdl(SIZES, LOSSES, 10, LOG2) == pytest.approx(10 * LOG2)
    assert mdl(SIZES, LOSSES, 20, LOG2) == pytest.approx(10 * LOG2 + 10 * 1.0)
    assert mdl(SIZES, LOSSES, 40, LOG2) == pytest.approx(10 * LOG2 + 10 * 1.0 + 20 * 0.5)


def test_mdl_matches_brute_force_per_example_sum():
    rng = np.random.default_rng(0)
    sizes = np.array([3, 7, 12, 30, 31, 64])
    losses = np.sort(rng.uniform(0.1, 2.0, sizes.size))[::-1]
    uc = math.log(10)
    for k, n in enumerate(sizes):
        # example i (0-based) is coded by the probe trained on the largest grid n_j <= i.
        per_example = [
            uc if i < sizes[0] else losses[np.searchsorted(sizes, i, "right") - 1] for i in range(n)
        ]
        assert mdl(sizes, losses, int(n), uc) == pytest.approx(sum(per_example)), k


def test_sdl_equals_mdl_minus_n_eps_when_curve_above_eps():
    eps = 0.1  # below every loss and below the uniform cost: Table 4.1's identity
    for n in (10, 20, 40):
        value, lower = sdl(SIZES, LOSSES, eps, n, LOG2)
        assert value == pytest.approx(mdl(SIZES, LOSSES, n, LOG2) - n * eps)
        assert lower is True


def test_sdl_clips_surplus_and_is_exact_once_eps_is_reached():
    eps = 0.6
    # first block [0.693 - 0.6]_+ * 10, chunk [1.0 - 0.6] * 10, chunk [0.5 - 0.6]_+ = 0.
    value, lower = sdl(SIZES, LOSSES, eps, 40, LOG2)
    assert value == pytest.approx(10 * (LOG2 - eps) + 10 * 0.4)
    assert lower is False  # L(40) = 0.2 <= 0.6
    value20, lower20 = sdl(SIZES, LOSSES, eps, 20, LOG2)
    assert value20 == pytest.approx(value) and lower20 is False  # L(20) = 0.5 <= 0.6
    value10, lower10 = sdl(SIZES, LOSSES, eps, 10, LOG2)
    assert value10 == pytest.approx(10 * (LOG2 - eps)) and lower10 is True
    # eps above the uniform cost: the first block costs nothing.
    assert sdl(SIZES, LOSSES, 2.0, 40, LOG2) == (0.0, False)


def test_esc_first_grid_point_at_or_below_eps():
    assert esc(SIZES, LOSSES, 0.5, 40) == (20.0, False)  # L(20) == eps counts (<=)
    assert esc(SIZES, LOSSES, 0.3, 40) == (40.0, False)
    assert esc(SIZES, LOSSES, 1.5, 40) == (10.0, False)
    assert esc(SIZES, LOSSES, 0.1, 40) == (40.0, True)  # never reached: "> 40"
    assert esc(SIZES, LOSSES, 0.3, 20) == (20.0, True)  # not reached by n = 20


@pytest.mark.parametrize(
    ("call", "arg"),
    [
        (lambda: va(SIZES, LOSSES, 15), "n"),
        (lambda: va(SIZES, LOSSES[:2], 10), "mean_losses"),
        (lambda: va([10, 10, 40], LOSSES, 10), "sizes"),
        (lambda: va([[10, 20, 40]], LOSSES, 10), "sizes"),
        (lambda: va([0, 20, 40], LOSSES, 20), "sizes"),
        (lambda: va([10.5, 20, 40], LOSSES, 20), "sizes"),
        (lambda: va(SIZES, [1.0, np.nan, 0.2], 10), "mean_losses"),
        (lambda: mdl(SIZES, LOSSES, 40, np.inf), "uniform_cost"),
        (lambda: mdl(SIZES, LOSSES, 41, LOG2), "n"),
        (lambda: sdl(SIZES, LOSSES, 0.0, 40, LOG2), "eps"),
        (lambda: sdl(SIZES, LOSSES, -0.1, 40, LOG2), "eps"),
        (lambda: esc(SIZES, LOSSES, np.nan, 40), "eps"),
        (lambda: esc(SIZES, LOSSES, 0.1, 12.5), "n"),
        (lambda: mdl(SIZES, LOSSES, 40, LOG2, convention="center"), "convention"),
        (lambda: sdl(SIZES, LOSSES, 0.1, 40, LOG2, convention="RIGHT"), "convention"),
        (lambda: mdl(SIZES, LOSSES, 40, LOG2, convention=1), "convention"),
    ],
)
def test_bad_inputs_raise_input_error_naming_the_argument(call, arg):
    with pytest.raises(InputError, match=rf"^{arg}:"):
        call()


def test_inputs_are_not_modified():
    sizes, losses = SIZES.copy(), LOSSES.copy()
    mdl(sizes, losses, 40, LOG2)
    sdl(sizes, losses, 0.1, 40, LOG2)
    np.testing.assert_array_equal(sizes, SIZES)
    np.testing.assert_array_equal(losses, LOSSES)


def test_compute_measures_values_and_order():
    seeds = np.stack([LOSSES - 0.05, LOSSES + 0.05], axis=1)  # mean curve == LOSSES
    out = compute_measures(_curve(seeds), eps=[0.1, 0.6], n_boot=200)
    keys = [(m.measure, m.n, m.eps) for m in out]
    assert keys == [
        ("VA", 10, None), ("MDL", 10, None), ("SDL", 10, 0.1), ("SDL", 10, 0.6),
        ("eSC", 10, 0.1), ("eSC", 10, 0.6),
        ("VA", 40, None), ("MDL", 40, None), ("SDL", 40, 0.1), ("SDL", 40, 0.6),
        ("eSC", 40, 0.1), ("eSC", 40, 0.6),
        ("MI", None, None),
    ]  # fmt: skip
    by_key = {k: m for k, m in zip(keys, out, strict=True)}
    assert by_key[("MDL", 40, None)].value == pytest.approx(mdl(SIZES, LOSSES, 40, LOG2))
    assert by_key[("SDL", 40, 0.1)].value == pytest.approx(sdl(SIZES, LOSSES, 0.1, 40, LOG2)[0])
    assert by_key[("SDL", 40, 0.1)].lower_bound is True
    assert by_key[("eSC", 40, 0.6)].value == 20.0 and not by_key[("eSC", 40, 0.6)].lower_bound
    assert by_key[("eSC", 40, 0.1)].lower_bound is True
    assert by_key[("MI", None, None)].value == pytest.approx(0.2)
    assert all(isinstance(m, Measure) and m.metric == "nll" for m in out)
    for m in out:  # the percentile interval brackets the point estimate here
        assert m.ci[0] <= m.value + 1e-12 and m.value - 1e-12 <= m.ci[1], m


def test_bootstrap_ci_collapses_with_identical_seeds_or_one_seed():
    same = np.repeat(LOSSES[:, None], 4, axis=1)
    for losses in (same, LOSSES[:, None]):
        for m in compute_measures(_curve(losses), eps=[0.3], n_boot=100):
            assert m.ci == pytest.approx((m.value, m.value)), m


def test_bootstrap_ci_is_seeded_and_widens_with_spread():
    rng = np.random.default_rng(1)
    losses = LOSSES[:, None] + rng.normal(0, 0.05, (3, 6))
    a = compute_measures(_curve(losses), eps=[0.3], n_boot=300, seed=7)
    b = compute_measures(_curve(losses), eps=[0.3], n_boot=300, seed=7)
    assert a == b
    va40 = next(m for m in a if m.measure == "VA" and m.n == 40)
    assert va40.ci[0] < va40.value < va40.ci[1]
    # brute force: resample columns, mean curve, percentile interval
    rng2 = np.random.default_rng(7)
    idx = rng2.integers(0, 6, size=(300, 6))
    ref = np.quantile(losses[2][idx].mean(axis=1), [0.025, 0.975])
    assert va40.ci == pytest.approx(tuple(ref))


def test_bootstrap_means_and_mean_curve_ci_shapes():
    losses = np.stack([LOSSES, LOSSES + 0.1, LOSSES + 0.2], axis=1)
    boots = bootstrap_means(losses, 50, 0)
    assert boots.shape == (50, 3)
    assert np.all(boots >= LOSSES - 1e-12) and np.all(boots <= LOSSES + 0.2 + 1e-12)
    band = mean_curve_ci(losses, n_boot=50)
    assert band.shape == (3, 2)
    assert np.all(band[:, 0] <= losses.mean(1)) and np.all(losses.mean(1) <= band[:, 1])
    np.testing.assert_allclose(mean_curve_ci(LOSSES[:, None]), np.stack([LOSSES, LOSSES], 1))


def test_error_metric_gives_va_esc_mi_and_refuses_codelengths():
    errors = np.array([[0.5, 0.5], [0.2, 0.3], [0.05, 0.05]])
    out = compute_measures(_curve(errors, metric="error"), eps=[0.1], metric="error", n_boot=20)
    assert {m.measure for m in out} == {"VA", "eSC", "MI"}
    assert next(m for m in out if m.measure == "eSC" and m.n == 40).value == 40.0
    with pytest.raises(InputError, match="^measures:.*nll"):
        compute_measures(_curve(errors, metric="error"), metric="error", measures=["MDL"])


@pytest.mark.parametrize(
    ("kwargs", "arg"),
    [
        ({"eps": [0.0]}, "eps"),
        ({"eps": [-1.0]}, "eps"),
        ({"at": [15]}, "at"),
        ({"at": []}, "at"),
        ({"metric": "mse"}, "metric"),
        ({"measures": ["AUC"]}, "measures"),
        ({"n_boot": -1}, "n_boot"),
        ({"ci": 1.5}, "ci"),
        ({"convention": "middle"}, "convention"),
        ({"convention": "Left"}, "convention"),
        ({"convention": None}, "convention"),
    ],
)
def test_compute_measures_bad_inputs(kwargs, arg):
    with pytest.raises(InputError, match=rf"^{arg}:"):
        compute_measures(_curve(LOSSES[:, None]), **kwargs)


# ------------------------------------------------------ left vs right summation convention
#
# Hand-computed reference for the two conventions (by hand from the definitions): sizes
# [10, 100, 1000], losses [2, 1, 0.5], 10 classes (uniform cost log 10 = 2.302585 nats).
#
# left  (App. 4.A's text; [0, n_1) at log K, [n_j, n_{j+1}) at L(n_j)):
#   MDL(1000)      = 10 * log 10 + 90 * 2 + 900 * 1                       = 1103.0259
#   SDL(1000, 0.6) = 10 * (log 10 - 0.6) + 90 * (2 - 0.6) + 900 * (1 - 0.6) = 503.0259
# right (reprieve's code; [0, n_1) at L(n_1), (n_{j-1}, n_j] at L(n_j)):
#   MDL(1000)      = 10 * 2 + 90 * 1 + 900 * 0.5                          = 560
#   SDL(1000, 0.6) = 10 * (2 - 0.6) + 90 * (1 - 0.6) + 900 * [0.5 - 0.6]_+  = 50

R_SIZES = np.array([10, 100, 1000])
R_LOSSES = np.array([2.0, 1.0, 0.5])
LOG10 = math.log(10.0)


def test_mdl_and_sdl_left_vs_right_hand_computed():
    assert mdl(R_SIZES, R_LOSSES, 1000, LOG10) == pytest.approx(1103.0259, abs=1e-4)
    assert mdl(R_SIZES, R_LOSSES, 1000, LOG10, convention="left") == pytest.approx(
        10 * LOG10 + 90 * 2 + 900 * 1
    )
    assert mdl(R_SIZES, R_LOSSES, 1000, LOG10, convention="right") == pytest.approx(560.0)
    left = sdl(R_SIZES, R_LOSSES, 0.6, 1000, LOG10)
    assert left[0] == pytest.approx(503.0259, abs=1e-4) and left[1] is False
    assert sdl(R_SIZES, R_LOSSES, 0.6, 1000, LOG10, convention="left") == left
    right = sdl(R_SIZES, R_LOSSES, 0.6, 1000, LOG10, convention="right")
    assert right[0] == pytest.approx(50.0) and right[1] is False  # L(1000) = 0.5 <= 0.6
    # smaller n: right MDL(10) = 10 * 2, MDL(100) = 20 + 90; SDL(100) = 14 + 36, open.
    assert mdl(R_SIZES, R_LOSSES, 10, LOG10, convention="right") == pytest.approx(20.0)
    assert mdl(R_SIZES, R_LOSSES, 100, LOG10, convention="right") == pytest.approx(110.0)
    assert sdl(R_SIZES, R_LOSSES, 0.6, 100, LOG10, convention="right") == (
        pytest.approx(50.0),
        True,
    )


def test_right_edge_ignores_the_uniform_cost():
    for uc in (0.0, LOG2, 50.0):
        assert mdl(SIZES, LOSSES, 40, uc, convention="right") == pytest.approx(
            10 * 1.0 + 10 * 0.5 + 20 * 0.2
        )
        assert sdl(SIZES, LOSSES, 0.3, 40, uc, convention="right") == (
            pytest.approx(10 * 0.7 + 10 * 0.2),
            False,
        )


def test_right_mdl_matches_brute_force_per_example_sum():
    rng = np.random.default_rng(0)
    sizes = np.array([3, 7, 12, 30, 31, 64])
    losses = np.sort(rng.uniform(0.1, 2.0, sizes.size))[::-1]
    for n in sizes:
        # example i (1-based) is coded at the loss of the smallest grid n_j >= i.
        per_example = [losses[np.searchsorted(sizes, i, "left")] for i in range(1, n + 1)]
        assert mdl(sizes, losses, int(n), 9.9, convention="right") == pytest.approx(
            sum(per_example)
        )


@pytest.mark.parametrize("convention", ["left", "right"])
def test_sdl_lower_bound_and_esc_agree_and_sdl_stops_at_esc(convention):
    sizes = np.array([5, 10, 20, 40, 80, 160])
    losses = np.array([2.0, 1.4, 0.9, 0.45, 0.3, 0.25])  # non-increasing
    for eps in (0.1, 0.3, 0.5, 1.0, 3.0):
        n_esc, esc_open = esc(sizes, losses, eps, 160)
        for n in sizes:
            value, lower = sdl(sizes, losses, eps, int(n), LOG2, convention=convention)
            # lower bound exactly while eSC is also a lower bound at n
            assert lower == esc(sizes, losses, eps, int(n))[1], (eps, n)
            if not esc_open and n >= n_esc:  # nothing is added after eSC
                assert value == pytest.approx(
                    sdl(sizes, losses, eps, int(n_esc), LOG2, convention=convention)[0]
                )
    # with every summed loss above eps: SDL = MDL - n eps (Table 4.1's identity)
    uc = 5.0
    for n in sizes:
        k = int(np.searchsorted(sizes, n))
        used = losses[: k + 1] if convention == "right" else np.r_[uc, losses[:k]]
        eps = float(used.min()) * 0.9
        value = sdl(sizes, losses, eps, int(n), uc, convention=convention)[0]
        ref = mdl(sizes, losses, int(n), uc, convention=convention) - n * eps
        assert value == pytest.approx(ref)


def test_right_is_below_left_for_a_decreasing_curve():
    # first block coded at L(n_1) < log K and each chunk at its right (lower) edge
    for n in R_SIZES:
        assert mdl(R_SIZES, R_LOSSES, int(n), LOG10, convention="right") < mdl(
            R_SIZES, R_LOSSES, int(n), LOG10
        )


def test_compute_measures_convention_matches_the_pure_functions():
    seeds = np.stack([R_LOSSES - 0.05, R_LOSSES + 0.05], axis=1)  # mean curve == R_LOSSES
    curve = _curve(seeds, sizes=R_SIZES, uniform_cost=LOG10)
    default = compute_measures(curve, eps=[0.6], n_boot=50)
    assert default == compute_measures(curve, eps=[0.6], n_boot=50, convention="left")
    right = compute_measures(curve, eps=[0.6], n_boot=50, convention="right")
    by_key = {(m.measure, m.n, m.eps): m for m in right}
    assert by_key[("MDL", 1000, None)].value == pytest.approx(560.0)
    assert by_key[("SDL", 1000, 0.6)].value == pytest.approx(50.0)
    assert by_key[("MDL", 10, None)].value == pytest.approx(20.0)
    assert {(m.measure, m.n, m.eps): m.value for m in default}[("MDL", 1000, None)] == (
        pytest.approx(1103.0259, abs=1e-4)
    )
    for d, r in zip(default, right, strict=True):  # VA, eSC, MI and the flags do not change
        assert (d.measure, d.n, d.eps, d.lower_bound) == (r.measure, r.n, r.eps, r.lower_bound)
        if d.measure not in ("MDL", "SDL"):
            assert d == r
    for m in right:  # the bootstrap interval is recomputed with the same convention
        assert m.ci[0] <= m.value + 1e-9 <= m.ci[1] + 2e-9, m
