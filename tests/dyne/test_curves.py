"""Learning-curve summaries: AUC = mean evaluation return, final return, relative gain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.dyne.curves import curve_metrics, relative_gain


def test_curve_metrics_by_hand():
    m = curve_metrics(np.array([100, 200, 300]), np.array([-3.0, -2.0, -1.0]))
    assert m == {
        "eval_step": [100, 200, 300],
        "eval_return": [-3.0, -2.0, -1.0],
        "auc": -2.0,
        "final_return": -1.0,
    }
    assert all(type(s) is int for s in m["eval_step"])
    with pytest.raises(InputError, match="^returns"):
        curve_metrics([], [])


def test_relative_gain_reads_against_the_base_magnitude():
    assert relative_gain(-50.0, -100.0) == 0.5  # a smaller loss: +50%
    assert relative_gain(150.0, 100.0) == 0.5
    assert relative_gain(-150.0, -100.0) == -0.5
    assert math.isnan(relative_gain(1.0, 0.0))
    assert math.isnan(relative_gain(math.nan, 1.0)) and math.isnan(relative_gain(1.0, math.inf))
