"""Experiment registry: ``name -> module path``, imported lazily.

An experiment is one module with a module-level ``EXPERIMENT``; adding one to the
project is one line in :data:`_BUILTIN`. Names starting with ``_`` are hidden from
:func:`list_experiments` (the runner's own self-test lives there).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from frugalrl.core.errors import InputError
from frugalrl.runner.experiment import Experiment

_BUILTIN: dict[str, str] = {
    # ch. 4: representation evaluation
    "parity": "frugalrl.experiments.parity",
    "mnist": "frugalrl.experiments.mnist",
    # the agents every later chapter builds on
    "agents-sanity": "frugalrl.experiments.agents_sanity",
    # ch. 3: decoupled exploration
    "gridworld-warmstart": "frugalrl.experiments.gridworld_warmstart",
    "gridworld-exploration": "frugalrl.experiments.gridworld_exploration",
    "hallway": "frugalrl.experiments.hallway",
    "control-explore": "frugalrl.experiments.control_explore",
    "deep-presets": "frugalrl.experiments.deep_presets",
    # ch. 5: dynamics-aware embeddings
    "dyne-exploration": "frugalrl.experiments.dyne_exploration",
    "dyne-action-space": "frugalrl.experiments.dyne_action_space",
    "dyne-td3": "frugalrl.experiments.dyne_td3",
    "dyne-k": "frugalrl.experiments.dyne_k",
    "dyne-state-value": "frugalrl.experiments.dyne_state_value",
    "dyne-pixels": "frugalrl.experiments.dyne_pixels",
    # ch. 6: offline contextual bandits
    "bandit-stability": "frugalrl.experiments.bandit_stability",
    "bandit-error": "frugalrl.experiments.bandit_error",
    "bandit-classification": "frugalrl.experiments.bandit_classification",
    # ch. 7: offline RL
    "offline-gridworld": "frugalrl.experiments.offline_gridworld",
    "offline-mujoco": "frugalrl.experiments.offline_mujoco",
    "_selftest": "frugalrl.runner._selftest",
}

_registry: dict[str, str] = dict(_BUILTIN)


@dataclass(frozen=True)
class ListedExperiment:
    """One row of ``frugalrl list``.

    Attributes:
      name: registry name.
      module: the module path it is imported from.
      summary: the experiment's one-line summary, or ``None`` when the import failed.
      error: ``"ExcType: message"`` when the module failed to import, else ``None``.
    """

    name: str
    module: str
    summary: str | None
    error: str | None


def register_experiment(name: str, module: str) -> None:
    """Register (or re-point) an experiment name to a module defining ``EXPERIMENT``.

    Worker processes receive the module path, not the name, so a dynamically registered
    experiment runs on every backend as long as its module is importable there.

    Args:
      name: the name used by :func:`frugalrl.runner.run_experiment` and ``frugalrl run``.
      module: dotted module path, e.g. ``"mypkg.my_experiment"``.
    """
    if not name or "/" in name or name.startswith("."):
        raise InputError(f"name: not a valid experiment name: {name!r}")
    _registry[name] = module


def experiment_names(include_hidden: bool = False) -> list[str]:
    """Registered experiment names (hidden ``_``-prefixed ones only when asked)."""
    return [n for n in _registry if include_hidden or not n.startswith("_")]


def module_path(name: str) -> str:
    """The module path registered for ``name``.

    Raises:
      InputError: unknown name (the message lists the known ones).
    """
    if name not in _registry:
        known = ", ".join(experiment_names()) or "(none)"
        raise InputError(f"experiment: unknown experiment {name!r}; known: {known}")
    return _registry[name]


def load_module_experiment(module: str) -> Experiment:
    """Import ``module`` and return its ``EXPERIMENT`` (used by worker processes)."""
    mod = importlib.import_module(module)
    exp = getattr(mod, "EXPERIMENT", None)
    if not isinstance(exp, Experiment):
        raise TypeError(f"{module} does not define EXPERIMENT = Experiment(...)")
    return exp


def get_experiment(name: str) -> Experiment:
    """Import and return the registered experiment ``name``.

    Raises:
      InputError: unknown name. Import errors of a registered module propagate.
    """
    return load_module_experiment(module_path(name))


def list_experiments() -> list[ListedExperiment]:
    """Every visible experiment with its summary; an import failure is reported, not raised."""
    rows = []
    for name in experiment_names():
        module = _registry[name]
        try:
            exp = load_module_experiment(module)
        except Exception as err:  # shown to the user instead
            rows.append(ListedExperiment(name, module, None, f"{type(err).__name__}: {err}"))
        else:
            rows.append(ListedExperiment(name, module, exp.summary, None))
    return rows
