"""Seed groups: seed s of a group = the single-seed run of seed s; run folders; resume."""

import dataclasses
import importlib
import json
import types

import numpy as np
import pytest

from frugalrl.agents import get_agent
from frugalrl.core.errors import InputError
from frugalrl.loop import TIMING_KEYS, load_checkpoint, train
from frugalrl.loop.learner import AgentLearner
from frugalrl.loop.seeds import (
    VMAP_RTOL,
    SeedGroup,
    resolve_blocks,
    resolve_strategy,
    widest_layer,
)
from frugalrl.loop.train import train_seeds

train_mod = importlib.import_module("frugalrl.loop.train")

KW = {"steps": 300, "eval_every": 150, "eval_episodes": 1}
FILES = ("config.json", "metrics.csv", "episodes.csv", "checkpoint.npz", "summary.json")


def _reproducible(metrics):
    return {k: v for k, v in metrics.items() if k not in TIMING_KEYS}


def _close(a, b):
    """Every number of ``a`` within VMAP_RTOL of ``b`` (absolute VMAP_RTOL near zero)."""
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], bool | int) or k in ("eval_step",):
            assert a[k] == b[k], k
        else:
            np.testing.assert_allclose(a[k], b[k], rtol=VMAP_RTOL, atol=VMAP_RTOL, err_msg=k)


@pytest.fixture(scope="module")
def singles():
    """Single-seed runs of seeds 0 and 5 (conftest's tiny SAC: 2x32, batch 32)."""
    base = get_agent("sac").presets["default"]
    tiny = dataclasses.replace(
        base, actor_hidden=(32, 32), critic_hidden=(32, 32), batch_size=32, warmup_steps=100,
        buffer_size=10_000,
    )  # fmt: skip
    return {s: train("sac", tiny, "Pendulum-v1", seed=s, **KW) for s in (0, 5)}


def test_calls_gives_each_seed_its_single_seed_numbers_and_folder(singles, tiny, tmp_path):
    out = tmp_path / "group"
    group = train_seeds(
        "sac", tiny("sac"), "Pendulum-v1", seeds=[5, 0], out=out, strategy="calls", **KW
    )
    assert list(group) == [5, 0]
    for s in (0, 5):
        assert _reproducible(group[s]) == _reproducible(singles[s])  # bit-identical
        for name in (*FILES, "report.md", "plots/learning_curve.png"):
            assert (out / f"seed{s}" / name).is_file(), name
        run = json.loads((out / f"seed{s}" / "config.json").read_text())["run"]
        assert run["seed"] == s and run["agent"] == "sac"


@pytest.mark.parametrize("blocks", [1, 2])
def test_vmap_matches_single_seeds_within_tolerance_and_reruns_exactly(singles, tiny, blocks):
    kw = {**KW, "strategy": "vmap", "blocks": blocks}  # 2 blocks: one vmapped seed each
    group = train_seeds("sac", tiny("sac"), "Pendulum-v1", seeds=[0, 5], **kw)
    for s in (0, 5):
        _close(_reproducible(group[s]), _reproducible(singles[s]))
        assert group[s]["updates"] == singles[s]["updates"]
    again = train_seeds("sac", tiny("sac"), "Pendulum-v1", seeds=[0, 5], **kw)
    assert {s: _reproducible(m) for s, m in again.items()} == {
        s: _reproducible(m) for s, m in group.items()
    }


@pytest.mark.parametrize(("strategy", "crash_at"), [("calls", 3), ("vmap", 4)])
def test_group_resumes_exactly_after_a_crash(strategy, crash_at, tiny, tmp_path, monkeypatch):
    """Checkpoints at 150 and 300 for each of 2 seeds: the 3rd save leaves seed 0 at 300
    and seed 1 at 150 (a kill between two seeds' saves), the 4th both at 300."""
    kw = {**KW, "steps": 400, "checkpoint_every": 150, "strategy": strategy}
    args = ("sac", tiny("sac"), "Pendulum-v1")
    reference = train_seeds(*args, seeds=[0, 1], **{**kw, "checkpoint_every": 0})
    out = tmp_path / "group"
    real_save = train_mod.ckpt.save_checkpoint
    calls = []

    def crash(*a, **k):
        real_save(*a, **k)
        calls.append(1)
        if len(calls) == crash_at:
            raise RuntimeError("simulated crash")

    monkeypatch.setattr(train_mod.ckpt, "save_checkpoint", crash)
    with pytest.raises(RuntimeError, match="simulated crash"):
        train_seeds(*args, seeds=[0, 1], out=out, **kw)
    monkeypatch.setattr(train_mod.ckpt, "save_checkpoint", real_save)
    steps = [load_checkpoint(out / f"seed{s}" / "checkpoint.npz").meta["t"] for s in (0, 1)]
    assert steps == ([300, 150] if crash_at == 3 else [300, 300])
    resumed = train_seeds(*args, seeds=[0, 1], out=out, resume=True, **kw)
    for s in (0, 1):
        assert _reproducible(resumed[s]) == _reproducible(reference[s])
    # resuming a finished group returns its results without training again
    again = train_seeds(*args, seeds=[0, 1], out=out, resume=True, **kw)
    assert {s: _reproducible(m) for s, m in again.items()} == {
        s: _reproducible(m) for s, m in reference.items()
    }


