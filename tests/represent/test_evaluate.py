"""evaluate_representations / Comparison outputs on a tiny 3-class problem.

Every successful evaluation here uses the same shapes (80 examples, 3 features, sizes
10/20/40, 2 seeds, a 16-unit probe) so the jitted probe program compiles once per file.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.represent import (
    Comparison,
    ProbeConfig,
    auto_epsilon,
    compute_measures,
    evaluate_representations,
    loss_data_curve,
    mdl,
    prepare_probe_data,
)

CONFIG = ProbeConfig(hidden=(16,), steps=50, learning_rate=1e-2)
SIZES = [10, 20, 40]
KW = {"sizes": SIZES, "seeds": 2, "config": CONFIG, "progress": False, "n_boot": 200}


def _data():
    rng = np.random.default_rng(0)
    y = rng.integers(0, 3, 80)
    good = np.eye(3)[y] * 3.0 + rng.normal(0, 0.3, (80, 3))  # labels are linearly readable
    noise = rng.normal(size=(80, 3))  # carries no information about y
    return good, noise, y


@pytest.fixture(scope="module")
def comparison() -> Comparison:
    good, noise, y = _data()
    return evaluate_representations({"good": good, "noise": noise}, y, eps=[0.3, 0.9], **KW)


def test_curves_and_measures_shapes(comparison):
    assert list(comparison.curves) == ["good", "noise"]
    for curve in comparison.curves.values():
        np.testing.assert_array_equal(curve.sizes, SIZES)
        assert curve.losses["nll"].shape == (3, 2)
        assert curve.uniform_cost == pytest.approx(math.log(3))
    assert comparison.eps == [0.3, 0.9]
    assert comparison.notes == []


def test_informative_representation_wins(comparison):
    def value(name, measure, n, eps=None):
        return next(
            m for m in comparison.measures[name] if (m.measure, m.n, m.eps) == (measure, n, eps)
        )

    assert value("good", "VA", 40).value < value("noise", "VA", 40).value
    assert value("good", "MDL", 40).value < value("noise", "MDL", 40).value
    # MDL at the first grid point is the uniform code for the first block only.
    assert value("good", "MDL", 10).value == pytest.approx(10 * math.log(3))
    assert value("noise", "eSC", 40, 0.3).lower_bound  # noise never gets below 0.3 nats


def test_measures_equal_compute_measures_on_the_curves(comparison):
    for name, curve in comparison.curves.items():
        ref = compute_measures(curve, eps=[0.3, 0.9], n_boot=200, seed=0)
        assert comparison.measures[name] == ref


def test_same_split_subsets_and_keys_for_every_representation():
    good, noise, y = _data()
    both = evaluate_representations({"a": good, "b": good.copy(), "c": noise}, y, eps=[0.5], **KW)
    alone = evaluate_representations({"a": good}, y, eps=[0.5], **KW)
    np.testing.assert_array_equal(both.curves["a"].losses["nll"], both.curves["b"].losses["nll"])
    np.testing.assert_array_equal(both.curves["a"].losses["nll"], alone.curves["a"].losses["nll"])


def test_callable_representation_equals_precomputed_array():
    good, _, y = _data()
    w = np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.2], [0.3, 0.0, 1.0]])
    as_array = evaluate_representations({"r": good @ w}, y, eps=[0.5], **KW)
    as_fn = evaluate_representations({"r": lambda x: x @ w}, y, eps=[0.5], inputs=good, **KW)
    np.testing.assert_allclose(
        as_fn.curves["r"].losses["nll"], as_array.curves["r"].losses["nll"], rtol=1e-5
    )


def test_inputs_are_not_modified():
    good, noise, y = _data()
    copies = good.copy(), noise.copy(), y.copy()
    evaluate_representations({"good": good, "noise": noise}, y, eps=[0.5], **KW)
    for before, after in zip(copies, (good, noise, y), strict=True):
        np.testing.assert_array_equal(before, after)


def test_error_metric_reports_va_esc_mi_only():
    good, _, y = _data()
    cmp = evaluate_representations({"good": good}, y, eps=[0.2], metric="error", **KW)
    assert {m.measure for m in cmp.measures["good"]} == {"VA", "eSC", "MI"}
    assert all(0.0 <= m.value <= 1.0 for m in cmp.measures["good"] if m.measure == "VA")


def test_auto_eps_from_first_representation_is_noted():
    good, noise, y = _data()
    tiny = ProbeConfig(hidden=(16,), steps=50, learning_rate=1e-2)
    cmp = evaluate_representations(
        {"good": good, "noise": noise}, y, eps="auto", eps_config=tiny, **KW
    )
    assert len(cmp.eps) == 1 and 0.0 < cmp.eps[0] < math.log(3)
    assert any("first representation 'good'" in note for note in cmp.notes)
    with_raw = evaluate_representations(
        {"noise": noise}, y, eps="auto", raw=good, eps_config=tiny, **KW
    )
    assert with_raw.eps == pytest.approx(cmp.eps)  # same raw data, same probe, same seed
    assert not any("first representation" in note for note in with_raw.notes)


def test_to_json_schema(comparison):
    out = comparison.to_json()
    json.dumps(out, allow_nan=False)  # strict JSON
    assert set(out) == {"convention", "whiten", "representations"}
    assert (out["convention"], out["whiten"]) == ("left", "per_feature")  # the defaults
    assert [r["name"] for r in out["representations"]] == ["good", "noise"]
    for rep in out["representations"]:
        assert set(rep) == {"name", "curve", "measures"}
        assert [p["n"] for p in rep["curve"]] == SIZES
        for p in rep["curve"]:
            assert set(p) == {"n", "loss_mean", "loss_ci", "losses"}
            assert isinstance(p["n"], int) and isinstance(p["loss_mean"], float)
            assert len(p["losses"]) == 2 and all(isinstance(v, float) for v in p["losses"])
            assert p["loss_mean"] == pytest.approx(np.mean(p["losses"]))
            lo, hi = p["loss_ci"]
            assert lo <= p["loss_mean"] + 1e-9 <= hi + 2e-9
        for m in rep["measures"]:
            assert set(m) == {"measure", "n", "eps", "value", "lower_bound", "ci"}
            assert m["measure"] in {"VA", "MI", "MDL", "SDL", "eSC"}
            assert m["n"] is None or isinstance(m["n"], int)
            assert m["eps"] is None or isinstance(m["eps"], float)
            assert isinstance(m["value"], float) and isinstance(m["lower_bound"], bool)
            assert len(m["ci"]) == 2 and all(isinstance(v, float) for v in m["ci"])
            assert (m["eps"] is not None) == (m["measure"] in {"SDL", "eSC"})
            assert (m["n"] is None) == (m["measure"] == "MI")


def test_plot_writes_png(comparison, tmp_path):
    path = tmp_path / "sub" / "curves.png"
    comparison.plot(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 5000


def test_markdown_table_layout(comparison):
    table = comparison.markdown_table()
    lines = table.splitlines()
    assert lines[0] == "| n | measure | good | noise |"
    body = [line for line in lines[2:] if line.startswith("|")]
    labels = [line.split("|")[2].strip() for line in body]
    per_n = ["VA", "MDL", "SDL, eps=0.3", "SDL, eps=0.9", "eSC, eps=0.3", "eSC, eps=0.9"]
    assert labels == per_n + per_n + ["MI (loss)"]
    assert body[0].split("|")[1].strip() == "10" and body[6].split("|")[1].strip() == "40"
    esc_noise = body[6 + 4].split("|")[4].strip()
    assert esc_noise == "> 40"  # lower bound written "> x"
    mdl10 = body[1].split("|")[3].strip()
    assert float(mdl10) == pytest.approx(10 * math.log(3), abs=0.01)
    # an n that is on the grid but not among the reported sizes is computed on the fly
    assert "| 20 | VA |" in comparison.markdown_table(small_n=20)
    with pytest.raises(InputError, match="^n:"):
        comparison.markdown_table(small_n=15)


@pytest.mark.parametrize(
    ("kwargs", "arg"),
    [
        ({"representations": {}}, "representations"),
        ({"seeds": 0}, "seeds"),
        ({"eps": [-0.1]}, "eps"),
        ({"eps": [0.0]}, "eps"),
        ({"eps": "often"}, "eps"),
        ({"metric": "mse"}, "metric"),
        ({"sizes": [10, 20, 100]}, "sizes"),
        ({"sizes": [20, 10]}, "sizes"),
        ({"at": [15]}, "at"),
        ({"val_representations": {"other": np.zeros((4, 3))}, "val_labels": [0, 1, 2, 0]},
         "val_representations"),
        ({"labels": np.arange(79)}, "labels"),
        ({"labels": np.full(80, 0.5)}, "labels"),
        ({"convention": "centre"}, "convention"),
        ({"convention": None}, "convention"),
        ({"whiten": "pca"}, "whiten"),
        ({"whiten": False}, "whiten"),
    ],
)  # fmt: skip
def test_bad_inputs_name_the_argument(kwargs, arg):
    good, _, y = _data()
    call = {"representations": {"good": good}, "labels": y, **KW, "eps": [0.5]}
    call.update(kwargs)
    reps, labels = call.pop("representations"), call.pop("labels")
    with pytest.raises(InputError, match=rf"^{arg}:"):
        evaluate_representations(reps, labels, **call)


def test_nan_features_name_the_representation():
    good, _, y = _data()
    bad = good.copy()
    bad[5, 1] = np.nan
    with pytest.raises(InputError, match=r"^features: contains NaN at row 5.*'bad'"):
        evaluate_representations({"good": good, "bad": bad}, y, eps=[0.5], **KW)


def test_defaults_are_the_left_convention_and_per_feature_whitening(comparison):
    assert (comparison.convention, comparison.whiten) == ("left", "per_feature")
    good, noise, y = _data()
    for name, x in (("good", good), ("noise", noise)):
        data = prepare_probe_data(x, y, seed=0, whiten="per_feature")
        curve = loss_data_curve(
            data, name=name, sizes=SIZES, seeds=2, config=CONFIG, seed=0, progress=False
        )
        np.testing.assert_array_equal(curve.losses["nll"], comparison.curves[name].losses["nll"])
    assert "Note:" not in comparison.markdown_table()


def test_right_convention_and_global_whitening_are_passed_through():
    good, _, y = _data()
    cmp = evaluate_representations(
        {"good": good}, y, eps=[0.3], convention="right", whiten="global", **KW
    )
    assert (cmp.convention, cmp.whiten) == ("right", "global")
    # the curve is the one of globally whitened probe data ...
    data = prepare_probe_data(good, y, seed=0, whiten="global")
    assert data.whiten == "global"
    curve = loss_data_curve(
        data, name="good", sizes=SIZES, seeds=2, config=CONFIG, seed=0, progress=False
    )
    np.testing.assert_array_equal(curve.losses["nll"], cmp.curves["good"].losses["nll"])
    # ... and its measures are right-edge sums
    ref = compute_measures(curve, eps=[0.3], n_boot=200, seed=0, convention="right")
    assert cmp.measures["good"] == ref
    mean = curve.mean("nll")
    mdl40 = next(m for m in cmp.measures["good"] if (m.measure, m.n) == ("MDL", 40))
    assert mdl40.value == pytest.approx(10 * mean[0] + 10 * mean[1] + 20 * mean[2])
    out = cmp.to_json()
    assert (out["convention"], out["whiten"]) == ("right", "global")
    table = cmp.markdown_table(small_n=20)  # n = 20 is recomputed with the same convention
    row = next(line for line in table.splitlines() if line.startswith("|  | MDL |"))
    assert float(row.split("|")[3]) == pytest.approx(
        mdl(SIZES, mean, 20, math.log(3), convention="right"), abs=0.01
    )
    assert "right-edge" in table and "whiten='global'" in table


def test_auto_eps_uses_the_same_whitening_as_the_curves():
    good, noise, y = _data()
    tiny = ProbeConfig(hidden=(16,), steps=50, learning_rate=1e-2)
    raw = good * np.array([1.0, 10.0, 0.1]) + 5.0  # scales differ, so the modes differ
    cmp = evaluate_representations(
        {"noise": noise}, y, eps="auto", raw=raw, eps_config=tiny, whiten="global", **KW
    )
    ref = auto_epsilon(raw, y, config=tiny, seed=0, whiten="global")
    assert cmp.eps == [pytest.approx(ref)]
    assert ref != pytest.approx(auto_epsilon(raw, y, config=tiny, seed=0))
