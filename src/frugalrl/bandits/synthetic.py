"""The synthetic linear-Gaussian bandit of §6.6.1 / App. 6.E.1.

θ ~ U([0,1])^{K×d}, x ~ N(0, I_d), r ~ N(θx, ε² I_K), uniform behaviour. The thesis
writes N(θx, ε I_K); the authors' code adds ``ε · randn`` (ε is the standard
deviation), which is what we do. The optimal policy is argmax_a (θx)_a.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from frugalrl.bandits.data import BanditDataset, make_dataset, sample_actions
from frugalrl.core.errors import InputError


@dataclass(frozen=True)
class SyntheticConfig:
    """Synthetic problem of §6.6.1 (defaults = the thesis settings)."""

    num_actions: int = 2
    """K, number of actions."""
    context_dim: int = 10
    """d, context dimension."""
    noise: float = 0.1
    """ε, standard deviation of the reward noise."""
    num_train: int = 100
    """N, training rounds."""
    num_test: int = 500
    """Held-out test contexts."""

    def validate(self) -> None:
        """Raise InputError naming the bad field."""
        if self.num_actions < 2:
            raise InputError(f"num_actions: needs K >= 2, got {self.num_actions}")
        if self.context_dim < 1:
            raise InputError(f"context_dim: must be >= 1, got {self.context_dim}")
        if not np.isfinite(self.noise) or self.noise < 0:
            raise InputError(f"noise: must be finite and >= 0, got {self.noise}")
        if self.num_train < 1:
            raise InputError(f"num_train: must be >= 1, got {self.num_train}")
        if self.num_test < 1:
            raise InputError(f"num_test: must be >= 1, got {self.num_test}")


@dataclass(frozen=True)
class SyntheticProblem:
    """A sampled reward matrix and its train / test data.

    Attributes:
      theta: (K, d) reward matrix.
      train: the logged training dataset (full rewards, expected rewards, behaviour).
      test: a held-out dataset from the same distribution (actions logged too).
    """

    theta: np.ndarray
    train: BanditDataset
    test: BanditDataset


def _split(key: jax.Array) -> tuple[jax.Array, jax.Array]:
    a, b = jax.random.split(key)
    return a, b


def sample_contexts_rewards(
    key: jax.Array, theta: np.ndarray, n: int, noise: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Draw x ~ N(0, I), E[r|x] = θx and r = θx + ε·noise; returns (x, r, θx)."""
    kx, kr = _split(key)
    k, d = theta.shape
    x = jax.random.normal(kx, (n, d), jnp.float32)
    mean = x @ jnp.asarray(theta, jnp.float32).T
    r = mean + noise * jax.random.normal(kr, (n, k), jnp.float32)
    return np.asarray(x), np.asarray(r), np.asarray(mean)


def uniform_dataset(
    key: jax.Array, x: np.ndarray, r: np.ndarray, mean: np.ndarray
) -> BanditDataset:
    """Log actions from the uniform behaviour at contexts ``x`` with reward vectors ``r``."""
    n, k = r.shape
    behaviour = np.full((n, k), 1.0 / k, dtype=np.float32)
    a = sample_actions(key, behaviour)
    return make_dataset(
        x,
        a,
        behaviour[np.arange(n), a],
        full_rewards=r,
        expected_rewards=mean,
        behaviour=behaviour,
    )


def make_synthetic_problem(
    key: jax.Array, config: SyntheticConfig = SyntheticConfig()
) -> SyntheticProblem:
    """Sample θ, a training set of N rounds and a test set (§6.6.1, App. 6.E.1).

    Args:
      key: PRNG key (θ, contexts, rewards and actions all derive from it).
      config: problem sizes and noise.

    Returns:
      The problem.
    """
    config.validate()
    k_theta, k_train, k_test, k_act, k_test_act = jax.random.split(key, 5)
    theta = np.asarray(
        jax.random.uniform(k_theta, (config.num_actions, config.context_dim), jnp.float32)
    )
    train = uniform_dataset(
        k_act, *sample_contexts_rewards(k_train, theta, config.num_train, config.noise)
    )
    test = uniform_dataset(
        k_test_act, *sample_contexts_rewards(k_test, theta, config.num_test, config.noise)
    )
    return SyntheticProblem(theta, train, test)
