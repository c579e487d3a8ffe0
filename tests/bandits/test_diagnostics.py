"""TV distances vs brute force, regret decomposition arithmetic, small stability test, plots."""

import jax
import numpy as np
import pytest

from frugalrl.bandits import (
    LearnerConfig,
    SyntheticConfig,
    action_stability,
    make_synthetic_problem,
    mean_off_diagonal,
    plot_learning_curves,
    plot_regret_bars,
    plot_tv_heatmaps,
    regret_decomposition,
    tv_distance_matrix,
)
from frugalrl.core.errors import InputError


def test_tv_matrix_brute_force():
    rng = np.random.default_rng(0)
    p = rng.dirichlet(np.ones(3), size=(4, 5))
    m = tv_distance_matrix(p)
    for i in range(4):
        for j in range(4):
            want = np.mean(
                [0.5 * sum(abs(p[i, k, a] - p[j, k, a]) for a in range(3)) for k in range(5)]
            )
            assert m[i, j] == pytest.approx(want)
    assert np.allclose(np.diag(m), 0) and np.allclose(m, m.T)
    onehot = np.array([[[1.0, 0.0]], [[0.0, 1.0]]])
    assert mean_off_diagonal(tv_distance_matrix(onehot)) == pytest.approx(1.0)


def test_regret_decomposition_arithmetic():
    d = regret_decomposition([1.0, 1.0], [0.9, 0.7], [0.5, 0.7])
    assert d.regret[0] == pytest.approx(0.4) and d.bandit[0] == pytest.approx(0.2)
    assert d.estimation[0] == pytest.approx(0.2) and d.approximation == (0.0, 0.0)
    assert d.regret[0] == pytest.approx(d.approximation[0] + d.estimation[0] + d.bandit[0])
    d2 = regret_decomposition([1.0], [0.8], [0.6], best_in_class_values=[0.9])
    assert d2.approximation[0] == pytest.approx(0.1) and d2.estimation[0] == pytest.approx(0.1)
    with pytest.raises(InputError, match="bandit_values"):
        regret_decomposition([1.0, 1.0], [0.9, 0.7], [0.5])


def test_action_stability_small(tmp_path):
    prob = make_synthetic_problem(
        jax.random.PRNGKey(0), SyntheticConfig(num_train=20, num_test=50, context_dim=3)
    )
    base = dict(hidden=(32,), epochs=20, curve_points=2, batch_size=5)
    res = action_stability(
        jax.random.PRNGKey(1),
        prob.train,
        prob.test,
        {
            "policy": LearnerConfig(objective="ips", **base),
            "full": LearnerConfig(objective="full", **base),
        },
        num_resamples=3,
    )
    assert res.tv["policy"].shape == (3, 3)
    # the full-feedback learner ignores the actions: with a shared init only the
    # minibatch order differs
    assert res.mean_tv["full"] < res.mean_tv["policy"]
    paths = [
        plot_tv_heatmaps(res.tv, tmp_path / "tv.png"),
        plot_learning_curves(res.curves, res.curve_epochs, tmp_path / "c.png"),
        plot_regret_bars(
            {"policy": regret_decomposition([1.0, 1.0], [0.9, 0.8], [0.5, 0.6]).as_dict()},
            tmp_path / "b.png",
        ),
    ]
    assert all(p.exists() and p.stat().st_size > 1000 for p in paths)
    with pytest.raises(InputError, match="num_resamples"):
        action_stability(
            jax.random.PRNGKey(1), prob.train, prob.test, {"p": LearnerConfig()}, num_resamples=1
        )


def test_public_api_imports():
    import frugalrl.bandits as b

    for name in b.__all__:
        assert hasattr(b, name)
