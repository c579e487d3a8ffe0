"""Pixel TD3 on the one online loop: uint8 frames in its own replay, exact resume."""

from __future__ import annotations

from dataclasses import replace

import gymnasium
import numpy as np

from frugalrl.agents.td3.config import TD3_PRESETS
from frugalrl.dyne.pixel_td3 import PixelEncoderConfig, pixel_learner, train_td3_env
from frugalrl.loop import TIMING_KEYS, ReplayOwner, load_checkpoint
from frugalrl.loop.online import OnlineLoop

CFG = replace(
    TD3_PRESETS["default"],
    warmup_steps=40,
    batch_size=8,
    actor_hidden=(16, 16),
    critic_hidden=(16, 16),
)
ENCODER = PixelEncoderConfig(base_channels=4, hidden=16, feature_dim=8)


class StripeEnv(gymnasium.Env):
    """A bright column at the agent's position on a 16x16 frame; reward -|x|; 20 steps."""

    observation_space = gymnasium.spaces.Box(0, 255, (16, 16, 3), np.uint8)
    action_space = gymnasium.spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.x = 0, float(self.np_random.uniform(-1, 1))
        return self._frame(), {}

    def _frame(self):
        frame = np.zeros((16, 16, 3), np.uint8)
        frame[:, int((self.x + 1) * 7.5)] = 255
        return frame

    def step(self, action):
        self.x = float(np.clip(self.x + 0.2 * float(action[0]), -1, 1))
        self.t += 1
        return self._frame(), -abs(self.x), False, self.t >= 20, {}


RUN = {
    "learner": "pixel-td3",
    "options": None,
    "learner_config": {},
    "seed": 2,
    "env": "stripe",
    "steps": 120,
    "eval_every": 60,
    "eval_episodes": 1,
}


def _loop(root):
    learner = pixel_learner((16, 16, 3), 1, CFG, ENCODER)
    spec = learner.spec(1)
    return OnlineLoop(learner, spec, StripeEnv(), StripeEnv(), dict(RUN), root, 50)


def _reproducible(metrics):
    return {k: v for k, v in metrics.items() if k not in TIMING_KEYS}


def test_pixel_td3_keeps_uint8_frames_and_resumes_exactly_mid_episode(tmp_path):
    reference = _loop(None).run(progress=False, tensorboard=False)
    assert reference["updates"] == 120 - 40 + 1
    interrupted = _loop(tmp_path)
    assert isinstance(interrupted.learner, ReplayOwner)
    interrupted.start_clock(False)
    while interrupted.t < 50:  # the checkpoint at step 50 falls mid-episode
        interrupted.after_step(interrupted.step())
    saved = load_checkpoint(tmp_path / "checkpoint.npz")
    assert saved.meta["t"] == 50 and saved.buffer["obs"].dtype == np.uint8
    resumed = _loop(tmp_path)
    resumed.restore()
    assert _reproducible(resumed.run(progress=False, tensorboard=False)) == _reproducible(reference)


def test_train_td3_env_is_the_loop_without_a_folder():
    learner = pixel_learner((16, 16, 3), 1, CFG, ENCODER)
    _, hist = train_td3_env(
        StripeEnv(), learner, CFG, steps=120, seed=2, eval_env=StripeEnv(), eval_every=60,
        eval_episodes=1,
    )  # fmt: skip
    reference = _loop(None).run(progress=False, tensorboard=False)
    np.testing.assert_array_equal(hist.eval_steps, reference["eval_step"])
    np.testing.assert_array_equal(hist.eval_returns, reference["eval_return"])
    assert len(hist.episode_returns) == 6
