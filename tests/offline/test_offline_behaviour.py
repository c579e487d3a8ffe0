"""SAC-based dataset kinds (medium, medium-replay, expert, medium-expert, mixtures)."""

import json

import numpy as np
import pytest

from frugalrl.agents.sac import SACConfig
from frugalrl.core.errors import InputError
from frugalrl.offline import load_d4rl, normalized_score
from frugalrl.offline.behaviour import (
    MIX_PROPORTIONS,
    PRESETS,
    GenerateConfig,
    GenerateResult,
    default_out_dir,
    generate,
    parse_kinds,
)

TINY_SAC = SACConfig(actor_hidden=(16, 16), critic_hidden=(16, 16), warmup_steps=100,
                     batch_size=32)  # fmt: skip
TINY = GenerateConfig(sac_steps=400, dataset_steps=1000, eval_every=100, eval_episodes=1,
                      sac_config=TINY_SAC)  # fmt: skip


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("gen") / "pendulum"
    return generate("Pendulum-v1", "all", seed=0, out_dir=out, config=TINY)


def _episodes(ds):
    return [
        (ds.observations[s:e], ds.actions[s:e])
        for s, e in zip(ds.episode_starts, ds.episode_ends, strict=True)
    ]


def test_all_kinds_written_in_d4rl_layout(generated):
    res = generated
    kinds = ["random", "medium", "medium-replay", "expert", "medium-expert"]
    kinds += [f"mixture-{p:g}" for p in MIX_PROPORTIONS]
    assert list(res.paths) == kinds and res.cached == ()
    data = {k: load_d4rl(p) for k, p in res.paths.items()}
    refs = res.references
    for kind, ds in data.items():
        meta = ds.metadata
        assert meta["kind"] == kind and meta["env_id"] == "Pendulum-v1" and meta["seed"] == 0
        assert meta["sac_steps"] == 400 and meta["dataset_steps"] == 1000
        assert meta["ref_random_return"] == pytest.approx(refs["random_return"])
        assert np.isfinite(meta["dataset_mean_return"])
        assert np.all(np.abs(ds.actions) <= 1) and not ds.terminals.any()
    for kind in ("random", "medium", "expert"):
        assert data[kind].size == 1000
    assert data["random"].metadata["policy"] == "random"
    assert data["medium"].metadata["policy"] == "sac-medium"
    assert data["medium"].metadata["policy_step"] == refs["medium_step"]
    assert data["expert"].metadata["policy_step"] == 400 == refs["expert_step"]
    assert data["expert"].metadata["policy_eval_return"] == pytest.approx(refs["expert_return"])
    # the medium policy: first evaluation reaching a third of the way from random to expert
    thr = refs["random_return"] + (refs["expert_return"] - refs["random_return"]) / 3
    steps, rets = refs["sac_eval_steps"], refs["sac_eval_returns"]
    assert steps == [100, 200, 300, 400]
    first = next((s for s, r in zip(steps, rets, strict=True) if r >= thr), 400)
    assert refs["medium_step"] == first
    # medium-replay: the replay buffer up to the medium point (warm-up included)
    replay = data["medium-replay"]
    assert replay.size == refs["medium_step"] and replay.metadata["policy"] == "sac-replay"
    np.testing.assert_array_equal(replay.observations[1:50], replay.next_observations[:49])
    # medium-expert = medium followed by expert
    me = data["medium-expert"]
    assert me.size == 2000
    np.testing.assert_array_equal(
        me.observations, np.concatenate([data["medium"].observations, data["expert"].observations])
    )
    np.testing.assert_array_equal(
        me.actions, np.concatenate([data["medium"].actions, data["expert"].actions])
    )
    # medium and expert act stochastically: different data from the random kind
    assert not np.allclose(data["medium"].actions, data["random"].actions)


