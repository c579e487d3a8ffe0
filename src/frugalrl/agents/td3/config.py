"""TD3 configuration and presets (Fujimoto, van Hoof & Meger 2018, "Addressing Function
Approximation Error in Actor-Critic Methods").

``default`` follows the authors' current code (github.com/sfujim/TD3, ``TD3.py``/``main.py``):
2x256 actor and critics, Adam 3e-4, batch 256, tau 0.005, policy delay 2, target noise 0.2
clipped at 0.5, exploration noise 0.1, 25k random start steps. ``paper`` is the 2018 paper's
Table 3 setting: 400-300 networks, Adam 1e-3, batch 100, 10k start steps. Actions are in
``[-1, 1]`` (max_action = 1), so the noise scales are used as given.
"""

from __future__ import annotations

from dataclasses import dataclass

from frugalrl.agents.common import check_common_config
from frugalrl.core.errors import InputError


@dataclass(frozen=True)
class TD3Config:
    """Hyperparameters of TD3."""

    gamma: float = 0.99
    """Discount factor."""
    batch_size: int = 256
    """Transitions per gradient step."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity (read by the loop)."""
    warmup_steps: int = 25_000
    """Environment steps with uniform random actions before learning (``start_timesteps``)."""
    updates_per_step: int = 1
    """Gradient steps per environment step (read by the loop)."""
    actor_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the deterministic policy (tanh output)."""
    critic_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of each twin Q MLP on ``[s, a]``."""
    activation: str = "relu"
    """Hidden activation."""
    actor_lr: float = 3e-4
    """Adam learning rate of the policy."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critics."""
    tau: float = 0.005
    """Polyak step of the target actor and critics."""
    policy_delay: int = 2
    """Actor and target updates happen every this many critic updates (``policy_freq``)."""
    target_noise: float = 0.2
    """Std of the Gaussian target-policy smoothing noise (``policy_noise``)."""
    target_noise_clip: float = 0.5
    """Smoothing noise is clipped to ``[-c, c]`` (``noise_clip``)."""
    exploration_noise: float = 0.1
    """Std of the Gaussian noise added to behaviour actions (``expl_noise``)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.tau <= 1.0:
            raise InputError(f"config.tau: must be in (0, 1], got {self.tau!r}")
        if not isinstance(self.policy_delay, int) or self.policy_delay < 1:
            raise InputError(
                f"config.policy_delay: must be a positive integer, got {self.policy_delay!r}"
            )
        for name in ("target_noise", "target_noise_clip", "exploration_noise"):
            if not getattr(self, name) >= 0:
                raise InputError(f"config.{name}: must be >= 0, got {getattr(self, name)!r}")
        check_common_config(self)


TD3_PRESETS: dict[str, TD3Config] = {
    "default": TD3Config(),
    "paper": TD3Config(
        batch_size=100,
        warmup_steps=10_000,
        actor_hidden=(400, 300),
        critic_hidden=(400, 300),
        actor_lr=1e-3,
        critic_lr=1e-3,
    ),
}
"""Named TD3 configurations: ``default`` (authors' current code) and ``paper`` (2018 paper)."""
