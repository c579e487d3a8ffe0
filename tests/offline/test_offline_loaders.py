"""D4RL / Minari loaders and writers: round trips, bad inputs, nothing written to the input."""

import hashlib

import h5py
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import (
    concatenate,
    detect_format,
    load_d4rl,
    load_dataset,
    load_minari,
    make_dataset,
    mix_episodes,
    normalized_score,
    reference_returns,
    write_d4rl,
    write_minari,
)


def _arrays(n=30, seed=0):
    rng = np.random.default_rng(seed)
    term = np.zeros(n, bool)
    tout = np.zeros(n, bool)
    term[9] = True  # episode 1: steps 0-9, terminal
    tout[19] = True  # episode 2: steps 10-19, time-out; episode 3: 20-29 (end of file)
    return {
        "observations": rng.normal(size=(n, 3)).astype(np.float32),
        "actions": rng.uniform(-1, 1, (n, 2)).astype(np.float32),
        "rewards": rng.normal(size=n).astype(np.float32),
        "terminals": term,
        "timeouts": tout,
    }


def _write_flat(path, arrays, **attrs):
    with h5py.File(path, "w") as f:
        for k, v in arrays.items():
            f.create_dataset(k, data=v)
        for k, v in attrs.items():
            f.attrs[k] = v
    return path


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_d4rl_round_trip_keeps_arrays_and_metadata(tmp_path):
    a = _arrays()
    src = _write_flat(tmp_path / "in.hdf5", a, env="hopper-medium-v2")
    before = _digest(src)
    ds = load_dataset(src)
    assert _digest(src) == before  # the user's file is untouched
    assert detect_format(src) == "d4rl" and ds.metadata["env"] == "hopper-medium-v2"
    np.testing.assert_array_equal(ds.observations, a["observations"])
    np.testing.assert_array_equal(ds.episode_ends, [10, 20, 30])
    np.testing.assert_array_equal(ds.next_observations[:9], a["observations"][1:10])
    assert not ds.has_next_obs[19] and ds.timeouts[29]  # the end of the file is a time-out
    out = write_d4rl(tmp_path / "out.hdf5", ds, metadata={"policy": "random", "seed": 3})
    back = load_d4rl(out)
    assert back.metadata["policy"] == "random" and back.metadata["seed"] == 3
    for name in ("observations", "actions", "rewards", "terminals", "timeouts", "has_next_obs"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ds, name))
    with pytest.raises(InputError, match="exists"):
        write_d4rl(out, ds)


def test_minari_round_trip_and_same_dataset_type(tmp_path):
    a = _arrays()
    nxt = np.roll(a["observations"], -1, axis=0)
    nxt[[9, 19, 29]] = 7.0  # the final states of the three episodes
    ds = make_dataset(**a, next_observations=nxt)
    path = write_minari(tmp_path / "main_data.hdf5", ds, metadata={"env_spec": "Hopper-v5"})
    with h5py.File(path, "r") as f:
        assert f["episode_1/observations"].shape == (11, 3)
        assert f.attrs["total_episodes"] == 3 and f.attrs["total_steps"] == 30
    assert detect_format(path) == "minari"
    back = load_minari(path)
    assert type(back) is type(ds)
    for name in (
        "observations",
        "actions",
        "rewards",
        "next_observations",
        "terminals",
        "timeouts",
    ):
        np.testing.assert_array_equal(getattr(back, name), getattr(ds, name))
    # a Minari dataset folder works too
    folder = tmp_path / "hopper-v0"
    (folder / "data").mkdir(parents=True)
    path.rename(folder / "data" / "main_data.hdf5")
    assert load_dataset(folder).size == 30


def test_minari_dict_observations_are_flattened(tmp_path):
    with h5py.File(tmp_path / "d.hdf5", "w") as f:
        g = f.create_group("episode_0")
        g.create_dataset("observations/b", data=np.ones((4, 2)))
        g.create_dataset("observations/a", data=np.zeros((4, 1)))
        g.create_dataset("actions", data=np.zeros((3, 1)))
        g.create_dataset("rewards", data=np.ones(3))
        g.create_dataset("terminations", data=np.array([0, 0, 1]))
        g.create_dataset("truncations", data=np.zeros(3))
    ds = load_dataset(tmp_path / "d.hdf5")
    np.testing.assert_array_equal(ds.observations[0], [0, 1, 1])


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda a: a.pop("timeouts"), "timeouts: missing"),
        (lambda a: a.pop("rewards"), "rewards: missing"),
        (lambda a: a.update(rewards=a["rewards"][:-1]), "rewards: length 29"),
        (lambda a: a["observations"].__setitem__((4, 1), np.nan), "observations: NaN/inf at row 4"),
        (lambda a: a["rewards"].__setitem__(7, np.inf), "rewards: NaN/inf at row 7"),
        (lambda a: a["actions"].__setitem__((2, 0), 1.5), r"actions: values outside \[-1, 1\]"),
        (lambda a: a.update(terminals=np.full(30, 2)), "terminals: values must be 0/1"),
    ],
)
def test_bad_d4rl_files_name_the_key(tmp_path, mutate, match):
    a = _arrays()
    mutate(a)
    path = _write_flat(tmp_path / "bad.hdf5", a)
    before = _digest(path)
    with pytest.raises(InputError, match=match):
        load_dataset(path)
    assert _digest(path) == before


