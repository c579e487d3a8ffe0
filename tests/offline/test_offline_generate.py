"""The random-policy generator: terminals vs time-outs, D4RL-layout file, cache folder."""

import numpy as np

from frugalrl.offline import default_data_dir, generate_random, load_d4rl


def test_random_dataset_on_pendulum(tmp_path):
    path = tmp_path / "pendulum-random.hdf5"
    ds = generate_random("Pendulum-v1", 250, seed=0, path=path)
    assert ds.size == 250 and ds.act_dim == 1 and ds.metadata["policy"] == "random"
    assert np.all(np.abs(ds.actions) <= 1)
    # Pendulum never terminates; its 200-step time limit is a time-out, not a terminal
    assert not ds.terminals.any()
    np.testing.assert_array_equal(np.flatnonzero(ds.timeouts), [199, 249])
    assert ds.has_next_obs.all() and ds.td_mask(sarsa=False).all()
    np.testing.assert_array_equal(ds.next_observations[:199], ds.observations[1:200])
    back = load_d4rl(path)
    np.testing.assert_array_equal(back.next_observations, ds.next_observations)
    assert back.metadata["env_id"] == "Pendulum-v1" and back.metadata["seed"] == 0
    again = generate_random("Pendulum-v1", 250, seed=0)
    np.testing.assert_array_equal(again.actions, ds.actions)  # same seed, same data


def test_default_data_dir_is_outside_the_repository(monkeypatch, tmp_path):
    monkeypatch.setenv("FRUGALRL_DATA", str(tmp_path / "cache"))
    assert default_data_dir() == tmp_path / "cache"
    monkeypatch.delenv("FRUGALRL_DATA")
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert default_data_dir() == tmp_path / "xdg" / "frugalrl" / "datasets"
