"""Sweeps of offline algorithms: the runs of a sweep, their metric names and configs."""

import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import SWEEPS, make_config
from frugalrl.offline.operators import REVKL
from frugalrl.offline.sweep import SweepRun, operator_of, run_key, sweep_config, sweep_runs


def test_sweep_runs_one_per_value_in_the_order_of_the_algorithms():
    runs = sweep_runs(("bc", "onestep-revkl", "onestep-easybcq"), {"revkl": (0.1, 10)})
    assert runs == [
        ("bc", None, None),
        ("onestep-revkl", "alpha", 0.1),
        ("onestep-revkl", "alpha", 10.0),
        *[("onestep-easybcq", "M", float(v)) for v in SWEEPS["easybcq"][1]],  # its own sweep
    ]
    assert all(isinstance(r, SweepRun) for r in runs)
    assert isinstance(runs[2].value, float) and runs[2].key == "onestep-revkl@10"
    assert sweep_runs(("iterative-revkl",)) == [
        ("iterative-revkl", "alpha", float(v)) for v in REVKL.sweep
    ]
    assert sweep_runs(()) == []
    with pytest.raises(InputError, match="algo"):
        sweep_runs(("onestep-nope",))


def test_run_key_and_operator_of():
    assert run_key("bc", None) == "bc"
    assert run_key("onestep-revkl", 0.1) == "onestep-revkl@0.1"
    assert run_key("onestep-easybcq", 10.0) == "onestep-easybcq@10"
    assert operator_of("multistep-revkl") is REVKL
    assert not operator_of("bc").improves
    with pytest.raises(InputError, match="algo"):
        operator_of("revkl")


def test_sweep_config_sets_the_checked_hyperparameter():
    cfg = sweep_config(SweepRun("onestep-easybcq", "M", 10.0), "quick", pi_steps=7)
    assert cfg.M == 10 and isinstance(cfg.M, int) and cfg.pi_steps == 7
    assert cfg == make_config("onestep-easybcq", "quick", M=10, pi_steps=7)
    rev = sweep_config(SweepRun("iterative-revkl", "alpha", 0.3), "paper", hidden=(8,))
    assert rev == make_config("iterative-revkl", "paper", alpha=0.3, hidden=(8,))
    assert sweep_config(SweepRun("bc", None, None)) == make_config("bc")
    with pytest.raises(InputError, match="alpha"):
        sweep_config(SweepRun("onestep-revkl", "alpha", -1.0))
    with pytest.raises(InputError, match="M"):
        sweep_config(SweepRun("onestep-easybcq", "M", 2.5))
