"""Diagnostics of off-policy evaluation (thesis §7.6, Figures 7.3 and 7.5, App. 7.C.2/7.C.4).

- :func:`kl_to_behaviour`: ``KL(pi || beta_hat)`` estimated with 10 samples per state
  and averaged over a batch of states (Fig 7.3, right).
- :func:`monte_carlo_q`: the "true" ``Q^pi(s, a)`` of logged state-actions by
  restoring the simulator state (D4RL's ``infos/qpos``/``infos/qvel``, also logged by
  :func:`~frugalrl.offline.generate.collect` on MuJoCo tasks), taking ``a`` and then
  following ``pi``; App. 7.C.2 uses 1000 pairs and 3 rollouts each.
- :func:`q_errors`: MSE (Fig 7.3, left) and the overestimation histogram
  ``Q_hat - Q^pi`` (Fig 7.5).
- :func:`monte_carlo_q_batched`: the same Monte-Carlo ``Q^pi`` for a stochastic,
  batched policy, every rollout side by side (one policy call per time step).
- :func:`collect_batched`: held-out data sampled with a batched policy in several
  environments side by side; App. 7.C.2 samples it with ``beta_hat``.
- :func:`fit_q_pi`: an *independently trained* ``Q^pi``: off-policy FQE (eq. 7.2,
  ``a' ~ pi``) from scratch on held-out data (App. 7.C.2, the control of Fig 7.3/7.5).
- :func:`shared_histograms`: histograms of several error samples on common bins (the
  side-by-side panels of Fig 7.5).
- :func:`diagnose_policy` (one policy: KL, training and independent Q minus Monte-Carlo
  Q^pi at tracked state-actions) and :func:`summarize_diagnoses` (its rows as curves and
  final-policy statistics).

The hooks that record these during :func:`~frugalrl.offline.fit` are in
:mod:`frugalrl.offline.hooks`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.offline.bc import PolicyConfig, adam, new_state, policy_log_prob, policy_sample
from frugalrl.offline.dataset import OfflineDataset, make_dataset
from frugalrl.offline.fqe import q_init

BatchedPolicy = Callable[[np.ndarray, jax.Array], np.ndarray]
"""``(obs (N, obs_dim) float32, key) -> (N, act_dim)`` actions in ``[-1, 1]``."""


@functools.partial(jax.jit, static_argnames=("cfg", "n_samples"))
def kl_to_behaviour(
    key: jax.Array,
    pi_params: Any,
    beta_params: Any,
    obs: jax.Array,
    cfg: PolicyConfig,
    n_samples: int = 10,
) -> jax.Array:
    """``mean_s mean_j [log pi(a_j|s) - log beta_hat(a_j|s)]``, ``a_j ~ pi(.|s)`` (App. 7.C.2).

    Jitted (``cfg`` and ``n_samples`` are static): one compiled program per network and
    batch shape instead of op-by-op dispatch at every checkpoint.

    Args:
      key: PRNG key.
      pi_params: policy parameters.
      beta_params: behaviour-cloned parameters.
      obs: ``(B, obs_dim)`` states (e.g. a training batch).
      cfg: the policy config both share.
      n_samples: samples per state (10).

    Returns:
      Scalar KL estimate.
    """
    a = policy_sample(key, pi_params, obs, cfg, n=n_samples)
    return jnp.mean(
        policy_log_prob(pi_params, obs, a, cfg) - policy_log_prob(beta_params, obs, a, cfg)
    )


def monte_carlo_q(
    env_id: str,
    policy: Callable[[np.ndarray], np.ndarray],
    qpos: np.ndarray,
    qvel: np.ndarray,
    actions: np.ndarray,
    *,
    rollouts: int = 3,
    gamma: float = 0.99,
    horizon: int = 1000,
    seed: int = 0,
) -> np.ndarray:
    """Monte-Carlo ``Q^pi(s_i, a_i)`` from restored MuJoCo states.

    Args:
      env_id: a MuJoCo Gymnasium id (``"Hopper-v5"``).
      policy: ``obs -> action`` in ``[-1, 1]`` (e.g. ``agent.predict``).
      qpos: ``(K, nq)`` positions of the states to evaluate.
      qvel: ``(K, nv)`` velocities.
      actions: ``(K, act_dim)`` first actions in ``[-1, 1]``.
      rollouts: rollouts per state-action (3); their returns are averaged.
      gamma: discount.
      horizon: steps per rollout at most (terminations end it earlier).
      seed: reset seed (MuJoCo dynamics are deterministic; a stochastic policy is not).

    Returns:
      ``(K,)`` discounted returns.

    Raises:
      InputError: lengths differ, or the env cannot restore a MuJoCo state.
    """
    from frugalrl.offline.generate import _make

    k = len(actions)
    if len(qpos) != k or len(qvel) != k:
        raise InputError(f"qpos/qvel: expected {k} rows like actions, got {len(qpos)}/{len(qvel)}")
    if rollouts < 1 or horizon < 1:
        raise InputError("rollouts/horizon: must be >= 1")
    env = _make(env_id, seed)
    base = env.unwrapped
    if not hasattr(base, "set_state") or not hasattr(base, "_get_obs"):
        env.close()
        raise InputError(f"env: {env_id} is not a MuJoCo env whose state can be restored")
    out = np.zeros(k)
    for i in range(k):
        total = 0.0
        for r in range(rollouts):
            env.reset(seed=seed + r)
            base.set_state(np.asarray(qpos[i]), np.asarray(qvel[i]))
            a = np.asarray(actions[i], np.float32)
            ret, disc = 0.0, 1.0
            for _ in range(horizon):
                obs, rew, term, _, _ = env.step(a)
                ret += disc * float(rew)
                disc *= gamma
                if term:
                    break
                a = np.asarray(policy(np.asarray(obs, np.float32)), np.float32)
            total += ret
        out[i] = total / rollouts
    env.close()
    return out


def q_errors(q_pred: np.ndarray, q_true: np.ndarray, bins: int = 30) -> dict[str, Any]:
    """MSE and overestimation statistics of ``q_pred`` against ``q_true`` (Fig 7.3, 7.5).

    Args:
      q_pred: ``(K,)`` estimated Q values.
      q_true: ``(K,)`` Monte-Carlo (or exact) values.
      bins: histogram bins.

    Returns:
      ``{"mse", "mean_error", "fraction_over", "hist_counts", "hist_edges"}`` with errors
      ``q_pred - q_true`` (positive = overestimation).
    """
    p, t = np.asarray(q_pred, np.float64), np.asarray(q_true, np.float64)
    if p.shape != t.shape or p.ndim != 1 or p.size == 0:
        raise InputError(f"q_pred: expected a non-empty 1-D array shaped like q_true {t.shape}")
    err = p - t
    counts, edges = np.histogram(err, bins=bins)
    return {
        "mse": float(np.mean(err**2)),
        "mean_error": float(err.mean()),
        "fraction_over": float(np.mean(err > 0)),
        "hist_counts": counts.tolist(),
        "hist_edges": edges.tolist(),
    }


def monte_carlo_q_batched(
    env_id: str,
    policy: BatchedPolicy,
    qpos: np.ndarray,
    qvel: np.ndarray,
    actions: np.ndarray,
    *,
    key: jax.Array,
    rollouts: int = 3,
    gamma: float = 0.99,
    horizon: int = 1000,
    seed: int = 0,
    max_envs: int = 64,
) -> np.ndarray:
    """Monte-Carlo ``Q^pi(s_i, a_i)`` of a stochastic policy, all rollouts side by side.

    The estimate of :func:`monte_carlo_q` (rollout ``r`` of pair ``i`` resets with
    ``seed + r``, restores ``(qpos_i, qvel_i)``, takes ``a_i`` and then follows the
    policy; a termination ends it, ``horizon`` cuts it), but the ``K * rollouts``
    rollouts run in up to ``max_envs`` environments at once and the policy is asked for
    all their actions in one call per time step (its batch always has the same size, so
    a jitted policy compiles once). App. 7.C.2: 1000 pairs, 3 rollouts each.

    Args:
      env_id: a MuJoCo Gymnasium id (``"Hopper-v5"``).
      policy: ``(obs batch, key) -> actions`` (e.g. samples of ``pi``).
      qpos: ``(K, nq)`` positions of the states to evaluate.
      qvel: ``(K, nv)`` velocities.
      actions: ``(K, act_dim)`` first actions in ``[-1, 1]``.
      key: PRNG key of the policy's samples (one split per batch and time step).
      rollouts: rollouts per state-action; their returns are averaged.
      gamma: discount.
      horizon: steps per rollout at most.
      seed: reset seed of the first rollout.
      max_envs: environments stepped side by side at most.

    Returns:
      ``(K,)`` mean discounted returns.

    Raises:
      InputError: lengths differ, a count is < 1, or the env cannot restore a state.
    """
    from frugalrl.envs import make_env

    k = len(actions)
    if len(qpos) != k or len(qvel) != k or k == 0:
        raise InputError(
            f"qpos/qvel: expected {k} (>= 1) rows like actions, got {len(qpos)}/{len(qvel)}"
        )
    for name, v in (("rollouts", rollouts), ("horizon", horizon), ("max_envs", max_envs)):
        if v < 1:
            raise InputError(f"{name}: must be >= 1, got {v}")
    jobs = [(i, r) for i in range(k) for r in range(rollouts)]
    n = min(len(jobs), max_envs)
    envs = [make_env(env_id) for _ in range(n)]
    try:
        base = envs[0].unwrapped
        if not hasattr(base, "set_state") or not hasattr(base, "_get_obs"):
            raise InputError(f"env: {env_id} is not a MuJoCo env whose state can be restored")
        returns = np.zeros(len(jobs))
        for c, start in enumerate(range(0, len(jobs), n)):
            chunk = jobs[start : start + n]
            keys = jax.random.split(jax.random.fold_in(key, c), horizon)
            obs = np.zeros((n, int(np.prod(envs[0].observation_space.shape or (1,)))), np.float32)
            alive = np.zeros(n, bool)
            act = np.zeros((n, actions.shape[1]), np.float32)
            for j, (i, r) in enumerate(chunk):
                envs[j].reset(seed=seed + r)
                envs[j].unwrapped.set_state(  # type: ignore[attr-defined]
                    np.asarray(qpos[i]), np.asarray(qvel[i])
                )
                act[j] = np.asarray(actions[i], np.float32)
                alive[j] = True
            disc = 1.0
            for t in range(horizon):
                if t > 0:
                    act = np.asarray(policy(obs, keys[t]), np.float32).reshape(n, -1)
                for j in map(int, np.flatnonzero(alive)):
                    nxt, rew, term, _, _ = envs[j].step(act[j])
                    returns[start + j] += disc * float(rew)
                    obs[j] = np.asarray(nxt, np.float32)
                    alive[j] = not term
                disc *= gamma
                if not alive.any():
                    break
    finally:
        for e in envs:
            e.close()
    return returns.reshape(k, rollouts).mean(axis=1)


def collect_batched(
    env_id: str,
    policy: BatchedPolicy,
    steps: int,
    *,
    key: jax.Array,
    seed: int = 0,
    n_envs: int = 16,
    metadata: dict[str, Any] | None = None,
) -> OfflineDataset:
    """Log ``steps`` transitions of ``policy`` run in ``n_envs`` environments side by side.

    Each environment's transitions stay contiguous in the result (its episodes follow
    each other; its last step is a time-out unless it is a terminal), so the dataset has
    the layout of :func:`~frugalrl.offline.generate.collect`, MuJoCo states included.
    Environment ``j`` resets with ``seed + j + n_envs * e`` for its ``e``-th episode.
    App. 7.C.2 samples held-out data of the training set's size with ``beta_hat``.

    Args:
      env_id: environment id (actions in ``[-1, 1]``).
      policy: ``(obs batch, key) -> actions``; called on all ``n_envs`` rows each step.
      steps: transitions to log (>= 2).
      key: PRNG key of the policy's samples.
      seed: reset seed.
      n_envs: environments side by side (at most ``steps``).
      metadata: extra facts for the dataset.

    Returns:
      The dataset (``metadata`` has ``env_id``, ``seed``, ``steps``).

    Raises:
      InputError: ``steps < 2`` or ``n_envs < 1``.
    """
    from frugalrl.envs import make_env

    if steps < 2:
        raise InputError(f"steps: need at least 2, got {steps}")
    if n_envs < 1:
        raise InputError(f"n_envs: must be >= 1, got {n_envs}")
    n = min(n_envs, steps)
    quota = [steps // n + int(j < steps % n) for j in range(n)]
    envs = [make_env(env_id) for _ in range(n)]
    names = ("obs", "act", "rew", "next", "term", "tout", "qpos", "qvel")
    logs: list[dict[str, list[Any]]] = [{m: [] for m in names} for _ in range(n)]
    try:
        episodes = [0] * n
        obs = np.stack(
            [np.asarray(e.reset(seed=seed + j)[0], np.float32) for j, e in enumerate(envs)]
        )
        sims: list[Any] = [getattr(e.unwrapped, "data", None) for e in envs]
        has_state = all(s is not None and hasattr(s, "qpos") for s in sims)
        t = 0
        while any(len(g["rew"]) < q for g, q in zip(logs, quota, strict=True)):
            act = np.clip(np.asarray(policy(obs, jax.random.fold_in(key, t)), np.float32), -1, 1)
            act = act.reshape(n, -1)
            t += 1
            for j, (e, g) in enumerate(zip(envs, logs, strict=True)):
                if len(g["rew"]) >= quota[j]:
                    continue
                if has_state:
                    g["qpos"].append(np.array(sims[j].qpos))
                    g["qvel"].append(np.array(sims[j].qvel))
                nxt, r, term, trunc, _ = e.step(act[j])
                last = len(g["rew"]) + 1 == quota[j]
                g["obs"].append(obs[j].copy())
                g["act"].append(act[j])
                g["rew"].append(float(r))
                g["next"].append(np.asarray(nxt, np.float32))
                g["term"].append(bool(term))
                g["tout"].append(not term and (bool(trunc) or last))
                if term or trunc:
                    episodes[j] += 1
                    obs[j] = np.asarray(e.reset(seed=seed + j + n * episodes[j])[0], np.float32)
                else:
                    obs[j] = np.asarray(nxt, np.float32)
    finally:
        for e in envs:
            e.close()
    cat = {m: [x for g in logs for x in g[m]] for m in names}
    extras = (
        {"infos/qpos": np.asarray(cat["qpos"]), "infos/qvel": np.asarray(cat["qvel"])}
        if has_state
        else None
    )
    return make_dataset(
        np.asarray(cat["obs"], np.float32),
        np.asarray(cat["act"], np.float32),
        np.asarray(cat["rew"], np.float32),
        np.asarray(cat["term"]),
        np.asarray(cat["tout"]),
        next_observations=np.asarray(cat["next"], np.float32),
        metadata={"env_id": env_id, "seed": seed, "steps": steps, **(metadata or {})},
        extras=extras,
    )


def fit_q_pi(key: jax.Array, dataset: OfflineDataset, pi_params: Any, cfg: Any, steps: int) -> Any:
    """An independently trained ``Q^pi``: off-policy FQE from scratch (App. 7.C.2).

    A fresh Q network (``cfg.q``) and Adam (``cfg.lr``, batch ``cfg.batch_size``) are
    trained for ``steps`` steps of eq. 7.2 with next actions sampled from ``pi`` and the
    soft target network of :mod:`frugalrl.offline.fqe` -- the training of the drivers'
    off-policy evaluation, but on ``dataset`` (held-out data) and not warm-started.

    Args:
      key: PRNG key (network initialisation and minibatches).
      dataset: the data to evaluate on (held-out, e.g. from :func:`collect_batched`).
      pi_params: parameters of the policy to evaluate (``cfg.policy``'s network).
      cfg: the :class:`~frugalrl.offline.drivers.OfflineConfig` of the networks.
      steps: FQE gradient steps (App. 7.C.2: 1M); chunks of ``cfg.log_every``.

    Returns:
      The Q parameters (for :func:`~frugalrl.offline.fqe.q_apply`).

    Raises:
      InputError: ``steps < 1``.
    """
    from frugalrl.offline.drivers import device_data, fqe_phase, step_config

    if steps < 1:
        raise InputError(f"steps: must be >= 1, got {steps}")
    data = device_data(dataset)
    k_init, k_train = jax.random.split(key)
    st = new_state(q_init(k_init, dataset.obs_dim, dataset.act_dim, cfg.q), adam(cfg.lr), True)
    static = step_config(cfg, improves=False)
    done = 0
    while done < steps:
        n = min(cfg.log_every, steps - done)
        k_train, k = jax.random.split(k_train)
        st, _ = fqe_phase(st, data, k, pi_params, cfg=static, n=n)
        done += n
    return st.params


def shared_histograms(
    errors: dict[str, np.ndarray], bins: int = 30
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Histograms of several error samples on the same bins (Fig 7.5's two panels).

    Args:
      errors: ``{name: (K_name,) errors}`` (e.g. training and independent ``Q - Q_MC``).
      bins: number of equal-width bins spanning all samples together.

    Returns:
      ``(edges (bins + 1,), {name: counts (bins,)})``.

    Raises:
      InputError: no sample, an empty sample, a non-finite value or ``bins < 1``.
    """
    if bins < 1:
        raise InputError(f"bins: must be >= 1, got {bins}")
    arrays = {k: np.asarray(v, np.float64).ravel() for k, v in errors.items()}
    if not arrays or any(a.size == 0 for a in arrays.values()):
        raise InputError("errors: need at least one non-empty sample")
    pooled = np.concatenate(list(arrays.values()))
    if not np.all(np.isfinite(pooled)):
        raise InputError("errors: values must be finite")
    lo, hi = float(pooled.min()), float(pooled.max())
    if lo == hi:
        lo, hi = lo - 0.5, hi + 0.5
    edges = np.linspace(lo, hi, bins + 1)
    return edges, {k: np.histogram(a, bins=edges)[0] for k, a in arrays.items()}


@functools.partial(jax.jit, static_argnames=("cfg",))
def _clipped_sample(params: Any, obs: jax.Array, key: jax.Array, cfg: PolicyConfig) -> jax.Array:
    return jnp.clip(policy_sample(key, params, obs, cfg), -1.0, 1.0)


def policy_sampler(params: Any, cfg: PolicyConfig) -> BatchedPolicy:
    """The :data:`BatchedPolicy` that samples ``pi(.|s)`` (clipped to ``[-1, 1]``).

    Args:
      params: policy parameters.
      cfg: their network's config.

    Returns:
      ``(obs batch, key) -> actions`` as a NumPy array (one jitted call per batch).
    """
    return lambda obs, k: np.asarray(_clipped_sample(params, jnp.asarray(obs), k, cfg))


def behaviour_heldout(
    key: jax.Array,
    env_id: str,
    beta_params: Any,
    cfg: PolicyConfig,
    steps: int,
    *,
    seed: int = 0,
) -> OfflineDataset:
    """Held-out data sampled with ``beta_hat`` (App. 7.C.2: the training set's size).

    The control of Fig 7.3/7.5 evaluates a policy on transitions it was not trained on:
    :func:`collect_batched` of :func:`policy_sampler` ``(beta_params)``.

    Args:
      key: PRNG key of the behaviour policy's samples.
      env_id: environment id.
      beta_params: behaviour-cloned parameters.
      cfg: their network's config.
      steps: transitions to log.
      seed: reset seed.

    Returns:
      The dataset (``metadata["policy"] == "beta_hat"``).
    """
    return collect_batched(
        env_id, policy_sampler(beta_params, cfg), steps, key=key, seed=seed,
        metadata={"policy": "beta_hat"},
    )  # fmt: skip


class TrackedPairs(NamedTuple):
    """Logged state-actions whose Q errors are tracked (App. 7.C.2: 1000 of them)."""

    obs: jax.Array
    """``(K, obs_dim)`` observations."""
    actions: np.ndarray
    """``(K, act_dim)`` logged actions."""
    qpos: np.ndarray
    """``(K, nq)`` MuJoCo positions there."""
    qvel: np.ndarray
    """``(K, nv)`` MuJoCo velocities there."""


def tracked_pairs(dataset: OfflineDataset, idx: np.ndarray) -> TrackedPairs:
    """The state-actions ``idx`` of ``dataset`` with their MuJoCo states.

    Raises:
      InputError: the dataset logs no MuJoCo states (``infos/qpos``, ``infos/qvel``).
    """
    if "infos/qpos" not in dataset.extras or "infos/qvel" not in dataset.extras:
        raise InputError("dataset: logs no MuJoCo states (infos/qpos, infos/qvel)")
    return TrackedPairs(
        jnp.asarray(dataset.observations[idx]),
        dataset.actions[idx],
        dataset.extras["infos/qpos"][idx],
        dataset.extras["infos/qvel"][idx],
    )


def diagnose_policy(
    key: jax.Array,
    env_id: str,
    pi_params: Any,
    q_params: Any,
    beta_params: Any,
    cfg: Any,
    kl_obs: jax.Array,
    pairs: TrackedPairs,
    *,
    kl_key: jax.Array | None = None,
    rollouts: int = 3,
    horizon: int = 1000,
    seed: int = 0,
    heldout: OfflineDataset | None = None,
    heldout_steps: int = 1,
) -> dict[str, Any]:
    """The §7.6 diagnostics of one policy and the Q it is improved against.

    Args:
      key: PRNG key: ``fold_in(key, 1)`` samples the Monte-Carlo rollouts'
        actions, ``fold_in(key, 2)`` trains the independent ``Q^pi``.
      env_id: the MuJoCo task.
      pi_params: the policy.
      q_params: the training Q (see ``critic_checkpoint`` of :func:`~frugalrl.offline.fit`).
      beta_params: ``beta_hat``.
      cfg: the :class:`~frugalrl.offline.drivers.OfflineConfig` of the networks (its
        ``q.gamma`` discounts the rollouts).
      kl_obs: ``(B, obs_dim)`` states of the KL estimate.
      pairs: the tracked state-actions (:func:`tracked_pairs`).
      kl_key: key of the KL estimate (``None``: ``fold_in(key, 0)``).
      rollouts: Monte-Carlo rollouts per pair.
      horizon: steps per rollout at most.
      seed: reset seed of the rollouts.
      heldout: data to train an independent ``Q^pi`` on (:func:`fit_q_pi`); ``None``: none.
      heldout_steps: its FQE steps.

    Returns:
      ``{"kl": float, "q_mc": (K,), "train": (K,) training Q - q_mc}`` and, with
      ``heldout``, ``"heldout": (K,)`` independent Q - q_mc.
    """
    from frugalrl.offline.fqe import q_apply

    kl_key = jax.random.fold_in(key, 0) if kl_key is None else kl_key
    kl = kl_to_behaviour(kl_key, pi_params, beta_params, kl_obs, cfg.policy)
    q_mc = monte_carlo_q_batched(
        env_id, policy_sampler(pi_params, cfg.policy), pairs.qpos, pairs.qvel, pairs.actions,
        key=jax.random.fold_in(key, 1), rollouts=rollouts, gamma=cfg.q.gamma, horizon=horizon,
        seed=seed,
    )  # fmt: skip
    acts = jnp.asarray(pairs.actions)
    row: dict[str, Any] = {
        "kl": float(kl),
        "q_mc": q_mc,
        "train": np.asarray(q_apply(q_params, pairs.obs, acts)) - q_mc,
    }
    if heldout is not None:
        q_ind = fit_q_pi(jax.random.fold_in(key, 2), heldout, pi_params, cfg, heldout_steps)
        row["heldout"] = np.asarray(q_apply(q_ind, pairs.obs, acts)) - q_mc
    return row


def summarize_diagnoses(rows: list[tuple[int, dict[str, Any]]], curve: bool) -> dict[str, Any]:
    """Curves and final-policy statistics of one run's :func:`diagnose_policy` rows.

    Args:
      rows: ``(policy steps, row)`` in order; the last is the final policy.
      curve: also the independent Q's MSE at every row (where every row has one).

    Returns:
      ``diag_steps``, ``kl_curve``, ``mse_curve`` and ``overest_curve`` (mean squared and
      mean training-Q error per row), the final policy's ``mc_q`` (mean Monte-Carlo Q),
      ``train_q_errors``, ``train_overest``, ``train_mse`` and, where it has one, the same
      ``heldout_*`` of the independent Q; with ``curve``, ``heldout_mse_curve``.
    """
    train = [r["train"] for _, r in rows]
    m: dict[str, Any] = {
        "diag_steps": [float(d) for d, _ in rows],
        "kl_curve": [r["kl"] for _, r in rows],
        "mse_curve": [float(np.mean(e**2)) for e in train],
        "overest_curve": [float(np.mean(e)) for e in train],
        "mc_q": float(np.mean(rows[-1][1]["q_mc"])),
        "train_q_errors": train[-1].tolist(),
        "train_overest": float(np.mean(train[-1])),
        "train_mse": float(np.mean(train[-1] ** 2)),
    }
    final = rows[-1][1]
    if "heldout" in final:
        m["heldout_q_errors"] = final["heldout"].tolist()
        m["heldout_overest"] = float(np.mean(final["heldout"]))
        m["heldout_mse"] = float(np.mean(final["heldout"] ** 2))
    if curve and all("heldout" in r for _, r in rows):
        m["heldout_mse_curve"] = [float(np.mean(r["heldout"] ** 2)) for _, r in rows]
    return m
