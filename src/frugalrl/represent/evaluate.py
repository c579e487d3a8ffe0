"""Compare representations on one task with loss-data curves (thesis §4.4-4.5, App. 4.A).

:func:`evaluate_representations` is the one-call entry point: it builds one loss-data curve
per representation under identical conditions (the same validation split, the same grid of
sizes, the same seeds, hence the same training subsets and probe keys), optionally sets
``eps`` from a large probe on the raw data (§4.4.3, :func:`auto_epsilon`), and computes VA,
MI, MDL, SDL and eSC with bootstrap intervals. The result is a
:class:`~frugalrl.represent.report.Comparison` (JSON, plot, Table 4.1).

Two choices where App. 4.A's text and the authors' reprieve code differ are arguments:
``convention`` (the Riemann sum of MDL/SDL: "left", the text's, default; "right", the code's,
which produced Table 4.1) and ``whiten`` (feature normalisation: "per_feature", default;
"global", the code's one scalar mean/std; "none").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import jax
import numpy as np

from frugalrl.core.errors import InputError
from frugalrl.represent.curves import LossDataCurve, check_sizes, default_sizes, loss_data_curve
from frugalrl.represent.data import Task, Whiten, check_whiten, prepare_probe_data
from frugalrl.represent.measures import Convention, Measure, check_convention, compute_measures
from frugalrl.represent.probes import ProbeConfig, per_example_losses, train_probes
from frugalrl.represent.report import Comparison

Representation = np.ndarray | Callable[[Any], Any]

AUTO_EPS_HIDDEN: tuple[int, ...] = (1024, 1024)
"""Width of the large probe that sets ``eps="auto"`` (§4.4.3: "a large model")."""


def auto_epsilon(
    raw_features: Representation,
    labels: Any,
    *,
    task: Task = "classification",
    metric: str = "nll",
    config: ProbeConfig | None = None,
    seed: int = 0,
    val_fraction: float = 0.2,
    val_features: Representation | None = None,
    val_labels: Any = None,
    inputs: Any = None,
    val_inputs: Any = None,
    whiten: Whiten = "per_feature",
) -> float:
    """Loss tolerance from a large probe trained on all the raw training data (§4.4.3).

    "Training a large model on the raw representation of the full evaluation dataset and
    using its validation loss as eps [...] guarantees that eps > H(Y | X)", so SDL is bounded
    for any representation at least as good as the raw data.

    Args:
      raw_features: the raw representation, an (N, D) array or a callable of ``inputs``.
      labels: (N,) class labels or (N,) / (N, T) regression targets.
      task: "classification" or "regression".
      metric: the loss to report ("nll", "error" or "mse").
      config: probe configuration; default ``ProbeConfig(hidden=(1024, 1024))``.
      seed: seed of the validation split and of the probe.
      val_fraction: held-out fraction when no validation set is given.
      val_features: explicit validation features (with ``val_labels``).
      val_labels: explicit validation labels.
      inputs: raw inputs for a callable ``raw_features``.
      val_inputs: raw validation inputs for a callable.
      whiten: feature whitening of the raw data (:func:`prepare_probe_data`); use the same
        mode as the curves whose measures the tolerance is for.

    Returns:
      The mean validation loss of the probe, floored at ``1e-12`` so that it is a valid
      (positive) tolerance; a 0-1 loss of exactly 0 therefore asks for a perfect predictor.
    """
    data = prepare_probe_data(
        raw_features,
        labels,
        task=task,
        val_features=val_features,
        val_labels=val_labels,
        val_fraction=val_fraction,
        seed=seed,
        inputs=inputs,
        val_inputs=val_inputs,
        whiten=whiten,
    )
    cfg = config if config is not None else ProbeConfig(hidden=AUTO_EPS_HIDDEN)
    key = jax.random.fold_in(jax.random.key(seed), 0x5E75)  # distinct from the curves' keys
    params = train_probes(data, [np.arange(data.n_train)], jax.random.split(key, 1), cfg)
    losses = per_example_losses(params, data.x_val, data.y_val, data.task, data.num_classes, cfg)
    if metric not in losses:
        raise InputError(f"metric: {metric!r} is not one of {sorted(losses)} for task {task!r}")
    return max(float(np.mean(losses[metric])), 1e-12)


def _check_seeds(seeds: object) -> int:
    if isinstance(seeds, bool) or not isinstance(seeds, int | np.integer) or seeds < 1:
        raise InputError(f"seeds: must be an integer >= 1, got {seeds!r}")
    return int(seeds)


def _check_eps_arg(eps: object) -> list[float] | None:
    """Return the tolerances, or None for ``"auto"``."""
    if isinstance(eps, str):
        if eps != "auto":
            raise InputError(f"eps: expected numbers > 0 or 'auto', got {eps!r}")
        return None
    values = [eps] if isinstance(eps, int | float | np.number) else list(eps)  # type: ignore[call-overload]
    out = []
    for e in values:
        try:
            f = float(e)
        except (TypeError, ValueError):
            raise InputError(f"eps: expected numbers > 0 or 'auto', got {e!r}") from None
        if not np.isfinite(f) or f <= 0:
            raise InputError(f"eps: each tolerance must be a finite number > 0, got {e!r}")
        out.append(f)
    return out


def evaluate_representations(
    representations: Mapping[str, Representation],
    labels: Any,
    *,
    task: Task = "classification",
    eps: Sequence[float] | float | str = "auto",
    raw: Representation | None = None,
    val_raw: Representation | None = None,
    at: Sequence[int] | None = None,
    sizes: Sequence[int] | np.ndarray | None = None,
    seeds: int = 5,
    config: ProbeConfig = ProbeConfig(),  # noqa: B008 - frozen dataclass, safe default
    eps_config: ProbeConfig | None = None,
    metric: str = "nll",
    seed: int = 0,
    val_fraction: float = 0.2,
    val_labels: Any = None,
    val_representations: Mapping[str, Representation] | None = None,
    inputs: Any = None,
    val_inputs: Any = None,
    n_boot: int = 1000,
    ci: float = 0.95,
    progress: bool = True,
    convention: Convention = "left",
    whiten: Whiten = "per_feature",
) -> Comparison:
    """Loss-data curves and every measure for several representations of one task (§4.5).

    All representations share the validation split (seeded by ``seed``), the grid of sizes and
    the seeds: seed ``s`` at size ``n`` trains on the same ``n`` examples with the same probe
    key for every representation, so the curves differ only through the representation.

    Args:
      representations: name -> (N, D) features or a callable mapping ``inputs`` to features.
      labels: (N,) class labels or (N,) / (N, T) regression targets.
      task: "classification" or "regression".
      eps: loss tolerances for SDL and eSC, or ``"auto"``: the validation loss of a large
        probe (``eps_config``) trained on all of ``raw`` (§4.4.3).
      raw: the raw representation for ``eps="auto"``; default the first representation (a
        note is recorded in the result).
      val_raw: validation features of ``raw`` when an explicit validation set is given.
      at: grid sizes at which VA, MDL, SDL and eSC are reported; default the smallest and
        the largest.
      sizes: the grid of evaluation-set sizes; default ``default_sizes(n_train)``.
      seeds: probes per size (each: its own init and subset), >= 1.
      config: probe configuration for the curves (App. 4.A defaults).
      eps_config: probe for ``eps="auto"``; default ``config`` with hidden ``(1024, 1024)``.
      metric: the loss the measures use: "nll" (default), "error" (classification) or
        "mse" (regression); MDL and SDL are only computed for "nll".
      seed: seed of the validation split, the subsets and the probes.
      val_fraction: held-out fraction when no explicit validation set is given.
      val_labels: labels of an explicit validation set.
      val_representations: name -> validation features (arrays or callables of
        ``val_inputs``); a callable representation without an entry here is applied to
        ``val_inputs``.
      inputs: raw inputs for callable representations.
      val_inputs: raw validation inputs for callable representations.
      n_boot: bootstrap resamples for the intervals.
      ci: confidence level of the intervals.
      progress: show a progress bar while probes train (default; on stderr, only while a
        terminal or notebook is watching); ``False``: no bar.
      convention: Riemann-sum convention of MDL and SDL (:func:`~frugalrl.represent.mdl`):
        "left" (default; App. 4.A's text: left edges, first block at the uniform code) or
        "right" (the authors' reprieve code, from which Table 4.1's numbers come).
      whiten: feature normalisation with training statistics
        (:func:`~frugalrl.represent.prepare_probe_data`): "per_feature" (default),
        "global" (reprieve's one scalar mean and std) or "none"; also used for the raw
        data of ``eps="auto"``.

    Returns:
      A :class:`~frugalrl.represent.report.Comparison` recording ``convention`` and
      ``whiten``.
    """
    if not isinstance(representations, Mapping) or len(representations) == 0:
        raise InputError("representations: expected a non-empty mapping name -> features")
    for name in representations:
        if not isinstance(name, str) or not name:
            raise InputError(f"representations: names must be non-empty strings, got {name!r}")
    n_seeds = _check_seeds(seeds)
    conv = check_convention(convention)
    mode = check_whiten(whiten)
    allowed = ("nll", "error") if task == "classification" else ("nll", "mse")
    if task in ("classification", "regression") and metric not in allowed:
        raise InputError(f"metric: must be one of {allowed} for task {task!r}, got {metric!r}")
    eps_values = _check_eps_arg(eps)
    val_reps = dict(val_representations or {})
    unknown = sorted(set(val_reps) - set(representations))
    if unknown:
        raise InputError(f"val_representations: unknown representations {unknown}")
    if val_reps and val_labels is None:
        raise InputError("val_labels: required with val_representations")

    datasets = {}
    for name, rep in representations.items():
        try:
            datasets[name] = prepare_probe_data(
                rep,
                labels,
                task=task,
                val_features=val_reps.get(name),
                val_labels=val_labels,
                val_fraction=val_fraction,
                seed=seed,
                inputs=inputs if callable(rep) else None,
                val_inputs=val_inputs if callable(rep) or callable(val_reps.get(name)) else None,
                whiten=mode,
            )
        except InputError as err:
            raise InputError(f"{err} (representation {name!r})") from None
    n_train = {d.n_train for d in datasets.values()}
    if len(n_train) != 1:
        raise InputError(f"representations: give different numbers of examples {sorted(n_train)}")
    n_examples = n_train.pop()
    grid = default_sizes(n_examples) if sizes is None else check_sizes(sizes, n_examples)

    notes: list[str] = []
    if eps_values is None:
        if raw is None:
            first = next(iter(representations))
            notes.append(
                f"eps='auto' used the first representation {first!r} as the raw data (no raw given)"
            )
            raw_rep, raw_val = representations[first], val_reps.get(first)
        else:
            raw_rep, raw_val = raw, val_raw
            if val_labels is not None and val_raw is None and not callable(raw):
                raise InputError("val_raw: required with an explicit validation set and array raw")
        eps_cfg = (
            eps_config
            if eps_config is not None
            else dataclasses.replace(config, hidden=AUTO_EPS_HIDDEN)
        )
        try:
            value = auto_epsilon(
                raw_rep,
                labels,
                task=task,
                metric=metric,
                config=eps_cfg,
                seed=seed,
                val_fraction=val_fraction,
                val_features=raw_val,
                val_labels=val_labels,
                inputs=inputs if callable(raw_rep) else None,
                val_inputs=val_inputs if callable(raw_rep) or callable(raw_val) else None,
                whiten=mode,
            )
        except InputError as err:
            raise InputError(f"{err} (raw data for eps='auto')") from None
        eps_values = [value]
        notes.append(
            f"eps={value:.4g}: validation {metric} of a {'x'.join(map(str, eps_cfg.hidden))} probe "
            "trained on all raw training data (thesis 4.4.3)"
        )

    curves: dict[str, LossDataCurve] = {}
    measures: dict[str, list[Measure]] = {}
    for name, data in datasets.items():
        curve = loss_data_curve(
            data, name=name, sizes=grid, seeds=n_seeds, config=config, seed=seed, progress=progress
        )
        curves[name] = curve
        measures[name] = compute_measures(
            curve,
            eps=eps_values,
            at=at,
            metric=metric,
            n_boot=n_boot,
            seed=seed,
            ci=ci,
            convention=conv,
        )
    return Comparison(
        curves=curves,
        measures=measures,
        eps=list(eps_values),
        metric=metric,
        notes=notes,
        n_boot=n_boot,
        ci=ci,
        seed=seed,
        convention=conv,
        whiten=mode,
    )
