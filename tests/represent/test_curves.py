import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.represent import curves as curves_mod
from frugalrl.represent.curves import default_sizes, loss_data_curve, refine_esc
from frugalrl.represent.data import prepare_probe_data
from frugalrl.represent.probes import ProbeConfig

# Every size >= batch_size and every call trains >= 4 probes, so all curves of a task share
# one compiled training program (one group, chunks of max_parallel=4).
CFG = ProbeConfig(
    hidden=(16,), steps=100, batch_size=16, learning_rate=1e-2, max_parallel=4, eval_batch_size=128
)
GRID = (16, 64, 320)


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 4))
    y = (x[:, 0] + x[:, 1] > 0).astype(int)  # linearly separable
    return prepare_probe_data(x, y, seed=0)


@pytest.fixture(scope="module")
def curve(data):
    return loss_data_curve(data, name="easy", sizes=GRID, seeds=2, config=CFG, progress=False)


def test_default_sizes_properties():
    for n_train, num, smallest in [(50000, 20, 10), (4000, 10, 10), (37, 10, 10), (12, 10, 10)]:
        s = default_sizes(n_train, num=num, smallest=smallest)
        assert s.dtype == np.int64
        assert s[0] == smallest and s[-1] == n_train
        assert np.all(np.diff(s) > 0) and len(s) <= num
        ratios = s[1:] / s[:-1]
        if n_train >= 1000:
            assert len(s) == num
            np.testing.assert_allclose(ratios, ratios.mean(), rtol=0.05)  # log-uniform
    np.testing.assert_array_equal(default_sizes(5), [5])
    np.testing.assert_array_equal(default_sizes(100, num=1), [100])
    with pytest.raises(InputError, match="n_train"):
        default_sizes(0)


@pytest.mark.parametrize(
    "kwargs,arg",
    [
        (dict(sizes=[64, 16]), "sizes"),
        (dict(sizes=[16, 16]), "sizes"),
        (dict(sizes=[0, 16]), "sizes"),
        (dict(sizes=[16, 10**6]), "sizes"),
        (dict(sizes=[1.5, 16]), "sizes"),
        (dict(sizes=[]), "sizes"),
        (dict(seeds=0), "seeds"),
        (dict(seeds=2.5), "seeds"),
    ],
)
def test_bad_sizes_and_seeds_raise(data, kwargs, arg):
    with pytest.raises(InputError) as info:
        loss_data_curve(data, config=CFG, progress=False, **kwargs)
    assert str(info.value).startswith(arg + ":")


def test_curve_learns_an_easy_problem(curve):
    assert curve.sizes.tolist() == list(GRID) and curve.sizes.dtype == np.int64
    assert set(curve.losses) == {"nll", "error"}
    assert curve.losses["nll"].shape == (3, 2)
    assert curve.uniform_cost == pytest.approx(np.log(2))
    nll, err = curve.mean("nll"), curve.mean("error")
    assert nll[-1] < 0.5 * nll[0]
    assert err[-1] < 0.1 and err[-1] <= err[0]
    np.testing.assert_allclose(nll, curve.losses["nll"].mean(1))


def test_curves_are_deterministic_and_keyed_by_size_value(data, curve):
    again = loss_data_curve(data, name="easy", sizes=GRID, seeds=2, config=CFG, progress=True)
    for m in curve.losses:
        np.testing.assert_array_equal(again.losses[m], curve.losses[m])
    other_seed = loss_data_curve(data, sizes=GRID, seeds=2, config=CFG, seed=1, progress=False)
    assert not np.allclose(other_seed.losses["nll"], curve.losses["nll"])
    # The probe for (n, s) does not depend on the rest of the grid.
    coarse = loss_data_curve(data, sizes=(16, 320), seeds=2, config=CFG, progress=False)
    np.testing.assert_allclose(coarse.losses["nll"], curve.losses["nll"][[0, 2]], rtol=1e-6)


def test_subsets_are_drawn_without_replacement(data, monkeypatch):
    seen = []
    real = curves_mod.train_probes

    def spy(d, subsets, keys, config, progress=None):
        seen.extend(np.asarray(s) for s in subsets)
        return real(d, subsets, keys, config, progress)

    monkeypatch.setattr(curves_mod, "train_probes", spy)
    loss_data_curve(data, sizes=(16, 300), seeds=2, config=CFG, progress=False)
    assert [s.size for s in seen] == [16, 16, 300, 300]
    for s in seen:
        assert np.unique(s).size == s.size
        assert s.min() >= 0 and s.max() < data.n_train
    assert not np.array_equal(seen[0], seen[1])  # seeds draw different subsets
    assert not np.array_equal(np.sort(seen[2]), np.sort(seen[3]))


def test_refine_esc_finds_the_crossing_between_grid_points(data, curve, monkeypatch):
    means = curve.mean("nll")
    assert means[0] > means[1]
    eps = float(0.5 * (means[0] + means[1]))  # first crossing lies in (16, 64]
    measured = {int(n): float(m) for n, m in zip(curve.sizes, means, strict=True)}
    real = curves_mod.loss_data_curve

    def spy(*args, **kwargs):
        sub = real(*args, **kwargs)
        measured.update({int(n): float(m) for n, m in zip(sub.sizes, sub.mean("nll"), strict=True)})
        return sub

    monkeypatch.setattr(curves_mod, "loss_data_curve", spy)
    n, lower = refine_esc(data, curve, eps, points=3, max_rounds=2, config=CFG)
    assert not lower
    assert 16 < n <= 64
    assert len(measured) > 3  # refinement trained new sizes
    assert measured[n] <= eps
    below = [m for m in measured if m < n]
    assert measured[max(below)] > eps
    # Every measured size below the answer is above eps (it is the first crossing).
    assert all(measured[m] > eps for m in below)


def test_refine_esc_lower_bound_and_first_point_without_training(data, curve):
    means = curve.mean("nll")
    assert refine_esc(data, curve, float(means.min()) / 2, config=CFG) == (320, True)
    assert refine_esc(data, curve, float(means.max()) + 1, config=CFG) == (16, False)
    with pytest.raises(InputError, match="eps"):
        refine_esc(data, curve, float("nan"), config=CFG)
    with pytest.raises(InputError, match="metric"):
        refine_esc(data, curve, 0.1, metric="mse", config=CFG)


def test_regression_curve_reports_nll_and_mse():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(300, 3))
    y = np.stack([2 * x[:, 0] - x[:, 1], x[:, 2]], axis=1)
    data = prepare_probe_data(x, y, task="regression", seed=0)
    c = loss_data_curve(data, sizes=(16, 240), seeds=2, config=CFG, progress=False)
    assert set(c.losses) == {"nll", "mse"} and c.num_classes is None
    mse, nll = c.mean("mse"), c.mean("nll")
    assert mse[-1] < 0.5 * mse[0] and mse[-1] < 0.3
    # Unit-variance Gaussian NLL summed over the 2 target dims.
    np.testing.assert_allclose(nll, np.log(2 * np.pi) + mse, rtol=1e-5)
    assert c.uniform_cost == pytest.approx(np.log(2 * np.pi) + 1, rel=1e-5)
