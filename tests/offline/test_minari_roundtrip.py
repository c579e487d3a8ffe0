"""Minari both ways: frugalrl writes what ``minari.load_dataset`` opens, and reads what
Minari writes, by dataset id, dataset folder, ``data/`` folder or HDF5 file. Nothing is
downloaded: every dataset lives under a temporary ``MINARI_DATASETS_PATH``."""

import hashlib
import importlib.metadata
import json
import sys

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import load_dataset, load_minari, make_dataset, minari_root, write_minari
from frugalrl.offline.writer import MINARI_FORMAT_VERSION

DATASET_ID = "frugalrl/toy-v0"


def _dataset(n=30, seed=0):
    rng = np.random.default_rng(seed)
    term = np.zeros(n, bool)
    tout = np.zeros(n, bool)
    term[9] = True  # episodes: 0-9 terminal, 10-19 time-out, 20-29 (end of the data)
    tout[19] = True
    obs = rng.normal(size=(n, 3)).astype(np.float32)
    nxt = np.roll(obs, -1, axis=0)
    nxt[[9, 19, 29]] = rng.normal(size=(3, 3))  # the final states of the episodes
    return make_dataset(
        obs,
        rng.uniform(-1, 1, (n, 2)).astype(np.float32),
        rng.normal(size=n).astype(np.float32),
        term,
        tout,
        next_observations=nxt,
        metadata={"policy": "uniform", "seed": 3},
    )


@pytest.fixture
def root(tmp_path, monkeypatch):
    r = tmp_path / "minari-root"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(r))
    return r


def _assert_same(back, ds):
    for name in ("observations", "actions", "rewards", "next_observations"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ds, name))
    np.testing.assert_array_equal(back.terminals, ds.terminals)
    np.testing.assert_array_equal(back.timeouts, ds.timeouts)


def test_minari_opens_what_frugalrl_writes(root):
    minari = pytest.importorskip("minari")
    ds = _dataset()
    folder = write_minari(root, ds, dataset_id=DATASET_ID, metadata={"env_id": "Pendulum-v1"})
    assert folder == root / DATASET_ID
    assert (folder / "data" / "main_data.hdf5").is_file()
    assert (folder / "data" / "metadata.json").is_file()
    m = minari.load_dataset(DATASET_ID)
    assert (m.total_episodes, m.total_steps) == (3, 30)
    assert m.spec.dataset_id == DATASET_ID and m.env_spec.id == "Pendulum-v1"
    assert m.observation_space.shape == (3,) and m.action_space.shape == (2,)
    assert list(DATASET_ID.split("/")) == [m.spec.namespace, "toy-v0"]
    episodes = list(m.iterate_episodes())
    for ep, s, e in zip(episodes, ds.episode_starts, ds.episode_ends, strict=True):
        obs = np.concatenate([ds.observations[s:e], ds.next_observations[e - 1 : e]])
        np.testing.assert_array_equal(ep.observations, obs)
        np.testing.assert_array_equal(ep.actions, ds.actions[s:e])
        np.testing.assert_array_equal(ep.rewards, ds.rewards[s:e])
        np.testing.assert_array_equal(ep.terminations, ds.terminals[s:e])
        np.testing.assert_array_equal(ep.truncations, ds.timeouts[s:e])
    assert DATASET_ID in minari.list_local_datasets()


def test_metadata_json_matches_minaris_own_serialisation(root):
    pytest.importorskip("minari")
    from gymnasium import spaces
    from minari.serialization import serialize_space

    ds = _dataset()
    folder = write_minari(root, ds, dataset_id=DATASET_ID, metadata={"author": "A. Author"})
    meta = json.loads((folder / "data" / "metadata.json").read_text())
    obs_box = spaces.Box(-np.inf, np.inf, (3,), np.float32)
    act_box = spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert json.loads(meta["observation_space"]) == json.loads(serialize_space(obs_box))
    assert json.loads(meta["action_space"]) == json.loads(serialize_space(act_box))
    assert meta["minari_version"] == importlib.metadata.version("minari")
    assert meta["data_format"] == "hdf5" and meta["author"] == ["A. Author"]
    assert meta["policy"] == "uniform" and meta["seed"] == 3


def test_frugalrl_loads_by_each_of_the_four_path_forms(root):
    ds = _dataset()
    folder = write_minari(root, ds, dataset_id=DATASET_ID)
    forms = [DATASET_ID, folder, folder / "data", folder / "data" / "main_data.hdf5"]
    for form in forms:
        for loader in (load_dataset, load_minari):
            back = loader(form)
            _assert_same(back, ds)
            assert back.metadata["dataset_id"] == DATASET_ID
            assert back.metadata["format"] == "minari"
            assert back.metadata["policy"] == "uniform"
    assert minari_root() == root


