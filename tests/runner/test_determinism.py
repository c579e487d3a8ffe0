"""Run-to-run determinism: the same cells give bit-identical metrics whether they run one
after the other in this process (``workers=1``) or at the same time in two worker
processes on a CPU that a busy-loop process also loads.

The cells are the experiments' own: one ``dyne-exploration`` cell (ReacherVertical,
MuJoCo contacts, DynE and decoder training) and one ``control-explore`` cell (SAC +
DEEP on walker-walk, the chapter-3 loop with its uniform warm-up actions), with tiny
configs. A small experiment module written for the test holds both, so that one run has
two cells and ``workers=2`` really runs them side by side; the workers import it from
``sys.path``, which the ``spawn`` start method hands on to them.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

from frugalrl.core.io import read_json
from frugalrl.runner import provenance, run_experiment
from frugalrl.runner.registry import register_experiment

MODULE = "frugalrl_determinism_mix"
NAME = "_determinism-mix"

SOURCE = textwrap.dedent(
    '''
    """Test-only experiment: one dyne-exploration cell and one control-explore cell."""

    from dataclasses import dataclass, field, replace

    from frugalrl.experiments import control_explore as ce
    from frugalrl.experiments import dyne_exploration as de
    from frugalrl.runner.experiment import Experiment

    TINY_SAC = dict(
        ce.QUICK_SAC, actor_hidden=(16,), critic_hidden=(16,), batch_size=16, warmup_steps=16
    )
    TINY_DEEP = dict(ce.QUICK_DEEP, hidden=(16,), batch_size=16, warmup_steps=16)


    def _dyne():
        return de.DynEExplorationConfig(
            seeds=1, envs=("reacher_vertical",), data_steps=400, hidden=(16,),
            model_steps=60, decoder_steps=60, episodes=2, horizon=30,
        )


    def _ch3():
        return replace(
            ce.make_config("quick"), seeds=1, tasks=("walker-walk",), methods=("sac_deep",),
            episodes=2, episode_steps=30, eval_every=1, final_eval_episodes=1,
            sac_overrides=TINY_SAC, deep_overrides=TINY_DEEP, count_capacity=64,
            buffer_size=1000, n_boot=10,
        )


    @dataclass(frozen=True)
    class MixConfig:
        seeds: int = 1
        dyne: de.DynEExplorationConfig = field(default_factory=_dyne)
        ch3: ce.ControlExploreConfig = field(default_factory=_ch3)


    def cells(config):
        return [de.cells(config.dyne)[0], ce.cells(config.ch3)[0]]


    def run_cell(config, cell, workdir):
        if "env" in cell.params:
            return de.run_cell(config.dyne, cell, workdir)
        return ce.run_cell(config.ch3, cell, workdir)


    EXPERIMENT = Experiment(
        name="_determinism-mix",
        summary="test only",
        make_config=lambda scale: MixConfig(),
        cells=cells,
        run_cell=run_cell,
        claims=lambda config, metrics: [],
        plots=lambda config, metrics, outdir: [],
    )
    '''
)


def _metrics(root: Path) -> dict[str, dict]:
    return {p.parent.name: read_json(p) for p in sorted(root.glob("cells/*/metrics.json"))}


def _differences(a: dict, b: dict) -> list[str]:
    out = []
    for cell in sorted(set(a) | set(b)):
        ma, mb = a.get(cell, {}), b.get(cell, {})
        for key in sorted(set(ma) | set(mb)):
            # JSON floats round-trip exactly, so == on the decoded values is bit for bit
            if json.dumps(ma.get(key)) != json.dumps(mb.get(key)):
                out.append(f"{cell}/{key}: {ma.get(key)!r} != {mb.get(key)!r}")
    return out


def test_same_metrics_in_process_and_in_two_loaded_workers(tmp_path, monkeypatch):
    src = tmp_path / "src"
    src.mkdir()
    (src / f"{MODULE}.py").write_text(SOURCE)
    monkeypatch.syspath_prepend(str(src))
    register_experiment(NAME, MODULE)

    one = run_experiment(NAME, out=tmp_path / "one", workers=1, progress=False)
    assert one.ok, one.failed
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        two = run_experiment(NAME, out=tmp_path / "two", workers=2, progress=False)
    finally:
        busy.kill()
        busy.wait()
    assert two.ok, two.failed

    first, second = _metrics(tmp_path / "one"), _metrics(tmp_path / "two")
    assert sorted(first) == ["reacher_vertical-seed0", "walker-walk-sac_deep-seed0"]
    assert sorted(second) == sorted(first)
    # the cells did real work: DynE moved the arm, DEEP's task policy earned a return
    assert first["reacher_vertical-seed0"]["dyne_mean_distance"] > 0.0
    assert first["walker-walk-sac_deep-seed0"]["final_return"] > 0.0
    assert _differences(first, second) == []


def test_provenance_records_what_can_change_the_numbers(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_experimental_ynn_fusion_type=dot")
    env = provenance.environment()
    assert env["numeric_env"]["XLA_FLAGS"] == "--xla_cpu_experimental_ynn_fusion_type=dot"
    assert env["usable_cores"] >= 1 and isinstance(env["cpu_features"], list)
    assert {"mujoco", "mujoco-core", "jaxlib", "scipy"} <= set(env["libraries"])

    base = {"cells_run": 1, "cpu_model": "X", "usable_cores": 1, "libraries": {"jax": "1"}}
    # an older session without the newer facts (or libraries) is no disagreement
    old = {k: v for k, v in base.items() if k != "usable_cores"}
    same = provenance.summarise([old, {**base, "numeric_env": {}, "cpu_features": ["avx"]}])
    assert same["mixed"] == [] and same["mixed_library_versions"] is False
    newer = {**base, "usable_cores": 2, "libraries": {"jax": "1", "scipy": "2"}}
    s = provenance.summarise([base, newer, {**base, "numeric_env": {}}])
    assert s["mixed"] == ["usable_cores"] and s["mixed_library_versions"] is False
    flags = {**base, "numeric_env": {"XLA_FLAGS": "--x"}}
    s = provenance.summarise(
        [{**base, "numeric_env": {}}, flags, {**base, "libraries": {"jax": "2"}}]
    )
    assert s["mixed"] == ["numeric_env", "libraries"] and s["mixed_library_versions"] is True
