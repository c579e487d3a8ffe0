"""frugalrl.offline re-exports its public names, each documented."""

import inspect

import frugalrl.offline as offline


def test_public_names_exist_and_are_documented():
    assert offline.__doc__ and offline.__all__
    missing = [n for n in offline.__all__ if not hasattr(offline, n)]
    assert not missing
    undocumented = [
        n
        for n in offline.__all__
        if (inspect.isfunction(getattr(offline, n)) or inspect.isclass(getattr(offline, n)))
        and not inspect.getdoc(getattr(offline, n))
    ]
    assert not undocumented
