"""Overparameterised bandit learners of §6.2.3, trained as one vmapped program.

A learner is a frozen :class:`LearnerConfig` plus pure functions of an immutable
:class:`LearnerState`: :func:`init`, :func:`update` (one SGD step on a minibatch),
:func:`policy_probs` / :func:`act`. :func:`train` trains a population (datasets, action
resamplings, seeds) of the same model as ``jax.vmap`` over a ``lax.scan`` of epochs of
a ``lax.scan`` of minibatch steps, jitted once.

Objectives (``LearnerConfig.objective``):
  ``"full"``  full feedback, eq. 6.1-6.2 (softmax policy);
  ``"ips"``   policy-based IPS, eq. 6.3-6.4, optional constant ``baseline``;
  ``"dm"``    value-based direct method, eq. 6.5-6.6 (Q network, greedy policy);
  ``"dr"``    doubly robust policy optimisation, eq. 6.36 (softmax policy on a fixed
              reward model ``q_hat``; see :func:`train_dr` for the two-stage fit with or
              without cross-fitting).

Defaults follow App. 6.E.1: MLP 1×512 ReLU, SGD momentum 0.9, lr 0.01, batch 10, weight
decay 1e-4, 1000 epochs, lr ÷10 after 200 epochs. Like the authors' code we clip the
gradient norm at 10 (``grad_clip``; the thesis text mentions clipping only for CIFAR).
Each epoch is a fresh random permutation; ``N mod batch`` examples are left out per
epoch (none for N=100, batch 10).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from frugalrl.bandits import objectives as obj
from frugalrl.core.errors import InputError
from frugalrl.core.networks import ACTIVATIONS, MLPParams, mlp_apply, mlp_init

OBJECTIVES = ("full", "ips", "dm", "dr")


@dataclass(frozen=True)
class LearnerConfig:
    """A bandit learner and its optimiser (App. 6.E.1 defaults)."""

    objective: str = "dm"
    """One of ``"full"``, ``"ips"``, ``"dm"``, ``"dr"`` (§6.2.3)."""
    baseline: float = 0.0
    """Constant baseline b of the IPS objective (r - b)/p · π(a|x) (§6.6.2: -0.1 / 0.1)."""
    hidden: tuple[int, ...] = (512,)
    """Hidden widths of the MLP (App. 6.E.1: one layer of 512)."""
    activation: str = "relu"
    """Hidden activation."""
    learning_rate: float = 0.01
    """Initial SGD learning rate."""
    momentum: float = 0.9
    """SGD momentum."""
    weight_decay: float = 1e-4
    """L2 weight decay added to the gradient (PyTorch SGD convention)."""
    batch_size: int = 10
    """Minibatch size (capped at N)."""
    epochs: int = 1000
    """Training epochs."""
    lr_decay_epochs: tuple[int, ...] = (200,)
    """Epochs after which the learning rate is multiplied by ``lr_decay_factor``."""
    lr_decay_factor: float = 0.1
    """Learning-rate multiplier at each decay epoch."""
    grad_clip: float | None = 10.0
    """Global gradient-norm clip (authors' code); None disables."""
    curve_points: int = 10
    """Learning-curve points recorded (evenly spaced; must divide ``epochs``)."""
    init: str = "torch"
    """Initialisation: ``"torch"`` (PyTorch ``nn.Linear`` default, U(±1/√fan_in) for weights
    and biases, as in the authors' code) or ``"lecun"`` (``core.networks.mlp_init``)."""

    def validate(self) -> None:
        """Raise InputError naming the bad field."""
        if self.objective not in OBJECTIVES:
            raise InputError(f"objective: expected one of {OBJECTIVES}, got {self.objective!r}")
        if self.activation not in ACTIVATIONS:
            raise InputError(f"activation: unknown {self.activation!r}")
        if any(h < 1 for h in self.hidden):
            raise InputError(f"hidden: widths must be >= 1, got {self.hidden}")
        if self.batch_size < 1:
            raise InputError(f"batch_size: must be >= 1, got {self.batch_size}")
        if self.epochs < 1:
            raise InputError(f"epochs: must be >= 1, got {self.epochs}")
        if self.curve_points < 1 or self.epochs % self.curve_points:
            raise InputError(
                f"curve_points: must be >= 1 and divide epochs={self.epochs}, "
                f"got {self.curve_points}"
            )
        if self.init not in ("torch", "lecun"):
            raise InputError(f"init: expected 'torch' or 'lecun', got {self.init!r}")
        if not self.learning_rate > 0:
            raise InputError(f"learning_rate: must be > 0, got {self.learning_rate}")

    @property
    def is_value_based(self) -> bool:
        """True for the Q-learning (direct method) learner."""
        return self.objective == "dm"


class LearnerState(NamedTuple):
    """Immutable learner state: network parameters, optimiser state, step count."""

    params: MLPParams
    opt_state: optax.OptState
    step: jax.Array


class TrainResult(NamedTuple):
    """A trained population (leading axis = member).

    Attributes:
      params: stacked network parameters.
      curves: metric -> (S, P) learning curves: ``train_objective`` (V̂ of the training
        objective for policy learners, squared error for ``dm``), ``train_value``
        (in-sample value eq. 6.7), ``test_value`` (V(π) on the test contexts),
        ``test_optimal`` (V(π*) on the test contexts).
      curve_epochs: (P,) epoch at which each curve point was recorded.
    """

    params: MLPParams
    curves: dict[str, np.ndarray]
    curve_epochs: np.ndarray


def _steps_per_epoch(n: int, config: LearnerConfig) -> tuple[int, int]:
    batch = min(config.batch_size, n)
    return batch, n // batch


def make_optimizer(config: LearnerConfig, steps_per_epoch: int) -> optax.GradientTransformation:
    """SGD + momentum, weight decay and the step learning-rate schedule of App. 6.E."""
    schedule = optax.piecewise_constant_schedule(
        config.learning_rate,
        {int(e) * steps_per_epoch: config.lr_decay_factor for e in config.lr_decay_epochs},
    )
    parts = []
    if config.grad_clip is not None:
        parts.append(optax.clip_by_global_norm(config.grad_clip))
    parts += [
        optax.add_decayed_weights(config.weight_decay),
        optax.sgd(schedule, momentum=config.momentum),
    ]
    return optax.chain(*parts)


def _torch_init(key: jax.Array, sizes: tuple[int, ...]) -> MLPParams:
    """PyTorch ``nn.Linear`` default init: weights and biases U(-1/√fan_in, 1/√fan_in)."""
    params: MLPParams = []
    for k, d_in, d_out in zip(
        jax.random.split(key, len(sizes) - 1), sizes[:-1], sizes[1:], strict=True
    ):
        kw, kb = jax.random.split(k)
        bound = 1.0 / np.sqrt(d_in)
        params.append(
            {
                "w": jax.random.uniform(kw, (d_in, d_out), jnp.float32, -bound, bound),
                "b": jax.random.uniform(kb, (d_out,), jnp.float32, -bound, bound),
            }
        )
    return params


def init(
    key: jax.Array,
    config: LearnerConfig,
    context_dim: int,
    num_actions: int,
    steps_per_epoch: int = 1,
) -> LearnerState:
    """Initialise the network (LeCun normal) and the optimiser state."""
    sizes = (context_dim, *config.hidden, num_actions)
    if config.init == "lecun":
        params = mlp_init(key, sizes)
    else:
        params = _torch_init(key, sizes)
    opt_state = make_optimizer(config, steps_per_epoch).init(params)
    return LearnerState(params, opt_state, jnp.zeros((), jnp.int32))


def _outputs(params: MLPParams, x: jax.Array, config: LearnerConfig) -> jax.Array:
    return mlp_apply(params, x, config.activation)


def loss_fn(params: MLPParams, batch: Mapping[str, jax.Array], config: LearnerConfig) -> jax.Array:
    """The learner's training loss on a minibatch (keys: x, a, r, p, r_full, q_hat)."""
    out = _outputs(params, batch["x"], config)
    if config.objective == "dm":
        return obj.dm_loss(out, batch["a"], batch["r"])
    logp = jax.nn.log_softmax(out, axis=-1)
    if config.objective == "full":
        return obj.full_feedback_loss(logp, batch["r_full"])
    if config.objective == "ips":
        return obj.ips_loss(logp, batch["a"], batch["r"], batch["p"], config.baseline)
    return obj.dr_loss(logp, batch["a"], batch["r"], batch["p"], batch["q_hat"])


def update(
    state: LearnerState, batch: Mapping[str, jax.Array], config: LearnerConfig, steps_per_epoch: int
) -> tuple[LearnerState, dict[str, jax.Array]]:
    """One SGD step; returns the new state and ``{"loss": ...}``."""
    loss, grads = jax.value_and_grad(loss_fn)(state.params, batch, config)
    updates, opt_state = make_optimizer(config, steps_per_epoch).update(
        grads, state.opt_state, state.params
    )
    params = optax.apply_updates(state.params, updates)
    return LearnerState(params, opt_state, state.step + 1), {"loss": loss}


def q_values(params: MLPParams, x: jax.Array, config: LearnerConfig) -> jax.Array:
    """Raw network outputs (Q(x, ·) for the ``dm`` learner)."""
    return _outputs(params, x, config)


def policy_probs(params: MLPParams, x: jax.Array, config: LearnerConfig) -> jax.Array:
    """π(·|x): softmax for policy learners, greedy one-hot argmax Q for ``dm`` (eq. 6.6)."""
    out = _outputs(params, x, config)
    if config.is_value_based:
        return jax.nn.one_hot(jnp.argmax(out, axis=-1), out.shape[-1], dtype=out.dtype)
    return jax.nn.softmax(out, axis=-1)


def act(
    params: MLPParams,
    x: jax.Array,
    key: jax.Array,
    config: LearnerConfig,
    deterministic: bool = False,
) -> jax.Array:
    """Sample (or, if ``deterministic``, take the mode of) an action from π(·|x)."""
    probs = policy_probs(params, x, config)
    if deterministic:
        return jnp.argmax(probs, axis=-1)
    return jax.random.categorical(key, jnp.log(jnp.maximum(probs, 1e-30)), axis=-1)


def _metrics(
    params: MLPParams, data: Mapping[str, jax.Array], test: Mapping[str, jax.Array], config
):
    train_obj = loss_fn(params, data, config)
    if not config.is_value_based:
        train_obj = -train_obj
    probs_tr = policy_probs(params, data["x"], config)
    probs_te = policy_probs(params, test["x"], config)
    return {
        "train_objective": train_obj,
        "train_value": jnp.mean(jnp.sum(probs_tr * data["q_true"], axis=1)),
        "test_value": jnp.mean(jnp.sum(probs_te * test["q_true"], axis=1)),
        "test_optimal": jnp.mean(jnp.max(test["q_true"], axis=1)),
    }


def _train_one(init_key, order_key, data, test, config: LearnerConfig):
    n, d = data["x"].shape
    k = data["q_true"].shape[1]
    batch, steps = _steps_per_epoch(n, config)
    state = init(init_key, config, d, k, steps)
    per_chunk = config.epochs // config.curve_points

    def step(state, ids):
        b = {name: v[ids] for name, v in data.items()}
        return update(state, b, config, steps)[0], None

    def epoch(state, key):
        perm = jax.random.permutation(key, n)[: steps * batch].reshape(steps, batch)
        return jax.lax.scan(step, state, perm)[0], None

    def chunk(state, keys):
        state = jax.lax.scan(epoch, state, keys)[0]
        return state, _metrics(state.params, data, test, config)

    keys = jax.random.split(order_key, config.epochs).reshape(config.curve_points, per_chunk, -1)
    state, curves = jax.lax.scan(chunk, state, keys)
    return state.params, curves


@partial(jax.jit, static_argnames=("config",))
def _train_vmapped(init_keys, order_keys, data, test, config):
    return jax.vmap(_train_one, in_axes=(0, 0, 0, 0, None))(
        init_keys, order_keys, data, test, config
    )


REQUIRED = {
    "full": ("r_full",),
    "ips": ("a", "r", "p"),
    "dm": ("a", "r"),
    "dr": ("a", "r", "p", "q_hat"),
}


def _check_data(
    data: Mapping[str, object], test: Mapping[str, object], config: LearnerConfig
) -> int:
    for name in ("x", "q_true", *REQUIRED[config.objective]):
        if name not in data:
            raise InputError(
                f"data: missing array {name!r} needed by objective {config.objective!r}"
            )
    for name in ("x", "q_true"):
        if name not in test:
            raise InputError(f"test: missing array {name!r}")
    x = np.asarray(data["x"]).shape
    if len(x) != 3 or x[1] == 0:
        raise InputError(f"data: 'x' must have shape (S, N, d) with N >= 1, got {x}")
    s = x[0]
    for name, v in [*data.items(), *test.items()]:
        if np.asarray(v).shape[0] != s:
            raise InputError(
                f"data: {name!r} has leading size {np.asarray(v).shape[0]}, expected S={s}"
            )
    if np.asarray(data["q_true"]).shape[-1] < 2:
        raise InputError("data: 'q_true' needs K >= 2 actions")
    return int(s)


def train(
    keys: jax.Array,
    data: Mapping[str, object],
    config: LearnerConfig,
    test: Mapping[str, object],
    init_keys: jax.Array | None = None,
) -> TrainResult:
    """Train S members of one learner as a single vmapped, jitted program.

    Args:
      keys: (S, 2) PRNG keys, one per member (split into init and minibatch-order keys).
      data: stacked training arrays with leading axis S: ``x`` (S, N, d), ``q_true``
        (S, N, K) expected rewards (for curves), and per objective ``a`` (S, N) actions,
        ``r`` (S, N) logged rewards, ``p`` (S, N) propensities, ``r_full`` (S, N, K)
        reward vectors, ``q_hat`` (S, N, K) reward-model predictions (``dr``).
      config: the learner.
      test: ``x`` (S, M, d) and ``q_true`` (S, M, K) held-out contexts and Q values.
      init_keys: optional (S, 2) keys for the network initialisation (e.g. one shared
        initialisation across action resamplings); default: derived from ``keys``.

    Returns:
      The trained population and its learning curves.
    """
    config.validate()
    s = _check_data(data, test, config)
    keys = jnp.asarray(keys)
    if keys.shape[0] != s:
        raise InputError(f"keys: {keys.shape[0]} keys for S={s} members")
    split = jax.vmap(jax.random.split)(keys)
    ik, ok = split[:, 0], split[:, 1]
    if init_keys is not None:
        ik = jnp.asarray(init_keys)
        if ik.shape[0] != s:
            raise InputError(f"init_keys: {ik.shape[0]} keys for S={s} members")
    needed = ("x", "q_true", *REQUIRED[config.objective])
    d = {
        name: jnp.asarray(data[name], jnp.int32 if name == "a" else jnp.float32) for name in needed
    }
    t = {name: jnp.asarray(test[name], jnp.float32) for name in ("x", "q_true")}
    params, curves = _train_vmapped(ik, ok, d, t, config)
    per_chunk = config.epochs // config.curve_points
    epochs = np.arange(1, config.curve_points + 1) * per_chunk
    return TrainResult(params, {k: np.asarray(v) for k, v in curves.items()}, epochs)


def population_probs(params: MLPParams, x: object, config: LearnerConfig) -> np.ndarray:
    """π(·|x) for every member: x is (S, M, d) or shared (M, d); returns (S, M, K)."""
    xa = jnp.asarray(x, jnp.float32)
    axis = 0 if xa.ndim == 3 else None
    return np.asarray(jax.vmap(policy_probs, in_axes=(0, axis, None))(params, xa, config))


def population_q(params: MLPParams, x: object, config: LearnerConfig) -> np.ndarray:
    """Network outputs for every member: x is (S, M, d) or shared (M, d); returns (S, M, K)."""
    xa = jnp.asarray(x, jnp.float32)
    axis = 0 if xa.ndim == 3 else None
    return np.asarray(jax.vmap(q_values, in_axes=(0, axis, None))(params, xa, config))


def train_dr(
    keys: jax.Array,
    data: Mapping[str, object],
    config: LearnerConfig,
    test: Mapping[str, object],
    q_config: LearnerConfig | None = None,
    cross_fit: bool = False,
) -> TrainResult:
    """Doubly robust policy optimisation (eq. 6.36): fit q̂ by the direct method, then π.

    Without cross-fitting q̂ is trained on all of S (with an interpolating model this
    makes DR equal to the value-based learner, Lemma 6.11). With two-fold cross-fitting
    q̂ on the first half of S is predicted by a model fit on the second half and vice
    versa.

    Args:
      keys: (S, 2) keys.
      data / test: as :func:`train` (``a``, ``r``, ``p`` required).
      config: the policy learner; its objective is forced to ``"dr"``.
      q_config: the reward-model learner (default: ``config`` with objective ``"dm"``).
      cross_fit: use two-fold cross-fitting.

    Returns:
      The trained DR policies.
    """
    from dataclasses import replace

    pol_cfg = replace(config, objective="dr")
    q_cfg = replace(q_config or config, objective="dm")
    k_q, k_pi = jnp.asarray(jax.vmap(lambda k: jax.random.split(k, 3))(jnp.asarray(keys)))[
        :, :2
    ].transpose(1, 0, 2)
    k_q2 = jax.vmap(lambda k: jax.random.fold_in(k, 1))(k_q)
    x = np.asarray(data["x"])
    n = x.shape[1]
    if not cross_fit:
        q_res = train(k_q, data, q_cfg, test)
        q_hat = population_q(q_res.params, x, q_cfg)
    else:
        if n < 2:
            raise InputError("data: cross-fitting needs N >= 2")
        h = (n + 1) // 2
        halves = [slice(0, h), slice(h, n)]
        q_hat = np.zeros((*x.shape[:2], np.asarray(data["q_true"]).shape[-1]), np.float32)
        for fit, pred, kk in ((halves[1], halves[0], k_q), (halves[0], halves[1], k_q2)):
            part = {name: np.asarray(v)[:, fit] for name, v in data.items()}
            q_res = train(kk, part, q_cfg, test)
            q_hat[:, pred] = population_q(q_res.params, x[:, pred], q_cfg)
    return train(k_pi, {**data, "q_hat": q_hat}, pol_cfg, test)
