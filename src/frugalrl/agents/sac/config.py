"""SAC configuration and presets (Haarnoja et al. 2018, "Soft Actor-Critic Algorithms and
Applications", learned temperature).

``default`` follows Stable-Baselines3 / jaxrl (2x256, lr 3e-4, batch 256, tau 0.005, alpha
starting at 1). ``deep-paper`` is the thesis's task policy (ch. 3), i.e. the pytorch_sac of
Yarats & Kostrikov (2020) as configured by the DEEP code : 2x1024, lr 1e-4 for actor,
critic and temperature, batch 1024, initial alpha 0.1, soft target update (tau 0.005) every 2
updates, log-std squashed by tanh into [-5, 2], 5000 random warm-up steps.
"""

from __future__ import annotations

from dataclasses import dataclass

from frugalrl.agents.common import check_common_config
from frugalrl.core.errors import InputError


@dataclass(frozen=True)
class SACConfig:
    """Hyperparameters of SAC; every field is read by ``sac.init``/``sac.update`` or the loop."""

    gamma: float = 0.99
    """Discount factor."""
    batch_size: int = 256
    """Transitions per gradient step (the loop samples batches of this size)."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity (read by the loop)."""
    warmup_steps: int = 1000
    """Environment steps with uniform random actions before learning starts (read by the loop)."""
    updates_per_step: int = 1
    """Gradient steps per environment step (read by the loop; fused with ``update_many``)."""
    actor_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the policy MLP (outputs mean and log-std)."""
    critic_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of each of the twin Q MLPs on ``[s, a]``."""
    activation: str = "relu"
    """Hidden activation (a key of ``frugalrl.core.networks.ACTIVATIONS``)."""
    actor_lr: float = 3e-4
    """Adam learning rate of the policy."""
    critic_lr: float = 3e-4
    """Adam learning rate of the twin critics."""
    temperature_lr: float = 3e-4
    """Adam learning rate of ``log alpha``."""
    tau: float = 0.005
    """Polyak step of the target critics."""
    target_update_period: int = 1
    """Soft-update the target critics every this many gradient steps (pytorch_sac's
    ``critic_target_update_frequency``)."""
    init_temperature: float = 1.0
    """Initial entropy temperature alpha."""
    learn_temperature: bool = True
    """Learn alpha by minimising ``J(alpha)`` (eq. 18); ``False`` keeps it fixed."""
    target_entropy: float | None = None
    """Entropy target; ``None`` means ``-action_dim`` (the paper's heuristic)."""
    log_std_min: float = -20.0
    """Smallest policy log-std."""
    log_std_max: float = 2.0
    """Largest policy log-std."""
    log_std_mode: str = "clip"
    """How the raw log-std is bounded: ``"clip"`` (SB3/jaxrl) or ``"tanh"`` (pytorch_sac)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.tau <= 1.0:
            raise InputError(f"config.tau: must be in (0, 1], got {self.tau!r}")
        if not isinstance(self.target_update_period, int) or self.target_update_period < 1:
            raise InputError(
                f"config.target_update_period: must be a positive integer, got "
                f"{self.target_update_period!r}"
            )
        if not self.init_temperature > 0:
            raise InputError(
                f"config.init_temperature: must be positive, got {self.init_temperature!r}"
            )
        if not self.log_std_min < self.log_std_max:
            raise InputError(
                f"config.log_std_min/log_std_max: need min < max, got "
                f"{self.log_std_min!r}, {self.log_std_max!r}"
            )
        if self.log_std_mode not in ("clip", "tanh"):
            raise InputError(
                f"config.log_std_mode: must be 'clip' or 'tanh', got {self.log_std_mode!r}"
            )
        check_common_config(self)


SAC_PRESETS: dict[str, SACConfig] = {
    "default": SACConfig(),
    "deep-paper": SACConfig(
        batch_size=1024,
        warmup_steps=5000,
        actor_hidden=(1024, 1024),
        critic_hidden=(1024, 1024),
        actor_lr=1e-4,
        critic_lr=1e-4,
        temperature_lr=1e-4,
        tau=0.005,
        target_update_period=2,
        init_temperature=0.1,
        log_std_min=-5.0,
        log_std_max=2.0,
        log_std_mode="tanh",
    ),
}
"""Named SAC configurations: ``default`` (SB3/jaxrl) and ``deep-paper`` (thesis ch. 3)."""