@pytest.mark.filterwarnings("ignore:.*(eval_env|env_spec).*:UserWarning")
def test_frugalrl_reads_what_minari_writes(root):
    minari = pytest.importorskip("minari")
    from gymnasium import spaces
    from minari.data_collector import EpisodeBuffer

    rng = np.random.default_rng(1)
    lengths = (4, 6)
    buffers = []
    for i, t in enumerate(lengths):
        buffers.append(
            EpisodeBuffer(
                id=i,
                observations=rng.normal(size=(t + 1, 3)).astype(np.float32),
                actions=rng.uniform(-1, 1, (t, 2)).astype(np.float32),
                rewards=rng.normal(size=t).astype(np.float32),  # frugalrl keeps float32
                terminations=np.arange(t) == t - 1 if i == 0 else np.zeros(t, bool),
                truncations=np.zeros(t, bool) if i == 0 else np.arange(t) == t - 1,
            )
        )
    minari.create_dataset_from_buffers(
        "test/theirs-v1",
        buffers,
        observation_space=spaces.Box(-np.inf, np.inf, (3,), np.float32),
        action_space=spaces.Box(-1, 1, (2,), np.float32),
        algorithm_name="random",
        author="x",
        author_email="x@example.org",
        code_permalink="https://example.org",
        description="test",
    )
    before = hashlib.sha256((root / "test/theirs-v1/data/main_data.hdf5").read_bytes()).digest()
    ds = load_dataset("test/theirs-v1")
    assert ds.size == sum(lengths) and ds.num_episodes == 2
    assert ds.metadata["dataset_id"] == "test/theirs-v1"
    assert ds.metadata["algorithm_name"] == "random"
    np.testing.assert_array_equal(
        ds.observations, np.concatenate([b.observations[:-1] for b in buffers])
    )
    np.testing.assert_array_equal(
        ds.next_observations, np.concatenate([b.observations[1:] for b in buffers])
    )
    np.testing.assert_array_equal(ds.actions, np.concatenate([b.actions for b in buffers]))
    np.testing.assert_array_equal(ds.rewards, np.concatenate([b.rewards for b in buffers]))
    np.testing.assert_array_equal(ds.terminals, np.concatenate([b.terminations for b in buffers]))
    np.testing.assert_array_equal(ds.timeouts, np.concatenate([b.truncations for b in buffers]))
    after = hashlib.sha256((root / "test/theirs-v1/data/main_data.hdf5").read_bytes()).digest()
    assert before == after  # read-only


def test_missing_ids_and_paths_name_the_argument(root, tmp_path):
    with pytest.raises(InputError, match="data: no such file, folder or Minari dataset id"):
        load_dataset("frugalrl/absent-v0")
    with pytest.raises(InputError, match="data: no such file, folder or Minari dataset id"):
        load_minari("absent-v3")
    with pytest.raises(InputError, match="data: no such file"):
        load_dataset(tmp_path / "absent.hdf5")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="data: .*folder without data/main_data.hdf5"):
        load_minari(tmp_path / "empty")


def test_bad_metadata_json_names_the_file(root):
    folder = write_minari(root, _dataset(), dataset_id=DATASET_ID)
    (folder / "data" / "metadata.json").write_text("{not json")
    with pytest.raises(InputError, match="metadata.json is not readable JSON"):
        load_dataset(DATASET_ID)


def test_writer_refuses_bad_ids_and_existing_folders(root):
    ds = _dataset()
    for bad in ("no-version", "../escape-v0", "/abs-v0", "a/../b-v0"):
        with pytest.raises(InputError, match="dataset_id"):
            write_minari(root, ds, dataset_id=bad)
    with pytest.raises(InputError, match="dataset_id: required"):
        write_minari(root, ds)
    write_minari(root, ds, dataset_id=DATASET_ID)
    with pytest.raises(InputError, match="exists; pass overwrite=True"):
        write_minari(root, ds, dataset_id=DATASET_ID)
    other = _dataset(seed=5)
    write_minari(root, other, dataset_id=DATASET_ID, overwrite=True)
    _assert_same(load_dataset(DATASET_ID), other)
    # no temporary folders are left beside the dataset
    assert sorted(p.name for p in (root / "frugalrl").iterdir()) == ["toy-v0"]


def test_writing_needs_no_minari(root, tmp_path, monkeypatch):
    real_version = importlib.metadata.version

    def version(name):
        if name == "minari":
            raise importlib.metadata.PackageNotFoundError(name)
        return real_version(name)

    monkeypatch.setattr(importlib.metadata, "version", version)
    monkeypatch.setitem(sys.modules, "minari", None)  # `import minari` fails
    ds = _dataset()
    folder = write_minari(root, ds, dataset_id=DATASET_ID)
    meta = json.loads((folder / "data" / "metadata.json").read_text())
    assert meta["minari_version"] == MINARI_FORMAT_VERSION
    _assert_same(load_dataset(DATASET_ID), ds)
    single = write_minari(tmp_path / "alone.hdf5", ds)  # the HDF5 file alone
    _assert_same(load_minari(single), ds)
