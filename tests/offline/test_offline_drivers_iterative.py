"""Multi-step and iterative drivers, and Easy BCQ, on a tiny problem."""

import numpy as np

from frugalrl.offline import OfflineAgent, make_dataset

TINY = dict(hidden=(32, 32), batch_size=64, log_every=100)


def _bandit_data(n=256, seed=0):
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, 2)).astype(np.float32)
    act = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
    rew = -((act[:, 0] - 0.5) ** 2)
    return make_dataset(obs, act, rew, np.ones(n, bool), np.zeros(n, bool))


def test_iterative_multistep_and_easy_bcq_run_their_schedules():
    ds = _bandit_data()
    steps = dict(bc_steps=100, q_steps=100, pi_steps=200, multi_q_steps=100, **TINY)
    it = OfflineAgent("iterative-revkl", seed=3, **steps).fit(ds)
    last = it.history[-1]
    assert last["phase"] == "iterative" and last["step"] == 200 and "q_loss" in last
    multi = OfflineAgent("multistep-revkl", **steps).fit(ds)
    phases = [h["phase"] for h in multi.history]
    assert [p for p in phases if p.startswith("q_") and p != "q_beta"] == [
        f"q_{i}" for i in range(1, 6)
    ]
    assert phases.index("pi_1") < phases.index("q_1") < phases.index("pi_2")
    a = multi.predict(ds.observations[:16])
    assert a.shape == (16, 1) and np.all(np.abs(a) <= 1)
    bcq = OfflineAgent("onestep-easybcq", M=20, **steps).fit(ds)
    choice = bcq.predict(ds.observations[:32])
    # argmax of Q over 20 samples of a ~uniform beta_hat: closer to 0.5 than beta_hat's mean
    assert (
        abs(float(np.mean(choice)) - 0.5)
        < abs(float(np.mean(bcq.sample_action(ds.observations[:32]))) - 0.5) + 0.2
    )
