"""DDQN configuration and presets: a Q network on ``[s, one_hot(a)]``, Boltzmann policy,
soft-DoubleDQN targets (thesis ch. 3, App. 3.C and 3.E).

``default`` is a general discrete-control setting (2x256, Adam 1e-3, batch 128, hard target
copy every 100 updates, tau 0.1 Boltzmann temperature as in App. 3.E.3). ``deep-explore`` is
the thesis's exploration Q (App. 3.C, 3.E.2-3.E.3): 2x512, Adam 1e-3, batch 128,
2 updates per env step, target copied every update, targets clipped to ``[0, 1/(1-gamma)]``,
128 warm-up steps.
"""

from __future__ import annotations

from dataclasses import dataclass

from frugalrl.agents.common import check_common_config
from frugalrl.core.errors import InputError


@dataclass(frozen=True)
class DDQNConfig:
    """Hyperparameters of DDQN with Boltzmann exploration and soft-DoubleDQN targets."""

    gamma: float = 0.99
    """Discount factor."""
    batch_size: int = 128
    """Transitions per gradient step."""
    buffer_size: int = 100_000
    """Replay buffer capacity (read by the loop)."""
    warmup_steps: int = 1000
    """Environment steps with uniform random actions before learning (read by the loop)."""
    updates_per_step: int = 1
    """Gradient steps per environment step (read by the loop)."""
    hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the Q MLP on ``[s, one_hot(a)]`` (App. 3.E.2 uses 2x512)."""
    activation: str = "relu"
    """Hidden activation."""
    learning_rate: float = 1e-3
    """Adam learning rate."""
    temperature: float = 0.1
    """Boltzmann behaviour temperature ``tau``: ``pi(a|s) ∝ exp(Q(s,a)/tau)`` (App. 3.E.3)."""
    target_temperature: float = 0.1
    """Temperature of the softmax replacing the max in the soft-DoubleDQN target."""
    target_update_period: int = 100
    """Hard-copy the online Q into the target every this many updates (1 = every update)."""
    target_clip: tuple[float, float] | None = None
    """Clip Bellman targets to ``[lo, hi]`` (App. 3.C value clipping); ``None`` = no clip."""

    def __post_init__(self) -> None:
        for name in ("temperature", "target_temperature"):
            if not getattr(self, name) > 0:
                raise InputError(f"config.{name}: must be positive, got {getattr(self, name)!r}")
        if not isinstance(self.target_update_period, int) or self.target_update_period < 1:
            raise InputError(
                "config.target_update_period: must be a positive integer, got "
                f"{self.target_update_period!r}"
            )
        if self.target_clip is not None and (
            len(self.target_clip) != 2 or not self.target_clip[0] <= self.target_clip[1]
        ):
            raise InputError(
                f"config.target_clip: must be None or (lo, hi) with lo <= hi, got "
                f"{self.target_clip!r}"
            )
        check_common_config(self)


DDQN_PRESETS: dict[str, DDQNConfig] = {
    "default": DDQNConfig(),
    "deep-explore": DDQNConfig(
        batch_size=128,
        warmup_steps=128,
        updates_per_step=2,
        hidden=(512, 512),
        learning_rate=1e-3,
        target_update_period=1,
        target_clip=(0.0, 100.0),
    ),
}
"""Named DDQN configurations: ``default`` and ``deep-explore`` (thesis App. 3.C/3.E)."""