def test_mixtures_are_whole_trajectories(generated):
    data = {k: load_d4rl(p) for k, p in generated.paths.items()}
    rand, med = _episodes(data["random"]), _episodes(data["medium"])
    for p in MIX_PROPORTIONS:
        mix = data[f"mixture-{p:g}"]
        assert mix.size == data["random"].size and mix.metadata["p_m"] == pytest.approx(p)
        n_med = 0
        for obs, act in _episodes(mix):
            src_r = [i for i, (o, _) in enumerate(rand) if np.array_equal(o[0], obs[0])]
            src_m = [i for i, (o, _) in enumerate(med) if np.array_equal(o[0], obs[0])]
            src = src_m if src_m else src_r
            assert src, "every mixture episode is an episode of random or medium"
            o, a = (med if src_m else rand)[src[0]]
            np.testing.assert_array_equal(act, a[: len(act)])  # whole (or final, cut) episode
            n_med += bool(src_m)
        frac = n_med / mix.num_episodes
        assert mix.metadata["medium_episode_fraction"] == pytest.approx(frac)
        if p in (0.0, 1.0):
            assert frac == p


def test_cache_reuse_and_scores(generated, tmp_path):
    res = generated
    again = generate("Pendulum-v1", "medium,random", seed=0, out_dir=res.out_dir, config=TINY)
    assert again.cached == ("medium", "random") and again.sac_run is None
    assert again.references["expert_return"] == res.references["expert_return"]
    manifest = json.loads((res.out_dir / "manifest.json").read_text())
    assert manifest["references"]["source"] == "measured"
    assert set(manifest["files"]) == set(res.paths)
    # which install wrote each kind: a cached file is reused by later runs, whatever theirs
    made = manifest["generated_with"]
    assert set(made) == set(res.paths) and made["random"]["libraries"]["numpy"] == np.__version__
    refs = {"random_return": -1000.0, "expert_return": -200.0}
    fake = GenerateResult(out_dir=tmp_path, paths={}, references=refs, cached=(), wall_s=0.0)
    np.testing.assert_allclose(fake.normalized_score([-1000.0, -200.0, -600.0]), [0, 100, 50])
    expected = normalized_score(-300.0, ref_min=-1000.0, ref_max=-200.0)
    assert fake.normalized_score(-300.0) == pytest.approx(expected)


def test_parse_kinds_and_bad_input(tmp_path, monkeypatch):
    assert parse_kinds("random, medium,random") == ("random", "medium")
    assert parse_kinds(["mixture-0.40"]) == ("mixture-0.4",)
    assert len(parse_kinds("mixtures")) == 7 and len(parse_kinds("all")) == 12
    for bad, word in (("bogus", "bogus"), ("mixture-2", "mixture-2"), ("mixture-x", "x"), ("", "")):
        with pytest.raises(InputError, match="kinds") as err:
            parse_kinds(bad)
        assert word in str(err.value)
    with pytest.raises(InputError, match="env"):
        generate("Nope-v0", "random", out_dir=tmp_path / "a", config=TINY)
    with pytest.raises(InputError, match="discrete"):
        generate("CartPole-v1", "random", out_dir=tmp_path / "b", config=TINY)
    with pytest.raises(InputError, match="preset"):
        generate("Pendulum-v1", "random", out_dir=tmp_path / "c", preset="huge")
    with pytest.raises(InputError, match="dataset_steps"):
        generate("Pendulum-v1", "random", out_dir=tmp_path / "d", config=TINY, dataset_steps=0)
    with pytest.raises(InputError, match="seed"):
        generate("Pendulum-v1", "random", out_dir=tmp_path / "e", config=TINY, seed=-1)
    with pytest.raises(InputError, match="medium_fraction"):
        GenerateConfig(sac_steps=1, dataset_steps=2, eval_every=1, eval_episodes=1,
                       medium_fraction=0.0)  # fmt: skip
    assert PRESETS["paper"].sac_steps == 1_000_000 == PRESETS["paper"].dataset_steps
    monkeypatch.setenv("FRUGALRL_DATA", str(tmp_path / "cache"))
    where = default_out_dir("Hopper-v5", 3, PRESETS["quick"])
    assert where.parent == tmp_path / "cache" and where.name.startswith("hopper-v5-seed3-")


def test_random_only_needs_no_sac(tmp_path):
    res = generate("Pendulum-v1", "random", seed=1, out_dir=tmp_path, config=TINY)
    assert res.sac_run is None and "expert_return" not in res.references
    assert load_d4rl(res.paths["random"]).size == 1000
    assert not (tmp_path / "sac").exists()
