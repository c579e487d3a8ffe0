"""The package floors of docs/architecture.md hold: no import runs back up.

Every ``import`` of a ``frugalrl`` module, at module level or inside a function, is read
from the source (``ast``, nothing is imported) and checked against :data:`FLOORS`: a
package may import only packages on a lower floor, so packages on the same floor never
import one another.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "frugalrl"

FLOORS = {
    "_version": 0,
    "core": 0,
    "agents": 1,
    "bandits": 1,
    "envs": 1,
    "represent": 1,
    "runner": 1,
    "loop": 2,
    "dyne": 3,
    "explore": 3,
    "offline": 3,
    "experiments": 4,
    "facade": 4,
    "cli": 5,
    "__init__": 6,
}
"""Package (or top-level module) of ``src/frugalrl`` -> floor, as in docs/architecture.md."""

LAZY_UPWARD = {
    ("loop/learners.py", "explore"),
    ("loop/learners.py", "dyne"),
}
"""The named-learner registry of ``frugalrl train`` builds DEEP, BBE, SAC 2Q and DynE-TD3
inside its factory functions: upward imports allowed there only, and only inside a
function (never when the module loads)."""


def _unit(relative: Path) -> str:
    """The floor unit of a file: its top-level package, or the top-level module itself."""
    return relative.parts[0] if len(relative.parts) > 1 else relative.stem


def _imported_units(source: str, relative: Path) -> list[tuple[str, int, bool]]:
    """``(unit, line, at_module_level)`` for each frugalrl import in the file ``relative``
    (to ``src/frugalrl``) whose text is ``source``."""
    tree = ast.parse(source, filename=str(relative))
    module_level = {id(node) for node in tree.body}
    package = ["frugalrl", *relative.parent.parts]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            names = [module] if node.module else [f"{module}.{a.name}" for a in node.names]
            if module == "frugalrl":
                names = [f"frugalrl.{alias.name}" for alias in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "frugalrl":
                unit = parts[1] if len(parts) > 1 else "__init__"
                found.append((unit, node.lineno, id(node) in module_level))
    return found


def _sources() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def test_every_package_has_a_floor():
    units = {_unit(p.relative_to(PACKAGE)) for p in _sources()}
    missing = sorted(units - set(FLOORS))
    assert not missing, f"give {missing} a floor in docs/architecture.md and FLOORS"


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_import_runs_back_up(path):
    relative = path.relative_to(PACKAGE)
    unit = _unit(relative)
    if unit not in FLOORS:
        pytest.skip(f"{unit} has no floor (see test_every_package_has_a_floor)")
    upward = []
    for target, line, at_module_level in _imported_units(path.read_text(), relative):
        if target == unit or target not in FLOORS:
            continue
        if FLOORS[target] < FLOORS[unit]:
            continue
        if (relative.as_posix(), target) in LAZY_UPWARD and not at_module_level:
            continue
        upward.append(f"{relative}:{line} imports {target} (floor {FLOORS[target]})")
    assert not upward, f"{unit} is on floor {FLOORS[unit]}: " + "; ".join(upward)


def test_the_checker_sees_nested_relative_and_root_imports():
    source = (
        "from .networks import mlp_init\n"
        "from .. import loop\n"
        "import frugalrl.envs.make\n"
        "def f():\n"
        "    from frugalrl.dyne import train_dyne\n"
    )
    got = _imported_units(source, Path("core/example.py"))
    assert got == [("core", 1, True), ("loop", 2, True), ("envs", 3, True), ("dyne", 5, False)]
