import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.core.replay import ReplayBuffer
from frugalrl.core.types import EnvSpec, Transition, bootstrap_mask


def _fill(buf, n, start=0):
    for i in range(start, start + n):
        buf.add(
            obs=[i, -i],
            action=[i / 10],
            reward=i,
            next_obs=[i + 1, -i - 1],
            terminated=i % 3 == 0,
            truncated=i % 3 == 1,
        )


def test_ring_buffer_overwrites_oldest():
    buf = ReplayBuffer(3, obs_dim=2, action_shape=(1,))
    _fill(buf, 2)
    assert len(buf) == 2 and buf.pointer == 2
    _fill(buf, 3, start=2)  # transitions 0..4; 0 and 1 overwritten by 3 and 4
    assert len(buf) == 3 and buf.pointer == 2
    state = buf.state_dict()
    np.testing.assert_array_equal(state["reward"], [3, 4, 2])
    np.testing.assert_array_equal(state["obs"][:, 0], [3, 4, 2])
    np.testing.assert_array_equal(state["next_obs"][:, 0], [4, 5, 3])
    np.testing.assert_array_equal(state["terminated"], [1, 0, 0])
    np.testing.assert_array_equal(state["truncated"], [0, 1, 0])
    assert state["obs"].dtype == np.float32 and state["action"].dtype == np.float32


