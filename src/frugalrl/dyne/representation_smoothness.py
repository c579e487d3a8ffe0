"""Value smoothness of one representation of states, all measures at once (thesis Fig 5.4).

:func:`smoothness_measures` gathers what §5.5.2's comparison reports for a representation:
the k-NN value-variance ratio (:func:`~frugalrl.dyne.knn_value_variance`) on z-scores and
on raw features, the same ratio for a second value estimate, and the dimension;
:func:`compare_representations` does so for several representations of the same states
and adds their t-SNE maps (:func:`~frugalrl.dyne.tsne_2d`) for the picture.
:func:`frame_pixels` turns frame stacks into the "pixels" representation.
"""

from __future__ import annotations

import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.dyne.value_smoothness import knn_value_variance, standardise, tsne_2d


def frame_pixels(frames: np.ndarray) -> np.ndarray:
    """The current RGB frame of each ``(N, H, W, 3F)`` uint8 frame stack, flattened to
    ``(N, H * W * 3)`` float32 in ``[0, 1]`` (Fig 5.4's pixel representation).

    Raises:
      InputError: ``frames`` not 4-D with a multiple of 3 channels.
    """
    if frames.ndim != 4 or frames.shape[-1] % 3:
        raise InputError(f"frames: must be (N, H, W, 3F), got shape {frames.shape}")
    return frames[..., -3:].reshape(len(frames), -1).astype(np.float32) / 255.0


def smoothness_measures(
    x: np.ndarray, values: np.ndarray, other_values: np.ndarray, knn: int
) -> dict[str, float]:
    """How smooth two value estimates are in the representation ``x`` of N states.

    Args:
      x: ``(N, D)`` the representation.
      values: ``(N,)`` the values the comparison is about.
      other_values: ``(N,)`` a second estimate of them, reported beside.
      knn: neighbours per state.

    Returns:
      ``knn_var_ratio`` (z-scored features), ``knn_var_ratio_unscaled`` (raw features),
      ``knn_var_ratio_other_value`` (z-scored, ``other_values``) and ``dims`` (``D``).
    """
    return {
        "knn_var_ratio": knn_value_variance(x, values, knn),
        "knn_var_ratio_unscaled": knn_value_variance(x, values, knn, scale=False),
        "knn_var_ratio_other_value": knn_value_variance(x, other_values, knn),
        "dims": float(x.shape[1]),
    }


def compare_representations(
    reps: dict[str, np.ndarray],
    values: np.ndarray,
    other_values: np.ndarray,
    knn: int,
    *,
    tsne_points: int,
    tsne_iterations: int,
    seed: int,
) -> dict[str, float | np.ndarray]:
    """:func:`smoothness_measures` and a t-SNE map of each representation of N states.

    Args:
      reps: name -> ``(N, D_name)`` representation of the same N states.
      values: ``(N,)`` the values the comparison is about.
      other_values: ``(N,)`` a second estimate, reported beside.
      knn: neighbours per state.
      tsne_points: states mapped by t-SNE (a random subset, in index order, when N is
        larger); the measures use every state.
      tsne_iterations: t-SNE optimisation steps.
      seed: seed of the subset (``seed + 99``) and of t-SNE.

    Returns:
      ``tsne_value`` (the subset's values), then per representation ``<measure>_<name>``
      for each :func:`smoothness_measures` entry and ``tsne_<name>_x``, ``tsne_<name>_y``
      (t-SNE of the subset's z-scores).

    Raises:
      InputError: ``tsne_points`` below 2.
    """
    if tsne_points < 2:
        raise InputError(f"tsne_points: must be >= 2, got {tsne_points}")
    n = len(values)
    rng = np.random.default_rng(seed + 99)
    sub = np.sort(rng.permutation(n)[:tsne_points])
    out: dict[str, float | np.ndarray] = {"tsne_value": values[sub]}
    for name, x in reps.items():
        for measure, value in smoothness_measures(x, values, other_values, knn).items():
            out[f"{measure}_{name}"] = value
        xy = tsne_2d(standardise(x[sub]), seed, tsne_iterations)
        out[f"tsne_{name}_x"], out[f"tsne_{name}_y"] = xy[:, 0], xy[:, 1]
    return out
