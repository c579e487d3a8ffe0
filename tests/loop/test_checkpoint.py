"""Checkpoint files: exact round trip of pytrees (keys, weak types), shape checks, atomicity."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.envs import make_env
from frugalrl.loop import EvalResult, episode_seed, evaluate, load_checkpoint, save_checkpoint
from frugalrl.loop.checkpoint import restore_agent_state
from frugalrl.loop.evaluate import EVAL, TRAIN


def _state():
    return {
        "w": jax.random.normal(jax.random.PRNGKey(0), (3, 4)),
        "step": jnp.zeros((), jnp.int32),
        "weak": jnp.asarray(0.5),  # weakly typed scalar
        "key": jax.random.key(7),  # typed PRNG key
        "count": 3,  # a Python scalar leaf
    }


def test_round_trip_is_exact(tmp_path):
    state = _state()
    path = tmp_path / "c.npz"
    buffer = {"obs": np.arange(6, dtype=np.float32).reshape(2, 3), "pointer": 2, "size": 2}
    meta = {"t": 5, "rows": [{"x": float("nan"), "y": float("inf"), "z": 0.1 + 0.2}]}
    save_checkpoint(path, state, buffer, {"obs": np.ones(3, np.float32)}, meta)
    c = load_checkpoint(path)
    assert c.meta["t"] == 5 and c.meta["rows"][0]["z"] == 0.1 + 0.2
    assert np.isnan(c.meta["rows"][0]["x"]) and c.meta["rows"][0]["y"] == float("inf")
    np.testing.assert_array_equal(c.buffer["obs"], buffer["obs"])
    assert c.buffer["pointer"] == 2 and c.arrays["obs"].dtype == np.float32
    template = {**_state(), "w": jnp.zeros((3, 4)), "key": jax.random.key(0), "count": 0}
    back = restore_agent_state(template, c.agent_leaves)
    np.testing.assert_array_equal(back["w"], state["w"])
    assert back["weak"].weak_type and not back["step"].weak_type
    assert back["count"] == 3 and isinstance(back["count"], int)
    assert jax.random.key_data(back["key"]).tolist() == jax.random.key_data(state["key"]).tolist()
    assert [p.name for p in tmp_path.iterdir()] == ["c.npz"]  # no temporary file left


def test_mismatched_state_is_an_input_error(tmp_path):
    path = tmp_path / "c.npz"
    save_checkpoint(path, {"w": jnp.zeros((3, 4))}, {}, {}, {})
    c = load_checkpoint(path)
    with pytest.raises(InputError, match="shape"):
        restore_agent_state({"w": jnp.zeros((4, 4))}, c.agent_leaves)
    with pytest.raises(InputError, match="holds 1 agent arrays"):
        restore_agent_state({"w": jnp.zeros((3, 4)), "v": jnp.zeros(1)}, c.agent_leaves)
    with pytest.raises(InputError, match="no checkpoint"):
        load_checkpoint(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not a readable"):
        load_checkpoint(tmp_path / "junk.npz")


def test_episode_seeds_are_distinct_per_stream_and_episode():
    seeds = {episode_seed(0, s, k) for s in (TRAIN, EVAL) for k in range(100)}
    assert len(seeds) == 200
    assert episode_seed(1, TRAIN, 0) != episode_seed(0, TRAIN, 0)
    assert episode_seed(3, EVAL, 2) == episode_seed(3, EVAL, 2)


def test_evaluate_matches_a_hand_rolled_loop():
    env = make_env("Pendulum-v1")

    def policy(params, obs):  # a deterministic linear policy
        return np.tanh(params @ obs)[None]

    params = np.array([0.3, -0.2, 0.1], np.float32)
    result = evaluate(policy, params, env, episodes=2, seed=5)
    assert isinstance(result, EvalResult)
    ref = make_env("Pendulum-v1")
    for j in range(2):
        obs, _ = ref.reset(seed=episode_seed(5, EVAL, j))
        total, done, n = 0.0, False, 0
        while not done:
            obs, r, term, trunc, _ = ref.step(policy(params, obs))
            total, done, n = total + float(r), term or trunc, n + 1
        assert result.returns[j] == total and result.lengths[j] == n == 200
    assert result.summary()["eval_return"] == pytest.approx(result.returns.mean())
    with pytest.raises(InputError, match="eval_episodes"):
        evaluate(policy, params, env, episodes=0, seed=0)
