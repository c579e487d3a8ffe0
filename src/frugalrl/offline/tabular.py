"""The tabular grid-world study of one-step vs multi-step offline RL (thesis §7.6.3, App. 7.A,
App. 7.C.3, Figures 7.4 and 7.7).

A ``size x size`` grid (15 in the thesis) with deterministic moves (up, down, left,
right; bumping into a wall stays put). Every action taken from the top-right corner
earns 1; every action taken from a state on the left or bottom wall earns a reward drawn
from ``N(-0.5, 1)``; everything else earns 0. The initial state is uniform and
``gamma = 0.9``.

The learner is given the true transitions and only estimates the rewards ``r_hat`` and
the behaviour ``beta_hat`` from the data. Q is evaluated by dynamic programming in the
empirical MDP (initialised with ``r_hat``, 100 sweeps); the reverse-KL regularised
improvement of eq. 7.4 is solved exactly,
``pi_i(a|s) ∝ beta_hat(a|s) exp(Q_hat^{pi_{i-1}}(s, a) / alpha)``.
One-step is ``pi_1``; multi-step iterates to ``pi_K``. Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frugalrl.core.errors import InputError

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3
NUM_ACTIONS = 4


@dataclass(frozen=True)
class GridWorld:
    """The grid-world MDP of App. 7.C.3.

    Attributes:
      size: side length (15 in the thesis).
      gamma: discount (0.9).
      good_reward: deterministic reward in the top-right corner (1).
      bad_mean: mean reward on the left and bottom walls (-0.5).
      bad_std: standard deviation of the wall rewards (1).
    """

    size: int = 15
    gamma: float = 0.9
    good_reward: float = 1.0
    bad_mean: float = -0.5
    bad_std: float = 1.0

    @property
    def num_states(self) -> int:
        """``size ** 2``; state ``s = row * size + col``, row 0 at the top."""
        return self.size * self.size

    def next_state(self) -> np.ndarray:
        """``(S, A)`` int array: the deterministic successor of every state-action."""
        n = self.size
        row, col = np.divmod(np.arange(n * n), n)
        out = np.empty((n * n, NUM_ACTIONS), np.int64)
        out[:, UP] = np.maximum(row - 1, 0) * n + col
        out[:, DOWN] = np.minimum(row + 1, n - 1) * n + col
        out[:, LEFT] = row * n + np.maximum(col - 1, 0)
        out[:, RIGHT] = row * n + np.minimum(col + 1, n - 1)
        return out

    def good_state(self) -> int:
        """The top-right corner."""
        return self.size - 1

    def bad_states(self) -> np.ndarray:
        """``(S,)`` bool: states on the left or bottom wall."""
        row, col = np.divmod(np.arange(self.num_states), self.size)
        return (col == 0) | (row == self.size - 1)

    def mean_reward(self) -> np.ndarray:
        """``(S, A)`` expected reward ``r(s, a)`` (independent of the action)."""
        r = np.where(self.bad_states(), self.bad_mean, 0.0)
        r[self.good_state()] = self.good_reward
        return np.repeat(r[:, None], NUM_ACTIONS, axis=1)


def _check_policy(pi: np.ndarray, num_states: int) -> np.ndarray:
    pi = np.asarray(pi, np.float64)
    if pi.shape != (num_states, NUM_ACTIONS):
        raise InputError(f"pi: expected shape ({num_states}, {NUM_ACTIONS}), got {pi.shape}")
    if np.any(pi < -1e-12) or not np.allclose(pi.sum(1), 1.0, atol=1e-8):
        raise InputError("pi: rows must be probability distributions")
    return pi


def evaluate_exact(mdp: GridWorld, pi: np.ndarray, reward: np.ndarray | None = None) -> np.ndarray:
    """Exact ``Q^pi`` by solving ``V = r_pi + gamma P_pi V`` (a linear system).

    Args:
      mdp: the grid world.
      pi: ``(S, A)`` policy.
      reward: ``(S, A)`` reward to evaluate (default the true mean reward).

    Returns:
      ``(S, A)`` ``Q^pi(s, a) = r(s, a) + gamma V^pi(T(s, a))``.
    """
    pi = _check_policy(pi, mdp.num_states)
    r = mdp.mean_reward() if reward is None else np.asarray(reward, np.float64)
    nxt = mdp.next_state()
    s = mdp.num_states
    p_pi = np.zeros((s, s))
    np.add.at(p_pi, (np.repeat(np.arange(s), NUM_ACTIONS), nxt.ravel()), pi.ravel())
    v = np.linalg.solve(np.eye(s) - mdp.gamma * p_pi, (pi * r).sum(1))
    return r + mdp.gamma * v[nxt]


def evaluate_dp(
    mdp: GridWorld, pi: np.ndarray, reward: np.ndarray, sweeps: int = 100
) -> np.ndarray:
    """Tabular Q evaluation by dynamic programming (App. 7.C.3).

    ``Q_0 = r``; ``Q_{k+1}(s, a) = r(s, a) + gamma sum_a' pi(a'|s') Q_k(s', a')`` with
    ``s' = T(s, a)``; ``sweeps`` iterations (100 in the thesis).

    Args:
      mdp: the grid world (transitions, discount).
      pi: ``(S, A)`` policy to evaluate.
      reward: ``(S, A)`` reward, e.g. the empirical ``r_hat``.
      sweeps: number of DP sweeps.

    Returns:
      ``(S, A)`` Q estimate.
    """
    pi = _check_policy(pi, mdp.num_states)
    nxt = mdp.next_state()
    q = np.array(reward, np.float64)
    for _ in range(sweeps):
        v = (pi * q).sum(1)
        q = reward + mdp.gamma * v[nxt]
    return q


def optimal_policy(mdp: GridWorld, tol: float = 1e-9) -> np.ndarray:
    """``pi*``: uniform over the actions maximising ``Q*`` (value iteration to ``tol``).

    Args:
      mdp: the grid world.
      tol: convergence and tie tolerance.

    Returns:
      ``(S, A)`` optimal policy.
    """
    r = mdp.mean_reward()
    nxt = mdp.next_state()
    q = r.copy()
    for _ in range(10_000):
        q_new = r + mdp.gamma * q.max(1)[nxt]
        if np.max(np.abs(q_new - q)) < tol:
            q = q_new
            break
        q = q_new
    best = q >= q.max(1, keepdims=True) - 1e-7
    return best / best.sum(1, keepdims=True)


def worst_policy(mdp: GridWorld) -> np.ndarray:
    """``pi^-`` of App. 7.A: always down or left (half each)."""
    pi = np.zeros((mdp.num_states, NUM_ACTIONS))
    pi[:, DOWN] = 0.5
    pi[:, LEFT] = 0.5
    return pi


def uniform_policy(mdp: GridWorld) -> np.ndarray:
    """The uniform policy ``u``."""
    return np.full((mdp.num_states, NUM_ACTIONS), 1.0 / NUM_ACTIONS)


def policy_return(mdp: GridWorld, pi: np.ndarray) -> float:
    """``J(pi) = E_{s0 ~ uniform} V^pi(s0)`` (eq. 7.1), exactly."""
    q = evaluate_exact(mdp, pi)
    return float(((np.asarray(pi) * q).sum(1)).mean())


@dataclass(frozen=True)
class GridData:
    """Counts and reward sums of a logged grid-world dataset.

    Attributes:
      counts: ``(S, A)`` visits of every state-action.
      reward_sums: ``(S, A)`` sum of the rewards observed there.
    """

    counts: np.ndarray
    reward_sums: np.ndarray

    def r_hat(self) -> np.ndarray:
        """Empirical mean reward (0 where never tried)."""
        return np.where(self.counts > 0, self.reward_sums / np.maximum(self.counts, 1), 0.0)

    def beta_hat(self) -> np.ndarray:
        """Empirical behaviour ``N(s, a) / N(s)`` (uniform at unvisited states)."""
        n_s = self.counts.sum(1, keepdims=True)
        return np.where(n_s > 0, self.counts / np.maximum(n_s, 1), 1.0 / NUM_ACTIONS)


def collect_grid_data(
    mdp: GridWorld,
    beta: np.ndarray,
    rng: np.random.Generator,
    trajectories: int = 100,
    length: int = 100,
) -> GridData:
    """Log ``trajectories`` episodes of ``length`` steps of ``beta`` from uniform starts.

    Args:
      mdp: the grid world.
      beta: ``(S, A)`` behaviour policy.
      rng: numpy generator (seeded by the caller).
      trajectories: number of trajectories (100).
      length: steps per trajectory (100).

    Returns:
      The counts and reward sums.
    """
    beta = _check_policy(beta, mdp.num_states)
    nxt = mdp.next_state()
    bad = mdp.bad_states()
    good = mdp.good_state()
    cdf = np.cumsum(beta, axis=1)
    counts = np.zeros_like(beta)
    sums = np.zeros_like(beta)
    s = rng.integers(0, mdp.num_states, size=trajectories)
    for _ in range(length):
        u = rng.random(trajectories)
        a = np.minimum((u[:, None] > cdf[s]).sum(1), NUM_ACTIONS - 1)
        r = np.where(bad[s], rng.normal(mdp.bad_mean, mdp.bad_std, trajectories), 0.0)
        r = np.where(s == good, mdp.good_reward, r)
        np.add.at(counts, (s, a), 1.0)
        np.add.at(sums, (s, a), r)
        s = nxt[s, a]
    return GridData(counts=counts, reward_sums=sums)


def regularized_improvement(beta_hat: np.ndarray, q: np.ndarray, alpha: float) -> np.ndarray:
    """Exact reverse-KL improvement ``pi(a|s) ∝ beta_hat(a|s) exp(Q(s, a) / alpha)`` (eq. 7.4).

    Args:
      beta_hat: ``(S, A)`` estimated behaviour.
      q: ``(S, A)`` Q estimate.
      alpha: regularisation strength (> 0).

    Returns:
      ``(S, A)`` policy, zero wherever ``beta_hat`` is zero.
    """
    if not alpha > 0:
        raise InputError(f"alpha: must be positive, got {alpha}")
    with np.errstate(divide="ignore"):
        logits = np.log(beta_hat) + q / alpha
    logits = logits - logits.max(1, keepdims=True)
    w = np.exp(logits)
    return w / w.sum(1, keepdims=True)


@dataclass(frozen=True)
class StudyResult:
    """One run of offline regularised policy iteration in the grid world.

    Attributes:
      policies: ``(K + 1, S, A)``: ``pi_0 = beta_hat``, ``pi_1`` (one-step), ..., ``pi_K``.
      returns: ``(K + 1,)`` true ``J(pi_i)``.
      q_true: ``(K + 1, S, A)`` true ``Q^{pi_i}``.
      q_error: ``(K + 1, S, A)`` ``Q_eps^{pi_i}``: the Q of ``pi_i`` under the reward error
        ``eps = r_hat - r`` (bottom row of Fig 7.4).
      reward_error: ``(S, A)`` ``eps``.
      q_hat: ``(K + 1, S, A)`` the estimated ``Q_hat^{pi_i}`` the learner used.
    """

    policies: np.ndarray
    returns: np.ndarray
    q_true: np.ndarray
    q_error: np.ndarray
    reward_error: np.ndarray
    q_hat: np.ndarray


def offline_policy_iteration(
    mdp: GridWorld, data: GridData, *, alpha: float = 0.1, steps: int = 5, sweeps: int = 100
) -> StudyResult:
    """Multi-step offline regularised policy iteration; ``pi_1`` is the one-step policy.

    Args:
      mdp: the grid world (the learner knows its transitions, not its rewards).
      data: the logged counts.
      alpha: reverse-KL strength (0.1 in the thesis).
      steps: number of improvement steps ``K``.
      sweeps: DP sweeps per evaluation (100).

    Returns:
      The :class:`StudyResult`.
    """
    if steps < 1:
        raise InputError(f"steps: must be >= 1, got {steps}")
    r_hat = data.r_hat()
    beta_hat = data.beta_hat()
    eps = r_hat - mdp.mean_reward()
    pis, q_hats = [beta_hat], []
    for _ in range(steps):
        q_hat = evaluate_dp(mdp, pis[-1], r_hat, sweeps)
        q_hats.append(q_hat)
        pis.append(regularized_improvement(beta_hat, q_hat, alpha))
    q_hats.append(evaluate_dp(mdp, pis[-1], r_hat, sweeps))
    q_true = np.stack([evaluate_exact(mdp, p) for p in pis])
    q_err = np.stack([evaluate_exact(mdp, p, eps) for p in pis])
    returns = np.array([float((p * q).sum(1).mean()) for p, q in zip(pis, q_true, strict=True)])
    return StudyResult(
        policies=np.stack(pis),
        returns=returns,
        q_true=q_true,
        q_error=q_err,
        reward_error=eps,
        q_hat=np.stack(q_hats),
    )


def behaviour(mdp: GridWorld, kind: str, mix: float = 0.2) -> np.ndarray:
    """``beta = mix * pi_base + (1 - mix) * uniform`` with ``pi_base`` = ``pi*`` or ``pi^-``.

    Args:
      mdp: the grid world.
      kind: ``"optimal"`` (Fig 7.4) or ``"worst"`` (Fig 7.7, App. 7.A).
      mix: weight of the base policy (0.2).

    Returns:
      ``(S, A)`` behaviour policy.
    """
    if kind == "optimal":
        base = optimal_policy(mdp)
    elif kind == "worst":
        base = worst_policy(mdp)
    else:
        raise InputError(f"kind: expected 'optimal' or 'worst', got {kind!r}")
    if not 0.0 <= mix <= 1.0:
        raise InputError(f"mix: must lie in [0, 1], got {mix}")
    return mix * base + (1.0 - mix) * uniform_policy(mdp)
