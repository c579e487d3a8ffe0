"""Pixel observations for DynE: a stack of the latest 64x64 frames (thesis §5.6.2, App. 5.A.1).

:class:`PixelStack` replaces an env's observation by its rendered frames. App. 5.A.1 stacks
the current frame with the three most recent ones (``12x64x64`` in the authors' channel-first
layout). Here the layout is channel-last, the convention of JAX convolutions:

    obs.shape == (size, size, 3 * frames), dtype uint8
    obs[..., 3*i : 3*i+3]  is the RGB frame of time  t - (frames - 1) + i

so the oldest frame comes first and the current frame is ``obs[..., -3:]``. After a reset
every slot holds the first frame. The env's own low-dimensional observation is kept in
``info["state"]``.

Frames come from the env's ``rgb_array`` renderer. A frame of another size is resized to
``size x size`` (box averaging when the sizes divide evenly, which is how the thesis's
256x256 renders become 64x64; bilinear otherwise). MuJoCo envs need a headless OpenGL
backend: on headless Linux with an EGL library, importing this module sets
``MUJOCO_GL=egl`` when it is unset and MuJoCo is not yet imported; a renderer that cannot
start raises a ``RuntimeError`` saying how to enable EGL or OSMesa.
"""

from __future__ import annotations

import ctypes
import os
import sys
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from frugalrl.core.errors import InputError


def _default_headless_gl() -> None:
    """On headless Linux with an EGL library, default ``MUJOCO_GL`` to ``egl``.

    Only when MuJoCo is not imported yet (it reads the variable once, on import), the
    variable is unset and no display is available; elsewhere the user's choice stands.
    """
    if "mujoco" in sys.modules or "MUJOCO_GL" in os.environ or os.environ.get("DISPLAY"):
        return
    if not sys.platform.startswith("linux"):
        return
    try:
        ctypes.CDLL("libEGL.so.1")
    except OSError:
        return
    os.environ["MUJOCO_GL"] = "egl"


_default_headless_gl()

GL_HINT = (
    "rendering needs a headless OpenGL backend: set MUJOCO_GL=egl (or MUJOCO_GL=osmesa, "
    "with the OSMesa library installed) in the environment before mujoco is imported"
)
"""The advice given when an env's renderer cannot start."""


def resize_frame(frame: np.ndarray, size: int) -> np.ndarray:
    """Resize one ``(H, W, 3)`` uint8 frame to ``(size, size, 3)``.

    Box averaging when ``H`` and ``W`` are multiples of ``size``, bilinear interpolation
    (pixel centres aligned) otherwise; the identity when the frame already has the size.
    """
    h, w = frame.shape[:2]
    if (h, w) == (size, size):
        return frame
    if h % size == 0 and w % size == 0:
        fh, fw = h // size, w // size
        blocks = frame.reshape(size, fh, size, fw, -1).astype(np.float32)
        out = blocks.mean(axis=(1, 3))
    else:
        ys = (np.arange(size) + 0.5) * h / size - 0.5
        xs = (np.arange(size) + 0.5) * w / size - 0.5
        ys, xs = np.clip(ys, 0, h - 1), np.clip(xs, 0, w - 1)
        y0, x0 = np.floor(ys).astype(int), np.floor(xs).astype(int)
        y1, x1 = np.minimum(y0 + 1, h - 1), np.minimum(x0 + 1, w - 1)
        wy, wx = (ys - y0)[:, None, None], (xs - x0)[None, :, None]
        f = frame.astype(np.float32)
        top = f[y0][:, x0] * (1 - wx) + f[y0][:, x1] * wx
        bottom = f[y1][:, x0] * (1 - wx) + f[y1][:, x1] * wx
        out = top * (1 - wy) + bottom * wy
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