@pytest.mark.parametrize(
    ("seeds", "message"),
    [
        ([], "at least one seed"),
        ([1, 1], "each seed once"),
        ([-1], "seeds: must be an integer >= 0"),
        ([2**31], r"seeds: must be an integer in \[0, 2147483647\]"),
        (list(range(65)), "at most 64"),
        ("0,1", "must be a list"),
    ],
)
def test_bad_seed_lists(seeds, message, tiny):
    with pytest.raises(InputError, match=message):
        train_seeds("sac", tiny("sac"), "Pendulum-v1", seeds=seeds, steps=10)


def test_strategies_and_refusals(tiny, tmp_path):
    agent_loop = types.SimpleNamespace(learner=types.SimpleNamespace(name="deep-sac"))
    with pytest.raises(InputError, match="vmap supports the agents only"):
        resolve_strategy("vmap", [agent_loop])
    assert resolve_strategy("auto", [agent_loop]) == "calls"
    sac = get_agent("sac")
    small, wide = (
        tiny("sac"),
        dataclasses.replace(tiny("sac"), actor_hidden=(256, 256), critic_hidden=(256, 256)),
    )
    loops = lambda config: [types.SimpleNamespace(  # noqa: E731
        learner=AgentLearner(sac, config), warmstart_episodes=0) for _ in range(2)]  # fmt: skip
    assert resolve_strategy("auto", loops(small)) == "vmap"  # CPU, narrow: vmap is faster
    assert resolve_strategy("auto", loops(wide)) == "calls"  # CPU, 2x256: calls
    assert widest_layer(wide) == 256 and widest_layer(types.SimpleNamespace()) == 0
    with pytest.raises(InputError, match="strategy: must be one of"):
        train_seeds("sac", tiny("sac"), "Pendulum-v1", seeds=[0], steps=10, strategy="fast")
    single = tmp_path / "single"
    train("sac", tiny("sac"), "Pendulum-v1", steps=20, eval_every=20, eval_episodes=1, out=single)
    with pytest.raises(InputError, match="--out: .* single-seed training run"):
        train_seeds("sac", tiny("sac"), "Pendulum-v1", seeds=[0], steps=20, out=single)
    with pytest.raises(InputError, match="--resume: .* no seed group"):
        train_seeds("sac", tiny("sac"), "Pendulum-v1", seeds=[0], out=tmp_path / "no", resume=True)


def test_one_draw_for_all_seeds_is_each_replays_own_draw():
    import jax

    from frugalrl.core.replay import ReplayBuffer
    from frugalrl.loop.keys import StepKeys
    from frugalrl.loop.seeds import _draw_many

    buffers = [ReplayBuffer(100, 2) for _ in range(3)]
    for n, buf in zip((1, 37, 100), buffers, strict=True):
        for i in range(n):
            buf.add([i, 0], 0, 0.0, [0, 0], 0.0, 0.0)
    keys = np.stack([StepKeys(jax.random.PRNGKey(s))(7)[1] for s in range(3)])
    sizes = np.asarray([len(b) for b in buffers], np.int32)
    idx = np.asarray(_draw_many(keys, (2, 16), sizes))
    for k, buf, i in zip(keys, buffers, idx, strict=True):
        np.testing.assert_array_equal(buf.gather(i).obs, buf.sample_many(k, 2, 16).obs)


def test_vmap_blocks_cut_the_seeds_into_contiguous_blocks():
    seeds_mod = importlib.import_module("frugalrl.loop.seeds")
    loops = list(range(7))
    assert seeds_mod._split(loops, 3) == [[0, 1], [2, 3, 4], [5, 6]]
    assert seeds_mod._split(loops[:2], 4) == [[0], [1]]  # never an empty block
    assert resolve_blocks(3) == 3
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(InputError, match="^blocks: must be a positive integer"):
            resolve_blocks(bad)
    assert resolve_blocks(None) == 1
    with pytest.raises(InputError, match="^blocks"):
        SeedGroup(
            [types.SimpleNamespace(seed=0, learner=types.SimpleNamespace(name="x"))],
            "calls",
            blocks=0,
        )
