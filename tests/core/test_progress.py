"""progress= arguments: bars, none, automatic, or the caller's own callback."""

import pytest

from frugalrl.core import progress as prog
from frugalrl.core.errors import InputError


def test_progress_argument_resolves_to_a_callback_or_none(monkeypatch):
    seen = []

    def mine(phase, done, total):
        seen.append((phase, done, total))

    with prog.resolve_progress(mine) as cb:
        cb("bc", 1, 2)
    assert seen == [("bc", 1, 2)]
    with prog.resolve_progress(False) as cb:
        assert cb is None
    with prog.resolve_progress(True) as cb:
        cb("bc", 5, 10)  # draws a bar; must not fail outside a terminal
        cb("bc", 10, 10)
    monkeypatch.setattr(prog, "interactive", lambda: False)
    with prog.resolve_progress(None) as cb:
        assert cb is None
    monkeypatch.setattr(prog, "interactive", lambda: True)
    with prog.resolve_progress(None) as cb:
        assert callable(cb)
    with pytest.raises(InputError, match="^progress"), prog.resolve_progress("yes"):
        pass