def test_out_of_range_actions_can_be_rescaled(tmp_path):
    a = _arrays()
    a["actions"] = 2.0 * a["actions"]  # an env with bounds [-2, 2]
    path = _write_flat(tmp_path / "wide.hdf5", a)
    ds = load_d4rl(path, rescale_actions=(-2.0, 2.0))
    np.testing.assert_allclose(ds.actions, a["actions"] / 2.0, atol=1e-6)
    ds2 = load_d4rl(path, rescale_actions=True)
    assert ds2.actions.min() == pytest.approx(-1) and ds2.actions.max() == pytest.approx(1)
    assert "action_rescaled_from" in ds2.metadata


def test_bad_minari_episode_names_the_group(tmp_path):
    with h5py.File(tmp_path / "m.hdf5", "w") as f:
        g = f.create_group("episode_0")
        g.create_dataset("observations", data=np.zeros((3, 2)))  # should be T + 1 = 4
        g.create_dataset("actions", data=np.zeros((3, 1)))
        g.create_dataset("rewards", data=np.zeros(3))
        g.create_dataset("terminations", data=np.zeros(3))
        g.create_dataset("truncations", data=np.zeros(3))
        h = f.create_group("episode_1")
        h.create_dataset("observations", data=np.zeros((2, 2)))
    with pytest.raises(InputError, match=r"episode_0/observations: expected 4 rows"):
        load_minari(tmp_path / "m.hdf5")


def test_truncated_and_non_hdf5_files(tmp_path):
    good = _write_flat(tmp_path / "good.hdf5", _arrays(n=2000))
    data = good.read_bytes()
    cut = tmp_path / "cut.hdf5"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="data:"):
        load_dataset(cut)
    text = tmp_path / "notes.hdf5"
    text.write_text("not an hdf5 file\n")
    with pytest.raises(InputError, match="not a readable HDF5 file"):
        load_dataset(text)
    with pytest.raises(InputError, match="no such file"):
        load_dataset(tmp_path / "missing.hdf5")
    empty = tmp_path / "empty.hdf5"
    with h5py.File(empty, "w") as f:
        f.create_dataset("other", data=[1])
    with pytest.raises(InputError, match="neither D4RL"):
        load_dataset(empty)


def test_normalize_and_user_arrays_not_modified():
    a = _arrays()
    obs = a["observations"].copy()
    ds = make_dataset(**a).normalized()
    np.testing.assert_array_equal(a["observations"], obs)
    np.testing.assert_allclose(ds.observations.mean(0), 0.0, atol=1e-5)
    assert len(ds.metadata["obs_mean"]) == 3


def test_concatenate_mixtures():
    d1, d2 = make_dataset(**_arrays(seed=1)), make_dataset(**_arrays(seed=2))
    mix = concatenate([d1, d2], metadata={"p_m": 0.5})
    assert mix.size == 60 and mix.num_episodes == 6


def test_normalized_scores_use_d4rl_references():
    assert normalized_score(3234.3, "hopper-medium-v2") == pytest.approx(100.0)
    assert normalized_score(-280.178953, "HalfCheetah-v5") == pytest.approx(0.0)
    np.testing.assert_allclose(
        normalized_score([1.629008, 4592.3], "walker2d-random-v2"), [0.0, 100.0]
    )
    assert reference_returns("mujoco/ant/expert-v0")["source"] == "d4rl:ant"
    own = reference_returns("Hopper-v5", ref_min=0.0, ref_max=10.0)
    assert own["source"] == "user" and normalized_score(5.0, ref_min=0.0, ref_max=10.0) == 50.0
    with pytest.raises(InputError, match="env"):
        normalized_score(1.0, "CartPole-v1")


def test_mixtures_draw_whole_episodes_with_probability_p():
    a = _arrays(n=300, seed=1)
    a["terminals"][:] = False
    a["timeouts"][:] = False
    a["timeouts"][9::10] = True  # 30 episodes of 10 steps
    first = make_dataset(**a)
    b = dict(a, rewards=a["rewards"] + 100.0)  # "medium": recognisable rewards
    second = make_dataset(**b)
    for p in (0.0, 0.4, 1.0):
        mix = mix_episodes(first, second, p, seed=0)
        assert mix.size == first.size and mix.metadata["p_m"] == p
        frac = np.mean(mix.episode_returns() > 500)
        assert frac == (0.0 if p == 0 else 1.0 if p == 1 else frac)
        if p == 0.4:
            assert 0.1 < frac < 0.7
    with pytest.raises(InputError, match="p_second"):
        mix_episodes(first, second, 1.5, seed=0)
