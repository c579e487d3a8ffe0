"""The offline-gridworld experiment through the runner protocol (a reduced config)."""

from dataclasses import replace

import numpy as np

from frugalrl.experiments import offline_gridworld as exp


def test_cells_claims_and_plots(tmp_path):
    cfg = replace(exp.make_config("quick"), seeds=3)
    assert exp.make_config("paper").seeds == 100 and exp.make_config("quick").size == 15
    cells = exp.cells(cfg)
    assert len(cells) == 6 and len({c.id for c in cells}) == 6
    metrics = {}
    for c in cells:
        d = tmp_path / c.id
        d.mkdir()
        metrics[c.id] = exp.run_cell(cfg, c, d)
    m0 = metrics["optimal-seed0"]
    assert len(m0["returns"]) == cfg.steps + 1 and len(m0["panel_pi"]) == 6 * 225 * 4
    assert "panel_pi" not in metrics["optimal-seed1"]
    claims = {c.id: c for c in exp.claims(cfg, metrics)}
    one = claims["onestep-beats-multistep-optimal-behaviour"]
    # the verdict is computed from the numbers, whatever they are
    ev = one.evidence
    assert one.reproduced == (ev["mean_return_onestep"] > ev["mean_return_multistep"])
    rows = [m for k, m in metrics.items() if k.startswith("optimal")]
    assert ev["mean_return_onestep"] == np.mean([m["return_onestep"] for m in rows])
    two = claims["multistep-beats-onestep-worst-behaviour"]
    assert two.reproduced == (
        two.evidence["mean_return_multistep"] > two.evidence["mean_return_onestep"]
    )
    paths = exp.plots(cfg, metrics, tmp_path)
    assert [p.name for p in paths] == [
        "gridworld_optimal.png",
        "gridworld_worst.png",
        "gridworld_returns.png",
    ]
    assert all(p.stat().st_size > 1000 for p in paths)
    # with no cells at all, nothing is claimed reproduced
    assert not any(c.reproduced for c in exp.claims(cfg, {}))
