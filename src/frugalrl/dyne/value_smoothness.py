"""How smooth a policy's value is in a representation of states (thesis §5.5.2, Fig 5.4).

Fig 5.4 colours t-SNE maps of ReacherVertical states by their value and argues that the
DynE state embedding keeps states of similar value together. These functions put a number
on it and gather what it needs:

* the measure: :func:`knn_value_variance` (the variance of values among each state's
  :func:`neighbours`, over the variance of all values), on per-dimension z-scores
  (:func:`standardise`) of the representation's informative latents (:func:`active_dims`);
* diagnostics: :func:`linear_r2` (what a linear map recovers from a representation),
  :func:`final_distance` (how close a policy's rollouts end to the target);
* ReacherVertical states and values: :func:`collect_reacher_states` (policy and random
  rollouts keeping each state's simulator state), :func:`reacher_policy_values` (exact
  Monte-Carlo returns of a deterministic TD3 policy from restored states) and
  :func:`td3_state_values` (the critic's ``min_j Q_j(s, pi(s))``);
* the picture: :func:`tsne_2d`.

The measure and diagnostics are pure NumPy functions of arrays; the rollouts step
simulators (deterministic given their seeds).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.core.errors import InputError

# ---------------------------------------------------------------- the measure


def standardise(x: np.ndarray) -> np.ndarray:
    """Per-dimension z-scores of ``(N, D)`` features; constant dimensions become 0 (§5.5.2)."""
    x = np.asarray(x, np.float64)
    std = x.std(0)
    return (x - x.mean(0)) / np.where(std > 1e-12, std, 1.0)


def active_dims(z: np.ndarray, threshold: float) -> np.ndarray:
    """Indices of latents whose value varies by more than ``threshold`` (variance) over the
    states (Burda et al. 2016's active units); every index when none does.

    A latent that barely moves carries no information, and z-scoring it (:func:`standardise`)
    would blow its noise up to unit scale, so the measure of §5.5.2 drops it first.
    """
    var = np.asarray(z, np.float64).var(0)
    keep = np.flatnonzero(var > threshold)
    return keep if keep.size else np.arange(var.shape[0])


def neighbours(x: np.ndarray, knn: int) -> np.ndarray:
    """``(N, knn)`` indices of each point's nearest neighbours (Euclidean), itself excluded.

    Raises:
      InputError: ``knn`` not in ``[1, N - 1]``.
    """
    from sklearn.neighbors import NearestNeighbors

    n = x.shape[0]
    if not 1 <= knn < n:
        raise InputError(f"knn: must be in [1, {n - 1}] for {n} states, got {knn}")
    idx = NearestNeighbors(n_neighbors=knn + 1).fit(x).kneighbors(x, return_distance=False)
    own = idx == np.arange(n)[:, None]
    # a duplicate point may come before the point itself: then drop the farthest instead
    own[~own.any(1), -1] = True
    return idx[~own].reshape(n, knn)


def knn_value_variance(x: np.ndarray, values: np.ndarray, knn: int, scale: bool = True) -> float:
    """Mean variance of values among each state's ``knn`` nearest neighbours, over the
    variance of all values (0: neighbours share their value; ~(knn-1)/knn: random).

    The number behind Fig 5.4's "neighborhoods with more similar values" (§5.5.2).

    Args:
      x: ``(N, D)`` a representation of N states.
      values: ``(N,)`` their values.
      knn: neighbours per state (:func:`neighbours`).
      scale: standardise every dimension first (:func:`standardise`).

    Returns:
      The ratio; ``nan`` when all values are equal.

    Raises:
      InputError: ``values`` not ``(N,)``, or ``knn`` out of range.
    """
    v = np.asarray(values, np.float64)
    if v.ndim != 1 or v.shape[0] != np.shape(x)[0]:
        raise InputError(f"values: expected ({np.shape(x)[0]},), got {v.shape}")
    feats = standardise(x) if scale else np.asarray(x, np.float64)
    idx = neighbours(feats, knn)
    total = float(v.var())
    if total <= 0:
        return float("nan")
    return float(v[idx].var(axis=1).mean() / total)


# ---------------------------------------------------------------- diagnostics


def linear_r2(x: np.ndarray, y: np.ndarray) -> float:
    """R^2 of the least-squares affine map from ``x (N, D)`` to ``y (N, P)`` (in-sample):
    how much of ``y`` (e.g. the target position, §5.5.2) a representation keeps linearly;
    ``nan`` when ``y`` is constant."""
    x1 = np.concatenate([np.asarray(x, np.float64), np.ones((len(x), 1))], axis=1)
    y = np.asarray(y, np.float64)
    coef, *_ = np.linalg.lstsq(x1, y, rcond=None)
    resid = ((y - x1 @ coef) ** 2).sum()
    total = ((y - y.mean(0)) ** 2).sum()
    return float(1.0 - resid / total) if total > 0 else float("nan")


def final_distance(data: dict[str, np.ndarray]) -> float:
    """Mean ``||tip - target||`` in the last state of the policy's rollouts (``nan`` without
    any): how far the trained policy is from reaching (a near-optimal one ends near 0).

    Args:
      data: ``obs (N, 10)`` ReacherVertical observations (``tip - target`` at columns 8-9),
        ``t (N,)`` steps within episodes, ``policy (N,)`` 1 for policy rollouts, as
        :func:`collect_reacher_states` gives them.
    """
    t = np.asarray(data["t"])
    last = (np.asarray(data["policy"]) == 1) & np.append(t[1:] == 0, True)
    if not last.any():
        return float("nan")
    return float(np.linalg.norm(data["obs"][last, 8:10], axis=1).mean())


# ---------------------------------------------------------------- states and their values


def td3_state_values(state: Any, obs: np.ndarray) -> np.ndarray:
    """The TD3 critic's value of each state, ``min_j Q_j(s, pi(s))`` (clipped double Q).

    Args:
      state: a TD3 state (:func:`frugalrl.agents.td3.init` or a trained one).
      obs: ``(N, obs_dim)`` observations.

    Returns:
      ``(N,)`` float64 values.
    """
    from frugalrl.agents.common import critic_values
    from frugalrl.agents.td3.losses import policy

    @jax.jit
    def value(s: Any, o: jax.Array) -> jax.Array:
        q = critic_values(s.critic, o, policy(s.actor, o, s.config), s.config.activation)
        return jnp.min(q, axis=0)

    return np.asarray(value(state, jnp.asarray(obs, jnp.float32)), np.float64)


def collect_reacher_states(
    env: Any,
    state: Any,
    *,
    policy_episodes: int,
    random_episodes: int,
    behaviour_noise: float,
    seed: int,
    pixels: bool,
) -> dict[str, np.ndarray]:
    """Roll a TD3 policy (with behaviour noise), then the uniform random policy, in a
    ReacherVertical env; keep every visited state (the states of Fig 5.4, §5.5.2).

    Episode ``ep`` resets with seed ``seed * 100003 + 50_000 + ep``; behaviour noise and
    random actions come from ``numpy.random.default_rng(seed + 1234)``.

    Args:
      env: ``frugalrl/ReacherVertical-v0`` (its info carries ``qpos``, ``qvel``,
        ``target``), or, with ``pixels``, a :class:`~frugalrl.dyne.PixelStack` around it
        (whose info carries the low-d observation as ``state``). The caller closes it.
      state: a TD3 state; its deterministic policy acts in the first ``policy_episodes``.
      policy_episodes: rollouts of the policy.
      random_episodes: rollouts of the uniform random policy after them.
      behaviour_noise: std of the Gaussian noise added to the policy's actions.
      seed: seeds the resets and the noise.
      pixels: keep the frame stacks too.

    Returns:
      ``obs (N, 10)``, ``t (N,)`` (step in its episode), ``policy (N,)`` (1 for policy
      rollouts), ``reward (N,)`` (of the action taken in the state), the simulator state
      ``qpos (N, 2)``, ``qvel (N, 2)``, ``target (N, 2)`` (to restart from it,
      :func:`reacher_policy_values`) and, with ``pixels``, ``frames (N, size, size, 12)``
      uint8 stacks.
    """
    from frugalrl.agents.td3.losses import policy

    pi = jax.jit(lambda actor, o: policy(actor, o, state.config))
    rng = np.random.default_rng(seed + 1234)
    names = ("obs", "t", "policy", "reward", "qpos", "qvel", "target", "frames")
    out: dict[str, list[Any]] = {k: [] for k in names}
    for ep in range(policy_episodes + random_episodes):
        use_policy = ep < policy_episodes
        first, info = env.reset(seed=seed * 100003 + 50_000 + ep)
        low = info["state"] if pixels else first
        frames = first
        t, done = 0, False
        while not done:
            out["obs"].append(np.asarray(low, np.float32))
            for name in ("qpos", "qvel", "target"):
                out[name].append(np.asarray(info[name], np.float64))
            if pixels:
                out["frames"].append(frames)
            out["t"].append(t)
            out["policy"].append(float(use_policy))
            if use_policy:
                a = np.asarray(pi(state.actor, jnp.asarray(low, jnp.float32)))
                a = np.clip(a + behaviour_noise * rng.normal(size=a.shape), -1, 1)
            else:
                a = rng.uniform(-1.0, 1.0, env.action_space.shape)
            nxt, r, terminated, truncated, info = env.step(a.astype(np.float32))
            out["reward"].append(float(r))
            low = info["state"] if pixels else nxt
            frames = nxt
            t += 1
            done = bool(terminated or truncated)
    result = {k: np.asarray(v) for k, v in out.items() if v}
    result["obs"] = result["obs"].astype(np.float32)
    return result


def reacher_policy_values(
    state: Any,
    starts: dict[str, np.ndarray],
    horizon: int,
    chunk: int = 250,
) -> np.ndarray:
    """Discounted returns of the deterministic policy ``pi`` from each state (Monte Carlo):
    the values Fig 5.4 colours states by (§5.5.2).

    Every state is restored exactly in a fresh ReacherVertical simulator (joint positions,
    velocities and target) and ``pi`` is rolled for ``horizon`` steps; the environment is
    deterministic, so one rollout gives ``V_H(s) = sum_{t < H} gamma^t r_t`` exactly.
    Simulators step in lockstep, ``chunk`` at a time, with one batched policy call per step.

    Args:
      state: a trained TD3 state (its actor and ``config.gamma`` are used).
      starts: ``obs (N, 10)``, ``qpos``, ``qvel``, ``target`` as
        :func:`collect_reacher_states` gives them.
      horizon: steps per rollout (>= 1).
      chunk: simulators stepped together.

    Returns:
      ``(N,)`` float64 values.

    Raises:
      InputError: ``horizon`` not an integer >= 1.
    """
    from frugalrl.agents.td3.losses import policy
    from frugalrl.envs.reacher import ReacherVerticalEnv

    if isinstance(horizon, bool) or int(horizon) != horizon or horizon < 1:
        raise InputError(f"horizon: must be an integer >= 1, got {horizon!r}")
    pi = jax.jit(lambda actor, o: policy(actor, o, state.config))
    gamma = float(state.config.gamma)
    n = len(starts["obs"])
    pool = [ReacherVerticalEnv() for _ in range(min(chunk, n))]
    values = np.zeros(n)
    for lo in range(0, n, chunk):
        idx = np.arange(lo, min(lo + chunk, n))
        envs = pool[: len(idx)]
        for env, i in zip(envs, idx, strict=True):
            env.reset(seed=0)
            env.set_target(starts["target"][i])
            env.set_state(starts["qpos"][i], starts["qvel"][i])
        obs = np.asarray(starts["obs"][idx], np.float32)
        discount = 1.0
        for _ in range(int(horizon)):
            actions = np.asarray(pi(state.actor, jnp.asarray(obs)))
            for j, env in enumerate(envs):
                o, r, *_ = env.step(actions[j])
                obs[j] = o
                values[idx[j]] += discount * r
            discount *= gamma
    return values


# ---------------------------------------------------------------- the picture


def tsne_2d(x: np.ndarray, seed: int, iterations: int) -> np.ndarray:
    """``(N, 2)`` t-SNE of ``x (N, D)`` (PCA to 50 dimensions first for wide inputs), as in
    Fig 5.4; single-threaded, because beside JAX's threads sklearn's thread pools
    oversubscribe a small CPU (~6x slower)."""
    from sklearn.decomposition import PCA
    from sklearn.manifold import TSNE
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        if x.shape[1] > 50:
            x = PCA(50, random_state=seed).fit_transform(x)
        perplexity = min(30.0, (x.shape[0] - 1) / 3.0)
        tsne = TSNE(2, perplexity=perplexity, max_iter=iterations, init="pca", random_state=seed)
        return np.asarray(tsne.fit_transform(x))
