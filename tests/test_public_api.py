"""Each subpackage re-exports its public names, and every public callable is documented."""

import importlib
import inspect

import pytest

import frugalrl

SUBPACKAGES = [
    "frugalrl.core",
    "frugalrl.represent",
    "frugalrl.runner",
    "frugalrl.agents",
    "frugalrl.bandits",
    "frugalrl.explore",
    "frugalrl.envs",
    "frugalrl.loop",
    "frugalrl.offline",
    "frugalrl.dyne",
]


def test_version():
    assert isinstance(frugalrl.__version__, str) and frugalrl.__version__.count(".") == 2


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_public_names_exist_and_are_documented(name):
    module = importlib.import_module(name)
    assert module.__doc__, f"{name} has no module docstring"
    exported = getattr(module, "__all__", None)
    assert exported, f"{name} defines no __all__"
    undocumented = []
    for attr in exported:
        obj = getattr(module, attr)  # raises if __all__ names something missing
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and not inspect.getdoc(obj):
            undocumented.append(attr)
    assert not undocumented, f"{name}: no docstring on {undocumented}"


def test_the_package_declares_its_types():
    from importlib.resources import files

    assert (files("frugalrl") / "py.typed").is_file()