def test_sampling_is_determined_by_key_and_rows_stay_aligned():
    buf = ReplayBuffer(50, obs_dim=2, action_shape=(1,))
    _fill(buf, 20)
    b1 = buf.sample(jax.random.key(0), 64)
    b2 = buf.sample(jax.random.key(0), 64)
    b3 = buf.sample(jax.random.key(1), 64)
    assert isinstance(b1, Transition)
    for x, y in zip(b1, b2, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(b1.reward, b3.reward)
    assert b1.obs.shape == (64, 2) and b1.action.shape == (64, 1) and b1.reward.shape == (64,)
    assert set(b1.reward.astype(int)) <= set(range(20))
    np.testing.assert_array_equal(b1.next_obs[:, 0], b1.obs[:, 0] + 1)
    np.testing.assert_allclose(b1.action[:, 0], b1.reward / 10, rtol=1e-6)
    idx = buf.sample_indices(jax.random.key(0), 64)
    np.testing.assert_array_equal(b1.reward, idx.astype(np.float32))


def test_sample_many_has_update_axis_and_matches_indices():
    buf = ReplayBuffer(30, obs_dim=2, action_shape=(1,))
    _fill(buf, 30)
    many = buf.sample_many(jax.random.key(7), 5, 8)
    assert many.obs.shape == (5, 8, 2) and many.terminated.shape == (5, 8)
    idx = np.asarray(jax.random.randint(jax.random.key(7), (5, 8), 0, 30))
    np.testing.assert_array_equal(many.reward, idx.astype(np.float32))


def test_state_dict_roundtrip_restores_exact_behaviour():
    buf = ReplayBuffer(4, obs_dim=2, action_shape=(1,))
    _fill(buf, 6)
    state = buf.state_dict()
    other = ReplayBuffer(4, obs_dim=2, action_shape=(1,))
    other.load_state_dict(state)
    assert len(other) == len(buf) and other.pointer == buf.pointer
    for x, y in zip(
        buf.sample(jax.random.key(2), 16), other.sample(jax.random.key(2), 16), strict=True
    ):
        np.testing.assert_array_equal(x, y)
    _fill(buf, 1, start=10)
    _fill(other, 1, start=10)
    for name in ("obs", "reward", "terminated"):
        np.testing.assert_array_equal(buf.state_dict()[name], other.state_dict()[name])
    state["reward"][:] = -1  # state_dict returns copies
    assert buf.state_dict()["reward"].min() >= 0
    # a partially filled buffer round-trips too
    small = ReplayBuffer(10, obs_dim=2, action_shape=(1,))
    _fill(small, 3)
    restored = ReplayBuffer(10, obs_dim=2, action_shape=(1,))
    restored.load_state_dict(small.state_dict())
    assert len(restored) == 3 and restored.pointer == 3


def test_discrete_buffer_from_spec_stores_int_actions():
    buf = ReplayBuffer.for_spec(EnvSpec(obs_dim=3, num_actions=4), capacity=5)
    buf.add(np.zeros(3), 2, 1.0, np.ones(3), False, True)
    batch = buf.sample(jax.random.key(0), 4)
    assert batch.action.dtype == np.int32 and batch.action.shape == (4,)
    np.testing.assert_array_equal(batch.action, 2)
    np.testing.assert_array_equal(batch.truncated, 1.0)
    # truncation keeps the bootstrap; only termination removes it
    np.testing.assert_array_equal(bootstrap_mask(batch.terminated), 1.0)
    np.testing.assert_array_equal(bootstrap_mask(np.array([1.0, 0.0])), [0.0, 1.0])


def test_bad_input_names_the_argument():
    buf = ReplayBuffer(3, obs_dim=2, action_shape=(1,))
    with pytest.raises(InputError, match="empty"):
        buf.sample(jax.random.key(0), 2)
    with pytest.raises(InputError, match="obs"):
        buf.add([1, 2, 3], [0.0], 0.0, [1, 2], False, False)
    with pytest.raises(InputError, match="reward"):
        buf.add([1, 2], [0.0], np.nan, [1, 2], False, False)
    with pytest.raises(InputError, match="action"):
        buf.add([1, 2], [0.0, 1.0], 0.0, [1, 2], False, False)
    with pytest.raises(InputError, match="capacity"):
        ReplayBuffer(0, obs_dim=2)
    _fill(buf, 1)
    with pytest.raises(InputError, match="batch_size"):
        buf.sample(jax.random.key(0), 0)
    with pytest.raises(InputError, match="capacity"):
        ReplayBuffer(5, obs_dim=2, action_shape=(1,)).load_state_dict(buf.state_dict())
    assert len(buf) == 1  # the failed add calls stored nothing


def test_gather_returns_the_stored_slots_and_checks_them():
    buf = ReplayBuffer(capacity=8, obs_dim=1, action_shape=(1,))
    for i in range(5):
        buf.add([i], [0.0], float(i), [i + 1], 0.0, 0.0)
    got = buf.gather(np.array([[4, 0], [2, 2]]))
    assert got.reward.shape == (2, 2) and got.reward.tolist() == [[4.0, 0.0], [2.0, 2.0]]
    for bad in ([5], [-1], [0.5]):
        with pytest.raises(InputError, match="idx"):
            buf.gather(np.array(bad))


# -- FieldReplay: any fields and dtypes -------------------------------------------------


def _field_replay(capacity=5):
    from frugalrl.core.replay import FieldReplay

    fields = {"frame": ((2, 2), np.uint8), "value": ((), np.float32)}
    return FieldReplay(capacity, fields)


def test_field_replay_keeps_dtypes_wraps_and_counts_rows_ever_added():
    replay = _field_replay()
    frames = np.arange(7 * 4, dtype=np.uint8).reshape(7, 2, 2)
    replay.add_rows({"frame": frames[:3], "value": np.arange(3.0)})
    replay.add_rows({"frame": frames[3:], "value": np.arange(3.0, 7.0)})
    assert len(replay) == 5 and replay.added == 7 and replay.pointer == 2
    # rows 5 and 6 overwrote slots 0 and 1 (the oldest)
    np.testing.assert_array_equal(replay.gather(np.arange(5))["value"], [5, 6, 2, 3, 4])
    batch = replay.gather(np.array([0, 4]))
    assert batch["frame"].dtype == np.uint8
    np.testing.assert_array_equal(batch["frame"], frames[[5, 4]])


def test_field_replay_samples_like_the_transition_buffer_and_round_trips():
    replay = _field_replay(capacity=8)
    replay.add_rows({"frame": np.zeros((6, 2, 2), np.uint8), "value": np.arange(6.0)})
    key = jax.random.key(3)
    idx = np.asarray(jax.random.randint(key, (2, 4), 0, 6, dtype=np.int32))
    np.testing.assert_array_equal(replay.sample_many(key, 2, 4)["value"], idx.astype(np.float32))
    again = _field_replay(capacity=8)
    again.load_state_dict(replay.state_dict())
    assert again.added == 6 and len(again) == 6
    np.testing.assert_array_equal(again.sample(key, 5)["value"], replay.sample(key, 5)["value"])


def test_field_replay_refuses_bad_rows_naming_the_field():
    replay = _field_replay()
    with pytest.raises(InputError, match="^rows: expected fields"):
        replay.add_rows({"frame": np.zeros((1, 2, 2))})
    with pytest.raises(InputError, match="^frame: expected shape"):
        replay.add_rows({"frame": np.zeros((1, 3, 2)), "value": np.zeros(1)})
    with pytest.raises(InputError, match="^value: 2 rows"):
        replay.add_rows({"frame": np.zeros((1, 2, 2)), "value": np.zeros(2)})
    with pytest.raises(InputError, match="^value: contains a non-finite"):
        replay.add_rows({"frame": np.zeros((1, 2, 2)), "value": [np.nan]})
    with pytest.raises(InputError, match="^rows: 6 rows do not fit"):
        replay.add_rows({"frame": np.zeros((6, 2, 2)), "value": np.zeros(6)})
    assert len(replay) == 0 and replay.added == 0
    other = _field_replay()
    other.fields["value"] = ((), np.dtype(np.float64))
    with pytest.raises(InputError, match="^state.fields"):
        other.load_state_dict(replay.state_dict())
