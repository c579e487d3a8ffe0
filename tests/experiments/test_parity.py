"""The §4.3.1 parity experiment: configs, a tiny cell, claims on hand-made numbers, plots."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.experiments import parity
from frugalrl.experiments._common import curve_measures
from frugalrl.represent.parity_task import binary_entropy


def test_configs_and_cells():
    for scale in ("quick", "paper"):
        cfg = parity.make_config(scale)
        assert cfg.sizes[-1] == cfg.n_train and cfg.small_n in cfg.sizes[1:]
        assert min(cfg.eps) < binary_entropy(cfg.noise)
        ids = [c.id for c in parity.cells(cfg)]
        assert len(ids) == len(set(ids)) == 2 * cfg.seeds
    with pytest.raises(InputError, match="scale"):
        parity.make_config("huge")


def _tiny():
    return replace(
        parity.make_config("quick"),
        seeds=1,
        n_train=16,
        n_val=40,
        sizes=(8, 16),  # one batch group (batch 8) -> one compiled probe program
        small_n=16,
        hidden=(8,),
        steps=5,
        batch_size=8,
    )


def test_tiny_run_cell_returns_curve_and_measures(tmp_path):
    cfg = _tiny()
    cell = parity.cells(cfg)[1]
    m = parity.run_cell(cfg, cell, tmp_path)
    assert m["representation"] == cell.params["representation"]
    assert m["sizes"] == [8, 16] and len(m["nll_mean"]) == 2 and len(m["error_mean"]) == 2
    assert m["n_small"] == 16 and m["n_large"] == 16
    assert m["uniform_cost"] == pytest.approx(math.log(2))
    for key in ("va_nll_small", "va_nll_large", "mdl_small", "mdl_large", "va_error_large"):
        assert np.isfinite(m[key])
    for key in ("sdl_eps0.1_large", "esc_eps0.1_large"):
        assert np.isfinite(m[key]) and m[f"{key}_lower_bound"] in (0, 1)
    assert m["mdl_small"] == pytest.approx(8 * math.log(2) + 8 * m["nll_mean"][0])


def _cell(rep, sizes, nll, seed=0):
    sizes = np.asarray(sizes)
    m = curve_measures(sizes, np.asarray(nll), np.asarray(nll) / 2, math.log(2), (0.1,), 16)
    return {f"{rep}-seed{seed}": {"representation": rep, **m}}


SIZES = [4, 16, 64, 256, 1024]


def _claims(noisy, raw):
    cfg = replace(parity.make_config("quick"), sizes=tuple(SIZES), small_n=16)
    metrics = {**_cell("noisy_label", SIZES, noisy), **_cell("raw_bits", SIZES, raw)}
    return {c.id: c for c in parity.claims(cfg, metrics)}


def test_claims_reproduced_on_a_flipping_curve():
    c = _claims(noisy=[0.5, 0.33, 0.33, 0.33, 0.33], raw=[3.0, 3.0, 0.01, 0.0, 0.0])
    assert c["small-n-prefers-noisy-label"].reproduced
    assert c["large-n-prefers-raw-bits"].reproduced
    assert c["sdl-esc-lower-bound-below-floor"].reproduced
    ev = c["sdl-esc-lower-bound-below-floor"].evidence
    assert ev["esc_eps0.1_raw_bits"] == 64 and ev["esc_eps0.1_noisy_label_lower_bound"] == 1.0


def test_claims_not_reproduced_when_raw_bits_never_learn():
    c = _claims(noisy=[0.5, 0.33, 0.33, 0.33, 0.33], raw=[3.0, 3.0, 2.0, 1.0, 0.7])
    assert c["small-n-prefers-noisy-label"].reproduced
    assert not c["large-n-prefers-raw-bits"].reproduced
    assert not c["sdl-esc-lower-bound-below-floor"].reproduced


def test_claims_averaged_over_seeds_and_incomplete():
    cfg = replace(parity.make_config("quick"), sizes=tuple(SIZES), small_n=16)
    metrics = {
        **_cell("noisy_label", SIZES, [0.5, 0.33, 0.33, 0.33, 0.33]),
        **_cell("raw_bits", SIZES, [3.0, 3.0, 0.01, 0.0, 0.0], seed=0),
        **_cell("raw_bits", SIZES, [3.0, 3.0, 0.4, 0.2, 0.2], seed=1),
    }
    large = {c.id: c for c in parity.claims(cfg, metrics)}["large-n-prefers-raw-bits"]
    assert large.evidence["va_raw_bits"] == pytest.approx(0.1)  # mean of 0.0 and 0.2
    only = parity.claims(cfg, _cell("raw_bits", SIZES, [1.0] * 5))
    assert len(only) == 1 and not only[0].reproduced


def test_plots_write_pngs(tmp_path):
    cfg = replace(parity.make_config("quick"), sizes=tuple(SIZES), small_n=16)
    metrics = {
        **_cell("noisy_label", SIZES, [0.5, 0.33, 0.33, 0.33, 0.33]),
        **_cell("raw_bits", SIZES, [3.0, 3.0, 0.01, 0.001, 0.001]),
    }
    paths = parity.plots(cfg, metrics, tmp_path)
    assert [p.name for p in paths] == ["parity_nll.png", "parity_error.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
