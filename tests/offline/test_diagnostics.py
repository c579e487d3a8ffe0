"""Fig 7.3/7.5 diagnostics: batched Monte-Carlo Q, batched held-out sampling, an
independently trained Q^pi and common-bin histograms, each against a brute-force
reference."""

import jax
import numpy as np
import pytest

from frugalrl.core.errors import InputError
from frugalrl.offline import collect, make_config, make_dataset, q_apply
from frugalrl.offline.diagnostics import (
    collect_batched,
    fit_q_pi,
    monte_carlo_q,
    monte_carlo_q_batched,
    shared_histograms,
)

ENV = "InvertedPendulum-v5"


def _push(obs):
    """A deterministic feedback policy (the pole still falls within a few dozen steps)."""
    return np.clip(0.3 + 0.5 * np.asarray(obs)[..., :1], -1.0, 1.0).astype(np.float32)


def test_batched_monte_carlo_q_equals_the_one_rollout_at_a_time_reference():
    ds = collect(ENV, lambda o, k: np.zeros(1, np.float32), 60, seed=0)
    picks = [0, 5, 17, 30]
    qpos, qvel = ds.extras["infos/qpos"][picks], ds.extras["infos/qvel"][picks]
    acts = ds.actions[picks] + np.float32(0.2)  # not the logged actions: Q(s, a) for any a
    ref = monte_carlo_q(ENV, _push, qpos, qvel, acts, rollouts=2, gamma=0.95, horizon=40)
    for max_envs in (3, 64):  # several chunks (the last one part-filled), and one chunk
        got = monte_carlo_q_batched(ENV, lambda o, k: _push(o), qpos, qvel, acts,
                                    key=jax.random.PRNGKey(0), rollouts=2, gamma=0.95,
                                    horizon=40, max_envs=max_envs)  # fmt: skip
        np.testing.assert_allclose(got, ref, rtol=1e-9)
    assert np.all(ref > 0)
    with pytest.raises(InputError, match="qpos"):
        monte_carlo_q_batched(ENV, lambda o, k: _push(o), qpos[:1], qvel, acts,
                              key=jax.random.PRNGKey(0))  # fmt: skip
    with pytest.raises(InputError, match="rollouts"):
        monte_carlo_q_batched(ENV, lambda o, k: _push(o), qpos, qvel, acts,
                              key=jax.random.PRNGKey(0), rollouts=0)  # fmt: skip


def test_stochastic_monte_carlo_q_follows_its_key():
    ds = collect(ENV, lambda o, k: np.zeros(1, np.float32), 20, seed=1)
    qpos, qvel, acts = ds.extras["infos/qpos"][:3], ds.extras["infos/qvel"][:3], ds.actions[:3]

    def noisy(obs, key):
        return np.asarray(jax.random.uniform(key, (len(obs), 1), minval=-1.0, maxval=1.0))

    run = lambda k: monte_carlo_q_batched(ENV, noisy, qpos, qvel, acts, key=k, rollouts=3,
                                          horizon=30)  # fmt: skip
    a, b = run(jax.random.PRNGKey(3)), run(jax.random.PRNGKey(3))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, run(jax.random.PRNGKey(4)))


def test_collect_batched_keeps_each_environment_contiguous():
    steps, n = 70, 3
    ds = collect_batched(ENV, lambda o, k: _push(o), steps, key=jax.random.PRNGKey(0),
                         seed=5, n_envs=n, metadata={"policy": "push"})  # fmt: skip
    assert ds.size == steps and ds.metadata["policy"] == "push"
    assert ds.extras["infos/qpos"].shape[0] == steps
    ends = set(ds.episode_ends.tolist())
    for j in (24, 47, 70):  # stream ends (24 + 23 + 23 steps) are episode ends
        assert j in ends
    inside = ~(ds.terminals | ds.timeouts)
    np.testing.assert_array_equal(ds.next_observations[:-1][inside[:-1]],
                                  ds.observations[1:][inside[:-1]])  # fmt: skip
    assert ds.terminals.any()  # the pole falls: terminals are logged as such
    # Brute force: replaying a logged state and action gives the logged reward and next state.
    from frugalrl.envs import make_env

    env = make_env(ENV)
    for i in (0, 30, 69):
        env.reset(seed=0)
        env.unwrapped.set_state(ds.extras["infos/qpos"][i], ds.extras["infos/qvel"][i])
        nxt, r, term, _, _ = env.step(ds.actions[i])
        np.testing.assert_allclose(nxt, ds.next_observations[i], rtol=1e-5, atol=1e-6)
        assert r == ds.rewards[i] and term == ds.terminals[i]
    env.close()
    with pytest.raises(InputError, match="steps"):
        collect_batched(ENV, lambda o, k: _push(o), 1, key=jax.random.PRNGKey(0))


