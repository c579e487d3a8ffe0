"""The three chapter-6 experiments on tiny configs: cells run, claims read the numbers."""

import json
from dataclasses import replace

import pytest

from frugalrl.bandits import LearnerConfig, SyntheticConfig
from frugalrl.core.errors import InputError
from frugalrl.experiments import bandit_classification, bandit_error, bandit_stability

TINY = LearnerConfig(hidden=(16,), epochs=4, curve_points=2, batch_size=5)
PROBLEM = SyntheticConfig(num_train=10, num_test=20, context_dim=3)


def _run(exp, cfg, tmp_path):
    metrics = {c.id: exp.run_cell(cfg, c, tmp_path) for c in exp.cells(cfg)}
    json.dumps(metrics)  # flat, JSON-able
    claims = exp.claims(cfg, metrics)
    plots = exp.plots(cfg, metrics, tmp_path)
    return metrics, claims, plots


@pytest.mark.parametrize("mod", [bandit_stability, bandit_error, bandit_classification])
def test_configs_and_protocol(mod):
    for scale in ("quick", "paper"):
        cfg = mod.make_config(scale)
        assert isinstance(cfg.seeds, int) and mod.EXPERIMENT.cells(cfg)
    with pytest.raises(InputError, match="scale"):
        mod.make_config("huge")
    assert mod.EXPERIMENT.name.startswith("bandit-")


def test_stability_tiny(tmp_path):
    cfg = replace(
        bandit_stability.make_config("quick"),
        num_resamples=2,
        problem=PROBLEM,
        learner=TINY,
        learners=("policy", "value"),
    )
    metrics, claims, plots = _run(bandit_stability.EXPERIMENT, cfg, tmp_path)
    assert set(metrics) == {"policy-seed0", "value-seed0"}
    assert len(metrics["policy-seed0"]["tv"]) == 4
    (claim,) = claims
    assert claim.evidence["policy_mean_tv"] == pytest.approx(metrics["policy-seed0"]["mean_tv"])
    assert claim.reproduced == (
        claim.evidence["policy_mean_tv"] >= cfg.policy_tv_min
        and claim.evidence["value_mean_tv"] <= cfg.value_tv_max
    )
    assert all(p.exists() for p in plots)


def test_stability_claim_from_numbers_and_missing_cells():
    cfg = bandit_stability.make_config("quick")
    good = {"policy-seed0": {"mean_tv": 0.4}, "value-seed0": {"mean_tv": 0.01}}
    bad = {"policy-seed0": {"mean_tv": 0.05}, "value-seed0": {"mean_tv": 0.01}}
    assert bandit_stability.claims(cfg, good)[0].reproduced
    assert not bandit_stability.claims(cfg, bad)[0].reproduced
    assert not bandit_stability.claims(cfg, {})[0].reproduced


def test_error_tiny(tmp_path):
    cfg = replace(
        bandit_error.make_config("quick"),
        seeds=2,
        problem=PROBLEM,
        learner=TINY,
        learners=("full", "policy"),
    )
    metrics, claims, plots = _run(bandit_error.EXPERIMENT, cfg, tmp_path)
    assert len(metrics["policy"]["test_values"]) == 2
    assert metrics["policy"]["optimal_values"] == metrics["full"]["optimal_values"]  # same data
    (claim,) = claims
    assert not claim.reproduced  # the value-based cell is missing
    dec = bandit_error.decompositions(cfg, metrics)
    ff = sum(metrics["full"]["test_values"]) / 2
    pb = sum(metrics["policy"]["test_values"]) / 2
    assert dec["policy"]["bandit_mean"] == pytest.approx(ff - pb, abs=1e-6)
    assert plots and plots[0].exists()


def test_error_claim_from_numbers():
    cfg = bandit_error.make_config("quick")
    opt = [0.6, 0.5]
    metrics = {
        "full": {"test_values": [0.58, 0.49], "optimal_values": opt},
        "policy": {"test_values": [0.3, 0.3], "optimal_values": opt},
        "value": {"test_values": [0.58, 0.48], "optimal_values": opt},
    }
    (claim,) = bandit_error.claims(cfg, metrics)
    assert claim.reproduced
    assert claim.evidence["policy_bandit_mean"] == pytest.approx(0.235)
    assert claim.evidence["value_bandit_mean"] == pytest.approx(0.005)
    metrics["value"]["test_values"] = [0.4, 0.4]
    assert not bandit_error.claims(cfg, metrics)[0].reproduced


def test_classification_tiny(tmp_path):
    cfg = replace(
        bandit_classification.make_config("quick"),
        num_train=100,
        learners=("full", "value"),
        num_test=50,
        dataset="sklearn",
        learner=LearnerConfig(
            hidden=(16,), epochs=2, curve_points=1, batch_size=50, learning_rate=0.1
        ),
    )
    metrics, claims, plots = _run(bandit_classification.EXPERIMENT, cfg, tmp_path)
    assert len(metrics) == 4
    assert metrics["handcrafted-full"]["test_values"] == metrics["uniform-full"]["test_values"]
    assert metrics["handcrafted-value"]["behaviour_error"] == pytest.approx(0.49, abs=0.01)
    assert [c.id for c in claims] == [
        "uniform-bandit-error-ordering",
        "handcrafted-bandit-error-ordering",
        "handcrafted-stable-close-to-value",
    ]
    assert not any(c.reproduced for c in claims)  # the policy learners' cells are missing
    dec = bandit_classification.decompositions(cfg, metrics, "uniform")
    want = metrics["uniform-full"]["test_values"][0] - metrics["uniform-value"]["test_values"][0]
    assert dec["value"]["bandit_mean"] == pytest.approx(want, abs=1e-6)
    assert (tmp_path / "data_source.txt").exists()
    assert len(plots) == 4


def test_classification_claims_from_numbers():
    cfg = bandit_classification.make_config("quick")
    vals = {"full": 0.9, "value": 0.88, "policy-stable": 0.85, "policy-unstable": 0.6}
    metrics = {
        f"{b}-{n}": {"test_values": [v], "behaviour_error": 0.49}
        for b in ("uniform", "handcrafted")
        for n, v in vals.items()
    }
    claims = bandit_classification.claims(cfg, metrics)
    assert [c.reproduced for c in claims] == [True, True, True]
    assert claims[0].evidence["policy-unstable_bandit_mean"] == pytest.approx(0.3)
    metrics["handcrafted-policy-stable"]["test_values"] = [0.7]
    assert not bandit_classification.claims(cfg, metrics)[2].reproduced