class PixelStack(gymnasium.Wrapper):  # type: ignore[type-arg]
    """Observations = the latest ``frames`` rendered RGB frames, stacked on the channel axis.

    Args:
      env: an env created with ``render_mode="rgb_array"``.
      size: side of the square frames in pixels (>= 8; the thesis uses 64).
      frames: how many frames to stack (>= 1; the thesis uses 4).

    The observation space is ``Box(0, 255, (size, size, 3 * frames), uint8)``, oldest frame
    first (see the module docstring). ``info["state"]`` holds the wrapped env's observation.
    """

    def __init__(
        self,
        env: gymnasium.Env,  # type: ignore[type-arg]
        size: int = 64,
        frames: int = 4,
    ) -> None:
        if not isinstance(env, gymnasium.Env):
            raise InputError(f"env: expected a gymnasium.Env, got {type(env).__name__}")
        for name, value, low in (("size", size, 8), ("frames", frames, 1)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
                raise InputError(f"{name}: must be an integer >= {low}, got {value!r}")
        if env.render_mode != "rgb_array":
            raise InputError(
                "env: PixelStack needs an env made with render_mode='rgb_array', "
                f"got render_mode={env.render_mode!r}"
            )
        super().__init__(env)
        self.size = int(size)
        self.frames = int(frames)
        self.observation_space = spaces.Box(
            0, 255, shape=(self.size, self.size, 3 * self.frames), dtype=np.uint8
        )
        self._stack: np.ndarray | None = None

    def _frame(self) -> np.ndarray:
        try:
            raw = self.env.render()
        except Exception as err:  # the GL backends raise several unrelated types
            raise RuntimeError(f"PixelStack: the env's renderer failed ({err}); {GL_HINT}") from err
        if raw is None:
            raise InputError("env: render() returned None; create it with render_mode='rgb_array'")
        frame = np.asarray(raw)
        if frame.ndim != 3 or frame.shape[2] not in (3, 4) or frame.shape[0] < 1:
            raise InputError(f"env: render() must give (H, W, 3) frames, got {frame.shape}")
        frame = frame[..., :3]
        if frame.dtype != np.uint8:
            frame = np.clip(np.rint(frame), 0, 255).astype(np.uint8)
        return resize_frame(frame, self.size)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the env; every slot of the stack holds the first frame."""
        state, info = self.env.reset(seed=seed, options=options)
        first = self._frame()
        self._stack = np.concatenate([first] * self.frames, axis=-1)
        return self._stack.copy(), {**info, "state": state}

    def step(self, action: Any) -> tuple[np.ndarray, Any, bool, bool, dict[str, Any]]:
        """Step the env and push its new frame; the oldest frame drops out."""
        if self._stack is None:
            raise InputError("env: call reset() before step()")
        state, reward, terminated, truncated, info = self.env.step(action)
        frame = self._frame()
        self._stack = np.concatenate([self._stack[..., 3:], frame], axis=-1)
        return self._stack.copy(), reward, terminated, truncated, {**info, "state": state}


def split_frames(obs: np.ndarray) -> np.ndarray:
    """``(..., H, W, 3F)`` stacked frames -> ``(..., F, H, W, 3)``, oldest first."""
    x = np.asarray(obs)
    if x.ndim < 3 or x.shape[-1] % 3 != 0:
        raise InputError(f"obs: expected (..., H, W, 3*frames), got {x.shape}")
    f = x.shape[-1] // 3
    x = x.reshape(*x.shape[:-1], f, 3)
    return np.moveaxis(x, -2, -4)


class PixelWindowDataset:
    """k-step windows of pixel observations, stored as single frames plus indices.

    Window ``n`` is the stacked observation ``frames[obs_index[n]]`` (oldest first), the raw
    actions ``actions[n]`` (``a_t..a_{t+k-1}``) and the prediction target
    ``frames[target_index[n]]``: the ``P`` latest frames of the stack at ``t+k`` (App. 5.B
    predicts the two latest, ``t+k-1`` and ``t+k``). Frames are kept once, so 100K steps
    of 64x64 RGB take ~1.2 GB rather than ~7 GB of materialised stacks.

    Attributes:
      frames: ``(M, H, W, 3)`` uint8.
      obs_index: ``(N, F)`` int32 indices into ``frames``.
      target_index: ``(N, P)`` int32 indices into ``frames``.
      actions: ``(N, k, |A|)`` float32 in the action space's units.
      action_low, action_high: ``(|A|,)`` bounds of one raw action.
    """

    def __init__(
        self,
        frames: np.ndarray,
        obs_index: np.ndarray,
        target_index: np.ndarray,
        actions: np.ndarray,
        action_low: np.ndarray,
        action_high: np.ndarray,
    ) -> None:
        frames = np.asarray(frames)
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
            raise InputError(
                f"frames: expected (M, H, W, 3) uint8, got {frames.shape} {frames.dtype}"
            )
        if frames.shape[1] != frames.shape[2]:
            raise InputError(f"frames: must be square, got {frames.shape[1:3]}")
        obs_index = np.asarray(obs_index, np.int32)
        target_index = np.asarray(target_index, np.int32)
        actions = np.asarray(actions, np.float32)
        n = obs_index.shape[0] if obs_index.ndim == 2 else -1
        if n < 1:
            raise InputError(f"obs_index: expected (N >= 1, F), got {obs_index.shape}")
        if target_index.ndim != 2 or target_index.shape[0] != n:
            raise InputError(f"target_index: expected ({n}, P), got {target_index.shape}")
        if actions.ndim != 3 or actions.shape[0] != n:
            raise InputError(f"actions: expected ({n}, k, |A|), got {actions.shape}")
        if not np.all(np.isfinite(actions)):
            raise InputError("actions: contains NaN or inf")
        for name, idx in (("obs_index", obs_index), ("target_index", target_index)):
            if idx.min() < 0 or idx.max() >= frames.shape[0]:
                raise InputError(f"{name}: indices must lie in [0, {frames.shape[0]})")
        low = np.asarray(action_low, np.float32).reshape(-1)
        high = np.asarray(action_high, np.float32).reshape(-1)
        if low.shape != (actions.shape[2],) or high.shape != low.shape or not np.all(high > low):
            raise InputError("action_low, action_high: must be (|A|,) with high > low")
        self.frames, self.obs_index, self.target_index = frames, obs_index, target_index
        self.actions, self.action_low, self.action_high = actions, low, high

    @classmethod
    def from_arrays(
        cls,
        obs: np.ndarray,
        actions: np.ndarray,
        targets: np.ndarray,
        action_low: np.ndarray,
        action_high: np.ndarray,
    ) -> PixelWindowDataset:
        """Build from materialised arrays ``obs (N, H, W, 3F)`` and ``targets (N, H, W, 3P)``."""
        o, t = split_frames(obs), split_frames(targets)
        if o.shape[0] != t.shape[0] or o.shape[2:] != t.shape[2:]:
            raise InputError(
                f"targets: shape {np.shape(targets)} does not match obs {np.shape(obs)}"
            )
        n, f, p = o.shape[0], o.shape[1], t.shape[1]
        frames = np.concatenate([o.reshape(-1, *o.shape[2:]), t.reshape(-1, *t.shape[2:])])
        obs_index = np.arange(n * f).reshape(n, f)
        target_index = n * f + np.arange(n * p).reshape(n, p)
        return cls(frames, obs_index, target_index, actions, action_low, action_high)

    @property
    def k(self) -> int:
        """Window length."""
        return int(self.actions.shape[1])

    @property
    def size(self) -> int:
        """Frame side in pixels."""
        return int(self.frames.shape[1])

    @property
    def stack(self) -> int:
        """Frames per observation F."""
        return int(self.obs_index.shape[1])

    @property
    def predict_frames(self) -> int:
        """Frames per target P."""
        return int(self.target_index.shape[1])

    @property
    def action_dim(self) -> int:
        """|A|."""
        return int(self.actions.shape[2])

    def __len__(self) -> int:
        return int(self.obs_index.shape[0])

    def obs(self, idx: Any = slice(None)) -> np.ndarray:
        """Stacked observations ``(B, H, W, 3F)`` of the windows ``idx``."""
        return _gather_stack(self.frames, self.obs_index[idx])

    def targets(self, idx: Any = slice(None)) -> np.ndarray:
        """Targets ``(B, H, W, 3P)`` of the windows ``idx``."""
        return _gather_stack(self.frames, self.target_index[idx])


def _gather_stack(frames: np.ndarray, index: np.ndarray) -> np.ndarray:
    x = frames[index]  # (B, F, H, W, 3)
    x = np.moveaxis(x, 1, 3)  # (B, H, W, F, 3)
    return x.reshape(*x.shape[:3], -1)


def collect_pixel_windows(
    env: PixelStack,
    *,
    num_steps: int,
    k: int = 4,
    predict_frames: int = 2,
    seed: int = 0,
) -> PixelWindowDataset:
    """Roll a uniform random policy through a :class:`PixelStack` and cut k-step windows.

    Args:
      env: a :class:`PixelStack` (any wrappers inside it) with a bounded 1-D Box action space.
      num_steps: environment steps in total (episodes reset as they end).
      k: window length (>= 1).
      predict_frames: frames per target P (1 <= P <= the stack size; App. 5.B: 2).
      seed: seeds the resets and the policy.

    Returns:
      Every window ``(stack_t, a_t..a_{t+k-1}, latest P frames of stack_{t+k})`` that fits
      inside an episode.
    """
    from frugalrl.dyne.collect import box_action_space, check_k

    if not isinstance(env, PixelStack):
        raise InputError(f"env: expected a PixelStack, got {type(env).__name__}")
    k = check_k(k)
    if isinstance(predict_frames, bool) or not 1 <= int(predict_frames) <= env.frames:
        raise InputError(f"predict_frames: must be in [1, {env.frames}], got {predict_frames!r}")
    if int(num_steps) != num_steps or num_steps < k:
        raise InputError(f"num_steps: must be an integer >= k={k}, got {num_steps!r}")
    space = box_action_space(env)
    rng = np.random.default_rng(seed)
    low, high = np.asarray(space.low, np.float32), np.asarray(space.high, np.float32)
    f, p = env.frames, int(predict_frames)
    frames: list[np.ndarray] = []
    obs_idx, tgt_idx, acts = [], [], []
    taken, episode = 0, 0
    while taken < num_steps:
        obs, _ = env.reset(seed=int(seed) * 100003 + episode)
        episode += 1
        base = len(frames)
        frames.append(obs[..., -3:])
        actions = []
        done = False
        while not done and taken < num_steps:
            a = rng.uniform(low, high).astype(np.float32)
            obs, _, terminated, truncated, _ = env.step(a)
            frames.append(obs[..., -3:])
            actions.append(a)
            taken += 1
            done = bool(terminated or truncated)
        t_len = len(actions)
        if t_len < k:
            continue
        ts = np.arange(t_len - k + 1)
        obs_idx.append(base + np.maximum(ts[:, None] - np.arange(f - 1, -1, -1)[None, :], 0))
        tgt_idx.append(base + np.maximum(ts[:, None] + k - np.arange(p - 1, -1, -1)[None, :], 0))
        ac = np.stack(actions)
        acts.append(ac[ts[:, None] + np.arange(k)[None, :]])
    if not obs_idx:
        raise InputError(f"num_steps: no episode was at least k={k} steps long")
    return PixelWindowDataset(
        np.stack(frames),
        np.concatenate(obs_idx),
        np.concatenate(tgt_idx),
        np.concatenate(acts),
        low,
        high,
    )
