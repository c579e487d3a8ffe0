"""Frame-stack envs and their uniform-random window data sets, cached on disk.

The pixel representations (§5.6.2) are trained on windows of uniform-random play rendered
as stacks of the latest frames (:class:`~frugalrl.dyne.PixelStack`). Rendering is the
slow part, so :func:`cached_pixel_windows` collects a data set once and shares it
between processes through a file-locked ``.npz`` (:func:`frugalrl.core.io.arrays_computed_once`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import frugalrl.dyne.pixels  # noqa: F401  (chooses EGL before MuJoCo loads, so envs can render)
from frugalrl.core.io import arrays_computed_once
from frugalrl.dyne.pixels import PixelStack, PixelWindowDataset, collect_pixel_windows

WINDOW_ARRAYS = ("frames", "obs_index", "target_index", "actions", "action_low", "action_high")
"""The arrays of a :class:`~frugalrl.dyne.PixelWindowDataset`, as cached."""


def pixel_env(env_id: str, frame_size: int, frames: int) -> PixelStack:
    """The Gymnasium env ``env_id`` rendered as stacks of ``frames`` frames of
    ``frame_size`` pixels a side (``frugalrl/`` ids included)."""
    import gymnasium

    import frugalrl.envs  # noqa: F401  (registers the frugalrl/ ids)

    env = gymnasium.make(env_id, render_mode="rgb_array")
    return PixelStack(env, size=frame_size, frames=frames)


def cached_pixel_windows(
    folder: str | Path,
    make_env: Callable[[], Any],
    *,
    num_steps: int,
    k: int,
    predict_frames: int,
    seed: int,
) -> PixelWindowDataset:
    """The uniform-random windows saved in ``folder``, or collected there first.

    Callers take turns through a file lock, so each data set is collected once.

    Args:
      folder: the data set's cache folder (created if missing; holds ``windows.npz``).
      make_env: builds the frame-stack env to collect on (closed after collection).
      num_steps: uniform-random-policy steps.
      k: actions per window.
      predict_frames: frames of ``t+k`` each window's target holds.
      seed: seeds the policy and the env.

    Returns:
      The :class:`~frugalrl.dyne.PixelWindowDataset`.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)

    def collect() -> dict[str, np.ndarray]:
        env = make_env()
        try:
            data = collect_pixel_windows(
                env, num_steps=num_steps, k=k, predict_frames=predict_frames, seed=seed
            )
        finally:
            env.close()
        return {name: getattr(data, name) for name in WINDOW_ARRAYS}

    return PixelWindowDataset(**arrays_computed_once(folder / "windows.npz", collect))
