"""Drivers and the OfflineAgent API on a tiny continuous problem (tiny nets, few steps)."""

import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import ALGOS, SWEEPS, OfflineAgent, make_config, make_dataset

TINY = dict(hidden=(32, 32), batch_size=64, log_every=100)


def _bandit_data(n=512, seed=0):
    """One-step episodes: reward = -(a - 0.5)^2, behaviour uniform on [-1, 1] (terminals)."""
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, 2)).astype(np.float32)
    act = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
    rew = -((act[:, 0] - 0.5) ** 2)
    return make_dataset(obs, act, rew, np.ones(n, bool), np.zeros(n, bool))


def test_presets_follow_appendix_7c():
    paper = make_config("multistep-revkl", "paper")
    assert (paper.bc_steps, paper.q_steps, paper.pi_steps) == (500_000, 2_000_000, 100_000)
    assert paper.multi_iterations == 5 and paper.multi_q_steps == 200_000
    assert paper.policy.hidden == (1024, 1024) and paper.batch_size == 512 and paper.lr == 1e-4
    assert make_config("iterative-revkl", "paper").iterative_q_per_pi == 2
    quick = make_config("onestep-revkl")
    assert quick.pi_steps < paper.pi_steps and quick.q.hidden == (256, 256)
    assert SWEEPS["revkl"] == ("alpha", (0.03, 0.1, 0.3, 1.0, 3.0, 10.0))
    assert SWEEPS["easybcq"][1] == (2, 5, 10, 20, 50, 100)
    assert SWEEPS["expweight"][1] == (0.1, 0.3, 1.0, 3.0, 10.0, 30.0)
    assert {"bc", "onestep-easybcq", "onestep-revkl", "onestep-expweight", "multistep-revkl",
            "iterative-revkl"} <= set(ALGOS)  # fmt: skip


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"algo": "sac"}, "algo"),
        ({"algo": "onestep-revkl", "alpha": -1.0}, "alpha"),
        ({"algo": "onestep-revkl", "bogus": 1}, "bogus"),
        ({"algo": "onestep-revkl", "preset": "huge"}, "preset"),
    ],
)
def test_bad_configs_name_the_argument(kwargs, match):
    algo = kwargs.pop("algo")
    with pytest.raises(InputError, match=match):
        make_config(algo, **kwargs)


STEPS = dict(alpha=0.01, bc_steps=400, q_steps=600, pi_steps=300, **TINY)


def test_one_step_revkl_moves_towards_the_better_action_and_round_trips(tmp_path):
    ds = _bandit_data()
    agent = OfflineAgent("onestep-revkl", **STEPS).fit(ds)
    phases = [h["phase"] for h in agent.history]
    assert phases[0] == "bc" and "q_beta" in phases and phases[-1] == "pi"
    obs = ds.observations[:64]
    a = agent.predict(obs)
    assert a.shape == (64, 1) and np.all(np.abs(a) <= 1)
    # beta_hat is ~uniform (mean ~0); one step of improvement heads for a = 0.5
    assert float(np.mean(a)) > 0.2
    assert agent.predict(obs[0]).shape == (1,)
    agent.save(tmp_path / "run")
    back = OfflineAgent.load(tmp_path / "run")
    np.testing.assert_allclose(back.predict(obs), a, rtol=1e-6)
    with pytest.raises(InputError, match="obs"):
        agent.predict(np.zeros((3, 5)))
    # same seed, same numbers (the compiled phases are reused: only step counts matter)
    again = OfflineAgent("onestep-revkl", **STEPS).fit(ds)
    np.testing.assert_array_equal(again.predict(obs), a)


def test_easy_bcq_needs_a_key():
    from frugalrl.offline.drivers import act

    with pytest.raises(InputError, match="key"):
        act(None, np.zeros((1, 2)), make_config("onestep-easybcq"), key=None)  # type: ignore[arg-type]


def test_observation_normalisation_is_saved_with_the_agent(tmp_path):
    ds = _bandit_data()
    shifted = make_dataset(
        ds.observations * 50.0 + 1000.0, ds.actions, ds.rewards, ds.terminals, ds.timeouts
    )
    agent = OfflineAgent("onestep-revkl", normalize_obs=True, **STEPS).fit(shifted)
    np.testing.assert_allclose(agent.obs_mean, shifted.observations.mean(0), rtol=1e-5)
    raw = shifted.observations[:8]
    agent.save(tmp_path / "norm")
    back = OfflineAgent.load(tmp_path / "norm")
    np.testing.assert_allclose(back.predict(raw), agent.predict(raw), rtol=1e-6)
    # normalising is the same as training on standardised data by hand
    plain = OfflineAgent("onestep-revkl", **STEPS).fit(shifted.normalized())
    std = (raw - agent.obs_mean) / agent.obs_std
    np.testing.assert_allclose(plain.predict(std), agent.predict(raw), rtol=1e-5, atol=1e-6)