def test_fit_q_pi_recovers_a_known_q_from_scratch():
    """One-step episodes with reward ``1 + a``: ``Q^pi(s, a) = 1 + a`` for every pi."""
    rng = np.random.default_rng(0)
    n = 512
    obs = rng.normal(size=(n, 2)).astype(np.float32)
    act = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
    ds = make_dataset(obs, act, 1.0 + act[:, 0], terminals=np.ones(n, bool),
                      timeouts=np.zeros(n, bool))  # fmt: skip
    cfg = make_config("onestep-revkl", hidden=(32,), lr=3e-3, batch_size=128, log_every=100)
    from frugalrl.offline import policy_init

    pi = policy_init(jax.random.PRNGKey(1), 2, 1, cfg.policy)
    q = fit_q_pi(jax.random.PRNGKey(2), ds, pi, cfg, steps=600)
    test_a = np.linspace(-1, 1, 9, dtype=np.float32)[:, None]
    test_s = np.zeros((9, 2), np.float32)
    pred = np.asarray(q_apply(q, test_s, test_a))
    assert np.max(np.abs(pred - (1.0 + test_a[:, 0]))) < 0.15
    again = fit_q_pi(jax.random.PRNGKey(2), ds, pi, cfg, steps=600)
    np.testing.assert_array_equal(np.asarray(q_apply(again, test_s, test_a)), pred)
    with pytest.raises(InputError, match="steps"):
        fit_q_pi(jax.random.PRNGKey(2), ds, pi, cfg, steps=0)


def test_shared_histograms_count_like_a_loop():
    errors = {"train": np.array([0.5, 2.0, 3.0, 3.0, -1.0]), "independent": np.array([0.0, 0.1])}
    edges, counts = shared_histograms(errors, bins=4)
    np.testing.assert_allclose(edges, [-1.0, 0.0, 1.0, 2.0, 3.0])
    for name, x in errors.items():
        brute = [sum(1 for v in x if lo <= v < hi or (b == 3 and v == hi))
                 for b, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True))]  # fmt: skip
        assert counts[name].tolist() == brute
    _, same = shared_histograms({"a": np.array([2.0, 2.0])}, bins=3)
    assert same["a"].sum() == 2
    with pytest.raises(InputError, match="errors"):
        shared_histograms({"a": np.array([])})
    with pytest.raises(InputError, match="bins"):
        shared_histograms(errors, bins=0)


def _leaves(tree):
    return [np.asarray(x) for x in jax.tree.leaves(tree)]


def test_critic_checkpoint_passes_the_q_the_policy_is_improved_against():
    """Iterative: the co-trained Q, which is the final Q at the last checkpoint (the policy
    hook is called at the same points); multi-step: Q^beta, then each evaluation."""
    from frugalrl.offline import fit

    rng = np.random.default_rng(0)
    n = 128
    obs = rng.normal(size=(n, 2)).astype(np.float32)
    act = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
    terminals = np.zeros(n, bool)
    terminals[9::10] = True
    ds = make_dataset(obs, act, -np.abs(act[:, 0]), terminals, np.zeros(n, bool))
    tiny = dict(hidden=(8,), batch_size=16, log_every=20, bc_steps=20, q_steps=20, pi_steps=40)
    seen, pol = [], []
    result = fit(jax.random.PRNGKey(0), ds, make_config("iterative-revkl", **tiny),
                 policy_checkpoint=lambda d, p, pol=pol: pol.append(d),
                 critic_checkpoint=lambda d, p, q, s=seen: s.append((d, p, q)))  # fmt: skip
    assert [d for d, _, _ in seen] == pol == [20, 40]
    for a, b in zip(_leaves(seen[-1][1]), _leaves(result.policy), strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(_leaves(seen[-1][2]), _leaves(result.q), strict=True):
        np.testing.assert_array_equal(a, b)
    assert not all(np.array_equal(a, b) for a, b in
                   zip(_leaves(seen[0][2]), _leaves(result.q), strict=True))  # fmt: skip
    # multi-step (5 x 8 policy steps): the first improvement is against Q^beta, later ones
    # against the evaluation of the previous policy
    seen = []
    cfg = make_config("multistep-revkl", **tiny, multi_q_steps=10)
    hook = lambda d, p, q: seen.append((d, q))
    result = fit(jax.random.PRNGKey(0), ds, cfg, critic_checkpoint=hook)
    assert [d for d, _ in seen] == [8, 16, 24, 32, 40]
    same = [all(np.array_equal(a, b) for a, b in zip(_leaves(q), _leaves(result.q_beta),
                                                       strict=True)) for _, q in seen]  # fmt: skip
    assert same == [True, False, False, False, False]
